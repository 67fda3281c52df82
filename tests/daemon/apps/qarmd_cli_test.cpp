// qarmd as a user runs it: its options, its exit status on a bad file, and signals.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "cli_support.hpp"
#include "command_client.hpp"
#include "test_paths.hpp"
#include "wait_until.hpp"
#include "waypoint_files.hpp"

namespace {

const std::string kQarmd = qarm::test::binary_path("daemon/qarmd");

using qarm::test::Outcome;

Outcome run(const std::string& command) { return qarm::test::run_command(command); }
std::string read(const std::string& path) { return qarm::test::read_whole_file(path); }
std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  return qarm::test::replace_first(text, from, to);
}

// config/qarmd.yaml with its files made absolute, so it can live in the scratch directory,
// and its command and stream sockets there too.
std::string shipped_config() {
  std::string text = read(qarm::test::source_path("config/qarmd.yaml"));
  text = replaced(text, "socket: out/qarmd/qarmd.sock",
                  "socket: " + (qarm::test::scratch_directory() / "qarmd.sock").string());
  text = replaced(text, "stream_socket: out/qarmd/stream.sock",
                  "stream_socket: " + (qarm::test::scratch_directory() / "stream.sock").string());
  text = replaced(text, "robot: robots/qarm.yaml", "robot: " + qarm::test::source_path("config/robots/qarm.yaml"));
  return replaced(text, "gains: gains/qarm_sim_500hz.yaml",
                  "gains: " + qarm::test::source_path("config/gains/qarm_sim_500hz.yaml"));
}

long count_lines(const std::string& path) {
  std::ifstream in(path);
  long n = 0;
  std::string line;
  while (std::getline(in, line)) ++n;
  return n;
}

// Starts qarmd with `args`, its output going to `log`.
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  return qarm::test::spawn_process(kQarmd, args, log);
}

// Waits until `path` has at least `lines` lines; false if `pid` exits first or a minute passed.
bool wait_for_lines(pid_t pid, const std::string& path, long lines) {
  bool exited = false;
  const bool seen = qarm::test::wait_until(
      [&] {
        exited = waitpid(pid, nullptr, WNOHANG) == pid;
        return exited || count_lines(path) >= lines;
      },
      qarm::test::kEventTimeoutS, std::chrono::milliseconds(10));
  return seen && !exited;
}

// Waits until `log` contains `text`; false if `pid` exits first or a minute passed.
bool wait_for_log(pid_t pid, const std::string& log, const std::string& text) {
  bool exited = false;
  const bool seen = qarm::test::wait_until(
      [&] {
        exited = waitpid(pid, nullptr, WNOHANG) == pid;
        return exited || read(log).find(text) != std::string::npos;
      },
      qarm::test::kEventTimeoutS, std::chrono::milliseconds(10));
  return seen && !exited;
}

int wait_exit(pid_t pid) { return qarm::test::wait_exit(pid); }

TEST(QarmdCli, PrintsItsVersion) {
  const Outcome o = run(kQarmd + " --version");
  EXPECT_EQ(o.status, 0);
  EXPECT_EQ(o.output.rfind("qarmd 0.", 0), 0u) << o.output;
}

TEST(QarmdCli, CheckConfigPrintsTheResolvedConfigurationAndExitsZero) {
  const Outcome o = run("(cd " + qarm::test::source_path("") + " && " + kQarmd + " --check-config 2>/dev/null)");
  ASSERT_EQ(o.status, 0) << o.output;
  const nlohmann::json c = nlohmann::json::parse(o.output);
  EXPECT_EQ(c["loop"]["rate_hz"], 500.0);
  EXPECT_EQ(c["loop"]["period_ns"], 2000000);
  EXPECT_EQ(c["backend"]["kind"], "simulated");
  EXPECT_EQ(c["controller"]["law"], "adaptive_ppc");
  ASSERT_EQ(c["joints"].size(), 4u);
  EXPECT_DOUBLE_EQ(c["joints"][1]["hard_velocity_limit_rad_s"].get<double>(), 1.2 * 2.5);
  EXPECT_EQ(c["joints"][1]["gains"]["K2"], 150.0);
  EXPECT_DOUBLE_EQ(c["joints"][0]["velocity_bound_c2_rad_s"].get<double>(), 1.5);
}

TEST(QarmdCli, ABadConfigurationExitsTwoNamingFileLineKeyAndRule) {
  const std::string text = replaced(shipped_config(), "priority: 80", "priority: 120");
  const std::string path = qarm::test::write_file("qarmd.yaml", text);
  int line = 0;
  std::istringstream lines(text);
  std::string l;
  for (int n = 1; std::getline(lines, l); ++n) {
    if (l.find("priority: 120") != std::string::npos) line = n;
  }
  for (const std::string& extra : {std::string(" --check-config"), std::string(" --clock virtual")}) {
    const Outcome o = run(kQarmd + " --config " + path + extra);
    EXPECT_EQ(o.status, 2) << o.output;
    EXPECT_NE(o.output.find(path + ":" + std::to_string(line) + ":"), std::string::npos) << o.output;
    EXPECT_NE(o.output.find("loop.priority"), std::string::npos) << o.output;
    EXPECT_NE(o.output.find("120"), std::string::npos) << o.output;
  }
}

TEST(QarmdCli, AMissingGainFileIsAConfigurationError) {
  const std::string text = replaced(shipped_config(), qarm::test::source_path("config/gains/qarm_sim_500hz.yaml"),
                                    "/nonexistent/gains.yaml");
  const Outcome o = run(kQarmd + " --check-config --config " + qarm::test::write_file("qarmd.yaml", text));
  EXPECT_EQ(o.status, 2) << o.output;
  EXPECT_NE(o.output.find("key 'gains'"), std::string::npos) << o.output;
}

TEST(QarmdCli, RunsForItsDurationOnTheVirtualClock) {
  const std::string config = qarm::test::write_file("qarmd.yaml", shipped_config());
  const auto out = qarm::test::scratch_directory() / "out";
  const Outcome o = run(kQarmd + " --config " + config + " --clock virtual --duration 2 --telemetry " + out.string());
  ASSERT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("running -> stopping"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("wake latency"), std::string::npos) << o.output;
  const nlohmann::json s = nlohmann::json::parse(read((out / "summary.json").string()));
  EXPECT_EQ(s["cycles"], 1500);  // 2 s, then 0.5 s slowing down and 0.5 s held
  EXPECT_EQ(count_lines((out / "telemetry.csv").string()), 1501);
  EXPECT_EQ(s["realtime"]["clock"], "virtual");
}

TEST(QarmdCli, SigtermMidRunStopsUnderControlWithCompleteTelemetry) {
  const std::string config = qarm::test::write_file("qarmd.yaml", shipped_config());
  const auto out = qarm::test::scratch_directory() / "out";
  const std::string log = (qarm::test::scratch_directory() / "log.txt").string();
  const pid_t pid =
      spawn({"--config", config, "--clock", "virtual", "--duration", "0", "--telemetry", out.string()}, log);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_lines(pid, (out / "telemetry.csv").string(), 2000)) << read(log);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 0) << read(log);

  const nlohmann::json s = nlohmann::json::parse(read((out / "summary.json").string()));
  EXPECT_TRUE(s["fault"].is_null());
  EXPECT_EQ(s["state"], "ready");
  const auto& t = s["transitions"];
  ASSERT_EQ(t.size(), 4u) << s.dump(2);
  EXPECT_EQ(t[2]["cause"], "stop_requested");
  EXPECT_EQ(t[3]["cause"], "stop_complete");
  // Every cycle's row is in the file, the last one whole.
  EXPECT_EQ(count_lines((out / "telemetry.csv").string()), s["cycles"].get<long>() + 1);
  EXPECT_EQ(s["telemetry"]["samples_dropped"], 0);
  const std::string csv = read((out / "telemetry.csv").string());
  ASSERT_FALSE(csv.empty());
  EXPECT_EQ(csv.back(), '\n');
  EXPECT_NE(read(log).find("controlled stop"), std::string::npos);
}

// Probe 7 of docs/security.md: a signal whose default would kill qarmd mid-run (SIGUSR1 did,
// exit 138) is a controlled stop: exit 0, summary.json written, the socket removed.
TEST(QarmdCli, EveryDefaultFatalSignalIsAControlledStop) {
  for (const int sig : {SIGUSR1, SIGALRM, SIGRTMIN + 2}) {
    SCOPED_TRACE(strsignal(sig));
    const std::string config = qarm::test::write_file("qarmd.yaml", shipped_config());
    const auto out = qarm::test::scratch_directory() / ("out-" + std::to_string(sig));
    const std::string log = (qarm::test::scratch_directory() / ("log-" + std::to_string(sig))).string();
    const pid_t pid =
        spawn({"--config", config, "--clock", "virtual", "--duration", "0", "--telemetry", out.string()}, log);
    ASSERT_GT(pid, 0);
    ASSERT_TRUE(wait_for_lines(pid, (out / "telemetry.csv").string(), 500)) << read(log);
    kill(pid, sig);
    EXPECT_EQ(wait_exit(pid), 0) << read(log);
    EXPECT_NE(read(log).find("controlled stop"), std::string::npos) << read(log);
    const nlohmann::json s = nlohmann::json::parse(read((out / "summary.json").string()));
    EXPECT_EQ(s["state"], "ready");
    EXPECT_FALSE(std::filesystem::exists(qarm::test::scratch_directory() / "qarmd.sock"));
  }
}

// Probe 11b of docs/security.md: glibc's reserved signal 32 (SIGCANCEL) cannot be blocked or
// taken by qarmd, and SIGKILL by nobody: either ended qarmd without a summary. summary.json is
// written as the run goes (every 0.5 s, from a snapshot the loop makes every 0.25 s): such a kill
// loses at most the last 0.75 s of it, and the next qarmd keeps it as summary.unfinished.json.
TEST(QarmdCli, AKillNoHandlerSeesLosesAtMostTheLastSecondOfTheSummary) {
  for (const int sig : {32, SIGKILL}) {
    SCOPED_TRACE(sig);
    const std::string config = qarm::test::write_file("qarmd.yaml", shipped_config());
    const auto out = qarm::test::scratch_directory() / ("out-" + std::to_string(sig));
    const std::string log = (qarm::test::scratch_directory() / ("log-" + std::to_string(sig))).string();
    const pid_t pid = qarm::test::spawn_with_default_signals(
        kQarmd, {"--config", config, "--duration", "0", "--telemetry", out.string()}, log);
    ASSERT_GT(pid, 0);
    ASSERT_TRUE(wait_for_lines(pid, (out / "telemetry.csv").string(), 1500)) << read(log);
    kill(pid, sig);
    EXPECT_EQ(wait_exit(pid), -1) << "ended by the signal, as nothing could take it";
    const long rows = count_lines((out / "telemetry.csv").string()) - 1;
    const nlohmann::json s = nlohmann::json::parse(read((out / "summary.json").string()), nullptr, false);
    ASSERT_TRUE(s.is_object()) << "a whole summary.json: " << read((out / "summary.json").string());
    EXPECT_TRUE(s.value("in_progress", false)) << s.dump(2);
    EXPECT_EQ(s.value("state", ""), "running");
    EXPECT_GT(s["joints"][1].value("peak_abs_velocity", 0.0), 0.0) << "the run's figures so far";
    const long cycles = s.value("cycles", 0L);
    EXPECT_GE(cycles, 1000);
    EXPECT_LE(rows - cycles, 500) << "the summary is at most a second (500 cycles) behind the telemetry";
    // The next qarmd in the same directory keeps it, and says so.
    const std::string log2 = log + "-next";
    const pid_t next =
        spawn({"--config", config, "--clock", "virtual", "--duration", "0.2", "--telemetry", out.string()}, log2);
    ASSERT_GT(next, 0);
    EXPECT_EQ(wait_exit(next), 0) << read(log2);
    EXPECT_NE(read(log2).find("ended without its final summary"), std::string::npos) << read(log2);
    const nlohmann::json kept = nlohmann::json::parse(read((out / "summary.unfinished.json").string()), nullptr, false);
    ASSERT_TRUE(kept.is_object());
    EXPECT_EQ(kept.value("cycles", 0L), cycles);
    EXPECT_FALSE(nlohmann::json::parse(read((out / "summary.json").string())).contains("in_progress"));
  }
}

// The README's first command on a machine that stalls: config/qarmd.yaml on the real clock,
// stopped for 200 ms mid-run (SIGSTOP), runs to its end. The simulated arm and its reference
// pause with qarmd (once an encoder_jump fault: the plant had run open-loop for the stall).
TEST(QarmdCli, TheSimulatedArmPausesOverAStallAndTheRunEndsWell) {
  const std::string config = qarm::test::write_file("qarmd.yaml", shipped_config());
  const auto out = qarm::test::scratch_directory() / "out";
  const std::string log = (qarm::test::scratch_directory() / "log.txt").string();
  const pid_t pid = spawn({"--config", config, "--duration", "2", "--telemetry", out.string()}, log);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_lines(pid, (out / "telemetry.csv").string(), 200)) << read(log);
  kill(pid, SIGSTOP);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  kill(pid, SIGCONT);
  EXPECT_EQ(wait_exit(pid), 0) << read(log);
  const nlohmann::json s = nlohmann::json::parse(read((out / "summary.json").string()));
  EXPECT_TRUE(s["fault"].is_null()) << s.dump(2);
  EXPECT_EQ(s["overruns"]["action"], "count");
  EXPECT_GE(s["overruns"]["stalls_absorbed"].get<long>(), 1) << s.dump(2);
  EXPECT_GE(s["overruns"]["absorbed_ms"].get<double>(), 150.0) << s.dump(2);
  EXPECT_EQ(s["overruns"]["missed_periods"], 0);
  EXPECT_EQ(s["cycles"], 1500) << "2 s of run and 1 s of stop, every period of it run";
  EXPECT_NE(read(log).find("paused the simulated arm"), std::string::npos) << read(log);
}

// Probe 8c of docs/security.md: SIGTERM while operators' files load (three of 20,000 waypoints
// each, in service mode) used to take 6.8 s to end qarmd: the command thread finished every
// load first. The load under way is cancelled, the rest answered "shutting down": qarmd exits
// within a second.
TEST(QarmdCli, SigtermWhileFilesLoadExitsWithinASecond) {
  std::string text = replaced(shipped_config(), "mode: run ", "mode: service ");
  text = replaced(text, "commands:                         # qarmctl",
                  "commands:\n  allowed_directories: [" + qarm::test::scratch_directory().string() + "]  # qarmctl");
  const std::string config = qarm::test::write_file("qarmd.yaml", text);
  const std::string big = qarm::test::waypoint_file("big", 20000);
  const auto out = qarm::test::scratch_directory() / "out";
  const std::string log = (qarm::test::scratch_directory() / "log.txt").string();
  const std::string socket = (qarm::test::scratch_directory() / "qarmd.sock").string();
  const pid_t pid = spawn({"--config", config, "--clock", "virtual", "--telemetry", out.string()}, log);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_log(pid, log, "commands on " + socket)) << read(log);
  qarm::daemon::protocol::Request start;
  start.kind = qarm::daemon::protocol::Request::Kind::Start;
  start.path = big;
  std::vector<std::unique_ptr<qarm::daemon::protocol::CommandClient>> loaders;
  for (int k = 0; k < 3; ++k) {
    loaders.push_back(std::make_unique<qarm::daemon::protocol::CommandClient>(socket, 30.0));
    ASSERT_TRUE(loaders.back()->send(qarm::daemon::protocol::request_line(start)));
  }
  // Read and loading: the stats say three requests came before this one.
  ASSERT_TRUE(qarm::test::wait_until(
      [&] {
        const nlohmann::json stats = qarm::test::request(socket, {{"cmd", "stats"}});
        return stats.value("ok", false) && stats["stats"]["clients"].value("requests", 0L) >= 4;
      },
      qarm::test::kEventTimeoutS, std::chrono::milliseconds(2)));
  const auto t0 = std::chrono::steady_clock::now();
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 0) << read(log);
  const double exit_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(exit_s, 1.0) << read(log);
  for (const auto& loader : loaders) {
    const nlohmann::json reply = nlohmann::json::parse(loader->read_line().value_or("{}"));
    EXPECT_FALSE(reply.value("ok", true)) << reply.dump();
  }
}

TEST(QarmdCli, ASecondSignalTakesTheTorqueOffAtOnce) {
  const std::string config =
      qarm::test::write_file("qarmd.yaml", replaced(shipped_config(), "hold_s: 0.5", "hold_s: 60"));
  const auto out = qarm::test::scratch_directory() / "out";
  const std::string log = (qarm::test::scratch_directory() / "log.txt").string();
  const pid_t pid =
      spawn({"--config", config, "--clock", "virtual", "--duration", "0", "--telemetry", out.string()}, log);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_lines(pid, (out / "telemetry.csv").string(), 1000)) << read(log);
  kill(pid, SIGINT);
  // The second signal waits for the loop to have begun the controlled stop (its 60 s hold
  // leaves time): sent earlier, it could merge with the first, or overtake its stop request.
  ASSERT_TRUE(wait_for_log(pid, log, "state running -> stopping")) << read(log);
  kill(pid, SIGINT);
  EXPECT_EQ(wait_exit(pid), 0) << read(log);
  const nlohmann::json s = nlohmann::json::parse(read((out / "summary.json").string()));
  const auto& t = s["transitions"];
  ASSERT_EQ(t.size(), 4u) << s.dump(2);
  EXPECT_EQ(t[3]["from"], "stopping");
  EXPECT_EQ(t[3]["cause"], "torque_off_requested");
  EXPECT_EQ(count_lines((out / "telemetry.csv").string()), s["cycles"].get<long>() + 1);
}

// A CPU that does not exist makes the pinning fail, whoever runs the test: the real-time
// set-up is then incomplete, and the policy decides.
std::string unpinnable(const std::string& policy) {
  return replaced(replaced(shipped_config(), "cpu: 1 ", "cpu: 1023 "), "realtime: best_effort", "realtime: " + policy);
}

TEST(QarmdCli, RequiredRealtimeThatCannotBeHadRefusesToStart) {
  const std::string config = qarm::test::write_file("qarmd.yaml", unpinnable("required"));
  const auto out = qarm::test::scratch_directory() / "out";
  const Outcome o = run(kQarmd + " --config " + config + " --duration 0.2 --telemetry " + out.string());
  EXPECT_EQ(o.status, 4) << o.output;
  EXPECT_NE(o.output.find("refusing to start"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("CPU 1023 does not exist"), std::string::npos) << o.output;
  const nlohmann::json s = nlohmann::json::parse(read((out / "summary.json").string()));
  EXPECT_EQ(s["cycles"], 0);
  EXPECT_EQ(s["state"], "initialising");
  EXPECT_EQ(count_lines((out / "telemetry.csv").string()), 1);  // the header: no torque, no cycle
}

TEST(QarmdCli, BestEffortRealtimeWarnsAndRuns) {
  // A few cycles, tolerant of slow ones (a sanitizer build does not keep 500 Hz): this is
  // about the policy, not the machine.
  std::string text = replaced(unpinnable("best_effort"), "stop: {decelerate_s: 0.5, hold_s: 0.5}",
                              "stop: {decelerate_s: 0, hold_s: 0}");
  text = replaced(text, "overruns: {max_consecutive: 3, max_in_window: 10, window_cycles: 500, action: count}",
                  "overruns: {max_consecutive: 100000, max_in_window: 1024, window_cycles: 1024}");
  text = replaced(text, "encoder_jump_rad: 0.05", "encoder_jump_rad: 1.0");
  const std::string config = qarm::test::write_file("qarmd.yaml", text);
  const auto out = qarm::test::scratch_directory() / "out";
  const Outcome o = run(kQarmd + " --config " + config + " --duration 0.02 --telemetry " + out.string());
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("running best-effort"), std::string::npos) << o.output;
  const nlohmann::json s = nlohmann::json::parse(read((out / "summary.json").string()));
  EXPECT_FALSE(s["realtime"]["pinned"].get<bool>());
  EXPECT_EQ(s["realtime"]["clock"], "real");
  EXPECT_GT(s["cycles"].get<long>(), 0);
}

TEST(QarmdCli, AMissingUsbDeviceExitsFiveWithTheReason) {
  std::string text = shipped_config();
  const auto from = text.find("backend:");
  const auto to = text.find("loop:");
  text = text.substr(0, from) + "backend:\n  kind: usb\n  usb: {vendor_id: 0x1209, product_id: 0x00fe}\n\n" +
         text.substr(to);
  text = replaced(text, "config/gains/qarm_sim_500hz.yaml", "config/gains/qarm_hw.yaml");  // every joint bounded
  text = replaced(text, "action: count", "action: fault");                                 // a real device
  const std::string config = qarm::test::write_file("qarmd.yaml", text);
  const auto out = qarm::test::scratch_directory() / "out";
  const Outcome o = run(kQarmd + " --config " + config + " --duration 1 --telemetry " + out.string());
  EXPECT_EQ(o.status, 5) << o.output;
  EXPECT_NE(o.output.find("no USB device 1209:00fe"), std::string::npos) << o.output;
}

TEST(QarmdCli, OnATerminalShowsALiveStatusLine) {
  const std::string config = qarm::test::write_file("qarmd.yaml", shipped_config());
  const auto out = qarm::test::scratch_directory() / "out";
  // script(1) gives qarmd a pseudo-terminal for stdout.
  const Outcome o = run("script -qec '" + kQarmd + " --config " + config +
                        " --clock virtual --duration 3 --telemetry " + out.string() + "' /dev/null");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("worst |e|/bound"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("wake p99"), std::string::npos) << o.output;
  // Without a terminal there is none.
  const Outcome piped =
      run(kQarmd + " --config " + config + " --clock virtual --duration 1 --telemetry " + out.string());
  EXPECT_EQ(piped.output.find("worst |e|/bound"), std::string::npos) << piped.output;
}

}  // namespace

namespace {

const std::string kQarmctl = qarm::test::binary_path("daemon/qarmctl");

Outcome qarmctl(const std::string& socket, const std::string& args) {
  return run(kQarmctl + " --socket " + socket + " " + args);
}

TEST(QarmctlCli, DrivesAServiceAndSighupReloadsOnlyAValidFile) {
  const std::string gains =
      qarm::test::write_file("gains.yaml", read(qarm::test::source_path("config/gains/qarm_sim_500hz.yaml")));
  const std::string config = qarm::test::write_file(
      "qarmd.yaml", replaced(shipped_config(), "gains: " + qarm::test::source_path("config/gains/qarm_sim_500hz.yaml"),
                             "gains: " + gains));
  const auto out = qarm::test::scratch_directory() / "out";
  const std::string socket = (qarm::test::scratch_directory() / "qarmd.sock").string();
  const std::string log = (qarm::test::scratch_directory() / "log.txt").string();
  const pid_t pid =
      spawn({"--config", config, "--clock", "virtual", "--mode", "service", "--telemetry", out.string()}, log);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_log(pid, log, "commands on " + socket)) << read(log);

  Outcome o = qarmctl(socket, "status");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("qarmd: ready, run 0"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("fault: none"), std::string::npos) << o.output;
  o = qarmctl(socket, "start");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("started at cycle"), std::string::npos) << o.output;
  o = qarmctl(socket, "--json status");
  EXPECT_EQ(o.status, 0) << o.output;
  const nlohmann::json status = nlohmann::json::parse(o.output);
  EXPECT_EQ(status["status"]["state"], "running");
  EXPECT_EQ(status["status"]["joints"].size(), 4u);
  o = qarmctl(socket, "tail --rate 50 --count 3");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_EQ(std::count(o.output.begin(), o.output.end(), '\n'), 3) << o.output;
  o = qarmctl(socket, "stats");
  EXPECT_NE(o.output.find("telemetry:"), std::string::npos) << o.output;

  // A broken gain file: SIGHUP is refused with the whole error, the run goes on.
  const std::string good = read(gains);
  std::ofstream(gains) << replaced(good, "Bd: 2.0", "Bd: 0.5");
  kill(pid, SIGHUP);
  ASSERT_TRUE(wait_for_log(pid, log, "reload rejected, the running gains stay")) << read(log);
  EXPECT_NE(read(log).find(gains + ":"), std::string::npos);
  EXPECT_NE(read(log).find("adaptive_ppc.Bd"), std::string::npos) << read(log);
  EXPECT_NE(qarmctl(socket, "status").output.find("running"), std::string::npos);
  std::ofstream(gains) << good;
  kill(pid, SIGHUP);
  ASSERT_TRUE(wait_for_log(pid, log, "reload: " + gains + " in use from cycle")) << read(log);
  o = qarmctl(socket, "--json status");
  EXPECT_EQ(nlohmann::json::parse(o.output)["status"]["reloads"], 1) << o.output;

  o = qarmctl(socket, "reload " + qarm::test::source_path("config/gains/paper_sim.yaml"));
  EXPECT_EQ(o.status, 1) << "refused by qarmd";
  EXPECT_NE(o.output.find("reload rejected"), std::string::npos) << o.output;
  o = qarmctl(socket, "clear-fault");
  EXPECT_EQ(o.status, 1);
  EXPECT_NE(o.output.find("no fault is latched"), std::string::npos) << o.output;
  o = qarmctl(socket, "stop");
  EXPECT_EQ(o.status, 0) << o.output;
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 0) << read(log);
  EXPECT_TRUE(std::filesystem::exists(out / "telemetry-0001.csv"));
}

// qarmctl's motion commands as a user types them: the goal with commas or spaces, negative
// angles, --duration, and refusals with qarmd's reason; home; start --stream.
TEST(QarmctlCli, MovesHomesAndStartsAStreamFromTheCommandLine) {
  const std::string config = qarm::test::write_file("qarmd.yaml", shipped_config());
  const std::string socket = (qarm::test::scratch_directory() / "qarmd.sock").string();
  const std::string log = (qarm::test::scratch_directory() / "log.txt").string();
  const auto out = qarm::test::scratch_directory() / "out";
  const pid_t pid =
      spawn({"--config", config, "--clock", "virtual", "--mode", "service", "--telemetry", out.string()}, log);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_log(pid, log, "commands on " + socket)) << read(log);
  const auto holding_at = [&](const std::array<double, 4>& goal) {
    nlohmann::json status;
    const bool there = qarm::test::wait_until([&] {
      const Outcome o = qarmctl(socket, "--json status");
      if (o.status != 0) return false;
      status = nlohmann::json::parse(o.output)["status"];
      if (status["state"] != "holding") return false;
      for (std::size_t i = 0; i < goal.size(); ++i) {
        if (std::abs(status["joints"][i]["q_ref"].get<double>() - goal[i]) > 1e-9) return false;
      }
      return true;
    });
    return there ? std::string() : status.dump();
  };

  Outcome o = qarmctl(socket, "move-to 0.2,-0.3,0.4,-0.1");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("to [0.2,-0.3,0.4,-0.1] rad"), std::string::npos) << o.output;
  EXPECT_EQ(holding_at({0.2, -0.3, 0.4, -0.1}), "");
  o = qarmctl(socket, "move-to -0.3 0.2 0.4 0 --duration 3");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("moving over 3.000 s"), std::string::npos) << o.output;
  EXPECT_EQ(holding_at({-0.3, 0.2, 0.4, 0.0}), "");
  o = qarmctl(socket, "move-to 0.3,0.2,0.4,0 --duration 0.05");
  EXPECT_EQ(o.status, 1) << o.output;
  EXPECT_NE(o.output.find("too short: joint 1 moves 0.600 rad"), std::string::npos) << o.output;
  for (const char* bad : {"move-to 0.1,0.2,0.3", "move-to 0.1,0.2,0.3,nan", "move-to 0.1,x,0.3,0.4", "move-to"}) {
    o = qarmctl(socket, bad);
    EXPECT_NE(o.status, 0) << bad;
    EXPECT_EQ(o.output.find("moving"), std::string::npos) << bad << ": " << o.output;
  }
  // A NaN passes every comparison a range makes: `--duration nan` was dropped and the shortest
  // move made. Every number on the command line must be finite.
  for (const char* bad : {"move-to 0.1,0.2,0.3,0.4 --duration nan", "move-to 0.1,0.2,0.3,0.4 --duration inf",
                          "home --duration nan", "--timeout nan status", "tail --rate nan --count 1"}) {
    o = qarmctl(socket, bad);
    EXPECT_NE(o.status, 0) << bad;
    EXPECT_NE(o.output.find("must be a finite number"), std::string::npos) << bad << ": " << o.output;
    EXPECT_EQ(o.output.find("moving"), std::string::npos) << bad << ": " << o.output;
  }
  o = qarmctl(socket, "recover");
  EXPECT_EQ(o.status, 1) << o.output;
  EXPECT_NE(o.output.find("recover refused: no fault is latched"), std::string::npos) << o.output;
  o = run(kQarmd + " --config " + config + " --duration nan --check-config");
  EXPECT_NE(o.status, 0);
  EXPECT_NE(o.output.find("must be a finite number"), std::string::npos) << o.output;
  o = qarmctl(socket, "move-to 3.1,0,0,0");
  EXPECT_EQ(o.status, 1) << o.output;
  EXPECT_NE(o.output.find("joint 1: 3.1 rad lies outside"), std::string::npos) << o.output;
  EXPECT_EQ(holding_at({-0.3, 0.2, 0.4, 0.0}), "") << "every refusal left the arm where it held";
  o = qarmctl(socket, "home");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_EQ(holding_at({0.0, 0.0, 0.0, 0.0}), "");
  o = qarmctl(socket, "start --stream");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("the setpoint stream on"), std::string::npos) << o.output;
  o = qarmctl(socket, "--json status");
  EXPECT_EQ(nlohmann::json::parse(o.output)["status"]["stream"], "following") << o.output;
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 0) << read(log);
}

// The installed examples, run as the docs say, against qarmd on the real clock: each streams its
// circle to the end while qarmd follows, and prints the worst error. The timeout is 2 s here, so
// a stall of a loaded machine is not taken for a client gone. On a loaded machine a client sends
// in bursts and the loop takes the newest of each: what is asserted is what qarmd did with every
// setpoint (taken, superseded, or refused for a reason, each counted), never how many got
// through in the time, and that the arm ends held without a fault (docs/testing.md).
TEST(StreamExamples, ThePythonAndTheCppExampleStreamACircleIntoQarmd) {
  const std::string config = qarm::test::write_file(
      "qarmd.yaml", replaced(shipped_config(), "stream_timeout_s: 0.1", "stream_timeout_s: 2.0"));
  const std::string socket = (qarm::test::scratch_directory() / "qarmd.sock").string();
  const std::string stream = (qarm::test::scratch_directory() / "stream.sock").string();
  const std::string log = (qarm::test::scratch_directory() / "log.txt").string();
  const auto out = qarm::test::scratch_directory() / "out";
  const pid_t pid = spawn({"--config", config, "--mode", "service", "--telemetry", out.string()}, log);
  ASSERT_GT(pid, 0);
  ASSERT_TRUE(wait_for_log(pid, log, "commands on " + socket)) << read(log);
  const std::string python = "PYTHONPATH=" + qarm::test::source_path("daemon/protocol/python") + " python3 " +
                             qarm::test::source_path("daemon/protocol/examples/stream_circle.py") + " --socket " +
                             stream + " --seconds 2.5";
  const std::string cpp = qarm::test::binary_path("daemon/protocol/qarm-stream-circle-example") + " " + stream + " 2.5";
  long received = 0;
  for (const std::string& example : {python, cpp}) {
    Outcome o = qarmctl(socket, "start --stream");
    ASSERT_EQ(o.status, 0) << o.output;
    o = run(example);
    EXPECT_EQ(o.status, 0) << example << "\n" << o.output << read(log);
    EXPECT_NE(o.output.find("worst |e| [rad]: "), std::string::npos) << o.output;
    EXPECT_EQ(qarmctl(socket, "hold").status, 0) << read(log);
    EXPECT_TRUE(qarm::test::wait_until([&] {
      return qarmctl(socket, "status").output.find("qarmd: holding") != std::string::npos;
    })) << "the stream ended at rest, then held\n"
        << read(log);
    o = qarmctl(socket, "--json stats");
    const nlohmann::json stats = nlohmann::json::parse(o.output)["stats"]["stream"];
    // 2.5 s at 500 Hz: each of the 1250 setpoints sent was received, and taken, superseded by a
    // newer one, dropped from a full queue or refused, each counted once.
    const long now_received = stats["setpoints_received"].get<long>();
    EXPECT_EQ(now_received - received, 1250) << stats.dump();
    received = now_received;
    long judged = stats["setpoints_dropped"].get<long>();
    for (const auto& [verdict, count] : stats["setpoints"].items()) judged += count.get<long>();
    EXPECT_EQ(judged, received) << stats.dump();
    EXPECT_GT(stats["setpoints"]["accepted"].get<long>(), 0) << stats.dump();
    for (const char* never : {"non_finite", "stale", "too_fast", "outside_limits", "velocity", "cannot_stop"}) {
      EXPECT_EQ(stats["setpoints"][never].get<long>(), 0) << never << " " << stats.dump();
    }
    const nlohmann::json latency = stats["latency_us"];
    EXPECT_LE(latency["p99"].get<double>(), latency["max"].get<double>());
  }
  const nlohmann::json status = nlohmann::json::parse(qarmctl(socket, "--json status").output)["status"];
  EXPECT_TRUE(status["fault"].is_null()) << status.dump() << read(log);
  kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 0) << read(log);
}

TEST(QarmctlCli, SaysWhenThereIsNoQarmd) {
  const Outcome o = qarmctl((qarm::test::scratch_directory() / "none.sock").string(), "status");
  EXPECT_EQ(o.status, 3);
  EXPECT_NE(o.output.find("is qarmd running?"), std::string::npos) << o.output;
  EXPECT_NE(run(kQarmctl + " fly").status, 0);
}

}  // namespace
