#include "qarm/daemon/offline/simulation.hpp"

#include <chrono>

#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/trajectory.hpp"

namespace qarm::daemon {
ClosedLoopSimulation::ClosedLoopSimulation(const config::Scenario& scenario)
    : scenario_(scenario),
      plant_(scenario.robot, scenario.plant, scenario.initial),
      hardware_(plant_),
      nominal_(scenario.robot, scenario.controller_model),
      estimator_(scenario.velocity_estimator, scenario.robot.joint_count()),
      statistics_(scenario.controller.ppc.performance, instantaneous_torque_limits(scenario.robot)),
      cycles_(scenario.cycles()) {
  controller_ = config::make_controller(scenario.controller, nominal_);
  const int n = scenario.robot.joint_count();
  state_.set_zero(n);
  reference_.set_zero(n);
  torque_.setZero(n);
  sample_.prepare(scenario.controller.ppc.performance);
  // Start-up: read the state before any torque, then enable.
  hardware_.read(state_);
  estimator_.reset(state_.position);
  estimator_.update(state_);
  controller_->reset(state_);
  hardware_.enable();
}

ClosedLoopSimulation::~ClosedLoopSimulation() = default;

void ClosedLoopSimulation::record_fault(double t_s, int joint, std::string_view reason) noexcept {
  hardware_.disable();
  torque_.setZero();
  fault_ = FaultRecord{t_s, joint, reason};
}

bool ClosedLoopSimulation::step() noexcept {
  if (fault_ || cycle_ >= cycles_) return false;
  const double t = static_cast<double>(cycle_) * scenario_.control_period_s;
  hardware_.read(state_);
  estimator_.update(state_);
  controller::evaluate_trajectory(scenario_.trajectory, t, reference_);
  sample_.dhat = controller_->lumped_uncertainty_estimate();  // the d_hat this torque uses
  const controller::StepResult result = controller_->step(t, state_, reference_, torque_);
  if (!result.is_ok()) {
    record_fault(t, result.joint, controller::to_string(result.reason));
  } else {
    hardware_.write(torque_);
  }

  sample_.record(t, reference_, state_, torque_, scenario_.controller.ppc.performance);
  sample_.has_true_state = true;
  sample_.q_true = plant_.true_state().position;
  sample_.dq_true = plant_.true_state().velocity;
  if (!plant_.lumped_uncertainty(hardware_.held_torque(), sample_.d)) sample_.d.setConstant(0.0);
  statistics_.add(sample_);
  ++cycle_;
  if (fault_) return false;
  if (!hardware_.advance(scenario_.control_period_s)) {
    record_fault(t, -1, "plant_integration_failed");
    return false;
  }
  return cycle_ < cycles_;
}

SimulationResult run_simulation(const config::Scenario& scenario, CsvTelemetryWriter* telemetry) {
  const auto start = std::chrono::steady_clock::now();
  ClosedLoopSimulation sim(scenario);
  const long decimation = scenario.telemetry_decimation;
  bool running = true;
  long samples = 0;
  while (running) {
    running = sim.step();
    if ((sim.cycle() - 1) % decimation == 0 || sim.fault()) {
      ++samples;
      if (telemetry != nullptr) telemetry->write(sim.last_sample());
    }
  }
  SimulationResult result;
  result.joints = sim.statistics().joints();
  result.fault = sim.fault();
  result.cycles = sim.cycle();
  result.samples = samples;
  result.sim_seconds = static_cast<double>(result.cycles) * scenario.control_period_s;
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace qarm::daemon
