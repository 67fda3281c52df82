#pragma once
// The rigid-body dynamics of RigidBodyDynamics, M(q), C(q, dq) dq and G(q) at one state,
// computed together over a chain of revolute DH joints: the link rotations are formed once per
// state (one sin/cos per joint), C dq by one recursive Newton-Euler pass, M and G from the
// composite bodies beyond each joint (the composite-rigid-body method).
// The simulated plant evaluates its dynamics four times per integration step, so this is
// what it uses; the law keeps KDL's. tests/controller/chain_dynamics_test.cpp holds it to
// KDL's values.

#include <Eigen/Core>
#include <array>

#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::controller {

class ChainDynamics {
 public:
  /// The chain of the robot model's DH rows and links, with the options' rotor inertia and
  /// payload as RigidBodyDynamics builds them; throws std::invalid_argument on a model with
  /// no joints or more than kMaxJoints.
  ChainDynamics(const RobotModel& model, const DynamicsOptions& options);

  [[nodiscard]] int joint_count() const noexcept { return n_; }

  /// M(q) [kg m^2], C(q, dq) dq and G(q) [N m], q [rad], dq [rad/s]; real-time safe. Returns
  /// false (outputs unspecified) when a result is not finite.
  bool evaluate(const JointVector& q, const JointVector& dq, JointMatrix& mass, JointVector& coriolis,
                JointVector& gravity) noexcept;

 private:
  struct Link {
    double cos_alpha = 1.0;
    double sin_alpha = 0.0;
    double theta_offset = 0.0;
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();   ///< r_i: this link's origin from the joint, in its frame
    Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();    ///< z_{i-1}, the joint's axis, in this link's frame
    Eigen::Vector3d com = Eigen::Vector3d::Zero();      ///< r_i + c_i: the centre of mass from the joint
    Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  ///< about the centre of mass, this link's axes
    double mass = 0.0;
    double rotor = 0.0;  ///< reflected rotor inertia on the joint [kg m^2]
  };

  /// C(q, dq) dq at the rotations of the last evaluate(): the joint torques of the motion with
  /// velocities `dq`, no acceleration and no gravity (one recursive Newton-Euler pass).
  void velocity_pass(const double* dq, double* torque) noexcept;

  int n_ = 0;
  Eigen::Vector3d minus_gravity_ = Eigen::Vector3d::Zero();
  std::array<Link, kMaxJoints> links_{};
  std::array<Eigen::Matrix3d, kMaxJoints> rotation_{};  ///< R_i, this link's frame in its parent's, at q
  // One pass's per-link force and moment (about the joint), each in its link's frame.
  std::array<Eigen::Vector3d, kMaxJoints> force_{};
  std::array<Eigen::Vector3d, kMaxJoints> moment_{};
  // The composite body beyond each joint: its inertia about the joint and first moment, in the
  // link's frame, and its mass.
  std::array<Eigen::Matrix3d, kMaxJoints> composite_inertia_{};
  std::array<Eigen::Vector3d, kMaxJoints> composite_first_{};
  std::array<double, kMaxJoints> composite_mass_{};
};

}  // namespace qarm::controller
