// qarmctl: talks to a running qarmd over its command socket (docs/commands.md). Human output
// by default, one JSON object per line with --json.

#include <CLI/CLI.hpp>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "qarm/daemon/apps/finite_number.hpp"
#include "qarm/daemon/apps/guarded_main.hpp"
#include "qarm/daemon/protocol/command_client.hpp"
#include "qarm/daemon/protocol/command_protocol.hpp"

namespace {

using nlohmann::json;

constexpr int kExitRefused = 1;       // qarmd answered with an error
constexpr int kExitNoDaemon = 3;      // no socket, no answer
constexpr int kExitStartRefused = 6;  // the envelope cannot carry the arm's start, as qarmd's own exit 6

bool start_refused_by_envelope(const json& reply) {
  const std::string reason = reply.value("reason", std::string());
  return reason == "start_outside_envelope" || reason.starts_with("start_needs_") || reason.starts_with("start_no_");
}

constexpr int kExitUsage = 2;  // as CLI11's own for a bad command line

volatile std::sig_atomic_t interrupted = 0;

/// "0,0.3,-0.2,0" as numbers: each finite, the whole text used; none when not.
std::optional<std::vector<double>> parse_angles(const std::string& text) {
  std::vector<double> out;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t comma = std::min(text.find(',', at), text.size());
    const std::string cell = text.substr(at, comma - at);
    char* end = nullptr;
    const double v = std::strtod(cell.c_str(), &end);
    if (cell.empty() || end != cell.c_str() + cell.size() || !std::isfinite(v)) return std::nullopt;
    out.push_back(v);
    at = comma + 1;
  }
  return out;
}

std::string number(const json& v, int precision = 4) {
  if (!v.is_number()) return "-";
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", precision, v.get<double>());
  return text;
}

void print_timing(const char* name, const json& t) {
  std::printf("  %-12s p50 %8.1f  p99 %8.1f  p99.9 %8.1f  max %8.1f\n", name, t.value("p50", 0.0), t.value("p99", 0.0),
              t.value("p99_9", 0.0), t.value("max", 0.0));
}

void print_fault(const json& fault) {
  if (fault.is_null()) {
    std::printf("fault: none\n");
    return;
  }
  const std::string joint = fault["joint"].is_null() ? "" : ", joint " + std::to_string(fault["joint"].get<int>());
  std::printf("fault: %s %s%s at t = %.3f s%s\n", fault.value("latched", false) ? "LATCHED" : "last (cleared)",
              fault.value("reason", std::string()).c_str(), joint.c_str(), fault.value("time", 0.0),
              fault.value("latched", false) ? "  (qarmctl clear-fault)" : "");
}

void print_status(const json& s) {
  std::printf("qarmd: %s, run %ld at t = %.3f s (%s mode, up %.1f s, cycle %ld)\n", s.value("state", "?").c_str(),
              s.value("runs", 0L), s.value("t", 0.0), s.value("mode", "?").c_str(), s.value("uptime", 0.0),
              s.value("cycle", 0L));
  std::printf(
      "joint    q [rad]  ref [rad]    e [rad]  bound [rad]  |e|/bound  dq [rad/s]  c2 [rad/s]  tau [N m]    d_hat  "
      "heat room\n");
  for (const json& j : s["joints"]) {
    const double bound = j.value("bound", 0.0);
    const std::string ratio = bound > 0.0 ? number(std::abs(j.value("e", 0.0)) / bound, 3) : "-";
    const std::string room = j.contains("thermal_headroom_pct") && j["thermal_headroom_pct"].is_number()
                                 ? number(j["thermal_headroom_pct"], 1) + " %"
                                 : "-";
    std::printf("%5d %10s %10s %10s %12s %10s %11s %11s %10s %8s %10s\n", j.value("joint", 0), number(j["q"]).c_str(),
                number(j["q_ref"]).c_str(), number(j["e"]).c_str(), number(j["bound"]).c_str(), ratio.c_str(),
                number(j["dq"], 3).c_str(), number(j["dq_bound"], 2).c_str(), number(j["tau"], 3).c_str(),
                number(j["d_hat"], 2).c_str(), room.c_str());
  }
  std::printf("timing [us]:\n");
  print_timing("wake latency", s["latency_us"]["wake"]);
  print_timing("compute", s["latency_us"]["compute"]);
  print_timing("HAL I/O", s["latency_us"]["hal_io"]);
  std::printf("overruns: %ld   faults: %ld (cleared %ld)\n", s.value("overruns", 0L), s.value("faults", 0L),
              s.value("faults_cleared", 0L));
  print_fault(s["fault"]);
  std::printf("gains: %s (reloads %ld%s)\n", s.value("gains", "").c_str(), s.value("reloads", 0L),
              s.value("blending", false) ? ", blending" : "");
  std::printf("trajectory: %s\n", s.value("trajectory", "").c_str());
}

void print_stats(const json& s) {
  std::printf("cycles %ld (up %.1f s), runs %ld, overruns %ld (missed periods %ld), HAL errors %ld\n",
              s.value("cycles", 0L), s.value("uptime", 0.0), s.value("runs", 0L), s.value("overruns", 0L),
              s.value("missed_periods", 0L), s.value("hal_errors", 0L));
  std::printf("faults %ld (cleared %ld), reloads %ld\n", s.value("faults", 0L), s.value("faults_cleared", 0L),
              s.value("reloads", 0L));
  std::printf("timing [us]:\n");
  print_timing("wake latency", s["latency_us"]["wake"]);
  print_timing("compute", s["latency_us"]["compute"]);
  print_timing("HAL I/O", s["latency_us"]["hal_io"]);
  const json& t = s["telemetry"];
  std::printf("telemetry: %ld samples pushed, %ld dropped, %ld events dropped, in %s\n", t.value("samples_pushed", 0L),
              t.value("samples_dropped", 0L), t.value("events_dropped", 0L), t.value("directory", "").c_str());
  const json& c = s["clients"];
  std::printf(
      "clients: %ld connected, %ld accepted, %ld refused; requests %ld, malformed %ld, oversized %ld, "
      "timed out %ld, slow readers %ld, tail lines dropped %ld\n",
      c.value("connected", 0L), c.value("accepted", 0L), c.value("refused", 0L), c.value("requests", 0L),
      c.value("malformed", 0L), c.value("oversized", 0L), c.value("timed_out", 0L), c.value("slow_readers", 0L),
      c.value("tail_lines_dropped", 0L));
}

void print_tail(const json& t) {
  std::printf("t %9.3f  %-8s  |e|/bound", t.value("t", 0.0), t.value("state", "?").c_str());
  for (std::size_t i = 0; i < t["e"].size(); ++i) {
    const double bound = t["bound"][i].is_number() ? t["bound"][i].get<double>() : 0.0;
    const double e = t["e"][i].is_number() ? t["e"][i].get<double>() : 0.0;
    std::printf(" %6s", bound > 0.0 ? number(std::abs(e) / bound, 3).c_str() : "-");
  }
  std::printf("  tau [N m]");
  for (const json& v : t["tau"]) std::printf(" %7s", number(v, 3).c_str());
  std::printf("\n");
  std::fflush(stdout);
}

using Kind = qarm::daemon::protocol::Request::Kind;

void print_result(Kind command, const json& r) {
  const std::string result = r.value("result", "");
  if (command == Kind::Start) {
    std::printf("%s at cycle %ld%s%s\n",
                result == "resumed" ? "resumed" : (result == "streaming" ? "streaming" : "started"),
                r.value("cycle", 0L),
                r.contains("trajectory") ? ("; trajectory " + r["trajectory"].get<std::string>()).c_str() : "",
                r.contains("telemetry") ? ("; telemetry in " + r["telemetry"].get<std::string>()).c_str() : "");
  } else if (command == Kind::MoveTo || command == Kind::Home) {
    std::printf("%s over %s s from cycle %ld%s%s; it holds there when it arrives\n",
                result == "started" ? "started a run: moving" : "moving", number(r["duration_s"], 3).c_str(),
                r.value("cycle", 0L), r.contains("goal_rad") ? (" to " + r["goal_rad"].dump()).c_str() : "",
                r.contains("goal_rad") ? " rad" : "");
  } else if (command == Kind::Recover && result == "recovering") {
    std::printf("recovering: moving over %s s from cycle %ld%s%s back inside the limits; then the controlled stop\n",
                number(r["duration_s"], 3).c_str(), r.value("cycle", 0L),
                r.contains("goal_rad") ? (" to " + r["goal_rad"].dump()).c_str() : "",
                r.contains("goal_rad") ? " rad" : "");
  } else if (command == Kind::Reload) {
    const double blend = r.value("blend_s", 0.0);
    std::printf("gains %s in use from cycle %ld%s\n", r.value("gains", "").c_str(), r.value("cycle", 0L),
                blend > 0.0 ? (", torque blended over " + number(r["blend_s"], 3) + " s").c_str() : "");
  } else {
    std::printf("%s: %s at cycle %ld\n", std::string(qarm::daemon::protocol::to_string(command)).c_str(),
                result.c_str(), r.value("cycle", 0L));
  }
}

std::string absolute(const std::string& path) {
  if (path.empty()) return path;
  return std::filesystem::absolute(path).lexically_normal().string();
}

/// What the command line says.
struct Options {
  std::string socket_path;
  bool as_json = false;
  double timeout_s = 5.0;
  std::string trajectory, gains;
  bool stream = false;
  double payload_kg = -1.0;  ///< start --payload; < 0: not given
  double rate_hz = 10.0;
  long count = 0;
  std::vector<std::string> goal_text;
  double move_s = 0.0;
};

/// qarmctl's options and subcommands, the subcommands named as the protocol's commands.
void add_options(CLI::App& app, Options& o) {
  const char* env_socket = std::getenv("QARMD_SOCKET");
  o.socket_path = env_socket != nullptr && *env_socket != '\0' ? env_socket : "/run/qarmd/qarmd.sock";
  app.add_option("--socket", o.socket_path, "qarmd's command socket (or QARMD_SOCKET)")->capture_default_str();
  app.add_flag("--json", o.as_json, "Print qarmd's answers as JSON lines");
  app.add_option("--timeout", o.timeout_s, "Seconds to wait for an answer")
      ->check(qarm::daemon::apps::finite_number())
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.set_version_flag("--version", std::string("qarmctl ") + QARM_VERSION);
  app.require_subcommand(1);

  app.add_subcommand("status", "State, run time, per-joint error against the envelope, latency, faults");
  auto* start = app.add_subcommand("start", "Start a run (ready), or resume one (holding)");
  start->add_option("trajectory", o.trajectory, "A trajectory file (config/trajectories/); default: the current one");
  start->add_flag("--stream", o.stream,
                  "The reference comes from the setpoint stream (commands.stream_socket, docs/streaming.md)");
  start
      ->add_option("--payload", o.payload_kg,
                   "The payload the arm carries in this run [kg], put into the law's model (default: the trajectory "
                   "file's payload_kg, else none)")
      ->check(qarm::daemon::apps::finite_number())
      ->check(CLI::Range(0.0, 10.0));
  app.add_subcommand("stop", "Slow to rest along the path, hold, then torque off");
  app.add_subcommand("hold", "Slow to rest along the path and hold there, torque on, until start or stop");
  app.add_subcommand("clear-fault", "Recover the hardware and clear a latched fault (torque stays off)");
  app.add_subcommand("recover",
                     "A fault with a joint a little outside its limits: move it back inside slowly (every check "
                     "armed), stop, and clear the fault");
  auto* reload = app.add_subcommand("reload", "Load a gain file (validated first) and blend it in");
  reload->add_option("gains", o.gains, "A gain file; default: the one in use");
  auto* move_to = app.add_subcommand(
      "move-to", "Move smoothly to joint angles, from where the arm holds or stands, then hold there");
  move_to->add_option("q", o.goal_text, "The goal, one angle per joint [rad]: Q1,Q2,Q3,Q4 or Q1 Q2 Q3 Q4")
      ->required()
      ->allow_extra_args();
  auto* home = app.add_subcommand("home", "Move to motion.home_rad (all 0 by default), then hold there");
  for (CLI::App* move : {move_to, home}) {
    move->add_option("--duration", o.move_s, "Seconds the move takes (default: the shortest the limits allow)")
        ->check(qarm::daemon::apps::finite_number())
        ->check(CLI::Range(1e-3, 3600.0));
  }
  app.add_subcommand("stats", "Counters: cycles, overruns, latency, telemetry, clients");
  auto* tail = app.add_subcommand("tail", "Live telemetry at a decimated rate, until Ctrl-C");
  tail->add_option("--rate", o.rate_hz, "Lines per second (0.1 to 50)")
      ->check(qarm::daemon::apps::finite_number())
      ->check(CLI::Range(0.1, 50.0))
      ->capture_default_str();
  tail->add_option("--count", o.count, "Stop after this many lines (0: until Ctrl-C)")->check(CLI::NonNegativeNumber);
}

/// The request the subcommand `name` and the options make; none (said on stderr) for a goal
/// that is not finite angles.
std::optional<qarm::daemon::protocol::Request> request_of(const std::string& name, const Options& o) {
  qarm::daemon::protocol::Request request;
  request.kind = qarm::daemon::protocol::parse_kind(name).value_or(Kind::Status);
  if (request.kind == Kind::Start) request.path = absolute(o.trajectory);
  if (request.kind == Kind::Start) request.stream = o.stream;
  if (request.kind == Kind::Start && o.payload_kg >= 0.0) request.payload_kg = o.payload_kg;
  if (request.kind == Kind::Reload) request.path = absolute(o.gains);
  if (request.kind == Kind::Tail) request.rate_hz = o.rate_hz;
  if (request.kind == Kind::MoveTo || request.kind == Kind::Home) request.duration_s = o.move_s;
  if (request.kind == Kind::MoveTo) {
    std::string joined;
    for (const std::string& part : o.goal_text) joined += (joined.empty() ? "" : ",") + part;
    const std::optional<std::vector<double>> goal = parse_angles(joined);
    if (!goal) {
      std::fprintf(stderr, "qarmctl: move-to: the goal must be finite angles [rad], e.g. 0,0.3,-0.2,0\n");
      return std::nullopt;
    }
    request.goal_rad = *goal;
  }
  return request;
}

using End = qarm::daemon::protocol::CommandClient::End;

/// A read that failed: qarmd closed the connection, or did not answer in time.
int no_answer(const qarm::daemon::protocol::CommandClient& client) {
  const bool closed = client.end() == End::Closed || client.end() == End::Interrupted;
  std::fprintf(stderr, "qarmctl: %s\n",
               closed ? "qarmd closed the connection without an answer" : client.error().c_str());
  return kExitNoDaemon;
}

/// The lines a tail sends after its answer, until --count or Ctrl-C.
int follow_tail(qarm::daemon::protocol::CommandClient& client, const Options& o) {
  client.set_timeout(std::max(o.timeout_s, 2.0 / o.rate_hz));
  for (long n = 0; (o.count == 0 || n < o.count) && interrupted == 0;) {
    const std::optional<std::string> next = client.read_line(&interrupted);
    if (!next) {
      if (client.end() == End::Timeout || client.end() == End::Error) return no_answer(client);
      break;
    }
    ++n;
    if (o.as_json) {
      std::printf("%s\n", next->c_str());
      std::fflush(stdout);
      continue;
    }
    const json sample = json::parse(*next, nullptr, false);
    if (!sample.is_discarded()) print_tail(sample);
  }
  return 0;
}

/// Sends `request`, reads qarmd's answer and prints it; the exit status.
int exchange(const qarm::daemon::protocol::Request& request, const Options& o) {
  qarm::daemon::protocol::CommandClient client(o.socket_path, o.timeout_s);
  if (!client.connected()) {
    std::fprintf(stderr, "qarmctl: %s\n", client.error().c_str());
    return kExitNoDaemon;
  }
  // A refusal may wait to be read with the connection closed behind it: read anyway.
  const bool sent = client.send(qarm::daemon::protocol::request_line(request));
  const std::string send_error = sent ? std::string() : client.error();
  const std::optional<std::string> line = client.read_line(&interrupted);
  if (!line && !sent) {
    std::fprintf(stderr, "qarmctl: %s\n", send_error.c_str());
    return kExitNoDaemon;
  }
  if (!line) return no_answer(client);
  const json reply = json::parse(*line, nullptr, false);
  if (reply.is_discarded() || !reply.is_object()) {
    std::fprintf(stderr, "qarmctl: qarmd sent something that is not JSON: %s\n", line->c_str());
    return kExitNoDaemon;
  }
  if (o.as_json) std::printf("%s\n", line->c_str());
  if (!reply.value("ok", false)) {
    if (!o.as_json) std::fprintf(stderr, "qarmctl: %s\n", reply.value("error", std::string("refused")).c_str());
    return start_refused_by_envelope(reply) ? kExitStartRefused : kExitRefused;
  }
  if (request.kind == Kind::Tail) return follow_tail(client, o);
  if (o.as_json) return 0;
  if (request.kind == Kind::Status) {
    print_status(reply["status"]);
  } else if (request.kind == Kind::Stats) {
    print_stats(reply["stats"]);
  } else {
    print_result(request.kind, reply);
  }
  return 0;
}

int run(int argc, char** argv) {
  CLI::App app{"qarmctl: command a running qarmd over its socket."};
  Options options;
  add_options(app, options);
  CLI11_PARSE(app, argc, argv);
  const std::optional<qarm::daemon::protocol::Request> request =
      request_of(app.get_subcommands().front()->get_name(), options);
  if (!request) return kExitUsage;

  struct sigaction action {};
  action.sa_handler = [](int) { interrupted = 1; };
  sigaction(SIGINT, &action, nullptr);  // no SA_RESTART: a blocked read returns
  sigaction(SIGTERM, &action, nullptr);
  try {
    return exchange(*request, options);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qarmctl: %s\n", e.what());
    return kExitNoDaemon;
  }
}

}  // namespace

int main(int argc, char** argv) {
  return qarm::daemon::apps::guarded_main("qarmctl", kExitNoDaemon, [&] { return run(argc, argv); });
}
