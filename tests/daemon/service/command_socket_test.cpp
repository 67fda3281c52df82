// The command socket against an in-process qarmd in loop.mode service on the simulated plant
// and the virtual clock: start, hold, resume, stop, status, stats and tail, the files a client
// may name, and clients that are malformed, oversized, slow, gone or not allowed.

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
#include "service_fixture.hpp"
#include "test_paths.hpp"

namespace qarm::daemon::service {
namespace {

using nlohmann::json;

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
  EXPECT_EQ(r.state, loop::SupervisorState::Ready);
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

TEST(CommandSocket, BadClientsGetAnErrorAndTheLoopRunsOn) {
  config::DaemonConfig config = service_config();
  config.commands.client_idle_timeout_s = 1.0;  // the silent and half-sent clients below are timed out
  Service s(config);
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  const json before = s.status([](const json& x) { return x.value("t", 0.0) > 0.2; });
  const std::string path = s.config.commands.socket_path;
  {
    protocol::CommandClient c(path, test::kReplyTimeoutS);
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
    protocol::CommandClient c(path, test::kReplyTimeoutS);
    ASSERT_TRUE(c.send(std::string(5000, 'a')));
    EXPECT_NE(c.read_line().value_or("").find("longer than 4096 bytes"), std::string::npos);
    EXPECT_TRUE(c.peer_closed());
  }
  {
    protocol::CommandClient c(path, test::kReplyTimeoutS);
    ASSERT_TRUE(c.send("{\"cmd\":"));
    EXPECT_NE(c.read_line().value_or("").find("not whole (no newline)"), std::string::npos);
    EXPECT_TRUE(c.peer_closed());
  }
  {
    protocol::CommandClient c(path, test::kReplyTimeoutS);
    EXPECT_NE(c.read_line().value_or("").find("no request"), std::string::npos);
    EXPECT_TRUE(c.peer_closed());
  }
  for (int k = 0; k < 20; ++k) {
    // Gone at once: with a tail asked for, a status unread, or a half-sent request.
    protocol::CommandClient c(path, test::kReplyTimeoutS);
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
  protocol::CommandClient a(c.commands.socket_path, test::kReplyTimeoutS),
      b(c.commands.socket_path, test::kReplyTimeoutS);
  ASSERT_TRUE(a.request({{"cmd", "status"}}).value("ok", false));
  ASSERT_TRUE(b.request({{"cmd", "status"}}).value("ok", false));
  protocol::CommandClient third(c.commands.socket_path, test::kReplyTimeoutS);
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
  protocol::CommandClient trickle(c.commands.socket_path, test::kReplyTimeoutS),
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
    std::vector<std::unique_ptr<protocol::CommandClient>> held;
    std::string report;
    for (int k = 0; k < 4; ++k) {
      held.push_back(std::make_unique<protocol::CommandClient>(c.commands.socket_path, test::kReplyTimeoutS));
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
    protocol::CommandClient root_a(c.commands.socket_path, test::kReplyTimeoutS);
    EXPECT_TRUE(root_a.request({{"cmd", "status"}}).value("ok", false));
    protocol::CommandClient root_b(c.commands.socket_path, test::kReplyTimeoutS);
    EXPECT_TRUE(root_b.request({{"cmd", "stop"}}).contains("ok"));
    EXPECT_EQ(s.daemon.command_counters().evicted, 1);
    [[maybe_unused]] const auto done = ::write(to_child[1], "x", 1);
    // Tail streams: two at once by default, whoever asks.
    root_a.close();
    protocol::CommandClient t1(c.commands.socket_path, test::kReplyTimeoutS),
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
  protocol::CommandClient c(s.config.commands.socket_path, test::kReplyTimeoutS);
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
  protocol::CommandClient bad(s.config.commands.socket_path, test::kReplyTimeoutS);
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
      protocol::CommandClient client(c.commands.socket_path, test::kReplyTimeoutS);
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
  loop::VirtualClock clock;
  backends::SimulatedBackend backend(c.scenario, clock);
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
}  // namespace qarm::daemon::service

namespace qarm::daemon::service {
namespace {

using nlohmann::json;

// A payload declared by the operator goes into the law's model for that run, is refused above
// the arm's rating, and a trajectory the arm could not hold with it is refused at load, with the
// time, joint and torque.
TEST(CommandSocket, AStartDeclaresAPayloadThatTheArmMustBeAbleToHold) {
  Service s(service_config());
  s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  json r = s.ask({{"cmd", "start"}, {"payload_kg", 0.5}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r["error"].get<std::string>().find("payload_max_kg 0.35"), std::string::npos) << r.dump();
  // Q2 held out at 1.3 rad with 0.35 kg at the tool: more than Q2's continuous 5.3 N m? Q3 at
  // 0.8 rad adds its share; the check names the first joint and time it finds.
  const std::string reach = test::write_file("reach.yaml", R"(payload_kg: 0.35
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: constant, value_rad: 1.3}
  - {type: constant, value_rad: -0.3}
  - {type: constant, value_rad: 0.0}
)");
  r = s.ask({{"cmd", "start"}, {"trajectory", reach}});
  EXPECT_FALSE(r.value("ok", true));
  const std::string why = r.value("error", std::string());
  EXPECT_NE(why.find("cannot be held"), std::string::npos) << r.dump();
  EXPECT_NE(why.find("at t = 0.000 s"), std::string::npos) << r.dump();
  EXPECT_NE(why.find("continuous rating"), std::string::npos) << r.dump();
  EXPECT_EQ(s.status([](const json&) { return true; })["runs"], 0) << "refused before any torque";
  EXPECT_FALSE(s.backend.enabled());

  // The start's plan carries the payload too (its gravity taken 30 % above the model, as the
  // arm's): at this start 0.2 kg leaves Q3 no room to accelerate, 0.05 kg does.
  r = s.ask({{"cmd", "start"}, {"payload_kg", 0.2}});
  EXPECT_EQ(r.value("reason", std::string()), "start_no_acceleration_room") << r.dump();
  r = s.ask({{"cmd", "start"}, {"payload_kg", 0.05}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  json st = s.status([](const json& x) { return state_of(x) == "running" && x.value("t", 0.0) > 0.5; });
  EXPECT_DOUBLE_EQ(st["payload_kg"].get<double>(), 0.05);
  EXPECT_TRUE(st["joints"][0].contains("thermal_headroom_pct"));
  // Holding, a resume keeps the run's payload and another one is refused.
  ASSERT_TRUE(s.ask({{"cmd", "hold"}}).value("ok", false));
  s.status([](const json& x) { return state_of(x) == "holding"; });
  r = s.ask({{"cmd", "start"}, {"payload_kg", 0.1}});
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_EQ(r.value("reason", std::string()), "holding_stop_first") << r.dump();
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  ASSERT_TRUE(s.ask({{"cmd", "stop"}}).value("ok", false));
  s.status([](const json& x) { return state_of(x) == "ready"; });
  // A new run without one carries none.
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  st = s.status([](const json& x) { return state_of(x) == "running" && x.value("runs", 0) == 2; });
  EXPECT_DOUBLE_EQ(st["payload_kg"].get<double>(), 0.0);
  EXPECT_EQ(s.finish().exit_code, kExitOk);
}

// The motors' heat is the service's, not a run's: a second run starts as warm as the first left
// the motors, and they cool with the torque off. Here Q3 holds an unmodelled 0.35 kg with a 3 s
// heating constant.
TEST(CommandSocket, TheMotorsStayWarmFromOneRunToTheNext) {
  config::DaemonConfig c = service_config();
  for (auto& a : c.scenario.robot.actuators) a.thermal_time_constant_s = 3.0;
  c.scenario.plant.true_model.payload_kg = 0.35;
  c.safety.collision.enabled = false;  // an unmodelled payload is a push the reflex would take for a contact
  Service s(c);
  const auto q3_heat = [](const json& st) {
    return 1.0 - st["joints"][2]["thermal_headroom_pct"].get<double>() / 100.0;
  };
  const json fresh = s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  EXPECT_LE(q3_heat(fresh), 0.5) << "a fresh qarmd assumes half the limit, and idle it cools";
  EXPECT_GT(q3_heat(fresh), 0.45);
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  s.status([](const json& x) { return state_of(x) == "running" && x.value("t", 0.0) > 2.0; });
  ASSERT_TRUE(s.ask({{"cmd", "stop"}}).value("ok", false));
  const json after = s.status([](const json& x) { return state_of(x) == "ready"; });
  const double warm = q3_heat(after);
  EXPECT_GT(warm, 0.6) << after.dump();
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  const json second = s.status([](const json& x) { return state_of(x) == "running" && x.value("runs", 0) == 2; });
  EXPECT_GT(q3_heat(second), warm - 0.01) << "the second run starts warm";
  ASSERT_TRUE(s.ask({{"cmd", "stop"}}).value("ok", false));
  const json stopped = s.status([](const json& x) { return state_of(x) == "ready"; });
  const json later = s.status([&](const json& x) { return x.value("cycle", 0L) > stopped.value("cycle", 0L) + 500; });
  EXPECT_LT(q3_heat(later), q3_heat(stopped)) << "torque off, it cools";
  EXPECT_EQ(s.finish().exit_code, kExitOk);
}

}  // namespace
}  // namespace qarm::daemon::service
