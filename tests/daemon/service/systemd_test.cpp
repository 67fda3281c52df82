// The systemd side: the unit passes systemd-analyze, its exposure stays low, the sysusers and
// tmpfiles snippets apply to a scratch root, and qarmd speaks the notify protocol (READY=1
// after start-up, WATCHDOG=1 only while the loop progresses, STOPPING=1 on SIGTERM).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "cli_support.hpp"
#include "qarm/daemon/service/service_notifier.hpp"
#include "test_paths.hpp"

namespace {

using qarm::test::Outcome;
using qarm::test::read_whole_file;
using qarm::test::replace_first;
using qarm::test::run_command;

const std::string kQarmd = qarm::test::binary_path("daemon/qarmd");

// The shipped unit with ExecStart pointing at the build (verify checks the binary exists).
std::string unit_for_build() {
  std::string unit = read_whole_file(qarm::test::source_path("systemd/qarmd.service"));
  return replace_first(unit, "ExecStart=/usr/bin/qarmd", "ExecStart=" + kQarmd);
}

TEST(SystemdUnit, PassesSystemdAnalyzeVerify) {
  const std::string unit = qarm::test::write_file("qarmd.service", unit_for_build());
  const Outcome o = run_command("systemd-analyze verify " + unit);
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_EQ(o.output, "") << o.output;
}

TEST(SystemdUnit, KeepsItsExposureScoreLow) {
  const std::string unit = qarm::test::write_file("qarmd.service", unit_for_build());
  const Outcome o = run_command("systemd-analyze security --offline=yes " + unit);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(o.output, m, std::regex(R"(Overall exposure level for qarmd\.service: ([0-9.]+))")))
      << o.output;
  EXPECT_LE(std::stod(m[1].str()), 1.5) << o.output;  // 1.4 when written (docs/operation.md)
}

TEST(SystemdUnit, DeclaresWhatTheDaemonNeeds) {
  const std::string unit = read_whole_file(qarm::test::source_path("systemd/qarmd.service"));
  for (const char* line :
       {"Type=notify", "WatchdogSec=", "Restart=on-failure", "LimitRTPRIO=", "LimitMEMLOCK=infinity",
        "CPUAffinity=", "User=qarm", "Group=qarm", "StateDirectory=qarmd", "LogsDirectory=qarmd",
        "RuntimeDirectory=qarmd", "ExecReload=/bin/kill -HUP $MAINPID", "NoNewPrivileges=yes", "ProtectSystem=strict",
        "ProtectHome=yes", "PrivateTmp=yes", "RestrictAddressFamilies=AF_UNIX",
        "CapabilityBoundingSet=", "DeviceAllow=char-usb_device rw"}) {
    EXPECT_NE(unit.find(line), std::string::npos) << line;
  }
}

TEST(SystemdFiles, SysusersAndTmpfilesApplyToAScratchRoot) {
  const auto root = qarm::test::scratch_directory() / "root";
  std::filesystem::create_directories(root / "etc");
  Outcome o =
      run_command("systemd-sysusers --root=" + root.string() + " " + qarm::test::source_path("systemd/qarmd.sysusers"));
  ASSERT_EQ(o.status, 0) << o.output;
  EXPECT_NE(read_whole_file((root / "etc/passwd").string()).find("qarm:x:"), std::string::npos);
  EXPECT_NE(read_whole_file((root / "etc/group").string()).find("qarm:x:"), std::string::npos);
  o = run_command("systemd-tmpfiles --root=" + root.string() + " --create " +
                  qarm::test::source_path("systemd/qarmd.tmpfiles"));
  ASSERT_EQ(o.status, 0) << o.output;
  EXPECT_TRUE(std::filesystem::is_directory(root / "etc/qarmd"));
  const std::string rule = read_whole_file(qarm::test::source_path("systemd/70-qarm.rules"));
  EXPECT_NE(rule.find(R"(ATTR{idVendor}=="1209", ATTR{idProduct}=="0001")"), std::string::npos);
  // Probe 7 of docs/security.md: the device is qarmd's user's alone, not the operators' group's.
  EXPECT_NE(rule.find(R"(MODE="0600", OWNER="qarm", GROUP="root")"), std::string::npos);
  EXPECT_EQ(rule.find(R"(GROUP="qarm")"), std::string::npos);
  EXPECT_TRUE(std::filesystem::is_directory(root / "var/lib/qarmd/tuning"));
  const auto tuning = std::filesystem::status(root / "var/lib/qarmd/tuning").permissions();
  EXPECT_EQ(tuning & std::filesystem::perms::others_all, std::filesystem::perms::none);
  EXPECT_NE(tuning & std::filesystem::perms::sticky_bit, std::filesystem::perms::none);
}

// Probe 7: no restart resumes motion, and the locked memory is bounded.
TEST(SystemdUnit, RestartsComeUpWithTheTorqueOffAndMemoryIsBounded) {
  const std::string unit = read_whole_file(qarm::test::source_path("systemd/qarmd.service"));
  EXPECT_NE(unit.find("--mode service\n"), std::string::npos);
  EXPECT_NE(unit.find("\nMemoryMax="), std::string::npos);
  EXPECT_NE(unit.find("\nMemorySwapMax=0\n"), std::string::npos);
  EXPECT_NE(unit.find("\nOOMScoreAdjust="), std::string::npos);
  EXPECT_NE(unit.find("\nRestartPreventExitStatus=2 4\n"), std::string::npos);
}

TEST(ServiceNotifier, PingsTheWatchdogOnlyWhileTheLoopProgresses) {
  std::vector<std::string> sent;
  qarm::daemon::service::ServiceNotifier n([&](std::string_view m) { sent.emplace_back(m); }, 100'000);  // 100 ms
  n.tick(10, 0);
  EXPECT_EQ(n.pings(), 1);
  n.tick(20, 10'000'000);  // too soon: half the interval has not passed
  EXPECT_EQ(n.pings(), 1);
  n.tick(20, 60'000'000);
  EXPECT_EQ(n.pings(), 2);
  for (std::int64_t t = 120'000'000; t < 1'000'000'000; t += 20'000'000) n.tick(20, t);  // stuck
  EXPECT_EQ(n.pings(), 2);
  n.tick(21, 1'000'000'000);
  EXPECT_EQ(n.pings(), 3);
  n.ready("running");
  n.stopping();
  ASSERT_EQ(sent.size(), 5u);
  EXPECT_EQ(sent[0], "WATCHDOG=1");
  EXPECT_EQ(sent[3], "READY=1\nSTATUS=running");
  EXPECT_EQ(sent[4], "STOPPING=1");
  qarm::daemon::service::ServiceNotifier off([&](std::string_view m) { sent.emplace_back(m); }, 0);
  off.tick(1, 0);
  EXPECT_EQ(off.pings(), 0);
}

// Plays systemd: a datagram socket as NOTIFY_SOCKET, WATCHDOG_USEC in the environment.
TEST(SystemdNotify, QarmdSaysReadyFeedsTheWatchdogAndSaysStopping) {
  const std::string path = (qarm::test::scratch_directory() / "notify.sock").string();
  const int sock = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(sock, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
  ASSERT_EQ(bind(sock, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0) << std::strerror(errno);
  timeval timeout{0, 200'000};
  setsockopt(sock, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof(timeout));

  const std::string out = (qarm::test::scratch_directory() / "out").string();
  unsetenv("WATCHDOG_PID");  // an inherited one would name another process and turn the watchdog off
  const pid_t pid = qarm::test::spawn_process(
      kQarmd,
      {"--config", qarm::test::source_path("config/qarmd.yaml"), "--clock", "virtual", "--duration", "0", "--telemetry",
       out, "--socket", (qarm::test::scratch_directory() / "qarmd.sock").string(), "--stream-socket", ""},
      (qarm::test::scratch_directory() / "log.txt").string(), {"NOTIFY_SOCKET=" + path, "WATCHDOG_USEC=100000"});
  ASSERT_GT(pid, 0);

  std::vector<std::string> messages;
  // Reads messages until one holds `wanted`; false if none does within the event timeout.
  const auto receive_until = [&](const std::string& wanted) {
    return qarm::test::wait_until([&] {
      char buffer[512];
      const ssize_t n = recv(sock, buffer, sizeof(buffer), 0);  // 200 ms at most
      if (n <= 0) return false;
      messages.emplace_back(buffer, static_cast<std::size_t>(n));
      return messages.back().find(wanted) != std::string::npos;
    });
  };
  EXPECT_TRUE(receive_until("READY=1"));
  int watchdog = 0;
  for (int i = 0; i < 5; ++i) watchdog += receive_until("WATCHDOG=1") ? 1 : 0;
  EXPECT_EQ(watchdog, 5);
  kill(pid, SIGTERM);
  EXPECT_TRUE(receive_until("STOPPING=1"));
  // Keep reading while qarmd ends: a notify socket nobody reads would block its sd_notify.
  std::atomic<bool> exited{false};
  std::thread drain([&] {
    char buffer[512];
    while (!exited.load()) recv(sock, buffer, sizeof(buffer), 0);  // 200 ms at most each
  });
  EXPECT_EQ(qarm::test::wait_exit(pid), 0);
  exited = true;
  drain.join();
  close(sock);
  EXPECT_EQ(messages.front().rfind("READY=1", 0), 0u) << "nothing before READY=1";
}

}  // namespace
