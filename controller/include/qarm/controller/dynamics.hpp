#pragma once
// Rigid-body dynamics of a serial arm in encoder coordinates, computed by Orocos KDL from the
// robot model: M(q) qdd + C(q, dq) dq + G(q) = tau.

#include <Eigen/Core>
#include <memory>

#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::controller {

/// M(q), C(q, dq) dq and G(q) with every KDL solver and buffer allocated at construction;
/// the compute functions neither allocate nor throw.
class RigidBodyDynamics {
 public:
  /// Builds the KDL chain from the DH rows and links; throws std::invalid_argument on a model
  /// with no joints or more than kMaxJoints.
  RigidBodyDynamics(const RobotModel& model, const DynamicsOptions& options);
  ~RigidBodyDynamics();
  RigidBodyDynamics(const RigidBodyDynamics&) = delete;
  RigidBodyDynamics& operator=(const RigidBodyDynamics&) = delete;
  RigidBodyDynamics(RigidBodyDynamics&&) noexcept;
  RigidBodyDynamics& operator=(RigidBodyDynamics&&) noexcept;

  [[nodiscard]] int joint_count() const noexcept { return joint_count_; }

  /// Inertia matrix M(q) [kg m^2], q [rad]; real-time safe. Returns false if KDL refused.
  bool mass_matrix(const JointVector& q, JointMatrix& mass) noexcept;
  /// Coriolis and centripetal torques C(q, dq) dq [N m]; real-time safe.
  bool coriolis_torques(const JointVector& q, const JointVector& dq, JointVector& coriolis) noexcept;
  /// Gravity torques G(q) [N m]; real-time safe.
  bool gravity_torques(const JointVector& q, JointVector& gravity) noexcept;
  /// Origin of the last DH frame in the base frame [m]; real-time safe.
  bool end_effector_position(const JointVector& q, Eigen::Vector3d& position) noexcept;
  /// Potential energy of all links in the gravity field [J], zero at base height; real-time safe.
  bool potential_energy(const JointVector& q, double& energy) noexcept;

  /// A payload declared for a run [kg]: a point mass at the origin of the last DH frame, on top
  /// of the one the options built in. M, C dq and G are linear in it, so it is added through a
  /// second chain that carries a unit mass there and nothing else; 0 leaves the model as built.
  /// Real-time safe.
  void set_added_payload(double kg) noexcept { added_payload_kg_ = kg > 0.0 ? kg : 0.0; }
  [[nodiscard]] double added_payload_kg() const noexcept { return added_payload_kg_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int joint_count_ = 0;
  double added_payload_kg_ = 0.0;
};

}  // namespace qarm::controller
