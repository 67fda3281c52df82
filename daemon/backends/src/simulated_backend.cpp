#include "qarm/daemon/backends/simulated_backend.hpp"

#include <cmath>

namespace qarm::daemon::backends {

SimulatedBackend::SimulatedBackend(const config::Scenario& scenario, loop::LoopClock& clock)
    : plant_(scenario.robot, scenario.plant, scenario.initial),
      hardware_(plant_),
      clock_(clock),
      period_s_(scenario.period_s()),
      period_ns_(scenario.period_ns) {}

hal::HalStatus SimulatedBackend::read(controller::JointState& state) noexcept {
  const std::int64_t now = clock_.now_ns();
  if (!started_) {
    started_ = true;
    origin_ns_ = now;
    last_read_ns_ = now;
  }
  std::int64_t due = (now - origin_ns_) / period_ns_;
  // On a real clock each cycle reads at its deadline plus a wake-up latency that varies, and
  // the first read (before the loop's first deadline) need not lie on the loop's grid: a
  // cycle woken earlier in its period than the one that set the grid would find no period
  // due, and the arm would read as standing still while its velocity says it moves (and the
  // next cycle would move it two). A later read always moves the plant at least one period,
  // and the grid moves back to that read. Two reads at one instant (the virtual clock's
  // start-up and first cycle) move it none.
  if (now > last_read_ns_ && due <= periods_) {
    due = periods_ + 1;
    origin_ns_ = now - due * period_ns_;
  }
  last_read_ns_ = now;
  while (periods_ < due && !integration_failed_) {
    // With the torque off the simulated arm rests where it is (SimulatedPlant::rest).
    if (hardware_.enabled()) {
      integration_failed_ = !hardware_.advance(period_s_);
    } else {
      plant_.rest(period_s_);
    }
    ++periods_;
  }
  // A plant that could not be integrated is a device that stopped answering sensibly.
  if (integration_failed_) return hal::HalStatus::DeviceFault;
  return hardware_.read(state);
}

hal::HalStatus SimulatedBackend::write(const controller::JointVector& torque) noexcept {
  return hardware_.write(torque);
}

void SimulatedBackend::fill(telemetry::TelemetrySample& sample) noexcept {
  sample.has_true_state = true;
  sample.q_true = plant_.true_state().position;
  sample.dq_true = plant_.true_state().velocity;
  if (!plant_.lumped_uncertainty(hardware_.held_torque(), sample.d)) sample.d.setConstant(0.0);
  plant_.contact_torque(sample.contact);
}

}  // namespace qarm::daemon::backends
