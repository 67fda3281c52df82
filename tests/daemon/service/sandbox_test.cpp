// The service's sandbox: qarm-sandbox-exec (tests/support/sandbox_exec.cpp) applies the seccomp
// part of a unit (RestrictAddressFamilies=, SystemCallFilter=, SystemCallArchitectures= and the
// like) without systemd, and qarmd with the robot PC's configuration must end the same way with
// and without systemd/qarmd.service around it. A rule that forbids what qarmd does fails here,
// not on the robot PC.

#include <grp.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <vector>

#include "cli_support.hpp"
#include "test_paths.hpp"
#include "wait_until.hpp"

namespace {

using qarm::test::read_whole_file;
using qarm::test::replace_first;

const std::string kQarmd = qarm::test::binary_path("daemon/qarmd");
const std::string kSandboxExec = qarm::test::binary_path("tests/qarm-sandbox-exec");
const std::string kUnit = qarm::test::source_path("systemd/qarmd.service");

struct Ending {
  int status = -1;  ///< exit status, -1 if a signal ended it
  int signal = 0;   ///< the signal that ended it, 0 if it exited
  std::string log;  ///< stdout and stderr
};

// Runs `command` (found on PATH), under `unit`'s sandbox unless `unit` is empty, to its end.
Ending run_to_end(const std::string& unit, const std::vector<std::string>& command, const std::string& log_name,
                  const std::vector<std::string>& extra_env = {}) {
  const std::string log = (qarm::test::scratch_directory() / log_name).string();
  std::vector<std::string> args = command;
  if (!unit.empty()) args.insert(args.begin(), {unit, "--"});
  // LeakSanitizer stops the world with ptrace, which @system-service does not allow: under
  // AddressSanitizer the check would hang qarmd's exit in the sandbox, so both runs go without it.
  const char* asan = std::getenv("ASAN_OPTIONS");
  std::vector<std::string> env = {"ASAN_OPTIONS=" + std::string(asan ? asan : "") + ":detect_leaks=0"};
  env.insert(env.end(), extra_env.begin(), extra_env.end());
  const pid_t pid = qarm::test::spawn_process(unit.empty() ? "/usr/bin/env" : kSandboxExec, args, log, env);
  Ending e;
  if (pid <= 0) return e;
  int raw = 0;
  if (!qarm::test::wait_until([&] { return waitpid(pid, &raw, WNOHANG) == pid; }, qarm::test::kEventTimeoutS,
                              std::chrono::milliseconds(5))) {
    ADD_FAILURE() << "still running after " << qarm::test::kEventTimeoutS << " s; killed";
    kill(pid, SIGKILL);
    waitpid(pid, &raw, 0);
  }
  e.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  e.signal = WIFSIGNALED(raw) ? WTERMSIG(raw) : 0;
  e.log = read_whole_file(log);
  return e;
}

// Opens one socket of each family and prints "<family> ok" or "<family> <errno name>".
const std::vector<std::string> kOpenSockets = {"python3", "-c", R"(
import errno, socket
for name, family, kind, protocol in (("AF_UNIX", socket.AF_UNIX, socket.SOCK_DGRAM, 0),
                                     ("AF_INET", socket.AF_INET, socket.SOCK_DGRAM, 0),
                                     ("AF_NETLINK", socket.AF_NETLINK, socket.SOCK_RAW, 15)):  # KOBJECT_UEVENT
    try:
        socket.socket(family, kind, protocol).close()
        print(name, "ok")
    except OSError as e:
        print(name, errno.errorcode[e.errno])
a, b = socket.socketpair()
print("socketpair ok")
)"};

// swapon(2) on a path that does not exist: harmless, and in @privileged (@swap).
const std::vector<std::string> kSwapon = {
    "python3", "-c", "import ctypes; print('swapon:', ctypes.CDLL(None).swapon(b'/nonexistent-qarm-swap', 0))"};

TEST(Sandbox, TheLauncherEnforcesTheUnitsRules) {
  const std::string allow_list = qarm::test::write_file("allow.service", R"([Service]
ExecStart=/bin/true
# Merged as systemd merges them: AF_UNIX alone is left.
RestrictAddressFamilies=AF_UNIX AF_INET
RestrictAddressFamilies=~AF_INET
SystemCallArchitectures=native
SystemCallFilter=@system-service
SystemCallFilter=~@privileged
)");
  const std::string deny_list =
      qarm::test::write_file("deny.service", "[Service]\nRestrictAddressFamilies=~AF_NETLINK\n");

  const Ending plain = run_to_end("", kOpenSockets, "plain.txt");
  ASSERT_EQ(plain.status, 0) << plain.log;
  ASSERT_EQ(plain.log, "AF_UNIX ok\nAF_INET ok\nAF_NETLINK ok\nsocketpair ok\n") << "this machine itself refuses";
  const Ending allowed = run_to_end(allow_list, kOpenSockets, "allow.txt");
  EXPECT_EQ(allowed.status, 0) << allowed.log;
  EXPECT_EQ(allowed.log, "AF_UNIX ok\nAF_INET EAFNOSUPPORT\nAF_NETLINK EAFNOSUPPORT\nsocketpair ok\n");
  const Ending denied = run_to_end(deny_list, kOpenSockets, "deny.txt");
  EXPECT_EQ(denied.status, 0) << denied.log;
  EXPECT_EQ(denied.log, "AF_UNIX ok\nAF_INET ok\nAF_NETLINK EAFNOSUPPORT\nsocketpair ok\n");

  const Ending swapon = run_to_end("", kSwapon, "swapon_plain.txt");
  EXPECT_EQ(swapon.status, 0) << swapon.log;
  EXPECT_NE(swapon.log.find("swapon: -1"), std::string::npos) << swapon.log;
  const Ending killed = run_to_end(allow_list, kSwapon, "swapon_sandboxed.txt");
  EXPECT_EQ(killed.signal, SIGSYS) << "status " << killed.status << ": " << killed.log;
  EXPECT_EQ(killed.log, "");
}

// A robot-PC configuration's service made one run, its telemetry and socket in `dir`, the
// socket's group one this machine has; real time stays required when the test can have it
// (root, as in CI).
void as_one_run_in(const std::filesystem::path& dir, std::string& text) {
  text = replace_first(text, "directory: /var/lib/qarmd/telemetry", "directory: " + (dir / "telemetry").string());
  text = replace_first(text, "socket: /run/qarmd/qarmd.sock", "socket: " + (dir / "qarmd.sock").string());
  text = replace_first(text, "socket: /run/qarmd/stream.sock", "socket: " + (dir / "stream.sock").string());
  text = replace_first(text, "mode: service ", "mode: run ");
  const group* own = getgrgid(getegid());
  text = replace_first(text, "group: qarm ", "group: " + std::string(own != nullptr ? own->gr_name : "root") + " ");
  if (geteuid() != 0) text = replace_first(text, "realtime: required", "realtime: best_effort");
}

// config/qarmd_hw.yaml with its robot and gain files in the scratch directory, its telemetry
// and socket there too, one run instead of the service mode, and the socket's group one this
// machine has. Real time stays required when the test can have it (root, as in CI).
std::string robot_pc_config() {
  const auto dir = qarm::test::scratch_directory();
  std::filesystem::create_directories(dir / "robots");
  std::filesystem::create_directories(dir / "gains");
  std::filesystem::copy_file(qarm::test::source_path("config/robots/qarm.yaml"), dir / "robots/qarm.yaml");
  std::filesystem::copy_file(qarm::test::source_path("config/gains/qarm_hw.yaml"), dir / "gains/qarm_hw.yaml");
  std::string text = read_whole_file(qarm::test::source_path("config/qarmd_hw.yaml"));
  as_one_run_in(dir, text);
  return text;
}

// The line qarmd logged at level error, without its time stamp.
std::string error_line(const std::string& log) {
  std::smatch m;
  return std::regex_search(log, m, std::regex("qarmd error: (.*)")) ? m[1].str() : std::string();
}

// A hardware configuration faults past its overrun policy, and this shared machine can pass it
// (27 ms without the CPU under AddressSanitizer, on two busy cores). Such an ending says nothing
// about the sandbox, so that run is repeated, three runs at most; any other ending stands.
Ending run_past_stalls(const std::string& unit, const std::vector<std::string>& command, const std::string& log_name,
                       const std::vector<std::string>& extra_env) {
  Ending e;
  for (int run = 0; run < 3; ++run) {
    e = run_to_end(unit, command, log_name, extra_env);
    if (error_line(e.log).find(": overrun_") == std::string::npos) break;
  }
  return e;
}

TEST(Sandbox, QarmdWithTheRobotPcConfigurationStartsUnderTheUnit) {
  const std::string config = qarm::test::write_file("qarmd.yaml", robot_pc_config());
  ASSERT_EQ(qarm::test::run_command(kQarmd + " --config " + config + " --check-config").status, 0);
  const std::vector<std::string> qarmd = {kQarmd, "--config", config, "--duration", "0.5"};
  const Ending plain = run_to_end("", qarmd, "plain.txt");
  const Ending sandboxed = run_to_end(kUnit, qarmd, "sandboxed.txt");
  // No QArm is plugged in here: qarmd gets as far as looking for it, with the unit as without.
  EXPECT_EQ(plain.status, 5) << plain.log;
  EXPECT_NE(error_line(plain.log).find("1209:0001"), std::string::npos) << plain.log;
  EXPECT_EQ(sandboxed.status, plain.status) << sandboxed.log;
  EXPECT_EQ(sandboxed.signal, 0) << "killed by a signal: a system call outside SystemCallFilter=?\n" << sandboxed.log;
  EXPECT_EQ(error_line(sandboxed.log), error_line(plain.log)) << sandboxed.log;
  EXPECT_EQ(sandboxed.log.find("libusb_init failed"), std::string::npos) << sandboxed.log;
}

// The rest of the start-up and the loop, which the missing device keeps the run above from:
// real time (SCHED_FIFO, pinning, mlockall), the command socket, the threads, the telemetry,
// on the simulated arm behind the robot PC's configuration.
TEST(Sandbox, QarmdOnTheSimulatedArmRunsUnderTheUnit) {
  std::string text = robot_pc_config();
  const auto usb = text.find("backend:\n");
  ASSERT_NE(usb, std::string::npos);
  text.replace(usb, text.find("\n\n", usb) - usb,
               "backend:\n  kind: simulated\n  simulated:\n    plant: {friction: true, rotor_inertia: true}\n"
               "    initial_state: {q_rad: [0.0, 0.0, 0.0, 0.0]}");
  // A stall of this shared machine is no finding here.
  text = replace_first(text, "max_consecutive: 3, max_in_window: 10, window_cycles: 500",
                       "max_consecutive: 100000, max_in_window: 1024, window_cycles: 1024");
  const std::string config = qarm::test::write_file("qarmd.yaml", text);
  const auto summary = [&] {
    return nlohmann::json::parse(read_whole_file((qarm::test::scratch_directory() / "telemetry/summary.json").string()),
                                 nullptr, false);
  };
  const std::vector<std::string> qarmd = {kQarmd, "--config", config, "--duration", "0.5"};
  const Ending plain = run_to_end("", qarmd, "plain.txt");
  ASSERT_EQ(plain.status, 0) << plain.log;
  const nlohmann::json plain_realtime = summary()["realtime"];
  std::filesystem::remove_all(qarm::test::scratch_directory() / "telemetry");
  const Ending sandboxed = run_to_end(kUnit, qarmd, "sandboxed.txt");
  EXPECT_EQ(sandboxed.status, 0) << sandboxed.log;
  EXPECT_EQ(sandboxed.signal, 0) << "killed by a signal: a system call outside SystemCallFilter=?\n" << sandboxed.log;
  EXPECT_EQ(summary()["realtime"], plain_realtime) << sandboxed.log;
  EXPECT_EQ(error_line(sandboxed.log), "") << sandboxed.log;
}

// The hil backend's robot-PC configuration (config/qarmd_hil.yaml) through the fake HIL board
// (tests/fake_hil, dlopen'd as Quanser's SDK would be): the library's loading, the board's
// calls in the cycle, real time and the rest, with the unit around it as without. What the real
// SDK does beyond this (its own sockets or device nodes) only a run on the robot PC shows.
TEST(Sandbox, QarmdThroughTheHilBackendRunsUnderTheUnit) {
  const auto dir = qarm::test::scratch_directory();
  std::string text = read_whole_file(qarm::test::source_path("config/qarmd_hil.yaml"));
  text = replace_first(text, "robot: robots/qarm.yaml", "robot: " + qarm::test::source_path("config/robots/qarm.yaml"));
  text = replace_first(text, "gains: gains/qarm_hw.yaml",
                       "gains: " + qarm::test::source_path("config/gains/qarm_hw.yaml"));
  text = replace_first(text, "library: libhil.so", std::string("library: ") + QARM_FAKE_HIL_LIBRARY);
  as_one_run_in(dir, text);
  // The loosest overrun policy a real device may have (qarm_ratings.hpp): 10 in a row, 100 a second.
  text = replace_first(text, "max_consecutive: 3, max_in_window: 10, window_cycles: 500",
                       "max_consecutive: 10, max_in_window: 100, window_cycles: 500");
  const std::string config = qarm::test::write_file("qarmd.yaml", text);
  const std::vector<std::string> env = {"QARM_FAKE_HIL_ROBOT=" + qarm::test::source_path("config/robots/qarm.yaml"),
                                        "QARM_FAKE_HIL_INITIAL_Q=0,0.1,0.1,0", "QARM_FAKE_HIL_FAULTS="};
  const std::vector<std::string> qarmd = {kQarmd, "--config", config, "--duration", "1"};
  const Ending plain = run_past_stalls("", qarmd, "plain.txt", env);
  ASSERT_EQ(plain.status, 0) << plain.log;
  const Ending sandboxed = run_past_stalls(kUnit, qarmd, "sandboxed.txt", env);
  EXPECT_EQ(sandboxed.status, 0) << sandboxed.log;
  EXPECT_EQ(sandboxed.signal, 0) << "killed by a signal: a system call outside SystemCallFilter=?\n" << sandboxed.log;
  EXPECT_EQ(error_line(sandboxed.log), "") << sandboxed.log;
  EXPECT_NE(sandboxed.log.find("HIL board qarm_usb"), std::string::npos) << sandboxed.log;
}

}  // namespace
