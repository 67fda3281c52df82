// The command surface under attack (docs/security.md, probes 8 to 12): loads that would keep a
// stop waiting, a stop sent and half-closed, goals at a limit, recovering an arm a little
// outside its limits, telemetry that cannot be created, SIGHUP's file, and client text that
// would forge log lines. qarmd in-process in loop.mode service on the virtual clock.

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <spdlog/sinks/ostream_sink.h>

#include "cli_support.hpp"
#include "command_client.hpp"
#include "daemon_test_support.hpp"
#include "file_loader.hpp"
#include "log_text.hpp"
#include "qarm/daemon/protocol/command_protocol.hpp"
#include "qarm/stream/stream_client.hpp"
#include "service_fixture.hpp"
#include "test_paths.hpp"
#include "waypoint_files.hpp"

namespace qarm::daemon::service {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Counts the requests the command thread has read and parsed, as `stats` says, less the stats
/// requests it made to ask.
class RequestsRead {
 public:
  explicit RequestsRead(const Service& s) : s_(s), base_(now()) {}
  /// Waits until `more` requests from others have been read since it was made.
  bool wait_for(long more) {
    return test::wait_until([&] { return now() >= base_ + more; }, test::kEventTimeoutS, std::chrono::milliseconds(5));
  }

 private:
  long now() {
    const json stats = s_.ask({{"cmd", "stats"}});
    ++asked_;
    return stats.value("ok", false) ? stats["stats"]["clients"].value("requests", 0L) - asked_ : -1;
  }
  const Service& s_;
  long asked_ = 0;
  long base_;
};

std::string start_line(const std::string& trajectory) {
  protocol::Request r;
  r.kind = protocol::Request::Kind::Start;
  r.path = trajectory;
  return protocol::request_line(r);
}

// Probe 8a: seven operators each ask to start a file of 20,000 waypoints (0.87 MB) while the arm
// runs; root's stop is read at once, answered within a second, and ends every start that was
// waiting or loading: the arm leaves `running` and does not come back to it.
TEST(CommandSurface, SevenLoadersCannotKeepRootsStopWaiting) {
  config::DaemonConfig c = service_config();
  // Here every client is root, whom the last slot's rule does not hold back: a slot more for the
  // test's own connections (the slots are CommandSocket.GroupMembersCannotLockOutRootFromTheLastSlot's).
  c.commands.max_clients = 9;
  Service s(c);
  const std::string big = test::waypoint_file("big", 20000);
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  s.status([](const json& x) { return x.value("t", 0.0) > 0.2; });
  RequestsRead read(s);
  std::vector<std::unique_ptr<protocol::CommandClient>> loaders;
  for (int k = 0; k < 7; ++k) {
    loaders.push_back(std::make_unique<protocol::CommandClient>(s.config.commands.socket_path, 60.0));
    ASSERT_TRUE(loaders.back()->send(start_line(big)));
  }
  ASSERT_TRUE(read.wait_for(7)) << "the seven starts were read";
  const auto t0 = Clock::now();
  const json stopped = s.ask({{"cmd", "stop"}});
  const double answered_s = seconds_since(t0);
  EXPECT_TRUE(stopped.value("ok", false)) << stopped.dump();
  EXPECT_EQ(stopped.value("result", ""), "stopping") << stopped.dump();
  EXPECT_LT(answered_s, 1.0) << "the stop waited for the loads";
  s.status([](const json& x) { return x.value("state", "") == "ready"; });
  for (const auto& loader : loaders) {
    const json reply = json::parse(loader->read_line().value_or("{}"));
    EXPECT_FALSE(reply.value("ok", true)) << reply.dump();
    EXPECT_NE(reply.value("error", "").find("superseded by a stop"), std::string::npos) << reply.dump();
  }
  const json after = s.status([](const json&) { return true; });
  EXPECT_EQ(after.value("state", ""), "ready");
  EXPECT_EQ(after.value("runs", 0L), 1) << "no start that waited behind the stop ran";
}

// Probe 8b: a stop sent and half-closed (shutdown(SHUT_WR)) while a file loads is carried out
// and answered; pipelined requests before the half-close are all answered, in order; a stop
// sent by a client that closes at once is still carried out.
TEST(CommandSurface, ARequestWholeBeforeTheEndOfItsInputIsCarriedOut) {
  Service s(service_config());
  const std::string big = test::waypoint_file("big", 20000);
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  s.status([](const json& x) { return x.value("t", 0.0) > 0.2; });
  RequestsRead read(s);
  protocol::CommandClient loader(s.config.commands.socket_path, 60.0);
  ASSERT_TRUE(loader.send(start_line(big)));
  ASSERT_TRUE(read.wait_for(1));
  {
    protocol::CommandClient c(s.config.commands.socket_path, test::kReplyTimeoutS);
    ASSERT_TRUE(c.send("{\"cmd\":\"stop\",\"id\":\"half\"}\n"));
    ASSERT_TRUE(c.finish_sending());
    const json reply = json::parse(c.read_line().value_or("{}"));
    EXPECT_TRUE(reply.value("ok", false)) << reply.dump();
    EXPECT_EQ(reply.value("id", ""), "half");
    EXPECT_TRUE(c.peer_closed()) << "closed once everything it sent was answered";
  }
  s.status([](const json& x) { return x.value("state", "") == "ready"; });
  {
    protocol::CommandClient c(s.config.commands.socket_path, test::kReplyTimeoutS);
    ASSERT_TRUE(c.send("{\"cmd\":\"status\",\"id\":1}\n{\"cmd\":\"start\",\"id\":2}\n{\"cmd\":\"stats\",\"id\":3}\n"));
    ASSERT_TRUE(c.finish_sending());
    for (int id = 1; id <= 3; ++id) {
      const json reply = json::parse(c.read_line().value_or("{}"));
      EXPECT_TRUE(reply.value("ok", false)) << reply.dump();
      EXPECT_EQ(reply.value("id", 0), id);
    }
    EXPECT_TRUE(c.peer_closed());
  }
  s.status([](const json& x) { return x.value("state", "") == "running"; });
  {
    protocol::CommandClient c(s.config.commands.socket_path, test::kReplyTimeoutS);
    ASSERT_TRUE(c.send("{\"cmd\":\"stop\"}\n"));
    c.close();
  }
  const json stopped = s.status([](const json& x) { return x.value("state", "") == "ready"; });
  EXPECT_EQ(stopped.value("state", ""), "ready") << "the stop of a client gone at once was carried out";
  EXPECT_FALSE(json::parse(loader.read_line().value_or("{}")).value("ok", true)) << "the load was superseded";
}

// Probe 9a: a goal at Q3's upper limit (1.3089969 rad) used to be accepted, and the arm faulted
// position_limit past it. Goals stay the goal margin (lambda_inf + safety.overshoot_margin_rad)
// inside each limit; one at the edge of that range is reached and held without a fault.
TEST(CommandSurface, GoalsStayTheGoalMarginInsideEachLimit) {
  config::DaemonConfig c = service_config();
  c.safety.stop = {0.2, 0.1};
  Service s(c);
  s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
  const double limit = c.scenario.robot.limits[2].position_max_rad;
  const config::PositionRange range = config::goal_range(c, 2);
  EXPECT_NEAR(limit - range.max_rad, 0.005 + 0.004, 1e-12) << "lambda_inf 0.005 rad and the 0.004 rad default";
  const json at_limit = s.ask({{"cmd", "move-to"}, {"q_rad", {0.0, 0.3, limit, 0.0}}});
  EXPECT_FALSE(at_limit.value("ok", true)) << at_limit.dump();
  EXPECT_NE(at_limit.value("error", "")
                .find("joint 3: 1.309 rad lies outside [-1.649, 1.3] rad: its limits less the "
                      "goal margin of 0.009 rad"),
            std::string::npos)
      << at_limit.dump();
  const json at_edge = s.ask({{"cmd", "move-to"}, {"q_rad", {0.0, 0.3, range.max_rad, 0.0}}});
  ASSERT_TRUE(at_edge.value("ok", false)) << at_edge.dump();
  const json held = s.status([](const json& x) { return x.value("state", "") == "holding"; });
  const double held_t = held.value("t", 0.0);
  const json later = s.status([&](const json& x) { return x.value("t", 0.0) > held_t + 2.0; });
  EXPECT_EQ(later.value("state", ""), "holding") << later.dump();
  EXPECT_TRUE(later["fault"].is_null()) << later.dump();
  EXPECT_LT(later["joints"][2].value("q", 9.0), limit);
  EXPECT_NEAR(later["joints"][2].value("q", 9.0), range.max_rad, 0.003);
}

// Probe 9a, waypoints: a file whose last point is Q3's upper limit is refused before any motion,
// naming the joint, the segment and the goal range; the same file ending at the range's edge runs.
TEST(CommandSurface, AWaypointFileToALimitIsRefusedWithTheJointAndTheMargin) {
  Service s(service_config());
  s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
  const auto file = [&](const std::string& name, double q3) {
    return test::write_file(name,
                            "trajectory:\n  type: waypoints\n  points:\n"
                            "    - {t_s: 0.0, q_rad: [0.0, 0.3, 0.3, 0.0]}\n"
                            "    - {t_s: 3.0, q_rad: [0.0, 0.3, " +
                                std::to_string(q3) + ", 0.0]}\n");
  };
  const json refused = s.ask({{"cmd", "start"}, {"trajectory", file("to_limit.yaml", 1.308997)}});
  EXPECT_FALSE(refused.value("ok", true)) << refused.dump();
  EXPECT_NE(refused.value("error", "").find("joint 3 in segment 1 (waypoints 1 to 2, t = 0.000 to 3.000 s)"),
            std::string::npos)
      << refused.dump();
  EXPECT_NE(refused.value("error", "").find("leaves [-1.649, 1.3] rad: its limits less the goal margin of 0.009 rad"),
            std::string::npos)
      << refused.dump();
  EXPECT_EQ(s.status([](const json&) { return true; }).value("runs", 0L), 0) << "no torque";
  const json started = s.ask({{"cmd", "start"}, {"trajectory", file("to_edge.yaml", 1.2999)}});
  EXPECT_TRUE(started.value("ok", false)) << started.dump();
}

// Probe 12b: 3,000 connections to the stream socket while a client streams gave 3,002 log lines.
// Refused connections are logged a line a second at most, with the count of the rest.
TEST(CommandSurface, AFloodOfStreamConnectionsLogsALineASecond) {
  auto text = std::make_shared<std::ostringstream>();
  auto logger = std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::ostream_sink_mt>(*text));
  logger->set_pattern("%v");
  config::DaemonConfig c = service_config();
  c.commands.stream_socket_path = (test::scratch_directory() / "stream.sock").string();
  long refused = 0;
  {
    Service s(c, logger);
    s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
    stream::Client first(c.commands.stream_socket_path);
    ASSERT_TRUE(first.connected()) << first.error();
    ASSERT_TRUE(test::wait_until([&] { return s.daemon.stream_counters()->clients.load() == 1; }, test::kEventTimeoutS,
                                 std::chrono::milliseconds(1)));
    const auto t0 = Clock::now();
    for (int k = 0; k < 3000; ++k) stream::Client second(c.commands.stream_socket_path);
    const double took_s = seconds_since(t0);
    ASSERT_TRUE(test::wait_until([&] { return s.daemon.stream_counters()->clients_refused.load() == 3000; },
                                 test::kEventTimeoutS, std::chrono::milliseconds(1)));
    refused = s.daemon.stream_counters()->clients_refused.load();
    s.finish();
    logger->flush();
    const std::string log = text->str();
    long lines = 0;
    for (std::size_t at = log.find("setpoint stream: connection refused"); at != std::string::npos;
         at = log.find("setpoint stream: connection refused", at + 1)) {
      ++lines;
    }
    EXPECT_GE(lines, 1);
    EXPECT_LE(lines, 2 + static_cast<long>(took_s + 1.0)) << "3000 refusals in " << took_s << " s:\n" << log;
  }
  EXPECT_EQ(refused, 3000);
}

/// The shipped simulated arm with joint `joint` starting `outside` rad beyond its upper limit.
config::DaemonConfig outside_config(int joint, double outside) {
  config::DaemonConfig c = service_config();
  c.scenario.initial.position[joint] =
      c.scenario.robot.limits[static_cast<std::size_t>(joint)].position_max_rad + outside;
  return c;
}

// Probe 9b: after a position_limit fault, clear-fault is refused while the joint is outside, and
// qarmd had to be restarted. `qarmctl recover` brings it back inside at
// safety.recover_speed_rad_s with every check armed, then stops: ready, the fault cleared.
TEST(CommandSurface, RecoverBringsAJointBackInsideItsLimitsAndLatchesReady) {
  Service s(outside_config(2, 0.02));
  const json faulted = s.status([](const json& x) { return x.value("state", "") == "fault"; });
  EXPECT_EQ(faulted["fault"].value("reason", ""), "position_limit") << faulted.dump();
  const json cleared = s.ask({{"cmd", "clear-fault"}});
  EXPECT_FALSE(cleared.value("ok", true));
  EXPECT_NE(cleared.value("error", "").find("outside its limit"), std::string::npos) << cleared.dump();
  const json recovering = s.ask({{"cmd", "recover"}});
  ASSERT_TRUE(recovering.value("ok", false)) << recovering.dump();
  EXPECT_EQ(recovering.value("result", ""), "recovering");
  const double goal = recovering["goal_rad"][2].get<double>();
  const config::PositionRange range = config::goal_range(s.config, 2);
  EXPECT_DOUBLE_EQ(goal, range.max_rad);
  // About 0.029 rad (from where the 12-bit encoder reads it) at a 0.05 rad/s peak: 1.875 x
  // 0.029 / 0.05 = 1.09 s, rounded up to 1 ms.
  const double from = recovering["from_rad"][2].get<double>();
  EXPECT_NEAR(from, 1.3089969389957472 + 0.02, 2 * 2 * std::numbers::pi / 4096);
  EXPECT_NEAR(recovering.value("duration_s", 0.0), 1.875 * (from - goal) / 0.05, 1e-3);
  const json ready = s.status([](const json& x) { return x.value("state", "") == "ready"; });
  EXPECT_EQ(ready.value("state", ""), "ready") << ready.dump();
  EXPECT_FALSE(ready["fault"].value("latched", true)) << ready.dump();
  EXPECT_NEAR(ready["joints"][2].value("q", 9.0), range.max_rad, 0.003);
  EXPECT_EQ(ready.value("faults_cleared", 0L), 1);
  const DaemonResult r = s.finish();
  EXPECT_EQ(r.exit_code, kExitOk);
  // Over the whole recovery (run 1) the joint never went further out than where it stood.
  std::istringstream rows(test::read_whole_file(s.config.telemetry.directory + "/telemetry-0001.csv"));
  std::string row;
  std::getline(rows, row);  // the header
  double q3_max = -1e9;
  long samples = 0;
  constexpr int kQ3 = 1 + 2 * 9 + 1;  // t, then nine fields a joint; q is the second
  while (std::getline(rows, row)) {
    std::stringstream cells(row);
    std::string cell;
    for (int k = 0; k <= kQ3 && std::getline(cells, cell, ','); ++k) {
      if (k == kQ3) q3_max = std::max(q3_max, std::stod(cell));
    }
    ++samples;
  }
  EXPECT_GT(samples, 500) << "the recovery's run was recorded";
  EXPECT_LE(q3_max, 1.3089969389957472 + 0.02 + 0.004) << "the joint went further out";
}

TEST(CommandSurface, RecoverRefusesAJointTooFarOutANonFaultAndAnArmInside) {
  {
    Service s(outside_config(1, 0.08));
    s.status([](const json& x) { return x.value("state", "") == "fault"; });
    const json r = s.ask({{"cmd", "recover"}});
    EXPECT_FALSE(r.value("ok", true));
    EXPECT_NE(r.value("error", "")
                  .find("joint 2 is at 1.563 rad, further outside its limit 1.484 rad than "
                        "safety.recover_max_rad"),
              std::string::npos)
        << r.dump();
    EXPECT_EQ(s.status([](const json&) { return true; }).value("state", ""), "fault");
  }
  {
    Service s(service_config());
    s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
    const json r = s.ask({{"cmd", "recover"}});
    EXPECT_FALSE(r.value("ok", true));
    EXPECT_NE(r.value("error", "").find("no fault is latched"), std::string::npos) << r.dump();
  }
  {
    // A fault with every joint inside: clear-fault is the command.
    Service s(service_config());
    s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
    s.hardware.failing = true;
    s.status([](const json& x) { return x.value("state", "") == "fault"; });
    s.hardware.failing = false;
    const json r = s.ask({{"cmd", "recover"}});
    EXPECT_FALSE(r.value("ok", true));
    EXPECT_NE(r.value("error", "").find("no joint is outside its limits"), std::string::npos) << r.dump();
  }
}

// Probe 10: a directory planted at the next telemetry name used to get "telemetry in
// .../telemetry-0001.csv" and a run that recorded nothing. The run is refused before any
// torque, saying why; once the name is free it starts.
TEST(CommandSurface, ARunWhoseTelemetryCannotBeCreatedIsRefusedBeforeTorque) {
  Service s(service_config());
  s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
  const std::filesystem::path planted = std::filesystem::path(s.config.telemetry.directory) / "telemetry-0001.csv";
  std::filesystem::create_directories(planted / "inside");
  for (const json& request : {json{{"cmd", "start"}}, json{{"cmd", "move-to"}, {"q_rad", {0.0, 0.3, 0.2, 0.0}}}}) {
    const json r = s.ask(request);
    EXPECT_FALSE(r.value("ok", true)) << r.dump();
    EXPECT_NE(r.value("error", "").find("refused before any torque: cannot replace " + planted.string()),
              std::string::npos)
        << r.dump();
  }
  const json still = s.status([](const json&) { return true; });
  EXPECT_EQ(still.value("state", ""), "ready");
  EXPECT_EQ(still.value("runs", 0L), 0);
  std::filesystem::remove_all(planted);
  const json started = s.ask({{"cmd", "start"}});
  ASSERT_TRUE(started.value("ok", false)) << started.dump();
  EXPECT_EQ(started.value("telemetry", ""), planted.string());
  s.status([](const json& x) { return x.value("t", 0.0) > 0.1; });
  s.finish();
  EXPECT_GT(test::read_whole_file(planted.string()).size(), 1000u) << "the run's samples are in its file";
}

// SIGHUP reloads the gain file qarmd.yaml names (docs/commands.md), not the last one a client
// reloaded; `reload` without a file reads again the one in use.
TEST(CommandSurface, SighupReloadsTheConfiguredGainFile) {
  Service s(service_config());
  s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
  const std::string configured = s.config.scenario.controller.source_file;
  const std::string other = test::write_file("other_gains.yaml", test::read_whole_file(configured));
  const json reloaded = s.ask({{"cmd", "reload"}, {"gains", other}});
  ASSERT_TRUE(reloaded.value("ok", false)) << reloaded.dump();
  EXPECT_EQ(s.status([](const json&) { return true; }).value("gains", ""), other);
  const json again = s.ask({{"cmd", "reload"}});
  ASSERT_TRUE(again.value("ok", false)) << again.dump();
  EXPECT_EQ(again.value("gains", ""), other) << "reload without a file: the one in use";
  s.daemon.request_reload();
  const json after = s.status([&](const json& x) { return x.value("gains", "") == configured; });
  EXPECT_EQ(after.value("gains", ""), configured) << "SIGHUP: the configured file";
}

// Probe 11: the C1 controls (NEL among them) and U+2028 / U+2029 in a client's text end lines
// in log viewers and in Python's splitlines(): they are logged escaped, as \n already is.
TEST(CommandSurface, UnicodeLineBreaksInClientTextAreLoggedEscaped) {
  auto text = std::make_shared<std::ostringstream>();
  auto logger = std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::ostream_sink_mt>(*text));
  logger->set_pattern("[%l] %v");
  {
    Service s(service_config(), logger);
    s.status([](const json& x) { return x.value("cycle", 0L) > 10; });
    for (const std::string& breaker :
         {std::string("\u2028"), std::string("\u2029"), std::string("\u0085"), std::string("\u009b")}) {
      const std::string forged = test::scratch_directory().string() + "/x" + breaker + "[error] FORGED on joint 2";
      EXPECT_FALSE(s.ask({{"cmd", "reload"}, {"gains", forged}}).value("ok", true));
    }
    s.finish();
  }
  logger->flush();
  const std::string log = text->str();
  for (const char* escaped :
       {"x\\u2028[error] FORGED", "x\\u2029[error] FORGED", "x\\u0085[error] FORGED", "x\\u009b[error] FORGED"}) {
    EXPECT_NE(log.find(escaped), std::string::npos) << escaped << " in " << log;
  }
  for (const char* raw : {"\u2028", "\u2029", "\u0085", "\u009b"}) EXPECT_EQ(log.find(raw), std::string::npos) << raw;
}

TEST(LogText, EscapesWhatCouldEndALineAndKeepsEveryOtherCharacter) {
  EXPECT_EQ(escape_for_log("a\nb\\c\x7f"), "a\\x0ab\\x5cc\\x7f");
  EXPECT_EQ(escape_for_log("caf\u00e9 \u6f22 \U0001f916"), "caf\u00e9 \u6f22 \U0001f916") << "well-formed text is kept";
  EXPECT_EQ(escape_for_log("\u0080\u0085\u009f\u00a0"), "\\u0080\\u0085\\u009f\u00a0");
  EXPECT_EQ(escape_for_log("\u2027\u2028\u2029\u202a"), "\u2027\\u2028\\u2029\u202a");
  // Not UTF-8: a lone NEL byte (Latin-1's line break), a stray continuation, an overlong form of
  // '/', a surrogate, a cut sequence.
  EXPECT_EQ(escape_for_log("\x85|\xbf|\xc0\xaf|\xed\xa0\x80|\xe2\x80"),
            "\\x85|\\xbf|\\xc0\\xaf|\\xed\\xa0\\x80|\\xe2\\x80");
}

// Probe 12: 3,000 connections to the stream socket, refused as a second client, used to log a
// line each. Refusals are logged at most once a second, with the count of the rest.
TEST(LogText, ARateLimitedLogSaysALineASecondAndCountsTheRest) {
  auto text = std::make_shared<std::ostringstream>();
  auto logger = std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::ostream_sink_mt>(*text));
  logger->set_pattern("%v");
  RateLimitedLog once(logger);
  RateLimitedLog burst(logger, RateLimitedLog::Level::Info, 10);
  for (int k = 0; k < 3000; ++k) {
    once.log("refused", k * 100'000);  // 3000 in 0.3 s
    burst.log("connected", k * 100'000);
  }
  once.log("refused", 1'300'000'000);
  logger->flush();
  const std::string log = text->str();
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1 + 10 + 1) << log;
  EXPECT_NE(log.find("refused (2999 more since the last such line)"), std::string::npos) << log;
}

TEST(FileLoader, RunsOneWorkAtATimeAndACancelledOneSeesItsStopToken) {
  FileLoader loader;
  EXPECT_TRUE(loader.idle());
  std::atomic<bool> started{false};
  std::atomic<bool> saw_stop{false};
  loader.run([&](const std::stop_token& stop) {
    started = true;
    while (!stop.stop_requested()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    saw_stop = true;
  });
  EXPECT_FALSE(loader.idle());
  ASSERT_TRUE(test::wait_until([&] { return started.load(); }, test::kEventTimeoutS, std::chrono::milliseconds(1)));
  EXPECT_FALSE(loader.collect()) << "still running";
  loader.cancel();
  ASSERT_TRUE(test::wait_until([&] { return loader.collect(); }, test::kEventTimeoutS, std::chrono::milliseconds(1)));
  EXPECT_TRUE(saw_stop.load());
  EXPECT_TRUE(loader.idle());
  int ran = 0;
  loader.run([&](const std::stop_token& stop) { ran = stop.stop_requested() ? -1 : 1; });
  ASSERT_TRUE(test::wait_until([&] { return loader.collect(); }, test::kEventTimeoutS, std::chrono::milliseconds(1)));
  EXPECT_EQ(ran, 1) << "a new work gets a fresh stop token";
}

}  // namespace
}  // namespace qarm::daemon::service
