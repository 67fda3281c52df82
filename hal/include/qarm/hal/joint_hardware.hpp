#pragma once
// The hardware seam: read joint state, write torques, enable and disable. The simulated plant,
// the USB driver and test doubles are implementations; the loop calls them through here.

#include <cstdint>
#include <string>
#include <string_view>

#include "qarm/controller/types.hpp"

namespace qarm::hal {

enum class HalStatus : std::uint8_t {
  Ok,
  Timeout,       ///< no answer within the transfer timeout
  Disconnected,  ///< the device is gone
  DeviceFault,   ///< the device reports a fault (over-current, e-stop, watchdog, ...)
  BadFrame,      ///< a malformed answer was received and discarded
};

std::string_view to_string(HalStatus status) noexcept;

/// What a device reports of its motors besides the joint state, from the latest read.
struct ActuatorReadings {
  controller::JointVector current_a;      ///< motor current [A], signed
  controller::JointVector temperature_c;  ///< motor temperature [C]
};

class JointHardware {
 public:
  JointHardware() = default;
  virtual ~JointHardware() = default;
  JointHardware(const JointHardware&) = delete;
  JointHardware& operator=(const JointHardware&) = delete;
  JointHardware(JointHardware&&) = delete;
  JointHardware& operator=(JointHardware&&) = delete;

  [[nodiscard]] virtual int joint_count() const noexcept = 0;
  /// Latest joint state in encoder coordinates, position [rad], velocity [rad/s]; real-time safe.
  virtual HalStatus read(controller::JointState& state) noexcept = 0;
  /// Joint torques [N m] to hold until the next write; ignored while disabled. Real-time safe.
  virtual HalStatus write(const controller::JointVector& torque) noexcept = 0;
  /// Allows torque; real-time safe.
  virtual HalStatus enable() noexcept = 0;
  /// Removes torque at once; real-time safe.
  virtual HalStatus disable() noexcept = 0;
  [[nodiscard]] virtual bool enabled() const noexcept = 0;
  /// The motors' currents and temperatures from the latest read, sized to joint_count();
  /// false when the device reports none (the simulated plant). Real-time safe.
  virtual bool read_actuators(ActuatorReadings& /*out*/) const noexcept { return false; }
  /// What went wrong in the latest failed call, as the device or its library says it (the HIL
  /// SDK's own message); empty when it says nothing more than the HalStatus. Not real-time
  /// safe: for the log, after the loop has reported the fault.
  [[nodiscard]] virtual std::string describe_last_error() const { return {}; }
  /// Who the device says it is, for `qarmd --check-hardware` and the log. Not real-time safe.
  [[nodiscard]] virtual std::string identity() const { return {}; }
  /// Re-establishes the device after a fault, torque off (the USB driver shakes hands again);
  /// empty on success, else why it failed. Not real-time safe: called from another thread
  /// while the loop leaves the hardware alone (qarmctl clear-fault).
  virtual std::string recover() { return {}; }
};

}  // namespace qarm::hal
