#pragma once
// Each motor's heat, as servo drives protect it: a normalised I^2t model (docs/daemon.md,
// "Motor heat"). theta_i = 1 is the winding at its limit, the steady state of the continuous
// current; theta follows (i / i_continuous)^2 with the heating time constant while it rises and
// the (longer) cooling one while it falls:
//   d theta / dt = ((i / i_c)^2 - theta) / tau,  tau = tau_heat if (i / i_c)^2 > theta else tau_cool.
// The modelled winding temperature is T_ambient + theta (T_limit - T_ambient). Real-time safe
// once built: no allocation, no locks.

#include <limits>

#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/types.hpp"
#include "qarm/daemon/telemetry/reason.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace qarm::daemon::loop {

/// The model's levels, as fractions of the limit (1 = at the limit) and the temperatures it maps onto.
struct HeatSettings {
  double warning = 0.9;  ///< a warning when a motor reaches this
  /// A fault (torque off) if, slowed and holding, it still reaches this; infinity: never.
  double fault = std::numeric_limits<double>::infinity();
  double initial = 0.5;     ///< what a fresh start assumes of a motor it has not seen
  double ambient_c = 25.0;  ///< the room
  double limit_c = 50.0;    ///< the temperature theta = 1 stands for (safety.motor_temperature_max_c)
};

class MotorHeat {
 public:
  /// What one step found: the first level crossed upwards (None: nothing new).
  enum class Level : std::uint8_t { None, Warning, Limit, Fault };
  struct Crossing {
    Level level = Level::None;
    int joint = -1;
    double load = 0.0;   ///< theta of that joint
    double limit = 0.0;  ///< the level it crossed
  };

  MotorHeat(const HeatSettings& settings, const controller::RobotModel& robot, double period_s);

  /// Starts from settings.initial, or warmer where a motor reports a higher temperature.
  void start(const hal::ActuatorReadings* measured) noexcept;
  /// One period with each motor's current [A] (measured, or commanded torque / k_t).
  Crossing step(const controller::JointVector& current_a) noexcept;
  /// One period with the current each torque [N m] needs.
  Crossing step_torque(const controller::JointVector& torque_nm) noexcept;

  [[nodiscard]] double load(int joint) const noexcept { return theta_[joint]; }
  [[nodiscard]] const controller::JointVector& loads() const noexcept { return theta_; }
  [[nodiscard]] double temperature_c(int joint) const noexcept;
  /// The highest load and its joint; -1 when there are no joints.
  [[nodiscard]] int hottest() const noexcept;
  [[nodiscard]] const HeatSettings& settings() const noexcept { return settings_; }

 private:
  HeatSettings settings_;
  int n_;
  controller::JointVector theta_, current_continuous_a_, torque_per_current_, heat_rate_, cool_rate_;
  controller::JointVector scratch_;
  controller::JointVector warned_;  ///< 1 while a joint stays above the warning's re-arm level
};

}  // namespace qarm::daemon::loop
