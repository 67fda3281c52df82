#pragma once
// The loop's only way to the hardware: a non-virtual wrapper that times each call on
// CLOCK_MONOTONIC, so HAL I/O time is measured the same way for every backend.

#include <cstdint>

#include "qarm/hal/joint_hardware.hpp"

namespace qarm::hal {

class TimedHardware {
 public:
  explicit TimedHardware(JointHardware& hardware) noexcept : hardware_(hardware) {}

  [[nodiscard]] int joint_count() const noexcept { return hardware_.joint_count(); }
  /// As JointHardware::read; the call's duration goes to last_read_ns(). Real-time safe.
  HalStatus read(controller::JointState& state) noexcept;
  /// As JointHardware::write; the call's duration goes to last_write_ns(). Real-time safe.
  HalStatus write(const controller::JointVector& torque) noexcept;
  HalStatus enable() noexcept { return hardware_.enable(); }
  HalStatus disable() noexcept { return hardware_.disable(); }
  [[nodiscard]] bool enabled() const noexcept { return hardware_.enabled(); }
  bool read_actuators(ActuatorReadings& out) const noexcept { return hardware_.read_actuators(out); }

  [[nodiscard]] std::int64_t last_read_ns() const noexcept { return last_read_ns_; }
  [[nodiscard]] std::int64_t last_write_ns() const noexcept { return last_write_ns_; }

 private:
  JointHardware& hardware_;
  std::int64_t last_read_ns_ = 0;
  std::int64_t last_write_ns_ = 0;
};

}  // namespace qarm::hal
