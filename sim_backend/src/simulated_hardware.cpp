#include "qarm/sim_backend/simulated_hardware.hpp"

namespace qarm::sim {

SimulatedJointHardware::SimulatedJointHardware(SimulatedPlant& plant) : plant_(plant) {
  held_.setZero(plant.joint_count());
}

hal::HalStatus SimulatedJointHardware::read(controller::JointState& state) noexcept {
  plant_.measure(state);
  return hal::HalStatus::Ok;
}

hal::HalStatus SimulatedJointHardware::write(const controller::JointVector& torque) noexcept {
  if (torque.size() != held_.size()) return hal::HalStatus::BadFrame;
  if (enabled_) held_ = torque;
  return hal::HalStatus::Ok;
}

hal::HalStatus SimulatedJointHardware::enable() noexcept {
  enabled_ = true;
  return hal::HalStatus::Ok;
}

hal::HalStatus SimulatedJointHardware::disable() noexcept {
  enabled_ = false;
  held_.setZero();
  return hal::HalStatus::Ok;
}

bool SimulatedJointHardware::advance(double period_s) noexcept { return plant_.advance(held_, period_s); }

}  // namespace qarm::sim
