// `trajectory: {type: waypoints, ...}`: times and joint angles, in the file itself (`points:`)
// or in a CSV file beside it (`csv:`), joined by controller::waypoint_trajectory.

#include <charconv>
#include <cmath>
#include <string>
#include <system_error>
#include <vector>

#include "qarm/config/config_error.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/controller/trajectory.hpp"
#include "scenario_sections.hpp"

namespace qarm::config {
namespace {

std::string column_name(std::size_t column) {
  return column == 0 ? std::string("t_s") : "q" + std::to_string(column) + "_rad";
}

/// The time rules every waypoint keeps; empty when `t` keeps them after `previous` (none for
/// the first point).
std::string time_rule_broken(double t, const double* previous) {
  if (previous == nullptr) return t == 0.0 ? "" : "the first waypoint must be at t_s = 0";
  if (!(t <= kMaxWaypointTimeS))
    return "must be at most " + std::to_string(static_cast<long>(kMaxWaypointTimeS)) + " s";
  if (!(t >= *previous + kMinWaypointGapS)) return "must be at least 1 ms after the previous waypoint's t_s";
  return {};
}

struct Waypoints {
  std::vector<double> times;
  std::vector<std::vector<double>> points;
};

/// One CSV line of numbers: t_s, then one angle per joint; false if its first cell is not a number.
bool parse_number(std::string_view cell, double& out) {
  while (!cell.empty() && (cell.front() == ' ' || cell.front() == '\t')) cell.remove_prefix(1);
  while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\t' || cell.back() == '\r')) cell.remove_suffix(1);
  if (cell.empty()) return false;
  const char* end = cell.data() + cell.size();
  const auto [ptr, ec] = std::from_chars(cell.data(), end, out);
  return ec == std::errc() && ptr == end;
}

Waypoints read_csv(const std::string& path, const std::string& text, std::size_t joints, const std::stop_token& stop) {
  Waypoints w;
  const auto fail = [&](int line, std::size_t column, const std::string& rule) {
    throw ConfigError(path, line, static_cast<int>(column) + 1, column_name(column), rule, "");
  };
  int line_number = 0;
  bool seen_row = false;
  std::size_t at = 0;
  while (at < text.size()) {
    std::size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const std::string_view line(text.data() + at, end - at);
    at = end + 1;
    ++line_number;
    if (line_number % 1024 == 0 && stop.stop_requested()) throw LoadCancelled();
    if (line.find_first_not_of(" \t\r") == std::string_view::npos || line.front() == '#') continue;
    std::vector<std::string_view> cells;
    for (std::size_t from = 0;;) {
      const std::size_t comma = line.find(',', from);
      cells.push_back(line.substr(from, comma == std::string_view::npos ? std::string_view::npos : comma - from));
      if (comma == std::string_view::npos) break;
      from = comma + 1;
    }
    double first = 0.0;
    if (!seen_row && !parse_number(cells[0], first)) {
      seen_row = true;  // a header: its names are the columns', whatever they say
      if (cells.size() != joints + 1) fail(line_number, 0, "the header needs t_s and one column per joint");
      continue;
    }
    seen_row = true;
    if (cells.size() != joints + 1) {
      fail(line_number, 0,
           "needs " + std::to_string(joints + 1) + " comma-separated numbers: t_s and one angle per joint");
    }
    std::vector<double> q(joints);
    double t = 0.0;
    for (std::size_t c = 0; c <= joints; ++c) {
      double v = 0.0;
      if (!parse_number(cells[c], v) || !std::isfinite(v)) fail(line_number, c, "must be a finite number");
      (c == 0 ? t : q[c - 1]) = v;
    }
    const std::string broken = time_rule_broken(t, w.times.empty() ? nullptr : &w.times.back());
    if (!broken.empty()) fail(line_number, 0, broken);
    if (w.times.size() >= kMaxWaypoints)
      fail(line_number, 0, "at most " + std::to_string(kMaxWaypoints) + " waypoints");
    w.times.push_back(t);
    w.points.push_back(std::move(q));
  }
  if (w.times.size() < 2) throw ConfigError(path, 0, 0, "t_s", "a waypoint file needs at least 2 waypoints", "");
  return w;
}

}  // namespace

std::vector<controller::JointTrajectory> read_waypoints(MapReader& trajectory, int joint_count, const FileReader& read,
                                                        const std::stop_token& stop) {
  const auto n = static_cast<std::size_t>(joint_count);
  trajectory.choice("type", {"waypoints"});
  const bool points = trajectory.has("points");
  if (points == trajectory.has("csv")) trajectory.fail("points", "waypoints need exactly one of points: or csv:");
  Waypoints w;
  if (points) {
    for (MapReader& p : trajectory.map_sequence("points", 2, kMaxWaypoints)) {
      if (w.times.size() % 1024 == 0 && stop.stop_requested()) throw LoadCancelled();
      const double t = p.number("t_s", non_negative());
      const std::string broken = time_rule_broken(t, w.times.empty() ? nullptr : &w.times.back());
      if (!broken.empty()) p.fail("t_s", broken);
      w.times.push_back(t);
      w.points.push_back(p.numbers("q_rad", n, finite()));
      p.finish();
    }
  } else {
    const std::string csv = resolve(trajectory.file(), trajectory.text("csv"));
    w = read_csv(csv, read(csv), n, stop);
  }
  trajectory.finish();
  auto joints = controller::waypoint_trajectory(w.times, w.points, stop);
  if (stop.stop_requested()) throw LoadCancelled();
  return joints;
}

}  // namespace qarm::config
