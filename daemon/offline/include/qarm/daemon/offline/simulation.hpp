#pragma once
// A scenario run as qarmd would run it: the same loop and cycle (ControlLoop), on the virtual
// clock and the simulated backend, in loop.mode run, as fast as the CPU allows. qarm-sim and
// qarm-sweep are this; the supervisor is on unless the run asks only to observe it.

#include <functional>
#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

#include "qarm/config/daemon_config.hpp"
#include "qarm/config/scenario.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/telemetry/csv_writer.hpp"
#include "qarm/daemon/telemetry/run_statistics.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace qarm::daemon::offline {

struct SimulationOptions {
  loop::SupervisorMode supervisor = loop::SupervisorMode::Enforce;
  /// Every scenario.telemetry_decimation-th sample goes here (and a fault's), if given.
  telemetry::CsvTelemetryWriter* telemetry = nullptr;
  /// Puts a hardware in front of the simulated backend (it gets the backend and returns what
  /// the loop talks to): for tests that count, inject or record.
  std::function<hal::JointHardware&(hal::JointHardware&)> hardware;
};

/// What a finished run reports.
struct SimulationResult {
  std::vector<telemetry::JointStatistics> joints;
  std::optional<telemetry::FaultRecord> fault;
  long cycles = 0;   ///< control periods run; the statistics cover every one
  long samples = 0;  ///< telemetry rows (every decimation-th cycle, and the fault cycle)
  double sim_seconds = 0.0;
  double wall_seconds = 0.0;
  loop::SupervisorMode supervisor = loop::SupervisorMode::Enforce;
  loop::ObservedFindings observed;   ///< what the supervisor found and, observing only, let pass
  telemetry::Finding start_refused;  ///< why the start was refused before any torque; ok() if it was not
  nlohmann::json envelope_start;     ///< envelope_start_json of the run
};

/// The configuration qarmd would run `scenario` with: loop.mode run on the virtual clock at the
/// scenario's period for its duration, no command socket, the default safety settings, and no
/// controlled stop (the run ends with its last period, as the scenario says).
config::DaemonConfig offline_config(const config::Scenario& scenario);

/// Runs `scenario` to its end through the loop; throws on a model the dynamics refuse.
SimulationResult run_simulation(const config::Scenario& scenario, const SimulationOptions& options = {});

/// The summary's "supervisor": its mode, and what it found and let pass when only observing
/// (null when nothing): how many cycles, and the first with its time, joint and reason.
nlohmann::json supervisor_json(const SimulationResult& result);

}  // namespace qarm::daemon::offline
