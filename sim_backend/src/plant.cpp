#include "qarm/sim_backend/plant.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace qarm::sim {

SimulatedPlant::SimulatedPlant(const controller::RobotModel& model, const PlantOptions& options,
                               const JointState& initial)
    : model_(model),
      options_(options),
      n_(model.joint_count()),
      true_dynamics_(model, options.true_model),
      nominal_dynamics_(model, options.nominal_model),
      mass_factor_(n_),
      rng_(options.seed) {
  if (options.substeps < 1) throw std::invalid_argument("plant substeps must be >= 1");
  if (initial.position.size() != n_ || initial.velocity.size() != n_) {
    throw std::invalid_argument("initial state has " + std::to_string(initial.position.size()) + " joints, the robot " +
                                std::to_string(n_));
  }
  state_ = initial;
  for (JointVector* v : {&applied_, &coriolis_, &gravity_, &rhs_, &k1q_, &k1v_, &k2q_, &k2v_, &k3q_, &k3v_, &k4q_,
                         &k4v_, &q_tmp_, &dq_tmp_, &qdd_}) {
    v->setZero(n_);
  }
  mass_.setZero(n_, n_);
}

void SimulatedPlant::saturate(const JointVector& torque, JointVector& applied) const noexcept {
  applied = torque;
  if (!options_.torque_saturation) return;
  for (int i = 0; i < n_; ++i) {
    const double limit = model_.limits[static_cast<std::size_t>(i)].torque_instantaneous_nm;
    applied[i] = std::clamp(applied[i], -limit, limit);
  }
}

bool SimulatedPlant::acceleration(const JointVector& q, const JointVector& dq, const JointVector& torque,
                                  JointVector& qdd) noexcept {
  if (!true_dynamics_.mass_matrix(q, mass_) || !true_dynamics_.coriolis_torques(q, dq, coriolis_) ||
      !true_dynamics_.gravity_torques(q, gravity_)) {
    return false;
  }
  rhs_ = torque - (1.0 + options_.delta_coriolis) * coriolis_ - (1.0 + options_.delta_gravity) * gravity_;
  if (options_.friction) {
    for (int i = 0; i < n_; ++i) {
      const controller::JointFriction& f = model_.friction[static_cast<std::size_t>(i)];
      rhs_[i] -=
          f.viscous_nm_s_per_rad * dq[i] + f.coulomb_nm * std::tanh(dq[i] / options_.coulomb_smoothing_velocity_rad_s);
    }
  }
  mass_ *= 1.0 + options_.delta_mass;
  mass_factor_.compute(mass_);
  if (mass_factor_.info() != Eigen::Success) return false;
  qdd = mass_factor_.solve(rhs_);
  return qdd.allFinite();
}

bool SimulatedPlant::advance(const JointVector& torque, double period_s) noexcept {
  saturate(torque, applied_);
  const double h = period_s / options_.substeps;
  JointVector q = state_.position;
  JointVector dq = state_.velocity;
  for (int s = 0; s < options_.substeps; ++s) {
    // Classic RK4 on (q, dq) with the torque held (zero-order hold over the period).
    if (!acceleration(q, dq, applied_, k1v_)) return false;
    k1q_ = dq;
    q_tmp_ = q + 0.5 * h * k1q_;
    dq_tmp_ = dq + 0.5 * h * k1v_;
    if (!acceleration(q_tmp_, dq_tmp_, applied_, k2v_)) return false;
    k2q_ = dq_tmp_;
    q_tmp_ = q + 0.5 * h * k2q_;
    dq_tmp_ = dq + 0.5 * h * k2v_;
    if (!acceleration(q_tmp_, dq_tmp_, applied_, k3v_)) return false;
    k3q_ = dq_tmp_;
    q_tmp_ = q + h * k3q_;
    dq_tmp_ = dq + h * k3v_;
    if (!acceleration(q_tmp_, dq_tmp_, applied_, k4v_)) return false;
    k4q_ = dq_tmp_;
    q += (h / 6.0) * (k1q_ + 2.0 * k2q_ + 2.0 * k3q_ + k4q_);
    dq += (h / 6.0) * (k1v_ + 2.0 * k2v_ + 2.0 * k3v_ + k4v_);
  }
  state_.position = q;
  state_.velocity = dq;
  time_s_ += period_s;
  return true;
}

double SimulatedPlant::gaussian() noexcept {
  // Box-Muller on the raw engine output: the same sequence on every standard library.
  constexpr double scale = 1.0 / 18446744073709551616.0;  // 2^-64
  const double u1 = (static_cast<double>(rng_()) + 0.5) * scale;
  const double u2 = (static_cast<double>(rng_()) + 0.5) * scale;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

void SimulatedPlant::rest(double period_s) noexcept {
  state_.velocity.setZero();
  time_s_ += period_s;
}

void SimulatedPlant::measure(JointState& measured) noexcept {
  measured.position.resize(n_);
  measured.velocity.resize(n_);
  for (int i = 0; i < n_; ++i) {
    const auto counts_per_rev =
        static_cast<double>(model_.actuators[static_cast<std::size_t>(i)].encoder_counts_per_rev);
    const double rad_per_count = 2.0 * std::numbers::pi / counts_per_rev;
    double counts = state_.position[i] / rad_per_count;
    if (options_.position_noise_counts > 0.0) counts += options_.position_noise_counts * gaussian();
    if (options_.encoder_quantisation) counts = std::round(counts);
    measured.position[i] = counts * rad_per_count;
    double velocity = state_.velocity[i];
    if (options_.velocity_noise_rad_s > 0.0) velocity += options_.velocity_noise_rad_s * gaussian();
    measured.velocity[i] = velocity;
  }
}

bool SimulatedPlant::lumped_uncertainty(const JointVector& torque, JointVector& d) noexcept {
  saturate(torque, applied_);
  if (!acceleration(state_.position, state_.velocity, applied_, qdd_)) return false;
  if (!nominal_dynamics_.mass_matrix(state_.position, mass_) ||
      !nominal_dynamics_.coriolis_torques(state_.position, state_.velocity, coriolis_) ||
      !nominal_dynamics_.gravity_torques(state_.position, gravity_)) {
    return false;
  }
  mass_factor_.compute(mass_);
  if (mass_factor_.info() != Eigen::Success) return false;
  d = qdd_ - mass_factor_.solve(applied_ - coriolis_ - gravity_);
  return d.allFinite();
}

bool SimulatedPlant::mechanical_energy(double& energy) noexcept {
  double potential = 0.0;
  if (!true_dynamics_.mass_matrix(state_.position, mass_) ||
      !true_dynamics_.potential_energy(state_.position, potential)) {
    return false;
  }
  const double kinetic = 0.5 * (1.0 + options_.delta_mass) * state_.velocity.dot(mass_ * state_.velocity);
  energy = kinetic + (1.0 + options_.delta_gravity) * potential;
  return true;
}

}  // namespace qarm::sim
