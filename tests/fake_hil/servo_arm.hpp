#pragma once
// The QArm's Dynamixel servos on the simulated plant, as the fake board drives them. Each joint is
// in one drive: position (the servo's own stiff PD loop on a setpoint that moves to the command
// within the robot file's velocity limit, as the servo's profile does), PWM (duty of the 12 V supply through
// the robot file's motor model V = R i + k_e dq) or current. All three set the target of a
// first-order current loop (1 ms), clamped at the joint's instantaneous rating; the joint torque
// is k_t i. Each period is integrated in sub-steps: the loop exactly, the plant by one RK4 step.
// The servo senses the plant's true state; what it reports is quantised as a servo reports it.

#include <array>
#include <numbers>

#include "fake_hil_control.hpp"
#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/types.hpp"
#include "qarm/sim_backend/plant.hpp"

namespace qarm::fake_hil {

enum class Drive { Position, Pwm, Current };

/// What the board reports of each joint, as of one instant.
struct ServoSample {
  std::array<double, kJoints> position_rad{};  ///< quantised to the encoder's counts
  std::array<double, kJoints> speed_rad_s{};   ///< in steps of 0.229 rev/min, toward zero
  std::array<double, kJoints> current_a{};
  std::array<double, kJoints> temperature_c{};
  std::array<double, kJoints> pwm_duty{};  ///< signed fraction of the supply applied
};

class ServoArm {
 public:
  static constexpr double kSupplyVoltageV = 12.0;
  static constexpr double kCurrentLoopTimeConstantS = 1e-3;
  static constexpr double kThermalTimeConstantS = 600.0;
  static constexpr double kAmbientC = 25.0;
  /// A joint held at its continuous current settles this far above ambient.
  static constexpr double kContinuousRiseC = 20.0;
  static constexpr double kSpeedStepRadS = 0.229 * 2.0 * std::numbers::pi / 60.0;
  static constexpr int kSubsteps = 10;
  /// Position mode's profile acceleration: within every joint's rating against gravity.
  static constexpr double kProfileAccelerationRadS2 = 10.0;

  /// `model` (kJoints joints, each with a torque constant) at rest at `initial` [rad], every
  /// joint in position mode holding it; throws std::invalid_argument otherwise. Not real-time safe.
  ServoArm(const controller::RobotModel& model, const std::array<double, kJoints>& initial);
  ServoArm(const ServoArm&) = delete;
  ServoArm& operator=(const ServoArm&) = delete;

  /// Every joint to position mode, holding where it is; real-time safe.
  void hold_present_positions() noexcept;
  /// `joint` to `drive`; entering a drive resets its command (position: the present position,
  /// duty and current: zero). Real-time safe.
  void set_drive(int joint, Drive drive) noexcept;
  /// The command of `joint`'s present drive, held until the next: position [rad], duty
  /// (clamped to [-1, 1]) or current [A]. Real-time safe.
  void command(int joint, double value) noexcept;
  /// Integrates `period_s` with the commands held; real-time safe. False if the plant failed.
  bool advance(double period_s) noexcept;
  /// The servos' report of the present instant; real-time safe.
  void sample(ServoSample& out) const noexcept;

  [[nodiscard]] Drive drive(int joint) const noexcept { return joints_[index(joint)].drive; }
  /// Whether the robot file gives `joint` a motor model (PWM drive needs it).
  [[nodiscard]] bool has_motor_model(int joint) const noexcept;
  [[nodiscard]] double true_position(int joint) const noexcept { return plant_.true_state().position[joint]; }
  [[nodiscard]] double true_velocity(int joint) const noexcept { return plant_.true_state().velocity[joint]; }
  [[nodiscard]] double current_a(int joint) const noexcept { return joints_[index(joint)].current_a; }

 private:
  struct Joint {
    Drive drive = Drive::Position;
    double command = 0.0;
    double setpoint_rad = 0.0;  ///< position mode: the profile's way to the command
    double setpoint_velocity_rad_s = 0.0;
    double velocity_limit_rad_s = 0.0;
    double current_a = 0.0;
    double temperature_c = kAmbientC;
    double stiffness_nm_per_rad = 0.0;  ///< position mode's PD
    double damping_nm_s_per_rad = 0.0;
    double current_limit_a = 0.0;     ///< torque_instantaneous / k_t
    double heating_c_per_s_a2 = 0.0;  ///< a of dT/dt = a i^2 - (T - ambient) / tau_th
  };

  static std::size_t index(int joint) noexcept { return static_cast<std::size_t>(joint); }
  [[nodiscard]] double current_target(int joint) const noexcept;
  void hold(Joint& joint, int index) noexcept;
  static void move_setpoint(Joint& joint, double h) noexcept;

  controller::RobotModel model_;
  sim::SimulatedPlant plant_;
  std::array<Joint, kJoints> joints_{};
  controller::JointVector torque_;
};

}  // namespace qarm::fake_hil
