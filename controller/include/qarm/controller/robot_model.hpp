#pragma once
// The robot description as data: what config/robots/*.yaml holds, already validated.

#include <array>
#include <string>
#include <vector>

namespace qarm::controller {

/// One standard-DH row and the rigid body of the link it ends in (frame i = the link's tip).
struct LinkModel {
  double dh_a_m = 0.0;            ///< a_i [m]
  double dh_alpha_rad = 0.0;      ///< alpha_i [rad]
  double dh_d_m = 0.0;            ///< d_i [m]
  double theta_offset_rad = 0.0;  ///< theta_i = phi_i + theta_offset_i, phi the encoder angle [rad]
  double mass_kg = 0.0;
  std::array<double, 3> com_m{};               ///< centre of mass in the DH tip frame [m]
  std::array<double, 3> inertia_diag_kg_m2{};  ///< Ixx, Iyy, Izz about the centre of mass [kg m^2]
};

/// Per-joint limits and actuator data, encoder coordinates.
struct JointLimits {
  double position_min_rad = 0.0;
  double position_max_rad = 0.0;
  double velocity_max_rad_s = 0.0;
  double torque_instantaneous_nm = 0.0;
  double torque_continuous_nm = 0.0;
};

/// Joint-space friction tau_f = viscous * dq + coulomb * sign(dq).
struct JointFriction {
  double viscous_nm_s_per_rad = 0.0;
  double coulomb_nm = 0.0;
};

struct JointActuator {
  double torque_per_current_nm_per_a = 0.0;    ///< through the gear, all motors of the joint
  double reflected_rotor_inertia_kg_m2 = 0.0;  ///< J * GR^2, added to M's diagonal when enabled
  int encoder_counts_per_rev = 4096;           ///< output-side encoder resolution
  /// The motor model for PWM drive (a `hil` backend in PWM mode), through the gear, all motors of
  /// the joint as one: V = R i + k_e dq. 0: not given (PWM drive refused).
  double armature_resistance_ohm = 0.0;
  double back_emf_v_s_per_rad = 0.0;
  /// The motor's heat (daemon::loop::MotorHeat): how fast its winding heats towards the steady
  /// state of its current, and how fast it cools [s].
  double thermal_time_constant_s = 30.0;
  double cooling_time_constant_s = 600.0;
};

struct RobotModel {
  std::string name;
  std::string source_file;  ///< where it was loaded from, for messages
  std::vector<LinkModel> links;
  std::vector<JointLimits> limits;
  std::vector<JointFriction> friction;
  std::vector<JointActuator> actuators;
  std::array<double, 3> gravity_m_s2{0.0, 0.0, -9.80665};  ///< in the base frame
  double payload_max_kg = 0.0;                             ///< largest payload the arm is rated for

  [[nodiscard]] int joint_count() const { return static_cast<int>(links.size()); }
  /// The motor current of a joint's instantaneous torque rating [A].
  [[nodiscard]] double current_instantaneous_a(int joint) const {
    const auto k = static_cast<std::size_t>(joint);
    return limits[k].torque_instantaneous_nm / actuators[k].torque_per_current_nm_per_a;
  }
};

/// Options that turn a RobotModel into a dynamics model: the nominal one the controller
/// uses, or the plant's, which may add what the controller does not know about.
struct DynamicsOptions {
  bool include_rotor_inertia = false;
  double payload_kg = 0.0;           ///< point mass at the origin of the last DH frame
  double rotor_inertia_scale = 1.0;  ///< the reflected rotor inertia over the robot file's
};

}  // namespace qarm::controller
