#include "qarm/controller/velocity_estimator.hpp"

#include <cmath>
#include <numbers>

namespace qarm::controller {

VelocityEstimator::VelocityEstimator(const VelocityEstimatorOptions& options, int joint_count) : options_(options) {
  previous_position_.setZero(joint_count);
  position_estimate_.setZero(joint_count);
  velocity_estimate_.setZero(joint_count);
}

void VelocityEstimator::reset(const JointVector& position) noexcept {
  previous_position_ = position;
  position_estimate_ = position;
  velocity_estimate_.setZero();
  primed_ = true;
}

void VelocityEstimator::update(JointState& state) noexcept {
  if (options_.kind == VelocityEstimatorKind::Channel) return;
  if (!primed_) reset(state.position);
  const double T = options_.period_s;
  if (options_.kind == VelocityEstimatorKind::Difference) {
    const double cutoff = options_.filter_cutoff_hz;
    // Exact discretisation of a first-order low-pass: y += (1 - exp(-2 pi f T)) (u - y).
    const double blend = cutoff > 0.0 ? 1.0 - std::exp(-2.0 * std::numbers::pi * cutoff * T) : 1.0;
    for (Eigen::Index i = 0; i < state.position.size(); ++i) {
      const double raw = (state.position[i] - previous_position_[i]) / T;
      velocity_estimate_[i] += blend * (raw - velocity_estimate_[i]);
    }
    previous_position_ = state.position;
  } else {
    const double w = options_.bandwidth_rad_s;
    const double l1 = 2.0 * options_.damping * w;
    const double l2 = w * w;
    // Predict over the period, then correct with the new measurement (the residual of the
    // prediction); stable for w T well below 1.
    for (Eigen::Index i = 0; i < state.position.size(); ++i) {
      const double predicted = position_estimate_[i] + T * velocity_estimate_[i];
      const double residual = state.position[i] - predicted;
      position_estimate_[i] = predicted + T * l1 * residual;
      velocity_estimate_[i] += T * l2 * residual;
    }
  }
  state.velocity = velocity_estimate_;
}

}  // namespace qarm::controller
