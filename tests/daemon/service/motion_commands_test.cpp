// What the command socket moves: move-to and home inside the envelope, a plain start after a
// move, waypoint files, a reload (refused, or blended in), and clear-fault's hardware recovery,
// against an in-process qarmd in loop.mode service on the simulated plant and the virtual clock.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_support.hpp"
#include "command_client.hpp"
#include "daemon_test_support.hpp"
#include "service_fixture.hpp"
#include "test_paths.hpp"

namespace qarm::daemon::service {
namespace {

using nlohmann::json;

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
TEST(MotionCommands, MoveToGoesToTheGoalInsideTheEnvelopeAndHoldsThere) {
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
TEST(MotionCommands, APlainStartAfterAMoveRunsTheConfiguredTrajectory) {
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
TEST(MotionCommands, MoveToRefusesGoalsOutsideTheLimitsAndKeepsTheTorqueOff) {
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
TEST(MotionCommands, AWaypointFileRunsToItsLastPointAndHolds) {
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

TEST(MotionCommands, AnInvalidReloadKeepsTheRunningGains) {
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

TEST(MotionCommands, AValidReloadBlendsInWithoutATorqueJump) {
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

TEST(MotionCommands, ClearFaultRecoversTheHardwareAndWaitsForAStart) {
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
TEST(MotionCommands, TorqueOffDuringARecoveryLeavesTheHardwareToIt) {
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
  EXPECT_EQ(s.finish().state, loop::SupervisorState::Fault);
}
}  // namespace
}  // namespace qarm::daemon::service
