#pragma once
// A JointHardware for tests: passes another hardware through and, from a given cycle on,
// corrupts what it reports or does, and records every torque the loop wrote.

#include <limits>

#include "qarm/hal/joint_hardware.hpp"

namespace qarm::test {

enum class InjectedFault {
  None,
  NanReading,      ///< the joint's position reads NaN
  EncoderJump,     ///< the joint's position jumps by `size` and stays offset
  FrozenSensor,    ///< the whole reading stops changing
  PositionOffset,  ///< the joint reads `size` off from then on (the tracking error grows by it)
  VelocityOffset,  ///< the joint's velocity reads `size` off from then on
  WeakActuator,    ///< the joint's actuator gives only `size` times the torque written
  ReadTimeout,     ///< every read times out
  DeviceFault,     ///< every read reports a device fault (e-stop, watchdog, a joint's status)
};

class FaultInjectingHardware final : public hal::JointHardware {
 public:
  /// `from_cycle`: the first control cycle (0-based, the start-up read excluded) affected.
  FaultInjectingHardware(hal::JointHardware& inner, InjectedFault fault, long from_cycle, int joint, double size)
      : inner_(inner), fault_(fault), from_cycle_(from_cycle), joint_(joint), size_(size) {}

  [[nodiscard]] int joint_count() const noexcept override { return inner_.joint_count(); }

  hal::HalStatus read(controller::JointState& state) noexcept override {
    const long cycle = reads_++ - 1;  // read 0 is the start-up read
    const hal::HalStatus status = inner_.read(state);
    if (cycle < from_cycle_ || fault_ == InjectedFault::None) return status;
    switch (fault_) {
      case InjectedFault::NanReading: state.position[joint_] = std::numeric_limits<double>::quiet_NaN(); break;
      case InjectedFault::EncoderJump:
      case InjectedFault::PositionOffset: state.position[joint_] += size_; break;
      case InjectedFault::VelocityOffset: state.velocity[joint_] += size_; break;
      case InjectedFault::FrozenSensor:
        if (cycle == from_cycle_) frozen_ = state;
        state = frozen_;
        break;
      case InjectedFault::ReadTimeout: return hal::HalStatus::Timeout;
      case InjectedFault::DeviceFault: return hal::HalStatus::DeviceFault;
      case InjectedFault::WeakActuator:
      case InjectedFault::None: break;
    }
    return status;
  }

  hal::HalStatus write(const controller::JointVector& torque) noexcept override {
    const long cycle = reads_ - 2;
    ++writes_;
    last_written_ = torque;
    if (torque.cwiseAbs().maxCoeff() > 0.0) last_nonzero_write_cycle_ = cycle;
    if (fault_ == InjectedFault::WeakActuator && cycle >= from_cycle_) {
      weakened_ = torque;
      weakened_[joint_] *= size_;
      return inner_.write(weakened_);
    }
    return inner_.write(torque);
  }

  hal::HalStatus enable() noexcept override {
    ++enable_calls_;
    enabled_ = true;
    return inner_.enable();
  }
  hal::HalStatus disable() noexcept override {
    enabled_ = false;
    return inner_.disable();
  }
  /// What the loop last commanded (kept here, so it can be asked after the run).
  [[nodiscard]] bool enabled() const noexcept override { return enabled_; }

  /// The cycle of the last write with any non-zero torque (-1: none).
  [[nodiscard]] long last_nonzero_write_cycle() const noexcept { return last_nonzero_write_cycle_; }
  [[nodiscard]] const controller::JointVector& last_written() const noexcept { return last_written_; }
  [[nodiscard]] long writes() const noexcept { return writes_; }
  [[nodiscard]] long enable_calls() const noexcept { return enable_calls_; }

 private:
  hal::JointHardware& inner_;
  InjectedFault fault_;
  long from_cycle_;
  int joint_;
  double size_;
  long reads_ = 0;
  long writes_ = 0;
  long enable_calls_ = 0;
  bool enabled_ = false;
  long last_nonzero_write_cycle_ = -1;
  controller::JointState frozen_;
  controller::JointVector last_written_, weakened_;
};

}  // namespace qarm::test
