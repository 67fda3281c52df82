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

/// The ceilings of the safety settings on the real arm, beyond the ratings above.
inline constexpr double kHardwareEncoderJumpMaxRad = 0.1;          ///< 32 cycles at the rated speed
inline constexpr double kHardwareFrozenSensorMotionMaxRad = 0.02;  ///< 16 encoder counts
inline constexpr int kHardwareHalErrorCyclesMax = 5;               ///< 10 ms of stale readings at 500 Hz
inline constexpr int kHardwareOverrunsConsecutiveMax = 10;
inline constexpr int kHardwareOverrunsInWindowMax = 100;  ///< and at most a fifth of window_cycles

}  // namespace qarm::config
