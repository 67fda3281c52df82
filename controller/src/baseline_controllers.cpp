#include "qarm/controller/baseline_controllers.hpp"

#include <cmath>
#include <utility>

namespace qarm::controller {
namespace {

bool inputs_finite(const JointState& s, const ReferenceSample& r) noexcept {
  return s.position.allFinite() && s.velocity.allFinite() && r.position.allFinite() && r.velocity.allFinite() &&
         r.acceleration.allFinite();
}

StepResult finish(JointVector& torque) noexcept {
  if (torque.allFinite()) return StepResult::ok();
  torque.setZero();
  return StepResult::fault(FaultReason::NonFiniteCommand);
}

// T(xi) = ln((1 + xi) / (1 - xi)) / 2, defined on (-1, 1).
double error_transformation(double xi) noexcept { return 0.5 * std::log((1.0 + xi) / (1.0 - xi)); }

}  // namespace

PdGravityController::PdGravityController(PdGravityGains gains, RigidBodyDynamics& nominal)
    : gains_(std::move(gains)), nominal_(nominal) {
  zero_.setZero(nominal.joint_count());
  gravity_.setZero(nominal.joint_count());
}

StepResult PdGravityController::step(double /*t_s*/, const JointState& state, const ReferenceSample& reference,
                                     JointVector& torque) noexcept {
  const int n = nominal_.joint_count();
  torque.setZero(n);
  if (!inputs_finite(state, reference)) return StepResult::fault(FaultReason::NonFiniteState);
  if (!nominal_.gravity_torques(state.position, gravity_)) return StepResult::fault(FaultReason::DynamicsFailure);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    torque[i] = gains_.kp[k] * (reference.position[i] - state.position[i]) +
                gains_.kd[k] * (reference.velocity[i] - state.velocity[i]) + gravity_[i];
  }
  return finish(torque);
}

ComputedTorqueController::ComputedTorqueController(ComputedTorqueGains gains, RigidBodyDynamics& nominal)
    : gains_(std::move(gains)), nominal_(nominal) {
  const int n = nominal.joint_count();
  for (JointVector* v : {&zero_, &coriolis_, &gravity_, &acceleration_}) v->setZero(n);
  mass_.setZero(n, n);
}

StepResult ComputedTorqueController::step(double /*t_s*/, const JointState& state, const ReferenceSample& reference,
                                          JointVector& torque) noexcept {
  const int n = nominal_.joint_count();
  torque.setZero(n);
  if (!inputs_finite(state, reference)) return StepResult::fault(FaultReason::NonFiniteState);
  if (!nominal_.mass_matrix(state.position, mass_) ||
      !nominal_.coriolis_torques(state.position, state.velocity, coriolis_) ||
      !nominal_.gravity_torques(state.position, gravity_)) {
    return StepResult::fault(FaultReason::DynamicsFailure);
  }
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    acceleration_[i] = reference.acceleration[i] + gains_.kv[k] * (reference.velocity[i] - state.velocity[i]) +
                       gains_.kp[k] * (reference.position[i] - state.position[i]);
  }
  torque.noalias() = mass_ * acceleration_;
  torque += coriolis_ + gravity_;
  return finish(torque);
}

ClassicPpcController::ClassicPpcController(ClassicPpcGains gains, PerformanceSpec performance,
                                           RigidBodyDynamics& nominal)
    : gains_(std::move(gains)), performance_(std::move(performance)), nominal_(nominal) {
  zero_.setZero(nominal.joint_count());
  gravity_.setZero(nominal.joint_count());
}

StepResult ClassicPpcController::step(double t_s, const JointState& state, const ReferenceSample& reference,
                                      JointVector& torque) noexcept {
  const int n = nominal_.joint_count();
  torque.setZero(n);
  if (!inputs_finite(state, reference)) return StepResult::fault(FaultReason::NonFiniteState);
  if (gains_.gravity_compensation && !nominal_.gravity_torques(state.position, gravity_)) {
    return StepResult::fault(FaultReason::DynamicsFailure);
  }
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double xi1 = (state.position[i] - reference.position[i]) / performance_.envelope(i, t_s);
    if (!(std::abs(xi1) < 1.0)) {
      torque.setZero(n);
      return StepResult::fault(FaultReason::PositionBarrier, i);
    }
    const double alpha = -gains_.k1[k] * error_transformation(xi1);  // desired velocity
    const double rho2 =
        (gains_.rho2_0_rad_s[k] - gains_.rho2_inf_rad_s[k]) * std::exp(-gains_.rho2_decay_per_s[k] * t_s) +
        gains_.rho2_inf_rad_s[k];
    const double xi2 = (state.velocity[i] - alpha) / rho2;
    if (!(std::abs(xi2) < 1.0)) {
      torque.setZero(n);
      return StepResult::fault(FaultReason::VelocityBarrier, i);
    }
    torque[i] = -gains_.k2[k] * error_transformation(xi2) + (gains_.gravity_compensation ? gravity_[i] : 0.0);
  }
  return finish(torque);
}

}  // namespace qarm::controller
