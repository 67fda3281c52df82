#pragma once
// The torque the world puts on the joints, estimated each period from the generalised momentum
// p = M(q) dq (De Luca's observer). The model says how p changes:
//   dp/dt = tau - C(q, dq) dq - G(q) - F(dq) + dM/dt dq + tau_ext,
// so what the measured change leaves over is the external torque, filtered at the gain K:
//   dr/dt = K (tau_ext - r).
// M, C dq and G are the law's nominal model (with the declared payload), F the robot file's
// friction (Coulomb smoothed over a small velocity). One period integrates the model by the
// trapezoid over the period's two readings; the filter is discretised exactly. Everything is
// sized at construction; update() neither allocates nor throws.

#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::controller {

class MomentumObserver {
 public:
  /// `gain_per_s` is K [1/s]; `coulomb_smoothing_rad_s` is v_s of tanh(dq / v_s).
  MomentumObserver(const RobotModel& model, double gain_per_s, double coulomb_smoothing_rad_s = 0.01);

  /// Starts over at `state`: the estimate is 0 and the next update() integrates from here.
  /// Real-time safe.
  void reset() noexcept { primed_ = false; }

  /// One period of `period_s`, ending at the reading `state`, over which `applied` [N m] was
  /// held. The first call after reset() only records the state. Returns false if the model
  /// refused the state (the estimate is left as it was). Real-time safe.
  bool update(RigidBodyDynamics& model, const JointState& state, const JointVector& applied, double period_s) noexcept;

  /// The estimated external torque r [N m], one entry per joint.
  [[nodiscard]] const JointVector& external_torque() const noexcept { return estimate_; }
  [[nodiscard]] bool primed() const noexcept { return primed_; }
  [[nodiscard]] double gain_per_s() const noexcept { return gain_; }

 private:
  /// M, C dq + G + F and p at `state` into the `now` buffers.
  bool evaluate(RigidBodyDynamics& model, const JointState& state) noexcept;

  RobotModel model_;
  double gain_;
  double smoothing_;
  int n_;
  bool primed_ = false;
  JointMatrix mass_, mass_previous_;
  JointVector forces_, forces_previous_;  ///< C dq + G + F
  JointVector momentum_, momentum_previous_;
  JointVector velocity_previous_;
  JointVector coriolis_, gravity_, impulse_, estimate_;
};

}  // namespace qarm::controller
