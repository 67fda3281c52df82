// The command socket against an in-process qarmd in loop.mode service on the simulated plant
// and the virtual clock: start, hold, resume, stop, clear-fault, reload, status, stats, tail,
// and clients that are malformed, oversized, slow, gone or not allowed.

#include <grp.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>
#include <vector>

#include <spdlog/sinks/ostream_sink.h>

#include "cli_support.hpp"
#include "command_client.hpp"
#include "daemon_test_support.hpp"
#include "qarm/daemon/protocol/command_protocol.hpp"
#include "service_fixture.hpp"
#include "test_paths.hpp"

namespace qarm::daemon {
namespace {

using nlohmann::json;

std::string state_of(const json& status) { return status.value("state", std::string()); }

std::vector<std::vector<double>> csv_rows(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(std::move(row));
  }
  return rows;
}

/// Column of joint j (0-based) for one of xd, q, e, bound, dq, dq_bound, tau, dhat, d (0..8).
std::size_t column(int joint, int field) {
  return 1 + static_cast<std::size_t>(joint) * 9 + static_cast<std::size_t>(field);
}
constexpr int kTau = 6;
constexpr int kDhat = 7;

TEST(CommandProtocol, ParsesEveryCommandAndItsArgument) {
  struct Case {
    const char* line;
    Request::Kind kind;
    const char* path;
    double rate;
  };
  for (const Case& c : {Case{R"({"cmd":"status"})", Request::Kind::Status, "", 10.0},
                        Case{R"({"cmd":"start","trajectory":"/t.yaml"})", Request::Kind::Start, "/t.yaml", 10.0},
                        Case{R"({"cmd":"start"})", Request::Kind::Start, "", 10.0},
                        Case{R"({"cmd":"stop"})", Request::Kind::Stop, "", 10.0},
                        Case{R"({"cmd":"hold","id":3})", Request::Kind::Hold, "", 10.0},
                        Case{R"({"cmd":"clear-fault"})", Request::Kind::ClearFault, "", 10.0},
                        Case{R"({"cmd":"reload","gains":"g.yaml"})", Request::Kind::Reload, "g.yaml", 10.0},
                        Case{R"({"cmd":"stats"})", Request::Kind::Stats, "", 10.0},
                        Case{R"({"cmd":"tail","rate_hz":25})", Request::Kind::Tail, "", 25.0}}) {
    const ParsedRequest p = parse_request(c.line);
    ASSERT_TRUE(p.ok) << c.line << ": " << p.error;
    EXPECT_EQ(p.request.kind, c.kind) << c.line;
    EXPECT_EQ(p.request.path, c.path) << c.line;
    EXPECT_DOUBLE_EQ(p.request.rate_hz, c.rate) << c.line;
  }
  EXPECT_EQ(parse_request(R"({"cmd":"hold","id":3})").request.id, 3);
}

TEST(CommandProtocol, RefusesWhatIsNotARequest) {
  for (const char* line :
       {"", "{", "null", "[]", "\"status\"", R"({"cmd":1})", R"({"cmd":"status","id":[1]})",
        R"({"cmd":"start","trajectory":""})", R"({"cmd":"start","trajectory":3})", R"({"cmd":"tail","rate_hz":"fast"})",
        R"({"cmd":"tail","rate_hz":0})", R"({"cmd":"tail","rate_hz":1e400})", R"({"cmd":"reload","trajectory":"x"})",
        R"({"cmd":"status","extra":1})",
        "{\"cmd\":\"st"
        "\xff"
        "atus\"}"}) {
    const ParsedRequest p = parse_request(line);
    EXPECT_FALSE(p.ok) << line;
    EXPECT_FALSE(p.error.empty()) << line;
  }
  EXPECT_FALSE(parse_request(std::string(5000, ' ')).ok);
  const std::string reply = error_line("bad \xff byte", "x");
  EXPECT_TRUE(json::parse(reply, nullptr, false).is_object()) << "invalid UTF-8 in an error is replaced, not thrown";
}

TEST(CommandSocket, AServiceStartsReadyWithTheTorqueOff) {
  Service s(service_config());
  const json status = s.status([](const json& st) { return st.value("cycle", 0L) > 100; });
  EXPECT_EQ(state_of(status), "ready");
  EXPECT_EQ(status["mode"], "service");
  EXPECT_DOUBLE_EQ(status["period_s"].get<double>(), 0.002) << "the loop's period, 500 Hz";
  EXPECT_EQ(status["runs"], 0);
  EXPECT_TRUE(status["fault"].is_null());
  EXPECT_FALSE(s.backend.enabled());
  struct stat st {};
  ASSERT_EQ(::stat(s.config.commands.socket_path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  EXPECT_EQ(st.st_gid, ::getegid());
  const DaemonResult r = s.finish();
  EXPECT_EQ(r.exit_code, kExitOk);
  EXPECT_FALSE(std::filesystem::exists(s.config.commands.socket_path)) << "the socket is removed at exit";
}

TEST(CommandSocket, StartHoldResumeStopAndStartAgain) {
  Service s(service_config());
  s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  const json started = s.ask({{"cmd", "start"}});
  ASSERT_TRUE(started.value("ok", false)) << started.dump();
  EXPECT_EQ(started["result"], "started");
  EXPECT_NE(started["telemetry"].get<std::string>().find("telemetry-0001.csv"), std::string::npos);
  json st = s.status([](const json& x) { return state_of(x) == "running" && x.value("t", 0.0) > 1.0; });
  ASSERT_EQ(state_of(st), "running");
  EXPECT_TRUE(s.backend.enabled());

  const json held = s.ask({{"cmd", "hold"}});
  ASSERT_TRUE(held.value("ok", false)) << held.dump();
  const double hold_t = held["t"].get<double>();
  // Past the deceleration, the reference's own time stands still while the run's goes on.
  const json a = s.status([&](const json& x) { return x.value("t", 0.0) > hold_t + 0.3; });
  const json b = s.status([&](const json& x) { return x.value("t", 0.0) > a.value("t", 0.0) + 0.2; });
  EXPECT_EQ(state_of(b), "holding");
  EXPECT_DOUBLE_EQ(a["reference_time"].get<double>(), b["reference_time"].get<double>());
  EXPECT_NEAR(b["reference_time"].get<double>(), hold_t + 0.5 * s.config.safety.stop.decelerate_s, 1e-6);
  for (const json& j : b["joints"]) EXPECT_LT(std::abs(j["e"].get<double>()), j["bound"].get<double>());
  EXPECT_TRUE(s.backend.enabled()) << "holding keeps the torque on";

  const json resumed = s.ask({{"cmd", "start"}});
  ASSERT_TRUE(resumed.value("ok", false)) << resumed.dump();
  EXPECT_EQ(resumed["result"], "resumed");
  st = s.status(
      [&](const json& x) { return x["reference_time"].get<double>() > b["reference_time"].get<double>() + 0.5; });
  EXPECT_EQ(state_of(st), "running");

  const json stopped = s.ask({{"cmd", "stop"}});
  ASSERT_TRUE(stopped.value("ok", false)) << stopped.dump();
  st = s.status([](const json& x) { return state_of(x) == "ready"; });
  EXPECT_EQ(state_of(st), "ready");
  EXPECT_FALSE(s.backend.enabled());

  const json again = s.ask({{"cmd", "start"}, {"trajectory", test::source_path("config/trajectories/home.yaml")}});
  ASSERT_TRUE(again.value("ok", false)) << again.dump();
  EXPECT_NE(again["telemetry"].get<std::string>().find("telemetry-0002.csv"), std::string::npos);
  st = s.status([](const json& x) { return state_of(x) == "running" && x.value("t", 0.0) > 0.5; });
  EXPECT_EQ(st["runs"], 2);
  EXPECT_EQ(st["trajectory"], test::source_path("config/trajectories/home.yaml"));
  for (const json& j : st["joints"]) EXPECT_DOUBLE_EQ(j["q_ref"].get<double>(), 0.0);

  const DaemonResult r = s.finish();
  EXPECT_EQ(r.exit_code, kExitOk);
  EXPECT_EQ(r.state, SupervisorState::Ready);
  const auto dir = std::filesystem::path(s.config.telemetry.directory);
  const auto first = csv_rows((dir / "telemetry-0001.csv").string());
  const auto second = csv_rows((dir / "telemetry-0002.csv").string());
  ASSERT_GT(first.size(), 1000u);
  ASSERT_GT(second.size(), 250u);
  // Each run's file starts at its own t = 0 and has every cycle up to the torque going off.
  EXPECT_DOUBLE_EQ(first.front()[0], 0.0);
  EXPECT_DOUBLE_EQ(second.front()[0], 0.0);
  for (std::size_t i = 1; i < first.size(); ++i) ASSERT_NEAR(first[i][0] - first[i - 1][0], 0.002, 1e-9) << i;
  EXPECT_TRUE(std::filesystem::exists(dir / "summary.json"));
}

TEST(CommandSocket, StartIsRefusedWithTheReason) {
  config::DaemonConfig config = service_config();
  config.motion.acceleration_max_rad_s2 = 100.0;  // the simulated arm may go past the QArm's rating
  Service s(config);
  s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  // Q2's reference at 2.1 rad/s: below c2 = 2.5, above the 0.6 c2 = 1.5 rad/s the law may ask for.
  const std::string fast = test::write_file("fast.yaml", R"(trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: sinusoid, amplitude_rad: 0.5, period_s: 1.5}
  - {type: constant, value_rad: 0.3}
  - {type: constant, value_rad: 0.0}
)");
  json r = s.ask({{"cmd", "start"}, {"trajectory", fast}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_EQ(r.value("reason", std::string()), "start_no_velocity_room") << r.dump();
  EXPECT_NE(r["error"].get<std::string>().find("joint 2: the reference moves"), std::string::npos) << r.dump();
  // Q1 2.9 rad from its reference: the 500 Hz envelope (gamma 2) would need T_p of minutes.
  const std::string far = test::write_file("far.yaml", R"(trajectory:
  - {type: constant, value_rad: 2.9}
  - {type: constant, value_rad: 0.3}
  - {type: constant, value_rad: 0.3}
  - {type: constant, value_rad: 0.0}
)");
  r = s.ask({{"cmd", "start"}, {"trajectory", far}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r["error"].get<std::string>().find("joint 1: the initial error 2.9 rad needs T_p ="), std::string::npos)
      << r.dump();
  // Probe 6 of docs/security.md: a 4 rad sinusoid on Q1 is refused before any motion, with the
  // first time and joint it would leave its goal range at (2.958 rad: the limit less 9 mrad).
  const std::string wide = test::write_file("wide.yaml", R"(trajectory:
  - {type: sinusoid, amplitude_rad: 4.0, period_s: 60.0}
  - {type: constant, value_rad: 0.3}
  - {type: constant, value_rad: 0.3}
  - {type: constant, value_rad: 0.0}
)");
  r = s.ask({{"cmd", "start"}, {"trajectory", wide}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r["error"].get<std::string>().find("joint 1 at t = 7.949 s"), std::string::npos) << r.dump();
  const std::string short_file = test::write_file("short.yaml", "trajectory:\n  - {type: constant, value_rad: 0.0}\n");
  r = s.ask({{"cmd", "start"}, {"trajectory", short_file}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r["error"].get<std::string>().find(short_file + ":2:"), std::string::npos) << r.dump();
  EXPECT_NE(r["error"].get<std::string>().find("trajectory"), std::string::npos) << r.dump();
  r = s.ask({{"cmd", "start"}, {"trajectory", "/nonexistent/trajectory.yaml"}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_EQ(state_of(s.status([](const json&) { return true; })), "ready");

  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  r = s.ask({{"cmd", "start"}});
  EXPECT_NE(r["error"].get<std::string>().find("a run is under way"), std::string::npos) << r.dump();
  ASSERT_TRUE(s.ask({{"cmd", "hold"}}).value("ok", false));
  r = s.ask({{"cmd", "start"}, {"trajectory", test::source_path("config/trajectories/home.yaml")}});
  EXPECT_NE(r["error"].get<std::string>().find("holding"), std::string::npos) << r.dump();
}

// A FIFO named in a reload or a start is refused at once: the command thread never waits in
// open() for a writer, and the next command is answered.
TEST(CommandProtocol, ReadsMoveToAndHomeAndRefusesHostileValues) {
  ParsedRequest p = parse_request(R"({"cmd":"move-to","q_rad":[0.1,-0.2,0.3,0],"duration_s":2.5})");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.request.kind, Request::Kind::MoveTo);
  EXPECT_EQ(p.request.goal_rad, (std::vector<double>{0.1, -0.2, 0.3, 0.0}));
  EXPECT_DOUBLE_EQ(p.request.duration_s, 2.5);
  EXPECT_EQ(parse_request(request_line(p.request)).request.goal_rad, p.request.goal_rad);
  EXPECT_DOUBLE_EQ(parse_request(request_line(p.request)).request.duration_s, 2.5);
  p = parse_request(R"({"cmd":"start","stream":true})");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_TRUE(p.request.stream);
  EXPECT_TRUE(parse_request(request_line(p.request)).request.stream);
  EXPECT_FALSE(parse_request(R"({"cmd":"start","stream":1})").ok);
  EXPECT_FALSE(parse_request(R"({"cmd":"start","stream":true,"trajectory":"t.yaml"})").ok);
  EXPECT_FALSE(parse_request(R"({"cmd":"hold","stream":true})").ok);
  p = parse_request(R"({"cmd":"home"})");
  ASSERT_TRUE(p.ok) << p.error;
  EXPECT_EQ(p.request.kind, Request::Kind::Home);
  EXPECT_EQ(p.request.duration_s, 0.0);
  for (const char* line :
       {R"({"cmd":"move-to"})", R"({"cmd":"move-to","q_rad":[]})", R"({"cmd":"move-to","q_rad":0.1})",
        R"({"cmd":"move-to","q_rad":["0",0,0,0]})", R"({"cmd":"move-to","q_rad":[1e400,0,0,0]})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0,0,0,0,0,0]})", R"({"cmd":"move-to","q_rad":[0,0,0,0],"duration_s":1e308})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0],"duration_s":0})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0],"duration_s":-1})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0],"duration_s":"2"})", R"({"cmd":"home","q_rad":[0,0,0,0]})",
        R"({"cmd":"move-to","q_rad":[0,0,0,0],"trajectory":"x"})"}) {
    const ParsedRequest bad = parse_request(line);
    EXPECT_FALSE(bad.ok) << line;
    EXPECT_FALSE(bad.error.empty()) << line;
  }
}

/// The columns of joint `j` in a run's telemetry: reference, error, bound.
struct Tracked {
  std::vector<double> xd, e, bound;
};
Tracked tracked(const std::vector<std::vector<double>>& rows, int j) {
  Tracked out;
  for (const auto& row : rows) {
    out.xd.push_back(row[column(j, 0)]);
    out.e.push_back(row[column(j, 2)]);
    out.bound.push_back(row[column(j, 3)]);
  }
  return out;
}

// From ready a move is a new run: it starts where the arm stands, keeps every joint within the
// move's speed, arrives inside the envelope and holds. From holding the next move starts where
// the reference holds, in the same run; home goes to motion.home_rad.
TEST(CommandSocket, MoveToGoesToTheGoalInsideTheEnvelopeAndHoldsThere) {
  Service s(service_config());
  const json ready = s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  const std::vector<double> goal{0.4, 0.5, 0.1, -0.5};
  const json moved = s.ask({{"cmd", "move-to"}, {"q_rad", goal}});
  ASSERT_TRUE(moved.value("ok", false)) << moved.dump();
  EXPECT_EQ(moved["result"], "started");
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(moved["from_rad"][i].get<double>(), ready["joints"][i]["q"].get<double>());
  }
  const double duration = moved["duration_s"].get<double>();
  const controller::MoveLimits limits = config::move_limits(s.config);
  std::vector<double> from;
  for (const json& q : moved["from_rad"]) from.push_back(q.get<double>());
  EXPECT_NEAR(duration, std::ceil(controller::shortest_move(from, goal, limits).duration_s * 1000) / 1000, 1e-9);
  const json held = s.status([](const json& x) { return state_of(x) == "holding"; });
  // The reference's own time stopped at the first cycle at or past the move's end.
  EXPECT_GE(held["reference_time"].get<double>(), duration - 1e-9);
  EXPECT_LT(held["reference_time"].get<double>(), duration + 0.002);
  for (std::size_t i = 0; i < 4; ++i) {
    const json& j = held["joints"][i];
    EXPECT_DOUBLE_EQ(j["q_ref"].get<double>(), goal[i]) << i;
    EXPECT_LT(std::abs(j["e"].get<double>()), j["bound"].get<double>()) << i;
  }
  EXPECT_TRUE(s.backend.enabled()) << "a move ends holding, torque on";

  // A second move, over a duration asked for; too short a one is refused first.
  const std::vector<double> second{-0.3, 0.2, 0.4, 0.0};
  const json short_move = s.ask({{"cmd", "move-to"}, {"q_rad", second}, {"duration_s", 0.2}});
  EXPECT_FALSE(short_move.value("ok", true));
  EXPECT_NE(short_move["error"].get<std::string>().find("too short: joint"), std::string::npos) << short_move.dump();
  const json again = s.ask({{"cmd", "move-to"}, {"q_rad", second}, {"duration_s", 3.0}});
  ASSERT_TRUE(again.value("ok", false)) << again.dump();
  EXPECT_EQ(again["result"], "moving");
  EXPECT_DOUBLE_EQ(again["duration_s"].get<double>(), 3.0);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(again["from_rad"][i].get<double>(), goal[i]);
  // A move while one is under way: hold first.
  const json busy = s.ask({{"cmd", "home"}});
  EXPECT_FALSE(busy.value("ok", true));
  EXPECT_NE(busy["error"].get<std::string>().find("hold first"), std::string::npos) << busy.dump();
  const json there = s.status([](const json& x) { return state_of(x) == "holding"; });
  EXPECT_EQ(there["runs"], 1) << "a move from holding goes on in the same run";
  for (std::size_t i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(there["joints"][i]["q_ref"].get<double>(), second[i]);

  const json home = s.ask({{"cmd", "home"}});
  ASSERT_TRUE(home.value("ok", false)) << home.dump();
  const json at_home = s.status([&](const json& x) {
    return state_of(x) == "holding" && x.value("t", 0.0) > there.value("t", 0.0) + home["duration_s"].get<double>();
  });
  for (std::size_t i = 0; i < 4; ++i) EXPECT_DOUBLE_EQ(at_home["joints"][i]["q_ref"].get<double>(), 0.0);
  const DaemonResult r = s.finish();
  EXPECT_EQ(r.exit_code, kExitOk);
  EXPECT_FALSE(r.fault.has_value());

  // The whole run: the reference never faster than the move's speed nor quicker to change it than
  // the acceleration limit, the error always inside its bound.
  const auto rows = csv_rows((std::filesystem::path(s.config.telemetry.directory) / "telemetry-0001.csv").string());
  ASSERT_GT(rows.size(), 1000u);
  double fastest_change = 0.0;
  for (int j = 0; j < 4; ++j) {
    const Tracked t = tracked(rows, j);
    const auto i = static_cast<std::size_t>(j);
    for (std::size_t k = 1; k < t.xd.size(); ++k) {
      ASSERT_LE(std::abs(t.xd[k] - t.xd[k - 1]) / 0.002, limits.speed_rad_s[i] * 1.001)
          << "joint " << j + 1 << " row " << k;
      ASSERT_LT(std::abs(t.e[k]), t.bound[k]) << "joint " << j + 1 << " row " << k;
      if (k < 2) continue;
      const double change = std::abs(t.xd[k] - 2.0 * t.xd[k - 1] + t.xd[k - 2]) / (0.002 * 0.002);
      ASSERT_LE(change, limits.acceleration_rad_s2[i] * 1.01) << "joint " << j + 1 << " row " << k;
      fastest_change = std::max(fastest_change, change / limits.acceleration_rad_s2[i]);
    }
  }
  EXPECT_GT(fastest_change, 0.9) << "the shortest move meets the acceleration limit on some joint";
}

// After a move and a stop, a plain start runs the configured trajectory, not the move again.
TEST(CommandSocket, APlainStartAfterAMoveRunsTheConfiguredTrajectory) {
  Service s(service_config());
  s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  ASSERT_TRUE(s.ask({{"cmd", "move-to"}, {"q_rad", {0.2, 0.2, 0.2, 0.2}}}).value("ok", false));
  const json moving = s.status([](const json& x) { return state_of(x) == "holding"; });
  EXPECT_NE(moving["trajectory"].get<std::string>().find("move-to from"), std::string::npos) << moving.dump();
  ASSERT_TRUE(s.ask({{"cmd", "stop"}}).value("ok", false));
  s.status([](const json& x) { return state_of(x) == "ready"; });
  const json started = s.ask({{"cmd", "start"}});
  ASSERT_TRUE(started.value("ok", false)) << started.dump();
  EXPECT_EQ(started["trajectory"], s.config.source_file);
  const json running = s.status([](const json& x) { return state_of(x) == "running" && x.value("t", 0.0) > 0.5; });
  EXPECT_EQ(running["trajectory"], s.config.source_file);
  controller::ReferenceSample r;
  controller::evaluate_trajectory(s.config.scenario.trajectory, running["reference_time"].get<double>(), r);
  EXPECT_NEAR(running["joints"][1]["q_ref"].get<double>(), r.position[1], 0.02);
}

// Where a move cannot go, or a request that is not one: refused, the torque stays off.
TEST(CommandSocket, MoveToRefusesGoalsOutsideTheLimitsAndKeepsTheTorqueOff) {
  Service s(service_config());
  s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  const auto refused = [&](const json& body, const std::string& why) {
    const json r = s.ask(body);
    EXPECT_FALSE(r.value("ok", true)) << body.dump();
    EXPECT_NE(r.value("error", std::string()).find(why), std::string::npos) << r.dump();
  };
  refused({{"cmd", "move-to"}, {"q_rad", {1e308, 0, 0, 0}}}, "joint 1: 1e+308 rad lies outside");
  refused({{"cmd", "move-to"}, {"q_rad", {0, 1.6, 0, 0}}}, "joint 2: 1.6 rad lies outside");
  refused({{"cmd", "move-to"}, {"q_rad", {0, 0, 0}}}, "needs 4 joint angles");
  refused({{"cmd", "move-to"}, {"q_rad", {0, 0, 0, 0}}, {"duration_s", 1e308}}, "at most 3600");
  refused({{"cmd", "move-to"}, {"q_rad", {2.9, 0, 0, 0}}, {"duration_s", 0.5}}, "too short");
  // 0.05 rad in 0.3 s is well inside the speed limit (0.31 rad/s at the peak), but its peak
  // acceleration, 3.2 rad/s^2, is not: it needs sqrt(5.77 x 0.05 / 1.047) = 0.525 s.
  const json at = s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
  std::vector<double> near;
  for (const json& j : at["joints"]) near.push_back(j["q"].get<double>());
  near[0] += 0.05;
  refused({{"cmd", "move-to"}, {"q_rad", near}, {"duration_s", 0.3}},
          "joint 1 moves 0.050 rad and needs at least 0.52");
  const json st = s.status([](const json& x) { return x.value("cycle", 0L) > 20; });
  EXPECT_EQ(state_of(st), "ready");
  EXPECT_FALSE(s.backend.enabled());
  EXPECT_EQ(st["runs"], 0);
}

// A waypoint file, from the file itself or a CSV beside it, runs to its last point and holds;
// a CSV outside the allowed directories is refused as any file there is.
TEST(CommandSocket, AWaypointFileRunsToItsLastPointAndHolds) {
  Service s(service_config());
  s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  const std::string circle = test::source_path("config/trajectories/circle.yaml");
  const json started = s.ask({{"cmd", "start"}, {"trajectory", circle}});
  ASSERT_TRUE(started.value("ok", false)) << started.dump();
  const json held = s.status([](const json& x) { return state_of(x) == "holding"; });
  EXPECT_GE(held["reference_time"].get<double>(), 9.5 - 1e-9);
  EXPECT_LT(held["reference_time"].get<double>(), 9.5 + 0.002);
  EXPECT_DOUBLE_EQ(held["joints"][1]["q_ref"].get<double>(), 0.3);
  for (const json& j : held["joints"]) EXPECT_LT(std::abs(j["e"].get<double>()), j["bound"].get<double>());
  EXPECT_EQ(held["trajectory"], circle);
  s.ask({{"cmd", "stop"}});
  s.status([](const json& x) { return state_of(x) == "ready"; });

  const std::string outside = "/tmp/qarm-outside-" + std::to_string(::getpid()) + ".csv";
  { std::ofstream(outside) << "0,0,0,0,0\n1,0,0.1,0,0\n"; }
  const std::string named =
      test::write_file("outside.yaml", "trajectory:\n  type: waypoints\n  csv: " + outside + "\n");
  const json refused = s.ask({{"cmd", "start"}, {"trajectory", named}});
  std::filesystem::remove(outside);
  EXPECT_FALSE(refused.value("ok", true));
  EXPECT_NE(refused["error"].get<std::string>().find("allowed"), std::string::npos) << refused.dump();

  // Waypoints whose second segment takes the shoulder past its limit (85 degrees, 1.484 rad):
  // refused at start, the first segment and joint named, the torque never on.
  const std::string beyond = test::write_file("beyond.yaml",
                                              "trajectory:\n  type: waypoints\n  points:\n"
                                              "    - {t_s: 0.0, q_rad: [0, 0, 0, 0]}\n"
                                              "    - {t_s: 4.0, q_rad: [0, 0.5, 0, 0]}\n"
                                              "    - {t_s: 8.0, q_rad: [0, 1.55, 0, 0]}\n");
  const json past = s.ask({{"cmd", "start"}, {"trajectory", beyond}});
  EXPECT_FALSE(past.value("ok", true));
  const std::string why = past.value("error", std::string());
  EXPECT_NE(why.find("joint 2 in segment 2 (waypoints 2 to 3, t = 4.000 to 8.000 s)"), std::string::npos) << why;
  EXPECT_NE(why.find("leaves ["), std::string::npos) << why;
  const json still = s.status([](const json& x) { return x.value("cycle", 0L) > 0; });
  EXPECT_EQ(state_of(still), "ready");
  EXPECT_FALSE(s.backend.enabled());
  const DaemonResult r = s.finish();
  EXPECT_FALSE(r.fault.has_value());
}

// scripts/live_plot.py, headless (matplotlib's Agg backend): frames of a run as it goes.
TEST(CommandSocket, TheLivePlotDrawsFramesOfARunHeadless) {
  Service s(service_config());
  s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  const auto frames = test::scratch_directory() / "frames";
  const test::Outcome o =
      test::run_command("/usr/bin/python3 " + test::source_path("scripts/live_plot.py") + " --socket " +
                        s.config.commands.socket_path + " --frames " + frames.string() + " --count 3 --fps 4");
  ASSERT_EQ(o.status, 0) << o.output;
  int count = 0;
  for (const auto& f : std::filesystem::directory_iterator(frames)) {
    EXPECT_GT(std::filesystem::file_size(f.path()), 10000u) << f.path();
    ++count;
  }
  EXPECT_GE(count, 3) << o.output;
  EXPECT_NE(o.output.find("frames in"), std::string::npos) << o.output;
  // It scrolls: no two frames alike.
  std::set<std::string> frames_seen;
  for (const auto& f : std::filesystem::directory_iterator(frames))
    frames_seen.insert(test::read_whole_file(f.path().string()));
  EXPECT_EQ(static_cast<int>(frames_seen.size()), count) << "a frame repeated: the plot stood still";
}

TEST(CommandSocket, AFifoNamedInAReloadOrAStartIsRefusedWithoutBlocking) {
  Service s(service_config());
  const std::string fifo = (test::scratch_directory() / "gains.fifo").string();
  std::filesystem::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  json r = s.ask({{"cmd", "reload"}, {"gains", fifo}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r.value("error", std::string()).find("is not a regular file"), std::string::npos) << r.dump();
  r = s.ask({{"cmd", "start"}, {"trajectory", fifo}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r.value("error", std::string()).find("is not a regular file"), std::string::npos) << r.dump();
  EXPECT_TRUE(s.ask({{"cmd", "status"}}).value("ok", false));
}

// Probe 1 of docs/security.md: a client may name any path. Only files beneath
// commands.allowed_directories are read, no link below them is followed, whether a path outside
// exists is not told, and no reply quotes a byte of the file.
TEST(CommandSocket, ClientFilesOnlyFromAllowedDirsNeverQuoted) {
  Service s(service_config());
  const auto error_of = [&](const std::string& command, const std::string& path) {
    const json r = s.ask({{"cmd", command}, {command == "reload" ? "gains" : "trajectory", path}});
    EXPECT_FALSE(r.value("ok", true)) << r.dump();
    return r.value("error", std::string());
  };
  const std::string scratch = test::scratch_directory().string();
  for (const std::string command : {"reload", "start"}) {
    const std::string passwd = error_of(command, "/etc/passwd");
    EXPECT_NE(passwd.find("is not beneath commands.allowed_directories"), std::string::npos) << passwd;
    EXPECT_EQ(passwd.find("root:"), std::string::npos) << passwd;
    // The same answer for a path outside that does not exist: existence is not told.
    const std::string missing = error_of(command, "/etc/no-such-file-here");
    EXPECT_EQ(test::replace_first(missing, "/etc/no-such-file-here", "/etc/passwd"), passwd);
    EXPECT_NE(error_of(command, scratch + "/../../../../etc/passwd").find("is not beneath"), std::string::npos);
  }
  // A link in an allowed directory, to the file or to a directory outside, is not followed.
  std::filesystem::create_symlink("/etc/passwd", scratch + "/passwd.yaml");
  std::filesystem::create_symlink("/etc", scratch + "/etc");
  EXPECT_NE(error_of("reload", scratch + "/passwd.yaml").find("is a symbolic link"), std::string::npos);
  EXPECT_NE(error_of("start", scratch + "/etc/passwd").find("a symbolic link or not a directory"), std::string::npos);
  // Inside, a file that is not the schema's is refused by key path, line and rule alone.
  const std::string key_file = test::write_file("key.yaml", "-----BEGIN OPENSSH PRIVATE KEY----- b3BlbnNzaC1rZXk\n");
  for (const std::string command : {"reload", "start"}) {
    const std::string text = error_of(command, key_file);
    EXPECT_NE(text.find("must be a map of keys"), std::string::npos) << text;
    EXPECT_EQ(text.find("b3BlbnNzaC1rZXk"), std::string::npos) << text;
    EXPECT_EQ(text.find("OPENSSH"), std::string::npos) << text;
  }
  const std::string home = test::read_whole_file(test::source_path("config/trajectories/home.yaml"));
  const std::string keyed = test::write_file("keyed.yaml", home + "secret_token_7f3a: 1\n");
  const std::string unknown = error_of("start", keyed);
  EXPECT_NE(unknown.find("is not a known key here"), std::string::npos) << unknown;
  EXPECT_EQ(unknown.find("secret_token_7f3a"), std::string::npos) << unknown;
  const std::string gains = test::read_whole_file(test::source_path("config/gains/qarm_sim_500hz.yaml"));
  const std::string misspelt = test::write_file(
      "misspelt.yaml", test::replace_first(gains, "preset_time_s:", "preset_timo_s:") + "\nsecret_token_7f3a: 1\n");
  const std::string reload = error_of("reload", misspelt);
  EXPECT_NE(reload.find("is required"), std::string::npos) << reload;
  EXPECT_EQ(reload.find("preset_timo_s"), std::string::npos) << reload;
  EXPECT_NE(reload.find(misspelt + ":"), std::string::npos) << reload;
  EXPECT_TRUE(s.ask({{"cmd", "status"}}).value("ok", false));
}

// Probe 5 of docs/security.md: links planted at the names qarmd writes in its telemetry
// directory; their targets stay as they were, and the run's files are written in their place.
TEST(CommandSocket, TelemetryNamesReplacedNotFollowed) {
  config::DaemonConfig c = service_config();
  std::filesystem::create_directories(c.telemetry.directory);
  const std::string csv_target = test::write_file("victim-csv", "kept\n");
  const std::string summary_target = test::write_file("victim-summary", "kept\n");
  std::filesystem::create_symlink(csv_target, c.telemetry.directory + "/telemetry-0001.csv");
  std::filesystem::create_symlink(summary_target, c.telemetry.directory + "/summary.json");
  {
    Service s(c);
    ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
    s.status([](const json& st) { return st.value("t", 0.0) > 0.2; });
    ASSERT_TRUE(s.ask({{"cmd", "stop"}}).value("ok", false));
    s.status([](const json& st) { return st.value("state", std::string()) == "ready"; });
    EXPECT_EQ(s.finish().exit_code, kExitOk);
  }
  EXPECT_EQ(test::read_whole_file(csv_target), "kept\n");
  EXPECT_EQ(test::read_whole_file(summary_target), "kept\n");
  for (const char* name : {"/telemetry-0001.csv", "/summary.json"}) {
    const auto status = std::filesystem::symlink_status(c.telemetry.directory + name);
    EXPECT_EQ(status.type(), std::filesystem::file_type::regular) << name;
  }
  EXPECT_FALSE(csv_rows(c.telemetry.directory + "/telemetry-0001.csv").empty());
}

TEST(CommandSocket, AnInvalidReloadKeepsTheRunningGains) {
  Service s(service_config());
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  const std::string shipped = test::read_whole_file(test::source_path("config/gains/qarm_sim_500hz.yaml"));

  const std::string envelope = test::write_file("envelope.yaml", test::replace_first(shipped, "h_u: 5.0", "h_u: 4.0"));
  json r = s.ask({{"cmd", "reload"}, {"gains", envelope}});
  EXPECT_FALSE(r.value("ok", true));
  const std::string text = r.value("error", std::string());
  EXPECT_NE(text.find("reload rejected, the running gains stay"), std::string::npos) << text;
  EXPECT_NE(text.find(envelope + ":"), std::string::npos) << text;
  // Probe 6 of docs/security.md: gains of 1e6 are past their ceiling, in a reload as in a file.
  const std::string huge =
      test::write_file("huge.yaml", test::replace_first(test::replace_first(shipped, "K1: [5, 11, 10, 5]", "K1: 1e6"),
                                                        "K2: [50, 150, 150, 50]", "K2: 1e6"));
  r = s.ask({{"cmd", "reload"}, {"gains", huge}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r.value("error", std::string()).find("key 'adaptive_ppc.K1': must be a finite number in (0, 1000]"),
            std::string::npos)
      << r.dump();
  EXPECT_NE(text.find("performance.h_u"), std::string::npos) << text;

  r = s.ask({{"cmd", "reload"}, {"gains", test::source_path("config/gains/baseline_pd_gravity.yaml")}});
  EXPECT_NE(r.value("error", std::string()).find("'controller': must stay adaptive_ppc"), std::string::npos)
      << r.dump();

  const std::string broken = test::write_file(
      "broken.yaml", test::replace_first(shipped, "K2: [50, 150, 150, 50]", "K2: [50, -150, 150, 50]"));
  r = s.ask({{"cmd", "reload"}, {"gains", broken}});
  EXPECT_NE(r.value("error", std::string()).find("adaptive_ppc.K2"), std::string::npos) << r.dump();

  const std::string syntax = test::write_file("syntax.yaml", shipped + "\n  bad: [1, 2\n");
  r = s.ask({{"cmd", "reload"}, {"gains", syntax}});
  EXPECT_FALSE(r.value("ok", true)) << r.dump();

  const json st = s.status([](const json& x) { return x.value("t", 0.0) > 0.5; });
  EXPECT_EQ(state_of(st), "running");
  EXPECT_EQ(st["reloads"], 0);
  EXPECT_EQ(st["gains"], s.config.scenario.controller.source_file);
}

struct ReloadRun {
  json ack;
  std::vector<std::vector<double>> rows;
};

ReloadRun reload_mid_run(double blend_s) {
  config::DaemonConfig c = service_config();
  c.commands.reload_blend_s = blend_s;
  Service s(c);
  EXPECT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  s.status([](const json& x) { return x.value("t", 0.0) > 3.0; });
  const std::string shipped = test::read_whole_file(test::source_path("config/gains/qarm_sim_500hz.yaml"));
  std::string stiffer = test::replace_first(shipped, "K1: [5, 11, 10, 5]", "K1: [5, 30, 30, 5]");
  stiffer = test::replace_first(stiffer, "K2: [50, 150, 150, 50]", "K2: [50, 300, 300, 50]");
  // Without friction compensation the law's torque loses the Coulomb term at once.
  stiffer = test::replace_first(stiffer, "friction_compensation: true", "friction_compensation: false");
  ReloadRun run;
  run.ack = s.ask({{"cmd", "reload"}, {"gains", test::write_file("stiffer.yaml", stiffer)}});
  const double at = run.ack.value("t", 0.0);
  s.status([&](const json& x) { return x.value("t", 0.0) > at + 0.5; });
  EXPECT_EQ(s.ask({{"cmd", "status"}})["status"]["reloads"], 1);
  s.finish();
  run.rows = csv_rows((std::filesystem::path(c.telemetry.directory) / "telemetry-0001.csv").string());
  return run;
}

/// The largest torque step of joint j over rows [from, to).
double largest_step(const std::vector<std::vector<double>>& rows, std::size_t from, std::size_t to, int j, int field) {
  double out = 0.0;
  for (std::size_t i = std::max<std::size_t>(from, 1); i < to; ++i) {
    out = std::max(out, std::abs(rows[i][column(j, field)] - rows[i - 1][column(j, field)]));
  }
  return out;
}

TEST(CommandSocket, AValidReloadBlendsInWithoutATorqueJump) {
  const ReloadRun blended = reload_mid_run(0.1);
  ASSERT_TRUE(blended.ack.value("ok", false)) << blended.ack.dump();
  EXPECT_EQ(blended.ack["result"], "blending");
  const auto swap = static_cast<std::size_t>(std::lround(blended.ack["t"].get<double>() / 0.002));
  ASSERT_GT(blended.rows.size(), swap + 200);
  ASSERT_NEAR(blended.rows[swap][0], blended.ack["t"].get<double>(), 1e-9);
  const ReloadRun abrupt = reload_mid_run(0.0);
  ASSERT_TRUE(abrupt.ack.value("ok", false)) << abrupt.ack.dump();
  EXPECT_EQ(abrupt.ack["result"], "swapped") << "a 0 s blend swaps at once";
  const auto abrupt_swap = static_cast<std::size_t>(std::lround(abrupt.ack["t"].get<double>() / 0.002));
  ASSERT_GT(abrupt.rows.size(), abrupt_swap + 200);

  bool abrupt_jumped = false;
  for (int j = 1; j <= 2; ++j) {
    // The law's own steps over the half second before the reload set the scale.
    const double usual = largest_step(blended.rows, swap - 250, swap, j, kTau);
    const double at_swap = largest_step(blended.rows, swap, swap + 1, j, kTau);
    const double blending = largest_step(blended.rows, swap, swap + 50, j, kTau);
    const double after = largest_step(blended.rows, swap + 50, swap + 300, j, kTau);
    EXPECT_LE(at_swap, 1.5 * usual) << "joint " << j + 1 << ": the torque jumped at the swap";
    // The blend never steps harder than one of the two laws does on its own.
    EXPECT_LE(blending, 1.5 * std::max(usual, after)) << "joint " << j + 1 << ": the blend stepped";
    // d_hat carries over: it neither resets nor jumps. A reset would be a step of |d_hat|
    // itself, which the law has learnt to well above its usual steps by now (the swap may
    // still fall where d_hat crosses zero, where a reset would change nothing).
    const double dhat_usual = largest_step(blended.rows, swap - 250, swap, j, kDhat);
    EXPECT_LE(largest_step(blended.rows, swap, swap + 1, j, kDhat), 2.0 * dhat_usual + 1e-6) << "joint " << j + 1;
    double dhat_learnt = 0.0;
    for (std::size_t i = swap - 250; i < swap; ++i) {
      dhat_learnt = std::max(dhat_learnt, std::abs(blended.rows[i][column(j, kDhat)]));
    }
    EXPECT_GT(dhat_learnt, 10.0 * (2.0 * dhat_usual + 1e-6)) << "joint " << j + 1 << ": no d_hat to carry over";

    const double abrupt_usual = largest_step(abrupt.rows, abrupt_swap - 250, abrupt_swap, j, kTau);
    if (largest_step(abrupt.rows, abrupt_swap, abrupt_swap + 1, j, kTau) > 1.5 * abrupt_usual) abrupt_jumped = true;
  }
  EXPECT_TRUE(abrupt_jumped) << "without the blend these gains change the torque at once: the check must see it";
}

TEST(CommandSocket, ClearFaultRecoversTheHardwareAndWaitsForAStart) {
  Service s(service_config());
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  s.status([](const json& x) { return x.value("t", 0.0) > 0.5; });
  s.hardware.failing = true;
  json st = s.status([](const json& x) { return state_of(x) == "fault"; });
  ASSERT_EQ(state_of(st), "fault");
  EXPECT_EQ(st["fault"]["reason"], "hal_device_fault");
  EXPECT_TRUE(st["fault"]["latched"].get<bool>());
  EXPECT_FALSE(s.backend.enabled());

  json r = s.ask({{"cmd", "start"}});
  EXPECT_NE(r.value("error", std::string()).find("a fault is latched"), std::string::npos) << r.dump();
  r = s.ask({{"cmd", "clear-fault"}});
  EXPECT_FALSE(r.value("ok", true)) << "the device still reports its fault";
  EXPECT_NE(r.value("error", std::string()).find("device_fault"), std::string::npos) << r.dump();
  EXPECT_EQ(s.hardware.recoveries.load(), 1);
  EXPECT_EQ(state_of(s.status([](const json&) { return true; })), "fault");

  s.hardware.failing = false;
  r = s.ask({{"cmd", "clear-fault"}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_EQ(s.hardware.recoveries.load(), 2);
  st = s.status([](const json& x) { return state_of(x) == "ready"; });
  EXPECT_EQ(state_of(st), "ready");
  EXPECT_FALSE(st["fault"]["latched"].get<bool>());
  EXPECT_EQ(st["faults_cleared"], 1);
  EXPECT_FALSE(s.backend.enabled()) << "clearing a fault does not turn the torque on";
  r = s.ask({{"cmd", "clear-fault"}});
  EXPECT_NE(r.value("error", std::string()).find("no fault is latched"), std::string::npos) << r.dump();

  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  st = s.status([](const json& x) { return state_of(x) == "running" && x.value("t", 0.0) > 0.3; });
  EXPECT_EQ(st["runs"], 2);
  EXPECT_EQ(s.finish().exit_code, kExitOk) << "a cleared fault is not the outcome";
}

// While the command thread recovers the hardware (a USB reconnect), the loop must not touch it,
// not even to take the torque off on a second signal: the torque is off already in a fault.
TEST(CommandSocket, TorqueOffDuringARecoveryLeavesTheHardwareToIt) {
  Service s(service_config());
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  s.status([](const json& x) { return x.value("t", 0.0) > 0.2; });
  s.hardware.failing = true;
  ASSERT_EQ(state_of(s.status([](const json& x) { return state_of(x) == "fault"; })), "fault");
  s.hardware.hold_recovery = true;
  std::thread client([&] { s.ask({{"cmd", "clear-fault"}}); });
  ASSERT_TRUE(test::wait_until([&] { return s.hardware.recovering.load(); })) << "clear-fault never recovered";
  s.daemon.request_torque_off();
  const bool finished = test::wait_until([&] { return s.daemon.finished(); });
  const int touched = s.hardware.calls_while_recovering.load();
  s.hardware.hold_recovery = false;
  client.join();
  EXPECT_TRUE(finished) << "the torque-off request ends the loop";
  EXPECT_EQ(touched, 0) << "the loop called the hardware while the command thread recovered it";
  EXPECT_EQ(s.finish().state, SupervisorState::Fault);
}

TEST(CommandSocket, BadClientsGetAnErrorAndTheLoopRunsOn) {
  config::DaemonConfig config = service_config();
  config.commands.client_idle_timeout_s = 1.0;  // the silent and half-sent clients below are timed out
  Service s(config);
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  const json before = s.status([](const json& x) { return x.value("t", 0.0) > 0.2; });
  const std::string path = s.config.commands.socket_path;
  {
    daemon::CommandClient c(path, test::kReplyTimeoutS);
    ASSERT_TRUE(c.send("not json\n"));
    EXPECT_NE(c.read_line().value_or("").find("not JSON"), std::string::npos);
    ASSERT_TRUE(c.send("{\"cmd\": \"fly\", \"id\": 7}\n"));
    const json unknown = json::parse(c.read_line().value_or("{}"));
    EXPECT_NE(unknown["error"].get<std::string>().find("unknown command 'fly'"), std::string::npos);
    EXPECT_EQ(unknown["id"], 7);
    ASSERT_TRUE(c.send("[1, 2]\n{\"cmd\": \"stop\", \"now\": true}\n"));
    EXPECT_NE(c.read_line().value_or("").find("must be a JSON object"), std::string::npos);
    EXPECT_NE(c.read_line().value_or("").find("takes no arguments"), std::string::npos);
    const json fine = c.request({{"cmd", "status"}, {"id", "a"}});
    EXPECT_TRUE(fine.value("ok", false)) << "a malformed line does not end the connection";
    EXPECT_EQ(fine["id"], "a");
  }
  {
    daemon::CommandClient c(path, test::kReplyTimeoutS);
    ASSERT_TRUE(c.send(std::string(5000, 'a')));
    EXPECT_NE(c.read_line().value_or("").find("longer than 4096 bytes"), std::string::npos);
    EXPECT_TRUE(c.peer_closed());
  }
  {
    daemon::CommandClient c(path, test::kReplyTimeoutS);
    ASSERT_TRUE(c.send("{\"cmd\":"));
    EXPECT_NE(c.read_line().value_or("").find("not whole (no newline)"), std::string::npos);
    EXPECT_TRUE(c.peer_closed());
  }
  {
    daemon::CommandClient c(path, test::kReplyTimeoutS);
    EXPECT_NE(c.read_line().value_or("").find("no request"), std::string::npos);
    EXPECT_TRUE(c.peer_closed());
  }
  for (int k = 0; k < 20; ++k) {
    // Gone at once: with a tail asked for, a status unread, or a half-sent request.
    daemon::CommandClient c(path, test::kReplyTimeoutS);
    c.send(k % 3 == 0   ? "{\"cmd\":\"tail\",\"rate_hz\":50}\n"
           : k % 3 == 1 ? "{\"cmd\":\"status\"}\n"
                        : "{\"cmd\":\"st");
  }
  const json after = s.status([&](const json& x) { return x.value("t", 0.0) > before.value("t", 0.0) + 0.5; });
  EXPECT_EQ(state_of(after), "running");
  EXPECT_TRUE(after["fault"].is_null());
  const json stats = s.ask({{"cmd", "stats"}});
  ASSERT_TRUE(stats.value("ok", false));
  EXPECT_GE(stats["stats"]["clients"]["malformed"], 4);
  EXPECT_EQ(stats["stats"]["clients"]["oversized"], 1);
  EXPECT_GE(stats["stats"]["clients"]["timed_out"], 2);
  const DaemonResult r = s.finish();
  EXPECT_EQ(r.exit_code, kExitOk);
  EXPECT_FALSE(r.fault);
}

TEST(CommandSocket, TooManyClientsAreTurnedAway) {
  config::DaemonConfig c = service_config();
  c.commands.max_clients = 2;
  Service s(c);
  daemon::CommandClient a(c.commands.socket_path, test::kReplyTimeoutS),
      b(c.commands.socket_path, test::kReplyTimeoutS);
  ASSERT_TRUE(a.request({{"cmd", "status"}}).value("ok", false));
  ASSERT_TRUE(b.request({{"cmd", "status"}}).value("ok", false));
  daemon::CommandClient third(c.commands.socket_path, test::kReplyTimeoutS);
  EXPECT_NE(third.read_line().value_or("").find("too many clients"), std::string::npos);
  a.close();
  const json later = test::wait_for_status(c.commands.socket_path, [](const json&) { return true; });
  EXPECT_FALSE(later.is_null()) << "a slot frees when a client leaves";
}

// Probe 3 of docs/security.md: bytes that trickle in without a newline do not keep a slot;
// a request is whole within commands.request_timeout_s of its first byte, and a connection
// without a whole request is idle, whatever it sends.
TEST(CommandSocket, TricklingClientsAreClosedWithinTheRequestTimeout) {
  config::DaemonConfig c = service_config();
  c.commands.request_timeout_s = 0.3;
  c.commands.client_idle_timeout_s = 0.6;
  Service s(c);
  daemon::CommandClient trickle(c.commands.socket_path, test::kReplyTimeoutS),
      blank(c.commands.socket_path, test::kReplyTimeoutS);
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  bool trickle_open = true, blank_open = true;
  while (std::chrono::steady_clock::now() < until && (trickle_open || blank_open)) {
    trickle_open = trickle_open && trickle.send(" ");
    blank_open = blank_open && blank.send("\n");  // empty lines are no request
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_NE(trickle.read_line().value_or("").find("not whole (no newline) 0.3 s after its first byte"),
            std::string::npos);
  EXPECT_NE(blank.read_line().value_or("").find("no request for 0.6 s"), std::string::npos);
  EXPECT_EQ(s.daemon.command_counters().timed_out, 2);
}

// Probe 3: eight operators' connections cannot lock out a stop. Members of the socket's group
// get all slots but the last; root or qarmd's user takes that one, and when every slot is
// taken pushes out the client longest without a request. Tail streams have their own limit.
TEST(CommandSocket, GroupMembersCannotLockOutRootFromTheLastSlot) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as another user";
  group* nogroup = ::getgrnam("nogroup");
  if (nogroup == nullptr) GTEST_SKIP() << "no group 'nogroup' here";
  config::DaemonConfig c = service_config();
  c.commands.socket_group = "nogroup";
  c.commands.max_clients = 4;
  std::filesystem::permissions(test::scratch_directory(), std::filesystem::perms(0755));
  int to_parent[2], to_child[2];
  ASSERT_EQ(::pipe(to_parent), 0);
  ASSERT_EQ(::pipe(to_child), 0);
  // Forked before qarmd's threads exist, so the child may allocate (no lock held by a thread
  // that is not there); it waits for the word to connect.
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(to_parent[0]);
    ::close(to_child[1]);
    const gid_t gid = nogroup->gr_gid;
    if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(65534) != 0) _exit(2);
    char word = 0;
    if (::read(to_child[0], &word, 1) != 1) _exit(3);
    std::vector<std::unique_ptr<daemon::CommandClient>> held;
    std::string report;
    for (int k = 0; k < 4; ++k) {
      held.push_back(std::make_unique<daemon::CommandClient>(c.commands.socket_path, test::kReplyTimeoutS));
      report += held.back()->request({{"cmd", "status"}}).dump() + "\n";
    }
    [[maybe_unused]] const auto n = ::write(to_parent[1], report.data(), report.size());
    ::close(to_parent[1]);
    [[maybe_unused]] const auto m = ::read(to_child[0], &word, 1);  // hold the slots until told
    _exit(0);
  }
  ::close(to_parent[1]);
  ::close(to_child[0]);
  std::string report;
  {
    Service s(c);
    [[maybe_unused]] const auto go = ::write(to_child[1], "g", 1);
    char chunk[4096];
    for (;;) {
      pollfd p{to_parent[0], POLLIN, 0};
      if (::poll(&p, 1, 30'000) <= 0) break;  // a child that hangs fails the test, not CI's clock
      const ssize_t n = ::read(to_parent[0], chunk, sizeof chunk);
      if (n <= 0) break;
      report.append(chunk, static_cast<std::size_t>(n));
    }
    EXPECT_EQ(std::count(report.begin(), report.end(), '\n'), 4) << report;
    EXPECT_NE(report.find("the last slot is kept for root and qarmd's user"), std::string::npos) << report;
    EXPECT_NE(report.find("\"ok\":true"), std::string::npos) << report;
    // Root takes the last slot, then pushes out the group member idle longest.
    daemon::CommandClient root_a(c.commands.socket_path, test::kReplyTimeoutS);
    EXPECT_TRUE(root_a.request({{"cmd", "status"}}).value("ok", false));
    daemon::CommandClient root_b(c.commands.socket_path, test::kReplyTimeoutS);
    EXPECT_TRUE(root_b.request({{"cmd", "stop"}}).contains("ok"));
    EXPECT_EQ(s.daemon.command_counters().evicted, 1);
    [[maybe_unused]] const auto done = ::write(to_child[1], "x", 1);
    // Tail streams: two at once by default, whoever asks.
    root_a.close();
    daemon::CommandClient t1(c.commands.socket_path, test::kReplyTimeoutS),
        t2(c.commands.socket_path, test::kReplyTimeoutS);
    ASSERT_TRUE(t1.request({{"cmd", "tail"}, {"rate_hz", 0.1}}).value("ok", false));
    ASSERT_TRUE(t2.request({{"cmd", "tail"}, {"rate_hz", 0.1}}).value("ok", false));
    EXPECT_NE(
        root_b.request({{"cmd", "tail"}, {"rate_hz", 0.1}}).value("error", std::string()).find("too many tail streams"),
        std::string::npos);
  }
  ::close(to_child[1]);
  ::close(to_parent[0]);
  if (std::count(report.begin(), report.end(), '\n') != 4) ::kill(child, SIGKILL);  // stuck: end it
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
}

// Probe 7: a path with a newline does not forge a log line; it is logged escaped.
TEST(CommandSocket, AClientStringWithANewlineIsLoggedEscaped) {
  auto text = std::make_shared<std::ostringstream>();
  auto logger = std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::ostream_sink_mt>(*text));
  logger->set_pattern("[%l] %v");
  {
    Service s(service_config(), logger);
    const std::string forged = test::scratch_directory().string() + "/x\n[error] FORGED fault on joint 2";
    EXPECT_FALSE(s.ask({{"cmd", "reload"}, {"gains", forged}}).value("ok", true));
    s.finish();
  }
  logger->flush();
  std::istringstream lines(text->str());
  bool escaped = false;
  for (std::string line; std::getline(lines, line);) {
    EXPECT_NE(line.rfind("[error] FORGED", 0), 0u) << "a forged line: " << line;
    escaped = escaped || line.find("x\\x0a[error] FORGED") != std::string::npos;
  }
  EXPECT_TRUE(escaped) << text->str();
}

TEST(CommandSocket, TailStreamsTheLoopsStatus) {
  Service s(service_config());
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  daemon::CommandClient c(s.config.commands.socket_path, test::kReplyTimeoutS);
  const json first = c.request({{"cmd", "tail"}, {"rate_hz", 50}});
  ASSERT_TRUE(first.value("ok", false)) << first.dump();
  long last_cycle = -1;
  for (int k = 0; k < 10; ++k) {
    const json line = json::parse(c.read_line().value_or("{}"));
    ASSERT_EQ(line["e"].size(), 4u);
    ASSERT_EQ(line["bound"].size(), 4u);
    EXPECT_GT(line["cycle"].get<long>(), last_cycle);
    last_cycle = line["cycle"].get<long>();
  }
  daemon::CommandClient bad(s.config.commands.socket_path, test::kReplyTimeoutS);
  EXPECT_NE(bad.request({{"cmd", "tail"}, {"rate_hz", 500}}).value("error", std::string()).find("between 0.1 and 50"),
            std::string::npos);
}

TEST(CommandSocket, OnlyRootAndTheGroupGetIn) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as other users";
  group* nogroup = ::getgrnam("nogroup");
  if (nogroup == nullptr) GTEST_SKIP() << "no group 'nogroup' here";
  const gid_t allowed = nogroup->gr_gid;
  config::DaemonConfig c = service_config();
  c.commands.socket_group = "nogroup";
  std::filesystem::permissions(test::scratch_directory(), std::filesystem::perms(0755));
  Service s(c);
  struct stat st {};
  ASSERT_EQ(::stat(c.commands.socket_path.c_str(), &st), 0);
  EXPECT_EQ(st.st_gid, allowed);
  // Let the file system pass everyone, so the refusal seen is qarmd's own SO_PEERCRED check.
  ::chmod(c.commands.socket_path.c_str(), 0666);
  const auto as_user = [&](gid_t gid, std::vector<gid_t> supplementary) {
    int pipe_fds[2];
    EXPECT_EQ(::pipe(pipe_fds), 0);
    const pid_t child = ::fork();
    if (child == 0) {
      ::close(pipe_fds[0]);
      if (::setgroups(supplementary.size(), supplementary.data()) != 0 || ::setgid(gid) != 0 || ::setuid(65534) != 0)
        _exit(2);
      daemon::CommandClient client(c.commands.socket_path, test::kReplyTimeoutS);
      const std::string reply = client.request({{"cmd", "status"}}).dump();
      [[maybe_unused]] const auto n = ::write(pipe_fds[1], reply.data(), reply.size());
      _exit(0);
    }
    ::close(pipe_fds[1]);
    std::string reply;
    char chunk[4096];
    for (ssize_t n; (n = ::read(pipe_fds[0], chunk, sizeof chunk)) > 0;)
      reply.append(chunk, static_cast<std::size_t>(n));
    ::close(pipe_fds[0]);
    int status = 0;
    ::waitpid(child, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    return reply;
  };
  const std::string outsider = as_user(1, {});
  EXPECT_NE(outsider.find("permission denied: uid 65534"), std::string::npos) << outsider;
  EXPECT_NE(outsider.find("nogroup"), std::string::npos) << outsider;
  EXPECT_NE(as_user(allowed, {}).find("\"ok\":true"), std::string::npos) << "the socket's group, as primary group";
  EXPECT_NE(as_user(1, {allowed}).find("\"ok\":true"), std::string::npos)
      << "the socket's group, as a supplementary one";
  EXPECT_TRUE(s.ask({{"cmd", "status"}}).value("ok", false)) << "root";
  const DaemonResult r = s.finish();
  EXPECT_EQ(r.exit_code, kExitOk);
  EXPECT_EQ(s.daemon.command_counters().refused, 1);
}

TEST(CommandSocket, ASecondQarmdOnTheSameSocketIsRefused) {
  Service first(service_config());
  config::DaemonConfig c = service_config();
  VirtualClock clock;
  SimulatedBackend backend(c.scenario, clock);
  Daemon second(c, backend, clock, &backend, test::quiet_options(c));
  try {
    second.start();
    ADD_FAILURE() << "a second qarmd started on a live socket";
  } catch (const CommandSocketError& e) {
    EXPECT_NE(std::string(e.what()).find("another qarmd listens on"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(first.ask({{"cmd", "status"}}).value("ok", false)) << "the first one is undisturbed";
}

TEST(CommandSocket, AStaleSocketFileIsReplaced) {
  config::DaemonConfig c = service_config();
  { Service s(c); }
  // A socket file nobody listens on, as a killed qarmd leaves it.
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, c.commands.socket_path.c_str(), sizeof address.sun_path - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0);
  ::close(fd);
  Service s(c);
  EXPECT_TRUE(s.ask({{"cmd", "status"}}).value("ok", false));
}

}  // namespace
}  // namespace qarm::daemon
