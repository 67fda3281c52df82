#include "qarm/controller/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace qarm::controller {
namespace {

/// The quintic on [0, d] with position, velocity and acceleration (p0, v0, a0) at 0 and
/// (p1, v1, a1) at d.
QuinticSegment hermite(double t0, double d, double p0, double v0, double a0, double p1, double v1, double a1) {
  const double h = p1 - p0;
  QuinticSegment s;
  s.t0_s = t0;
  s.duration_s = d;
  s.c = {p0,
         v0,
         0.5 * a0,
         (20.0 * h - (8.0 * v1 + 12.0 * v0) * d - (3.0 * a0 - a1) * d * d) / (2.0 * d * d * d),
         (-30.0 * h + (14.0 * v1 + 16.0 * v0) * d + (3.0 * a0 - 2.0 * a1) * d * d) / (2.0 * d * d * d * d),
         (12.0 * h - 6.0 * (v1 + v0) * d + (a1 - a0) * d * d) / (2.0 * d * d * d * d * d)};
  return s;
}

JointSample evaluate_waypoints(const JointTrajectory& j, double t) noexcept {
  const std::vector<QuinticSegment>& segments = j.segments;
  if (segments.empty()) return {j.offset_rad, 0.0, 0.0};
  if (!(t > 0.0)) return {segments.front().c[0], 0.0, 0.0};
  const QuinticSegment& last = segments.back();
  // At rest at the last point, exactly (the polynomial reaches it only to rounding).
  if (t >= last.t0_s + last.duration_s) return {j.offset_rad, 0.0, 0.0};
  // The last segment starting at or before t.
  const auto after = std::upper_bound(segments.begin(), segments.end(), t,
                                      [](double time, const QuinticSegment& s) { return time < s.t0_s; });
  if (after == segments.begin()) return {segments.front().c[0], 0.0, 0.0};  // before a first point later than 0
  const QuinticSegment& s = *(after - 1);
  return evaluate_segment(s, t - s.t0_s);
}

double sampled_peak_speed(const std::vector<QuinticSegment>& segments, const std::stop_token& stop) {
  constexpr int kSamples = 256;
  double peak = 0.0;
  for (std::size_t j = 0; j < segments.size(); ++j) {
    if (j % 1024 == 0 && stop.stop_requested()) return peak;
    const QuinticSegment& s = segments[j];
    for (int k = 0; k <= kSamples; ++k) {
      const double u = s.duration_s * static_cast<double>(k) / kSamples;
      peak = std::max(peak, std::abs(evaluate_segment(s, u).velocity));
    }
  }
  return peak * 1.001;
}

}  // namespace

JointSample evaluate_segment(const QuinticSegment& s, double u) noexcept {
  const auto& c = s.c;
  return {c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5])))),
          c[1] + u * (2.0 * c[2] + u * (3.0 * c[3] + u * (4.0 * c[4] + u * 5.0 * c[5]))),
          2.0 * c[2] + u * (6.0 * c[3] + u * (12.0 * c[4] + u * 20.0 * c[5]))};
}

JointSample evaluate_waypoint_segment(const JointTrajectory& joint, std::size_t k, double t) noexcept {
  const std::vector<QuinticSegment>& segments = joint.segments;
  const QuinticSegment& last = segments.back();
  if (!(t > 0.0)) return {segments.front().c[0], 0.0, 0.0};
  if (t >= last.t0_s + last.duration_s) return {joint.offset_rad, 0.0, 0.0};
  // As evaluate_trajectory chooses: the last segment starting at or before t.
  const QuinticSegment& s = k + 1 < segments.size() && t >= segments[k + 1].t0_s ? segments[k + 1] : segments[k];
  return evaluate_segment(s, t - s.t0_s);
}

JointTrajectory JointTrajectory::paper_experiment() {
  JointTrajectory t;
  t.kind = TrajectoryKind::PaperExperiment;
  t.amplitude_rad = 0.5;
  t.period_s = 15.0;
  t.offset_rad = -0.25;
  t.slope_rad_s = 0.25 / 30.0;
  return t;
}

void evaluate_trajectory(const std::vector<JointTrajectory>& joints, double t_s, ReferenceSample& out) noexcept {
  const auto n = static_cast<Eigen::Index>(joints.size());
  out.position.resize(n);
  out.velocity.resize(n);
  out.acceleration.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const JointTrajectory& j = joints[static_cast<std::size_t>(i)];
    if (j.kind == TrajectoryKind::Constant) {
      out.position[i] = j.offset_rad;
      out.velocity[i] = 0.0;
      out.acceleration[i] = 0.0;
      continue;
    }
    if (j.kind == TrajectoryKind::Waypoints) {
      const JointSample e = evaluate_waypoints(j, t_s);
      out.position[i] = e.position;
      out.velocity[i] = e.velocity;
      out.acceleration[i] = e.acceleration;
      continue;
    }
    const double w = 2.0 * std::numbers::pi / j.period_s;
    const double angle = w * t_s + j.phase_rad;
    const double s = std::sin(angle);
    const double c = std::cos(angle);
    out.position[i] = j.offset_rad + j.slope_rad_s * t_s + j.amplitude_rad * s;
    out.velocity[i] = j.slope_rad_s + j.amplitude_rad * w * c;
    out.acceleration[i] = -j.amplitude_rad * w * w * s;
  }
}

double peak_velocity(const JointTrajectory& joint) noexcept {
  if (joint.kind == TrajectoryKind::Constant) return 0.0;
  if (joint.kind == TrajectoryKind::Waypoints) return joint.peak_speed_rad_s;
  return std::abs(joint.slope_rad_s) + std::abs(joint.amplitude_rad) * 2.0 * std::numbers::pi / joint.period_s;
}

double trajectory_end(const std::vector<JointTrajectory>& joints) noexcept {
  double end = -1.0;
  for (const JointTrajectory& j : joints) {
    if (j.kind == TrajectoryKind::Sinusoid || j.kind == TrajectoryKind::PaperExperiment) {
      return std::numeric_limits<double>::infinity();
    }
    if (j.kind == TrajectoryKind::Waypoints && !j.segments.empty()) {
      end = std::max(end, j.segments.back().t0_s + j.segments.back().duration_s);
    }
  }
  return end < 0.0 ? std::numeric_limits<double>::infinity() : end;
}

std::vector<JointTrajectory> waypoint_trajectory(const std::vector<double>& times_s,
                                                 const std::vector<std::vector<double>>& points,
                                                 const std::stop_token& stop) {
  const std::size_t m = times_s.size();
  if (m < 2 || points.size() != m) throw std::invalid_argument("waypoints: at least 2 points, one per time");
  const std::size_t n = points.front().size();
  for (std::size_t k = 0; k < m; ++k) {
    if (points[k].size() != n) throw std::invalid_argument("waypoints: every point needs one angle per joint");
    if (k > 0 && !(times_s[k] > times_s[k - 1])) throw std::invalid_argument("waypoints: times must increase");
  }
  std::vector<JointTrajectory> out(n);
  std::vector<double> v(m), a(m);
  for (std::size_t i = 0; i < n; ++i) {
    if (stop.stop_requested()) return out;
    const auto slope = [&](std::size_t k) { return (points[k + 1][i] - points[k][i]) / (times_s[k + 1] - times_s[k]); };
    v.front() = v.back() = 0.0;
    for (std::size_t k = 1; k + 1 < m; ++k) {
      const double before = slope(k - 1);
      const double after = slope(k);
      const double d_before = times_s[k] - times_s[k - 1];
      const double d_after = times_s[k + 1] - times_s[k];
      // Fritsch and Butland's weighted harmonic mean: between the two slopes' sign, at most
      // three times the smaller, so a slow segment beside a fast one stays slow.
      v[k] = before * after <= 0.0 ? 0.0
                                   : 3.0 * (d_before + d_after) /
                                         ((2.0 * d_after + d_before) / before + (d_after + 2.0 * d_before) / after);
    }
    a.front() = a.back() = 0.0;
    for (std::size_t k = 1; k + 1 < m; ++k) a[k] = (v[k + 1] - v[k - 1]) / (times_s[k + 1] - times_s[k - 1]);
    JointTrajectory& j = out[i];
    j.kind = TrajectoryKind::Waypoints;
    j.offset_rad = points.back()[i];
    j.segments.reserve(m - 1);
    for (std::size_t k = 0; k + 1 < m; ++k) {
      j.segments.push_back(hermite(times_s[k], times_s[k + 1] - times_s[k], points[k][i], v[k], a[k], points[k + 1][i],
                                   v[k + 1], a[k + 1]));
    }
    j.peak_speed_rad_s = sampled_peak_speed(j.segments, stop);
  }
  return out;
}

MoveDuration shortest_move(const std::vector<double>& from, const std::vector<double>& to, const MoveLimits& limits) {
  MoveDuration out;
  for (std::size_t i = 0; i < from.size() && i < to.size(); ++i) {
    const double distance = std::abs(to[i] - from[i]);
    if (distance == 0.0) continue;
    const double by_speed = kMinimumJerkPeakSpeed * distance / limits.speed_rad_s.at(i);
    const double by_acceleration =
        std::sqrt(kMinimumJerkPeakAcceleration * distance / limits.acceleration_rad_s2.at(i));
    const double needed = std::max(by_speed, by_acceleration);
    if (needed > out.duration_s) out = MoveDuration{needed, static_cast<int>(i)};
  }
  return out;
}

std::vector<JointTrajectory> joint_move(const std::vector<double>& from, const std::vector<double>& to,
                                        double duration_s) {
  if (!(duration_s > 0.0) || !std::isfinite(duration_s)) throw std::invalid_argument("a move needs a duration > 0");
  return waypoint_trajectory({0.0, duration_s}, {from, to});
}

}  // namespace qarm::controller
