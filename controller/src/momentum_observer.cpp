#include "qarm/controller/momentum_observer.hpp"

#include <cmath>
#include <stdexcept>

namespace qarm::controller {

MomentumObserver::MomentumObserver(const RobotModel& model, double gain_per_s, double coulomb_smoothing_rad_s)
    : model_(model), gain_(gain_per_s), smoothing_(coulomb_smoothing_rad_s), n_(model.joint_count()) {
  if (!(gain_per_s > 0.0) || !std::isfinite(gain_per_s)) {
    throw std::invalid_argument("the momentum observer's gain must be a finite number > 0");
  }
  if (!(coulomb_smoothing_rad_s > 0.0)) throw std::invalid_argument("the Coulomb smoothing must be > 0");
  for (JointMatrix* m : {&mass_, &mass_previous_}) m->setZero(n_, n_);
  for (JointVector* v : {&forces_, &forces_previous_, &momentum_, &momentum_previous_, &velocity_previous_, &coriolis_,
                         &gravity_, &impulse_, &estimate_}) {
    v->setZero(n_);
  }
}

bool MomentumObserver::evaluate(RigidBodyDynamics& model, const JointState& state) noexcept {
  if (!model.mass_matrix(state.position, mass_) || !model.coriolis_torques(state.position, state.velocity, coriolis_) ||
      !model.gravity_torques(state.position, gravity_)) {
    return false;
  }
  forces_ = coriolis_ + gravity_;
  for (int i = 0; i < n_; ++i) {
    const JointFriction& f = model_.friction[static_cast<std::size_t>(i)];
    const double dq = state.velocity[i];
    forces_[i] += f.viscous_nm_s_per_rad * dq + f.coulomb_nm * std::tanh(dq / smoothing_);
  }
  momentum_ = mass_ * state.velocity;
  return momentum_.allFinite() && forces_.allFinite();
}

bool MomentumObserver::update(RigidBodyDynamics& model, const JointState& state, const JointVector& applied,
                              double period_s) noexcept {
  if (!evaluate(model, state)) return false;
  if (primed_) {
    // What the model explains of the momentum's change over the period, by the trapezoid:
    // the torque held, less the forces at both ends, plus dM/dt dq.
    impulse_ = period_s * (applied - 0.5 * (forces_ + forces_previous_)) +
               (mass_ - mass_previous_) * (0.5 * (state.velocity + velocity_previous_));
    // The rest is the world's: r follows its mean over the period at the rate K.
    const double keep = std::exp(-gain_ * period_s);
    estimate_ = keep * estimate_ + ((1.0 - keep) / period_s) * (momentum_ - momentum_previous_ - impulse_);
  } else {
    estimate_.setZero(n_);
    primed_ = true;
  }
  mass_previous_ = mass_;
  forces_previous_ = forces_;
  momentum_previous_ = momentum_;
  velocity_previous_ = state.velocity;
  return estimate_.allFinite();
}

}  // namespace qarm::controller
