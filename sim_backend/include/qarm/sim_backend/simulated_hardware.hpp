#pragma once
// The simulated plant behind the hardware seam. The caller owns time: advance(period) moves the
// plant on with the torque last written, so a virtual clock can run it faster than real time.

#include "qarm/hal/joint_hardware.hpp"
#include "qarm/sim_backend/plant.hpp"

namespace qarm::sim {

class SimulatedJointHardware final : public hal::JointHardware {
 public:
  explicit SimulatedJointHardware(SimulatedPlant& plant);

  [[nodiscard]] int joint_count() const noexcept override { return plant_.joint_count(); }
  hal::HalStatus read(controller::JointState& state) noexcept override;
  hal::HalStatus write(const controller::JointVector& torque) noexcept override;
  hal::HalStatus enable() noexcept override;
  hal::HalStatus disable() noexcept override;
  [[nodiscard]] bool enabled() const noexcept override { return enabled_; }

  /// Integrates the plant over `period_s` with the held torque (zero while disabled);
  /// real-time safe. Returns false if the plant could not be integrated.
  bool advance(double period_s) noexcept;
  /// The torque the plant is holding [N m], before actuator saturation.
  [[nodiscard]] const controller::JointVector& held_torque() const noexcept { return held_; }
  [[nodiscard]] SimulatedPlant& plant() noexcept { return plant_; }

 private:
  SimulatedPlant& plant_;
  controller::JointVector held_;
  bool enabled_ = false;
};

}  // namespace qarm::sim
