#pragma once
// What the loop runs on, in plain structs it owns: the period (its one home, in nanoseconds),
// the mode, the overrun policy, the supervisor's limits, the stream's limits, the robot, the
// law's parameters and performance, the configured trajectory and the velocity estimator.
// daemon/setup fills them from a validated configuration; nothing here knows the YAML schema.

#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "qarm/controller/enum_names.hpp"
#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/trajectory.hpp"
#include "qarm/controller/velocity_estimator.hpp"
#include "qarm/daemon/loop/motor_heat.hpp"
#include "qarm/daemon/loop/stream_reference.hpp"

namespace qarm::daemon::loop {

using Trajectory = std::vector<controller::JointTrajectory>;

/// What overruns past the policy do: fault (every real device), or are counted and reported
/// only (the simulated arm, whose time a stall pauses: docs/daemon.md).
enum class OverrunAction : std::uint8_t { Fault, Count };
inline constexpr controller::EnumNames<OverrunAction, 2> kOverrunActionNames{
    {{OverrunAction::Fault, "fault"}, {OverrunAction::Count, "count"}}};
constexpr std::string_view to_string(OverrunAction v) noexcept { return controller::name_in(kOverrunActionNames, v); }

/// The graded overrun policy: either count reached is a safe stop (torque off).
struct OverrunPolicy {
  int max_consecutive = 3;  ///< this many overruns in a row
  int max_in_window = 10;   ///< or this many within window_cycles
  int window_cycles = 500;
  OverrunAction action = OverrunAction::Fault;
};

/// The controlled stop: the reference slowed to rest along its path over decelerate_s, held for
/// hold_s, then the torque off; both 0: torque off at once [s].
struct StopSettings {
  double decelerate_s = 0.5;
  double hold_s = 0.5;
};

/// What the loop does once the observer has seen a collision: hold the arm compliantly where it
/// is, or first back it off along the reverse of its motion (docs/safety.md).
enum class CollisionReaction : std::uint8_t { Hold, BackOff };
inline constexpr controller::EnumNames<CollisionReaction, 2> kCollisionReactionNames{
    {{CollisionReaction::Hold, "hold"}, {CollisionReaction::BackOff, "back_off"}}};
constexpr std::string_view to_string(CollisionReaction v) noexcept {
  return controller::name_in(kCollisionReactionNames, v);
}

/// The collision reflex (docs/safety.md): a momentum observer's estimate of the external torque
/// against per-joint thresholds, every cycle the torque is on; past one, the run is abandoned
/// and the arm held by gravity compensation, a spring to where it stood and damping.
struct CollisionSettings {
  bool enabled = false;
  std::array<double, controller::kMaxJoints> threshold_nm{};  ///< |r_i| above this: a collision
  double preset_time_scale = 1.0;                             ///< the thresholds are this much higher until T_p
  double observer_gain_per_s = 50.0;
  int read_delay_cycles = 0;  ///< a reading is this many periods old: the torque it answers is that much older
  CollisionReaction reaction = CollisionReaction::Hold;
  std::array<double, controller::kMaxJoints> stiffness_nm_per_rad{};  ///< the hold's spring
  std::array<double, controller::kMaxJoints> damping_nm_s_per_rad{};  ///< and damping
  double back_off_rad = 0.0;  ///< back_off: this far (joint-space norm) against the motion
  double back_off_s = 0.2;    ///< over this long
};

/// What the supervisor checks every cycle (docs/daemon.md, "Supervisor").
struct SafetySettings {
  double velocity_limit_factor = 1.2;       ///< hard limit = factor x c2 (x the rated speed where c2 = inf)
  double position_margin_rad = 0.0;         ///< the position limits, shrunk by this
  double overshoot_margin_rad = 0.004;      ///< a recovering joint may stand this far beyond its bound [rad]
  double torque_overload_s = 0.1;           ///< the law above the instantaneous rating longer than this: fault
  HeatSettings heat;                        ///< the motor heat model's levels
  bool envelope_fault = true;               ///< |e| >= lambda after T_p: fault
  double encoder_jump_rad = 0.05;           ///< a position step larger than this in one cycle: fault
  double frozen_sensor_motion_rad = 0.003;  ///< motion the velocity implies while the position stays put
  int hal_error_cycles = 1;                 ///< this many failed reads in a row: fault
  double motor_temperature_max_c = 50.0;    ///< a motor hotter than this: fault
  double current_overload_s = 0.1;          ///< |i| above the instantaneous rating longer than this: fault
  double recover_max_rad = 0.05;            ///< a recover brings a joint back from at most this far out
  StopSettings stop;
  CollisionSettings collision;
};

struct LoopSettings {
  std::int64_t period_ns = 2'000'000;  ///< the control period: everyone who needs it reads it here
  bool service = false;                ///< loop.mode service: runs come and go until asked to end
  double duration_s = 0.0;             ///< each run's length; 0: unlimited
  int telemetry_decimation = 1;        ///< every k-th cycle's sample goes to telemetry
  OverrunPolicy overruns;
  SafetySettings safety;
  StreamReference::Limits stream;  ///< its period_s is period_s()
  controller::RobotModel robot;
  /// The law's parameters; their performance is every law's (the supervisor and statistics
  /// use it) and the planned start reads the rest.
  controller::PpcParameters law;
  Trajectory trajectory;  ///< the configured one
  controller::VelocityEstimatorOptions velocity_estimator;

  /// The period [s], from period_ns.
  [[nodiscard]] double period_s() const noexcept { return static_cast<double>(period_ns) / 1e9; }
};

}  // namespace qarm::daemon::loop
