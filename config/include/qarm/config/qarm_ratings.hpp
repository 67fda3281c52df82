#pragma once
// The QArm's published ratings (user manual V2.1, Table 7), built into qarmd: a configuration
// for the real arm (backend usb or hil) may stay below them, never above, whatever its robot,
// gain and safety files say. The simulated arm may be driven past them (the paper's
// simulation runs at 2.5 rad/s).

#include <array>
#include <numbers>

namespace qarm::config {

struct JointRating {
  double position_min_rad;
  double position_max_rad;
  double velocity_max_rad_s;
  double acceleration_max_rad_s2;
  double torque_instantaneous_nm;
  double torque_continuous_nm;
  double current_instantaneous_a;
  double current_continuous_a;
};

inline constexpr double kDegree = std::numbers::pi / 180.0;
inline constexpr std::array<JointRating, 4> kQarmRatings{{
    {-170 * kDegree, 170 * kDegree, std::numbers::pi / 2, std::numbers::pi / 3, 10.6, 2.65, 4.4, 1.1},  // Q1 base
    {-85 * kDegree, 85 * kDegree, std::numbers::pi / 2, std::numbers::pi / 3, 21.2, 5.3, 8.8, 2.2},     // Q2 shoulder
    {-95 * kDegree, 75 * kDegree, std::numbers::pi / 2, std::numbers::pi / 3, 10.6, 2.65, 4.4, 1.1},    // Q3 elbow
    {-160 * kDegree, 160 * kDegree, std::numbers::pi / 2, std::numbers::pi / 3, 4.1, 1.0, 2.3, 0.6},    // Q4 wrist
}};
inline constexpr double kQarmMotorTemperatureMaxC = 50.0;
inline constexpr double kQarmPayloadMaxKg = 0.35;  ///< continuous rating [UM]
inline constexpr int kQarmEncoderCountsPerRev = 4096;
inline constexpr double kQarmGravityM_S2 = 9.80665;  ///< Quanser's value, along -z of the base frame

/// One joint's model as Quanser publishes it (config/robots/qarm.yaml, its sources named
/// there): DH row, link mass, centre of mass and inertia in the DH tip frame, friction,
/// actuator. A real arm's robot file stays within stated tolerances of these (hardware_rules.cpp).
struct JointModelValues {
  double dh_a_m, dh_alpha_rad, dh_d_m, theta_offset_rad;
  double mass_kg;
  std::array<double, 3> com_m;
  std::array<double, 3> inertia_kg_m2;
  double viscous_nm_s_per_rad, coulomb_nm;
  double torque_per_current_nm_per_a, reflected_rotor_inertia_kg_m2;
  double armature_resistance_ohm, back_emf_v_s_per_rad;
};

inline constexpr double kQarmBeta = 0.141897054604164;  ///< atan(L3 / L2) [rad]
inline constexpr std::array<JointModelValues, 4> kQarmPublishedModel{{
    // Q1 base
    {.dh_a_m = 0.0,
     .dh_alpha_rad = -std::numbers::pi / 2,
     .dh_d_m = 0.14,
     .theta_offset_rad = 0.0,
     .mass_kg = 0.7906,
     .com_m = {0.0, 0.0399, 0.0003},
     .inertia_kg_m2 = {1.556e-3, 1.489e-3, 9.624e-4},
     .viscous_nm_s_per_rad = 0.2119,
     .coulomb_nm = 0.0838,
     .torque_per_current_nm_per_a = 2.409,
     .reflected_rotor_inertia_kg_m2 = 0.28,
     .armature_resistance_ohm = 2.727,
     .back_emf_v_s_per_rad = 3.820},
    // Q2 shoulder
    {.dh_a_m = 0.35355339059327373,
     .dh_alpha_rad = 0.0,
     .dh_d_m = 0.0,
     .theta_offset_rad = -(std::numbers::pi / 2 - kQarmBeta),
     .mass_kg = 0.4591,
     .com_m = {-0.1071, -0.0154, -0.0001},
     .inertia_kg_m2 = {1.922e-4, 9.541e-3, 9.610e-3},
     .viscous_nm_s_per_rad = 0.0457,
     .coulomb_nm = 0.6701,
     .torque_per_current_nm_per_a = 2.409,
     .reflected_rotor_inertia_kg_m2 = 0.56,
     .armature_resistance_ohm = 1.364,
     .back_emf_v_s_per_rad = 3.820},
    // Q3 elbow
    {.dh_a_m = 0.0,
     .dh_alpha_rad = -std::numbers::pi / 2,
     .dh_d_m = 0.0,
     .theta_offset_rad = -kQarmBeta,
     .mass_kg = 0.269,
     .com_m = {0.0094, 0.0020, 0.1561},
     .inertia_kg_m2 = {2.069e-3, 1.976e-3, 2.679e-4},
     .viscous_nm_s_per_rad = 0.001,
     .coulomb_nm = 0.6156,
     .torque_per_current_nm_per_a = 2.409,
     .reflected_rotor_inertia_kg_m2 = 0.14,
     .armature_resistance_ohm = 2.727,
     .back_emf_v_s_per_rad = 3.820},
    // Q4 wrist (its rotor inertia is not published)
    {.dh_a_m = 0.0,
     .dh_alpha_rad = 0.0,
     .dh_d_m = 0.40,
     .theta_offset_rad = 0.0,
     .mass_kg = 0.257,
     .com_m = {-0.0116, 0.0, -0.0998},
     .inertia_kg_m2 = {1.120e-3, 9.994e-4, 6.528e-4},
     .viscous_nm_s_per_rad = 0.008,
     .coulomb_nm = 0.0275,
     .torque_per_current_nm_per_a = 1.783,
     .reflected_rotor_inertia_kg_m2 = 0.0,
     .armature_resistance_ohm = 5.217,
     .back_emf_v_s_per_rad = 2.491},
}};

/// The ceilings of the safety settings on the real arm, beyond the ratings above.
inline constexpr double kHardwareEncoderJumpMaxRad = 0.1;          ///< 32 cycles at the rated speed
inline constexpr double kHardwareFrozenSensorMotionMaxRad = 0.02;  ///< 16 encoder counts
inline constexpr int kHardwareHalErrorCyclesMax = 5;               ///< 10 ms of stale readings at 500 Hz
inline constexpr int kHardwareOverrunsConsecutiveMax = 10;
inline constexpr int kHardwareOverrunsInWindowMax = 100;  ///< and at most a fifth of window_cycles
/// The narrowest final envelope and the smallest overshoot margin on the real arm, in encoder
/// counts: the error is measured to half a count, and the servo's overshoot is at least a count.
inline constexpr int kHardwareEnvelopeMinCounts = 2;

}  // namespace qarm::config
