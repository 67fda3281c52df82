#pragma once
// A stock QArm through Quanser's HIL SDK (board type `qarm_usb`): a JointHardware on a loaded
// HilLibrary. Each cycle is one hil_read (positions, speeds, temperatures on "other" channels,
// currents on analog ones) and one hil_write_other of the joints' drive: PWM duty through the
// robot file's motor model, or current through its torque constants. Torque off writes zero
// drive, then the last positions as position commands, then the safe options (the servos'
// position mode): the arm has no brakes, and in position mode its servos hold it.

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

#include "qarm/controller/robot_model.hpp"
#include "qarm/hal/hil_library.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace qarm::hal {

enum class HilDrive : std::uint8_t { Pwm, Current };

inline constexpr int kHilJoints = 4;
using HilChannels = std::array<hil::t_uint32, kHilJoints>;

struct HilDriverOptions {
  std::string board_type = "qarm_usb";
  std::string board_identifier = "0";
  HilDrive drive = HilDrive::Pwm;
  std::string drive_options;  ///< card-specific options that put the joints in the drive's mode
  std::string safe_options;   ///< ... and in the mode torque off leaves them in
  double supply_voltage_v = 12.0;
  HilChannels position_channels{1000, 1001, 1002, 1003};          ///< other, read, rad
  HilChannels speed_channels{3000, 3001, 3002, 3003};             ///< other, read, rad/s
  HilChannels current_channels{5, 6, 7, 8};                       ///< analog, read, A
  HilChannels temperature_channels{10000, 10001, 10002, 10003};   ///< other, read, C
  HilChannels drive_channels{11000, 11001, 11002, 11003};         ///< other, write: duty or A
  HilChannels position_command_channels{1000, 1001, 1002, 1003};  ///< other, write, rad
};

struct HilDriverCounters {
  long reads = 0;
  long writes = 0;
  long timeouts = 0;
  long disconnects = 0;
  long device_faults = 0;
  long bad_readings = 0;  ///< a read that returned a non-finite value
  long opens = 0;
};

/// The HalStatus of a failed call's result: QERR_TIMED_OUT a timeout; a board not found, a
/// handle no longer valid, a connection shut down, reset, aborted or not connected, or no such
/// device: disconnected; any other error a device fault. Real-time safe.
HalStatus hil_error_status(hil::t_error result) noexcept;

class HilDriver final : public JointHardware {
 public:
  /// `library` and `robot` must outlive the driver; the robot must have kHilJoints joints and,
  /// for PWM drive, a motor model on every joint. Throws std::invalid_argument otherwise.
  HilDriver(const HilLibrary& library, const controller::RobotModel& robot, HilDriverOptions options);
  ~HilDriver() override;
  HilDriver(const HilDriver&) = delete;
  HilDriver& operator=(const HilDriver&) = delete;

  /// hil_open and a first read; torque stays off, the joints' mode untouched. Throws
  /// std::runtime_error with the SDK's message. Not real-time safe.
  void connect();

  [[nodiscard]] int joint_count() const noexcept override { return kHilJoints; }
  HalStatus read(controller::JointState& state) noexcept override;
  HalStatus write(const controller::JointVector& torque) noexcept override;
  /// Zero drive, then the drive options: the next write carries torque.
  HalStatus enable() noexcept override;
  /// Zero drive, the last positions as position commands, then the safe options.
  HalStatus disable() noexcept override;
  [[nodiscard]] bool enabled() const noexcept override { return enabled_; }
  bool read_actuators(ActuatorReadings& out) const noexcept override;
  /// Closes the board and opens it again, torque off.
  std::string recover() override;
  [[nodiscard]] std::string describe_last_error() const override;
  [[nodiscard]] std::string identity() const override;

  /// The drive value (duty or A) for `torque` [N m] on `joint` at speed `speed` [rad/s]: the
  /// torque clamped at the instantaneous rating, then PWM: (R tau / k_t + k_e dq) / V_supply
  /// clamped to [-1, 1]; current: tau / k_t. Real-time safe.
  [[nodiscard]] double drive_value(int joint, double torque, double speed) const noexcept;

  [[nodiscard]] const HilDriverCounters& counters() const noexcept { return counters_; }

 private:
  HalStatus failed(hil::t_error result) noexcept;
  HalStatus write_zero_drive() noexcept;

  const HilLibrary& library_;
  const HilFunctions& api_;
  const controller::RobotModel& robot_;
  HilDriverOptions options_;
  hil::t_card card_ = nullptr;
  bool enabled_ = false;
  HilDriverCounters counters_;
  std::atomic<hil::t_error> last_error_{0};  ///< written by the loop, read by the log's thread
  std::array<hil::t_uint32, 3 * kHilJoints> other_read_channels_{};
  std::array<double, 3 * kHilJoints> other_values_{};
  std::array<double, kHilJoints> analog_values_{};
  std::array<double, kHilJoints> drive_{};
  std::array<double, kHilJoints> last_position_{};
  std::array<double, kHilJoints> last_speed_{};
  ActuatorReadings actuators_;
  bool have_reading_ = false;
};

}  // namespace qarm::hal
