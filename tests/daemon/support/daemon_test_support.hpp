#pragma once
// Running qarmd in-process for tests: the shipped config/qarmd.yaml on the virtual clock,
// telemetry into the test's scratch directory, a hardware wrapper of the test's choosing.

#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <fstream>
#include <functional>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "fault_injecting_hardware.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/backends/simulated_backend.hpp"
#include "qarm/daemon/service/daemon.hpp"
#include "test_paths.hpp"
#include "wait_until.hpp"

namespace qarm::test {

/// config/qarmd.yaml on the virtual clock for `duration_s`, writing to the scratch directory,
/// without a command socket; with `immediate_stop` the run ends at its duration with the
/// torque off at once.
inline config::DaemonConfig daemon_config(double duration_s, bool immediate_stop = true) {
  config::DaemonConfig c = config::load_daemon_config(source_path("config/qarmd.yaml"));
  c.loop.clock = config::ClockKind::Virtual;
  c.scenario.duration_s = duration_s;
  c.telemetry.directory = (scratch_directory() / "telemetry").string();
  c.commands.socket_path.clear();                         // tests that talk to qarmd give it a socket of their own
  c.commands.stream_socket_path.clear();                  // and a stream socket
  c.loop.overruns.action = config::OverrunAction::Fault;  // the robot's policy, judged on the virtual clock
  if (immediate_stop) c.safety.stop = {0.0, 0.0};
  return c;
}

/// The widest overrun policy the configuration allows (as `scripts/measure/soak.py --overruns count`
/// sets it): late cycles are counted, and only a stall of 100000 periods would be a fault.
inline constexpr config::OverrunPolicy kCountOverrunsOnly{100000, 1024, 1024};

/// daemon_config() in loop.mode service: no duration, a short controlled stop, a command socket
/// in the scratch directory.
inline config::DaemonConfig service_config() {
  config::DaemonConfig c = daemon_config(0.0, false);
  c.loop.mode = config::DaemonMode::Service;
  c.safety.stop = {0.2, 0.1};
  c.commands.socket_path = (scratch_directory() / "qarmd.sock").string();
  c.commands.allowed_directories.push_back(scratch_directory().string());  // the files tests write
  return c;
}

inline std::shared_ptr<spdlog::logger> quiet_logger() {
  return std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>());
}

/// The rows of telemetry.csv after its header.
inline std::vector<std::string> telemetry_rows(const config::DaemonConfig& c) {
  std::ifstream in(c.telemetry.directory + "/telemetry.csv");
  std::vector<std::string> rows;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) rows.push_back(line);
  return rows;
}

/// Telemetry into the configured directory, logs discarded.
inline daemon::service::DaemonOptions quiet_options(const config::DaemonConfig& c) {
  daemon::service::DaemonOptions options;
  options.telemetry_directory = c.telemetry.directory;
  options.logger = quiet_logger();
  return options;
}

/// Wakes late by `late_ns` on the listed cycles (counted as sleeps: one a cycle run).
class LateClock final : public daemon::loop::VirtualClock {
 public:
  LateClock(std::set<long> late_cycles, std::int64_t late_ns) : late_(std::move(late_cycles)), late_ns_(late_ns) {}
  void sleep_until(std::int64_t deadline_ns) noexcept override {
    VirtualClock::sleep_until(deadline_ns);
    if (late_.count(sleeps_++) > 0) advance(late_ns_);
  }

 private:
  std::set<long> late_;
  std::int64_t late_ns_;
  long sleeps_ = 0;
};

/// A started daemon on the simulated plant and the virtual clock, for tests that act on it
/// while it runs.
struct RunningDaemon {
  explicit RunningDaemon(const config::DaemonConfig& c)
      : backend(c.scenario, clock), daemon(c, backend, clock, &backend, quiet_options(c)) {
    daemon.start();
  }
  daemon::loop::VirtualClock clock;
  daemon::backends::SimulatedBackend backend;
  daemon::service::Daemon daemon;
};

/// Runs the daemon on the simulated plant; `wrap` may put a hardware in front of the plant
/// (it gets the plant's backend and returns what the loop talks to).
inline daemon::service::DaemonResult run_daemon(
    const config::DaemonConfig& c, daemon::loop::LoopClock& clock,
    const std::function<hal::JointHardware&(daemon::backends::SimulatedBackend&)>& wrap = {}) {
  daemon::backends::SimulatedBackend backend(c.scenario, clock);
  hal::JointHardware& hardware = wrap ? wrap(backend) : backend;
  daemon::service::Daemon d(c, hardware, clock, &backend, quiet_options(c));
  d.start();
  return d.join();
}

/// A run with a FaultInjectingHardware in front of the plant, kept for inspection.
struct InjectedRun {
  daemon::service::DaemonResult result;
  std::unique_ptr<FaultInjectingHardware> hardware;
};

inline InjectedRun run_with_fault(const config::DaemonConfig& c, daemon::loop::LoopClock& clock, InjectedFault fault,
                                  long from_cycle, int joint, double size) {
  InjectedRun run;
  run.result = run_daemon(c, clock, [&](daemon::backends::SimulatedBackend& backend) -> hal::JointHardware& {
    run.hardware = std::make_unique<FaultInjectingHardware>(backend, fault, from_cycle, joint, size);
    return *run.hardware;
  });
  return run;
}

}  // namespace qarm::test
