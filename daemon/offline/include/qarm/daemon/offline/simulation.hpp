#pragma once
// A scenario run closed loop on a virtual clock: plant behind the hardware seam, the law,
// the reference, one sample a period. Everything is built in the constructor; step() is the
// cycle and never allocates.

#include <memory>
#include <optional>

#include "qarm/config/scenario.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/velocity_estimator.hpp"
#include "qarm/daemon/telemetry/csv_writer.hpp"
#include "qarm/daemon/telemetry/run_statistics.hpp"
#include "qarm/sim_backend/simulated_hardware.hpp"

namespace qarm::daemon {

class ClosedLoopSimulation {
 public:
  /// Builds plant, models and controller from a validated scenario; throws on a bad model.
  explicit ClosedLoopSimulation(const config::Scenario& scenario);
  ~ClosedLoopSimulation();
  ClosedLoopSimulation(const ClosedLoopSimulation&) = delete;
  ClosedLoopSimulation& operator=(const ClosedLoopSimulation&) = delete;

  /// Runs one control period and fills last_sample(); returns false when the run has ended
  /// (duration reached, or a fault, after which the torque is off). Real-time safe.
  bool step() noexcept;

  [[nodiscard]] const TelemetrySample& last_sample() const noexcept { return sample_; }
  [[nodiscard]] const std::optional<FaultRecord>& fault() const noexcept { return fault_; }
  [[nodiscard]] long cycle() const noexcept { return cycle_; }
  [[nodiscard]] const RunStatistics& statistics() const noexcept { return statistics_; }
  [[nodiscard]] controller::JointController& law() noexcept { return *controller_; }
  [[nodiscard]] sim::SimulatedPlant& plant() noexcept { return plant_; }

 private:
  void record_fault(double t_s, int joint, std::string_view reason) noexcept;

  const config::Scenario& scenario_;
  sim::SimulatedPlant plant_;
  sim::SimulatedJointHardware hardware_;
  controller::RigidBodyDynamics nominal_;
  std::unique_ptr<controller::JointController> controller_;
  controller::VelocityEstimator estimator_;
  controller::JointState state_;
  controller::ReferenceSample reference_;
  controller::JointVector torque_;
  TelemetrySample sample_;
  RunStatistics statistics_;
  std::optional<FaultRecord> fault_;
  long cycle_ = 0;
  long cycles_;
};

/// What a finished run reports.
struct SimulationResult {
  std::vector<JointStatistics> joints;
  std::optional<FaultRecord> fault;
  long cycles = 0;   ///< control periods run; the statistics cover every one
  long samples = 0;  ///< telemetry rows (every decimation-th cycle, and the fault cycle)
  double sim_seconds = 0.0;
  double wall_seconds = 0.0;
};

/// Runs a scenario to its end as fast as the CPU allows; if `telemetry` is given, every
/// scenario.telemetry_decimation-th sample is written to it (and the fault sample always).
SimulationResult run_simulation(const config::Scenario& scenario, CsvTelemetryWriter* telemetry);

}  // namespace qarm::daemon
