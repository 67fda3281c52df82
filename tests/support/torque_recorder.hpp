#pragma once
// A JointHardware for tests that passes another through and keeps what was written to it.

#include <cmath>

#include "qarm/hal/joint_hardware.hpp"

namespace qarm::test {

class TorqueRecorder final : public hal::JointHardware {
 public:
  explicit TorqueRecorder(hal::JointHardware& inner) : inner_(inner) {}
  [[nodiscard]] int joint_count() const noexcept override { return inner_.joint_count(); }
  hal::HalStatus read(controller::JointState& state) noexcept override { return inner_.read(state); }
  hal::HalStatus write(const controller::JointVector& torque) noexcept override {
    ++writes;
    if (!torque.allFinite()) ++non_finite;
    last = torque;
    return inner_.write(torque);
  }
  hal::HalStatus enable() noexcept override { return inner_.enable(); }
  hal::HalStatus disable() noexcept override { return inner_.disable(); }
  [[nodiscard]] bool enabled() const noexcept override { return inner_.enabled(); }

  long writes = 0;
  long non_finite = 0;
  controller::JointVector last;  ///< the last torque written [N m]

 private:
  hal::JointHardware& inner_;
};

}  // namespace qarm::test
