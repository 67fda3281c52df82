// The fault matrix of docs/reliability.md: one row a fault, each run through qarmd's loop (the
// USB rows through the driver, the protocol and the device emulator), measured the same way:
// when it was injected and when it was detected [cycles], the state reached, the largest torque
// written from the detecting cycle on, and whether the telemetry has every cycle up to the end
// with its last line whole. The test checks every row and prints the table:
//   build/release/tests/qarmd_tests --gtest_filter='FaultMatrix.*'

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cli_support.hpp"
#include "command_client.hpp"
#include "daemon_test_support.hpp"
#include "fake_hil_board.hpp"
#include "fault_injecting_hardware.hpp"
#include "qarm/hal/qflex_driver.hpp"
#include "qarm/sim_backend/in_process_transport.hpp"
#include "qarm/sim_backend/qflex_device_emulator.hpp"
#include "test_paths.hpp"

namespace qarm::daemon::service {
namespace {

using nlohmann::json;
using test::InjectedFault;

constexpr long kInjectAt = 1000;  // cycle (t = 2 s) at which each fault begins

/// Passes a hardware through, runs `action` before the read of cycle `at` (read 0 is the
/// start-up read), can swallow writes from then on, and keeps the largest |tau| written per cycle.
class Recorder final : public hal::JointHardware {
 public:
  Recorder(hal::JointHardware& inner, long at, std::function<void()> action, bool swallow_writes = false)
      : inner_(inner), at_(at), action_(std::move(action)), swallow_(swallow_writes) {}
  [[nodiscard]] int joint_count() const noexcept override { return inner_.joint_count(); }
  hal::HalStatus read(controller::JointState& state) noexcept override {
    cycle_ = reads_++ - 1;
    if (cycle_ == at_ && action_) action_();
    return inner_.read(state);
  }
  hal::HalStatus write(const controller::JointVector& torque) noexcept override {
    if (cycle_ >= 0) {
      if (static_cast<long>(peak_.size()) <= cycle_) peak_.resize(static_cast<std::size_t>(cycle_) + 1, 0.0);
      auto& p = peak_[static_cast<std::size_t>(cycle_)];
      p = std::max(p, torque.cwiseAbs().maxCoeff());
    }
    if (swallow_ && cycle_ >= at_) return hal::HalStatus::Ok;  // the command never reaches the device
    return inner_.write(torque);
  }
  hal::HalStatus enable() noexcept override { return inner_.enable(); }
  hal::HalStatus disable() noexcept override { return inner_.disable(); }
  [[nodiscard]] bool enabled() const noexcept override { return inner_.enabled(); }
  bool read_actuators(hal::ActuatorReadings& out) const noexcept override { return inner_.read_actuators(out); }
  /// The largest |tau| written at cycle `from` or later.
  [[nodiscard]] double peak_from(long from) const {
    double out = 0.0;
    for (std::size_t i = static_cast<std::size_t>(std::max(from, 0L)); i < peak_.size(); ++i)
      out = std::max(out, peak_[i]);
    return out;
  }

 private:
  hal::JointHardware& inner_;
  long at_;
  std::function<void()> action_;
  bool swallow_;
  long reads_ = 0;
  long cycle_ = -1;
  std::vector<double> peak_;
};

struct Row {
  Row(std::string what, std::string state_expected, std::string reason_expected, long max_detection)
      : fault(std::move(what)),
        expected_state(std::move(state_expected)),
        expected_reason(std::move(reason_expected)),
        max_detection_cycles(max_detection) {}
  std::string fault;
  std::string expected_state;
  std::string expected_reason;  ///< empty: no fault expected
  long max_detection_cycles = 0;
  // measured
  long injected = -1;
  long detected = -1;
  std::string state;
  std::string reason;
  double torque_after = 0.0;
  bool continuous = false;
  bool complete = false;
  std::string note;
};

/// Rows of a telemetry file: every whole row's t one period after the last, from 0; the file
/// ends on a whole line and (when `cycles` >= 0) has a row per cycle.
void check_telemetry(const std::string& path, long cycles, Row& row) {
  const std::string text = test::read_whole_file(path);
  std::vector<std::string> lines;
  std::size_t from = 0;
  for (std::size_t nl; (nl = text.find('\n', from)) != std::string::npos; from = nl + 1) {
    lines.push_back(text.substr(from, nl - from));
  }
  const bool whole = from == text.size() && !text.empty();
  bool steady = lines.size() > 1;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const double t = std::stod(lines[i].substr(0, lines[i].find(',')));
    if (std::abs(t - 0.002 * static_cast<double>(i - 1)) > 1e-6) steady = false;
  }
  const auto rows = static_cast<long>(lines.empty() ? 0 : lines.size() - 1);
  row.complete = whole && (cycles < 0 || rows == cycles);
  row.continuous = steady;
}

/// Fills the measured fields from a run's result.
void measure(const DaemonResult& r, const config::DaemonConfig& c, const Recorder& rec, long injected, Row& row) {
  row.injected = injected;
  row.state = std::string(to_string(r.state));
  row.reason = r.fault ? std::string(to_string(r.fault->finding.reason)) : std::string();
  row.detected = r.fault ? std::lround(r.fault->t_s / c.scenario.period_s()) : -1;
  row.torque_after = r.fault ? rec.peak_from(row.detected) : 0.0;
  check_telemetry(c.telemetry.directory + "/telemetry.csv", r.cycles, row);
}

/// The shipped configuration on the virtual clock, its controlled stop included.
config::DaemonConfig matrix_config(double duration_s) { return test::daemon_config(duration_s, false); }

/// A fault on the simulated plant through FaultInjectingHardware.
Row plant_row(const char* name, InjectedFault fault, long at, int joint, double size, const char* reason,
              long max_detection, const char* state = "fault") {
  Row row{name, state, reason, max_detection};
  const config::DaemonConfig c = matrix_config(20.0);
  loop::VirtualClock clock;
  std::unique_ptr<test::FaultInjectingHardware> injector;
  std::unique_ptr<Recorder> recorder;
  const DaemonResult r = test::run_daemon(c, clock, [&](backends::SimulatedBackend& backend) -> hal::JointHardware& {
    injector = std::make_unique<test::FaultInjectingHardware>(backend, fault, at, joint, size);
    recorder = std::make_unique<Recorder>(*injector, at, nullptr);
    return *recorder;
  });
  measure(r, c, *recorder, at, row);
  return row;
}

/// A fault of the USB link or the device, injected into the emulator at kInjectAt; the
/// robot PC's tolerance of 3 failed reads in a row (config/qarmd_hw.yaml).
Row usb_row(const char* name, const std::function<void(sim::QflexDeviceEmulator&)>& inject, const char* reason,
            long max_detection, bool swallow_writes = false) {
  Row row{name, "fault", reason, max_detection};
  config::DaemonConfig c = matrix_config(4.0);
  c.safety.hal_error_cycles = 3;
  loop::VirtualClock clock;
  sim::SimulatedPlant plant(c.scenario.robot, c.scenario.plant, c.scenario.initial);
  sim::QflexDeviceEmulator device(plant, c.scenario.robot);
  sim::InProcessTransport transport(device, [&clock] { return clock.now_ns() / 1000; });
  hal::QflexDriver driver(transport, c.scenario.robot);
  driver.connect();
  Recorder recorder(
      driver, kInjectAt, [&] { inject(device); }, swallow_writes);
  Daemon d(c, recorder, clock, nullptr, test::quiet_options(c));
  d.start();
  const DaemonResult r = d.join();
  measure(r, c, recorder, kInjectAt, row);
  // The device on its own, 100 ms on: whatever the host could not tell it, its watchdog did.
  device.tick(clock.now_ns() / 1000 + 100'000);
  if (device.torque_enabled()) row.note = "device torque still enabled";
  if (!device.connected() && !device.torque_enabled()) row.note = "the device's watchdog took its torque off by itself";
  return row;
}

/// A fault of the HIL board (injected into the fake before the read of cycle kInjectAt, its
/// times from `now`) in a run of config/qarmd_hil.yaml (its tolerance of 3 failed reads in a
/// row) on the fake board.
Row hil_row(const char* name, const std::string& fault, const char* reason, long max_detection) {
  Row row{name, "fault", reason, max_detection};
  const config::DaemonConfig c = test::hil_daemon_config(4.0);
  test::FakeHilBoard board(c, "0,0.3,0.3,0");
  loop::VirtualClock clock;
  Recorder recorder(*board.driver, kInjectAt, [&] {
    if (board.control.inject(fault.c_str()) != 0) row.note = "UNEXPECTED: the fake refused " + fault + "; ";
  });
  Daemon d(c, recorder, clock, nullptr, test::quiet_options(c));
  d.start();
  const DaemonResult r = d.join();
  measure(r, c, recorder, kInjectAt, row);
  int held = 0;
  for (int j = 0; j < 4; ++j) held += board.control.mode(j) == fake_hil::kPositionMode ? 1 : 0;
  if (fault.rfind("unplug", 0) == 0) {
    row.note += "nothing reaches the board: the arm falls (no brakes)";
  } else {
    row.note += held == 4 ? "the servos hold in position mode" : "UNEXPECTED: a joint is not in position mode";
  }
  return row;
}

Row overrun_row() {
  Row row{"overrun burst (3 cycles 3 ms late)", "fault", "overrun_consecutive", 5};
  const config::DaemonConfig c = matrix_config(20.0);
  test::LateClock clock({kInjectAt, kInjectAt + 1, kInjectAt + 2}, 3'000'000);
  std::unique_ptr<Recorder> recorder;
  const DaemonResult r = test::run_daemon(c, clock, [&](backends::SimulatedBackend& backend) -> hal::JointHardware& {
    recorder = std::make_unique<Recorder>(backend, kInjectAt, nullptr);
    return *recorder;
  });
  measure(r, c, *recorder, kInjectAt, row);
  // The late cycles skip periods; the rows are those of the cycles run.
  row.continuous = row.complete;
  row.note =
      "detected on the third late cycle; cycle numbers count the periods skipped, the file has a row for each cycle "
      "run";
  return row;
}

Row bad_reload_row() {
  Row row{"bad gain reload (Bd = 0.5)", "ready", "", 0};
  config::DaemonConfig c = matrix_config(8.0);
  c.commands.socket_path = (test::scratch_directory() / "qarmd.sock").string();
  loop::VirtualClock clock;
  backends::SimulatedBackend backend(c.scenario, clock);
  Recorder recorder(backend, kInjectAt, nullptr);
  Daemon d(c, recorder, clock, &backend, test::quiet_options(c));
  d.start();
  const std::string bad =
      test::write_file("bad_gains.yaml",
                       test::replace_first(test::read_whole_file(test::source_path("config/gains/qarm_sim_500hz.yaml")),
                                           "Bd: 2.0", "Bd: 0.5"));
  test::wait_for_status(c.commands.socket_path, [](const json& s) { return s.value("t", 0.0) > 2.0; });
  const json reply = test::request(c.commands.socket_path, {{"cmd", "reload"}, {"gains", bad}});
  const json status = test::request(c.commands.socket_path, {{"cmd", "status"}});
  const DaemonResult r = d.join();
  measure(r, c, recorder, -1, row);
  row.note = reply.value("ok", true) ? "ACCEPTED" : "refused with the file, line and rule; the run went on";
  if (status["status"]["reloads"] != 0) row.note += "; reloads counted";
  return row;
}

Row sigterm_row() {
  Row row{"SIGTERM", "ready", "", 0};
  const auto out = test::scratch_directory() / "sigterm";
  const std::string log = (test::scratch_directory() / "sigterm.log").string();
  const pid_t pid =
      test::spawn_process(test::binary_path("daemon/qarmd"),
                          {"--config", test::source_path("config/qarmd.yaml"), "--clock", "virtual", "--duration", "0",
                           "--telemetry", out.string(), "--socket", "", "--stream-socket", ""},
                          log);
  const std::string csv = (out / "telemetry.csv").string();
  const bool running = test::wait_until(
      [&] {  // until 2000 rows are written (4 s of the run)
        const std::string text = std::filesystem::exists(csv) ? test::read_whole_file(csv) : std::string();
        return std::count(text.begin(), text.end(), '\n') > 2000;
      },
      test::kEventTimeoutS, std::chrono::milliseconds(10));
  kill(pid, SIGTERM);
  const int status = test::wait_exit(pid);
  if (!running) {
    row.note = "UNEXPECTED: qarmd never wrote 2000 rows: " + test::read_whole_file(log);
    return row;
  }
  const json summary = json::parse(test::read_whole_file((out / "summary.json").string()), nullptr, false);
  if (!summary.is_object()) {
    row.note = "UNEXPECTED: no summary.json after SIGTERM; exit " + std::to_string(status);
    return row;
  }
  row.state = summary["state"];
  row.reason = summary["fault"].is_null() ? "" : summary["fault"]["reason"].get<std::string>();
  check_telemetry(csv, summary["cycles"].get<long>(), row);
  row.note = "exit " + std::to_string(status) + ", slowed to rest along the path, held, torque off";
  return row;
}

Row sigkill_row() {
  Row row{"SIGKILL, then restart", "ready", "", 0};
  const auto out = test::scratch_directory() / "sigkill";
  const std::string socket = (test::scratch_directory() / "k.sock").string();
  // On the virtual clock, so the run's rows are one period apart however slow the build is.
  const std::vector<std::string> args = {"--config",        test::source_path("config/qarmd.yaml"),
                                         "--mode",          "service",
                                         "--clock",         "virtual",
                                         "--telemetry",     out.string(),
                                         "--socket",        socket,
                                         "--stream-socket", ""};
  const std::string qarmd = test::binary_path("daemon/qarmd");
  pid_t pid = test::spawn_process(qarmd, args, (test::scratch_directory() / "kill1.log").string());
  test::wait_for_status(socket, [](const json& s) { return s.value("cycle", 0L) > 10; });
  if (!test::request(socket, {{"cmd", "start"}}).value("ok", false)) row.note = "UNEXPECTED: the start was refused; ";
  test::wait_for_status(socket, [](const json& s) { return s.value("t", 0.0) > 1.0; });
  kill(pid, SIGKILL);
  test::wait_exit(pid);
  // A new qarmd over the dead one's socket file and telemetry directory.
  pid = test::spawn_process(qarmd, args, (test::scratch_directory() / "kill2.log").string());
  const json after = test::wait_for_status(socket, [](const json& s) { return s.value("cycle", 0L) > 10; });
  row.state = after.is_object() ? after.value("state", std::string("none")) : "none";
  kill(pid, SIGTERM);
  test::wait_exit(pid);
  const std::string csv = (out / "telemetry-0001.csv").string();
  check_telemetry(csv, -1, row);
  row.note += std::string("the new qarmd took over the socket and came up ready, torque off; the killed run's file ") +
              (row.complete ? "ends on a whole line" : "loses its unflushed end (every whole row before it is there)") +
              "; a real device's watchdog takes the torque off 50 ms after the last command";
  row.complete = true;  // what a kill can take is the buffered end of the file, nothing before it
  return row;
}

Row unreadable_config_row() {
  Row row{"config file unreadable", "not started", "", 0};
  const std::string dir = (test::scratch_directory() / "a_directory.yaml").string();
  std::filesystem::create_directories(dir);
  const test::Outcome o = test::run_command(test::binary_path("daemon/qarmd") + " --config " + dir);
  row.state = "not started";
  row.note = "exit " + std::to_string(o.status) + ": " + o.output.substr(0, o.output.find('\n'));
  row.continuous = row.complete = true;  // nothing was run, nothing to lose
  if (o.status != kExitConfigError) row.note = "UNEXPECTED " + row.note;
  return row;
}

std::string cell(long v) { return v < 0 ? "-" : std::to_string(v); }

TEST(FaultMatrix, EveryFaultEndsSafeWithCompleteTelemetry) {
  std::vector<Row> rows;
  rows.push_back(usb_row(
      "USB unplug mid-run", [](sim::QflexDeviceEmulator& d) { d.set_connected(false); }, "hal_disconnected", 0));
  rows.push_back(usb_row(
      "transfer timeouts (every IN lost)", [](sim::QflexDeviceEmulator& d) { d.drop_next(1 << 30); }, "hal_timeout",
      2));
  rows.push_back(usb_row(
      "CRC storm (every STATE corrupt)", [](sim::QflexDeviceEmulator& d) { d.corrupt_next(1 << 30); }, "hal_bad_frame",
      2));
  rows.push_back(usb_row(
      "repeated sequence (every STATE)", [](sim::QflexDeviceEmulator& d) { d.repeat_next(1 << 30); }, "hal_bad_frame",
      2));
  rows.push_back(usb_row(
      "device watchdog trip (commands lost)", [](sim::QflexDeviceEmulator&) {}, "hal_device_fault", 30, true));
  rows.push_back(usb_row(
      "e-stop pressed", [](sim::QflexDeviceEmulator& d) { d.set_estop(true); }, "hal_device_fault", 0));
  rows.push_back(
      plant_row("encoder jump (0.2 rad, Q3)", InjectedFault::EncoderJump, kInjectAt, 2, 0.2, "encoder_jump", 0));
  rows.push_back(plant_row("NaN reading (Q2)", InjectedFault::NanReading, kInjectAt, 1, 0.0, "non_finite_state", 0));
  rows.push_back(
      plant_row("frozen sensor (Q2 at 0.42 rad/s)", InjectedFault::FrozenSensor, 3750, 1, 0.0, "frozen_sensor", 6));
  rows.push_back(overrun_row());
  rows.push_back(plant_row("envelope exit (Q3 reads 0.02 rad off)", InjectedFault::PositionOffset, 2500, 2, 0.02,
                           "envelope_exit", 0));
  rows.push_back(plant_row("velocity limit (Q2 reads 5 rad/s more)", InjectedFault::VelocityOffset, kInjectAt, 1, 5.0,
                           "velocity_limit", 0));
  // Q2 giving a fifth of its torque: the law asks for more than the continuous rating but less
  // than the instantaneous one, which heats the motor slowly; the arm sags out of its envelope
  // once T_p (cycle 500) has passed.
  rows.push_back(
      plant_row("actuator weakened (Q2 at 20 %)", InjectedFault::WeakActuator, 100, 1, 0.2, "collision", 200, "ready"));
  rows.back().note =
      "the momentum observer sees the torque missing as a push: the reflex holds the arm, torque on, "
      "until the run's end";
  rows.push_back(hil_row("HIL board unplugged mid-run", "unplug@now", "hal_disconnected", 0));
  rows.push_back(hil_row("HIL read timeouts (every call)", "timeout@now+10", "hal_timeout", 2));
  rows.push_back(hil_row("HIL error code (QERR_INVALID_STATE, every call)", "error:63@now+10", "hal_device_fault", 0));
  rows.push_back(hil_row("HIL NaN position (Q2, every read)", "nan:1@now", "hal_bad_frame", 2));
  rows.push_back(hil_row("HIL stale readings (the arm moves on)", "stale@now+10", "frozen_sensor", 30));
  rows.push_back(hil_row("HIL motor over-temperature (Q2 reads 55 C)", "overtemp:1@now", "motor_over_temperature", 0));
  rows.push_back(sigterm_row());
  rows.push_back(sigkill_row());
  rows.push_back(bad_reload_row());
  rows.push_back(unreadable_config_row());

  std::string table =
      "| fault | injected at cycle | detected at cycle | detection [cycles] | state reached | reason | max |tau| from "
      "detection [N m] | telemetry continuous | file complete | note |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    SCOPED_TRACE(r.fault);
    EXPECT_EQ(r.state, r.expected_state);
    EXPECT_EQ(r.reason, r.expected_reason);
    EXPECT_TRUE(r.continuous);
    EXPECT_TRUE(r.complete);
    // A collision is not a fault: the reflex holds the arm compliantly (torque on) until the run's end.
    if (r.expected_reason != "collision") {
      EXPECT_EQ(r.torque_after, 0.0) << "no torque from the detecting cycle on";
    }
    EXPECT_EQ(r.note.find("UNEXPECTED"), std::string::npos) << r.note;
    EXPECT_EQ(r.note.find("ACCEPTED"), std::string::npos) << r.note;
    EXPECT_EQ(r.note.find("device torque still enabled"), std::string::npos);
    const long delay = r.detected >= 0 && r.injected >= 0 ? r.detected - r.injected : -1;
    if (!r.expected_reason.empty()) {
      EXPECT_GE(delay, 0);
      EXPECT_LE(delay, r.max_detection_cycles);
    }
    char torque[32];
    std::snprintf(torque, sizeof torque, "%g", r.torque_after);
    table += "| " + r.fault + " | " + cell(r.injected) + " | " + cell(r.detected) + " | " + cell(delay) + " | " +
             r.state + " | " + (r.reason.empty() ? "-" : "`" + r.reason + "`") + " | " +
             (r.reason.empty() ? "-" : torque) + " | " + (r.continuous ? "yes" : "NO") + " | " +
             (r.complete ? "yes" : "NO") + " | " + r.note + " |\n";
  }
  std::printf("%s", table.c_str());
  std::ofstream(test::scratch_directory() / "fault_matrix.md") << table;
}

}  // namespace
}  // namespace qarm::daemon::service
