#pragma once
// The QArm over the QFLEX-2-style protocol: a JointHardware on a UsbTransport. Encoder counts
// become radians through the robot file's resolution, torques become currents through its
// torque constants, clamped at the instantaneous ratings. Every refused frame is counted by
// kind and reported to the loop, never used.

#include <array>
#include <cstdint>
#include <string>

#include "qarm/controller/robot_model.hpp"
#include "qarm/hal/joint_hardware.hpp"
#include "qarm/hal/qflex_protocol.hpp"
#include "qarm/hal/usb_transport.hpp"

namespace qarm::hal {

struct QflexDriverOptions {
  int transfer_timeout_ms = 1;     ///< per transfer, in the cycle
  int handshake_timeout_ms = 100;  ///< per transfer, while connecting
  std::string expected_serial;     ///< empty: any
};

struct QflexDriverCounters {
  std::array<long, qflex::kDecodeErrorCount> decode_errors{};  ///< by DecodeError
  long frames = 0;                                             ///< valid STATE frames
  long timeouts = 0;
  long disconnects = 0;
  long stalls = 0;
  long transfer_errors = 0;
  long device_faults = 0;  ///< valid frames with a fault bit set
  long handshakes = 0;

  [[nodiscard]] long decode_error(qflex::DecodeError e) const { return decode_errors[static_cast<std::size_t>(e)]; }
};

class QflexDriver final : public JointHardware {
 public:
  /// `transport` and `robot` must outlive the driver.
  QflexDriver(UsbTransport& transport, const controller::RobotModel& robot, QflexDriverOptions options = {});

  /// Opens the device, shakes hands (version, joint count, encoder resolution and serial
  /// checked against the robot file and options), clears stale latches with a torque-off
  /// command and reads the first state. Torque stays off until enable(). Throws
  /// std::runtime_error naming what failed. Not real-time safe.
  void connect();
  /// connect() after a disconnection; false (and the reason in last_error()) if it failed.
  /// Not real-time safe.
  bool reconnect() noexcept;

  [[nodiscard]] int joint_count() const noexcept override { return robot_.joint_count(); }
  /// The device's latest STATE: position [rad], velocity [rad/s]. Real-time safe.
  HalStatus read(controller::JointState& state) noexcept override;
  /// Torques [N m] as currents, mode current while enabled, else a torque-off command.
  /// Real-time safe.
  HalStatus write(const controller::JointVector& torque) noexcept override;
  /// Lets the next command carry torque; real-time safe.
  HalStatus enable() noexcept override;
  /// Sends a torque-off command at once; real-time safe.
  HalStatus disable() noexcept override;
  [[nodiscard]] bool enabled() const noexcept override { return enabled_; }
  /// The latest STATE's currents and temperatures.
  bool read_actuators(ActuatorReadings& out) const noexcept override;
  [[nodiscard]] std::string identity() const override;
  /// reconnect(): a new handshake, which also clears the device's latches.
  std::string recover() override { return reconnect() ? std::string() : last_error_; }

  [[nodiscard]] bool connected() const noexcept { return connected_; }
  [[nodiscard]] const qflex::HelloReply& device() const noexcept { return device_; }
  [[nodiscard]] const qflex::State& last_state() const noexcept { return state_; }
  [[nodiscard]] const QflexDriverCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const std::string& last_error() const noexcept { return last_error_; }

 private:
  HalStatus send_command(qflex::Mode mode, std::uint8_t flags, const controller::JointVector* torque) noexcept;
  HalStatus receive_state(int timeout_ms) noexcept;
  HalStatus transfer_failed(TransferStatus status) noexcept;

  UsbTransport& transport_;
  const controller::RobotModel& robot_;
  QflexDriverOptions options_;
  QflexDriverCounters counters_;
  qflex::HelloReply device_;
  qflex::State state_;
  qflex::Command command_;
  qflex::FrameBuffer buffer_{};
  std::array<double, qflex::kMaxJoints> rad_per_count_{};
  std::uint16_t sequence_ = 0;
  std::uint16_t last_state_sequence_ = 0;
  bool have_state_ = false;
  bool enabled_ = false;
  bool connected_ = false;
  std::string last_error_;
};

}  // namespace qarm::hal
