#pragma once
// Baselines behind the same seam as the adaptive PPC, for comparison: PD with gravity
// compensation, computed torque, and the classic prescribed performance control of
// Bechlioulis and Rovithakis (logarithmic error transformation, needs |e(0)| < lambda0).

#include <vector>

#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/ppc_controller.hpp"

namespace qarm::controller {

/// tau = Kp e + Kd (xdot_d - x_2) + G(q).
struct PdGravityGains {
  std::vector<double> kp;  ///< [N m / rad]
  std::vector<double> kd;  ///< [N m s / rad]
};

/// tau = M (xddot_d + Kv (xdot_d - x_2) + Kp e) + C dq + G: exact linearisation on the model.
struct ComputedTorqueGains {
  std::vector<double> kp;  ///< [1/s^2]
  std::vector<double> kv;  ///< [1/s]
};

/// Low-complexity PPC: with e_1 = x_1 - x_d, xi_1 = e_1 / lambda(t), alpha = -k_1 T(xi_1),
/// e_2 = x_2 - alpha, xi_2 = e_2 / rho_2(t), tau = -k_2 T(xi_2) + G(q), T(xi) = ln((1 + xi) /
/// (1 - xi)) / 2. rho_2(t) = (rho2_0 - rho2_inf) exp(-decay t) + rho2_inf.
struct ClassicPpcGains {
  std::vector<double> k1;  ///< [rad/s]
  std::vector<double> k2;  ///< [N m]
  std::vector<double> rho2_0_rad_s;
  std::vector<double> rho2_inf_rad_s;
  std::vector<double> rho2_decay_per_s;
  bool gravity_compensation = true;
};

class PdGravityController final : public JointController {
 public:
  PdGravityController(PdGravityGains gains, RigidBodyDynamics& nominal);
  void reset(const JointState&) noexcept override {}
  StepResult step(double t_s, const JointState& state, const ReferenceSample& reference,
                  JointVector& torque) noexcept override;
  [[nodiscard]] const JointVector& lumped_uncertainty_estimate() const noexcept override { return zero_; }

 private:
  PdGravityGains gains_;
  RigidBodyDynamics& nominal_;
  JointVector zero_, gravity_;
};

class ComputedTorqueController final : public JointController {
 public:
  ComputedTorqueController(ComputedTorqueGains gains, RigidBodyDynamics& nominal);
  void reset(const JointState&) noexcept override {}
  StepResult step(double t_s, const JointState& state, const ReferenceSample& reference,
                  JointVector& torque) noexcept override;
  [[nodiscard]] const JointVector& lumped_uncertainty_estimate() const noexcept override { return zero_; }

 private:
  ComputedTorqueGains gains_;
  RigidBodyDynamics& nominal_;
  JointVector zero_, coriolis_, gravity_, acceleration_;
  JointMatrix mass_;
};

class ClassicPpcController final : public JointController {
 public:
  /// The error envelope is lambda(t) of `performance` (h_u does not apply: this law has no
  /// time-varying widening, so it needs |e(0)| < lambda0).
  ClassicPpcController(ClassicPpcGains gains, PerformanceSpec performance, RigidBodyDynamics& nominal);
  void reset(const JointState&) noexcept override {}
  StepResult step(double t_s, const JointState& state, const ReferenceSample& reference,
                  JointVector& torque) noexcept override;
  [[nodiscard]] const JointVector& lumped_uncertainty_estimate() const noexcept override { return zero_; }

 private:
  ClassicPpcGains gains_;
  PerformanceSpec performance_;
  RigidBodyDynamics& nominal_;
  JointVector zero_, gravity_;
};

}  // namespace qarm::controller
