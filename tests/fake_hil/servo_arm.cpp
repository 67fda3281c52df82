#include "servo_arm.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "qarm/controller/dynamics.hpp"

namespace qarm::fake_hil {
namespace {

// Position mode's PD: critically damped at this natural frequency on the joint's own inertia
// (the diagonal of M with the reflected rotor inertia, at the initial pose), updated every
// sub-step. Well below the current loop's 1000 rad/s; stiff enough that gravity bends even the
// light wrist (no rotor inertia in the robot file) by less than two counts.
constexpr double kHoldNaturalFrequencyRadS = 150.0;

sim::PlantOptions plant_options() {
  sim::PlantOptions o;
  o.true_model.include_rotor_inertia = true;
  o.nominal_model.include_rotor_inertia = true;
  o.friction = true;
  o.torque_saturation = true;
  // The period is integrated in kSubsteps calls, one RK4 step each: the plant's "substeps 10",
  // with the current loop's torque refreshed at every step.
  o.substeps = 1;
  return o;
}

controller::JointState at_rest(const std::array<double, kJoints>& q) {
  controller::JointState s;
  s.set_zero(kJoints);
  for (int j = 0; j < kJoints; ++j) s.position[j] = q[static_cast<std::size_t>(j)];
  return s;
}

const controller::RobotModel& checked(const controller::RobotModel& model) {
  if (model.joint_count() != kJoints) {
    throw std::invalid_argument(model.source_file + ": the fake QArm needs 4 joints, the robot has " +
                                std::to_string(model.joint_count()));
  }
  for (std::size_t j = 0; j < kJoints; ++j) {
    const auto& a = model.actuators[j];
    if (!(a.torque_per_current_nm_per_a > 0.0) || !(model.limits[j].torque_instantaneous_nm > 0.0) ||
        !(model.limits[j].torque_continuous_nm > 0.0)) {
      throw std::invalid_argument(model.source_file + ": joint " + std::to_string(j + 1) +
                                  " needs a torque constant and torque ratings");
    }
  }
  return model;
}

}  // namespace

ServoArm::ServoArm(const controller::RobotModel& model, const std::array<double, kJoints>& initial)
    : model_(checked(model)), plant_(model_, plant_options(), at_rest(initial)) {
  controller::RigidBodyDynamics dynamics(model_, plant_options().true_model);
  controller::JointMatrix mass;
  if (!dynamics.mass_matrix(at_rest(initial).position, mass)) {
    throw std::invalid_argument(model_.source_file + ": no inertia matrix at the initial pose");
  }
  for (std::size_t j = 0; j < kJoints; ++j) {
    Joint& joint = joints_[j];
    const auto& actuator = model_.actuators[j];
    const auto& limits = model_.limits[j];
    const double inertia = mass(static_cast<int>(j), static_cast<int>(j));
    joint.stiffness_nm_per_rad = inertia * kHoldNaturalFrequencyRadS * kHoldNaturalFrequencyRadS;
    joint.damping_nm_s_per_rad = 2.0 * inertia * kHoldNaturalFrequencyRadS;
    joint.current_limit_a = model_.current_instantaneous_a(static_cast<int>(j));
    joint.velocity_limit_rad_s = limits.velocity_max_rad_s > 0.0 ? limits.velocity_max_rad_s : 1.0;
    // Steady state a i_c^2 tau_th = rise at the continuous current i_c.
    const double continuous_a = limits.torque_continuous_nm / actuator.torque_per_current_nm_per_a;
    joint.heating_c_per_s_a2 = kContinuousRiseC / (kThermalTimeConstantS * continuous_a * continuous_a);
  }
  torque_.setZero(kJoints);
  hold_present_positions();
}

bool ServoArm::has_motor_model(int joint) const noexcept {
  const auto& a = model_.actuators[index(joint)];
  return a.armature_resistance_ohm > 0.0;
}

void ServoArm::hold(Joint& joint, int index) noexcept {
  joint.drive = Drive::Position;
  joint.command = true_position(index);
  joint.setpoint_rad = joint.command;
  joint.setpoint_velocity_rad_s = 0.0;
}

void ServoArm::hold_present_positions() noexcept {
  for (int j = 0; j < kJoints; ++j) hold(joints_[index(j)], j);
}

void ServoArm::set_drive(int joint, Drive drive) noexcept {
  Joint& j = joints_[index(joint)];
  if (j.drive == drive) return;
  if (drive == Drive::Position) {
    hold(j, joint);
  } else {
    j.drive = drive;
    j.command = 0.0;
  }
}

void ServoArm::move_setpoint(Joint& joint, double h) noexcept {
  // Toward the command as fast as the limits allow, braking in time: the speed that still stops
  // at the command, sqrt(2 a |e|), capped at the velocity limit; the speed changes by a h at most.
  const double a = kProfileAccelerationRadS2;
  const double error = joint.command - joint.setpoint_rad;
  if (std::abs(error) <= a * h * h && std::abs(joint.setpoint_velocity_rad_s) <= a * h) {
    joint.setpoint_rad = joint.command;
    joint.setpoint_velocity_rad_s = 0.0;
    return;
  }
  const double wanted =
      std::copysign(std::min(joint.velocity_limit_rad_s, std::sqrt(2.0 * a * std::abs(error))), error);
  joint.setpoint_velocity_rad_s += std::clamp(wanted - joint.setpoint_velocity_rad_s, -a * h, a * h);
  joint.setpoint_rad += joint.setpoint_velocity_rad_s * h;
}

void ServoArm::command(int joint, double value) noexcept {
  Joint& j = joints_[index(joint)];
  j.command = j.drive == Drive::Pwm ? std::clamp(value, -1.0, 1.0) : value;
}

double ServoArm::current_target(int joint) const noexcept {
  const Joint& j = joints_[index(joint)];
  const auto& actuator = model_.actuators[index(joint)];
  const double q = true_position(joint);
  const double dq = true_velocity(joint);
  double target = 0.0;
  switch (j.drive) {
    case Drive::Position:
      target =
          (j.stiffness_nm_per_rad * (j.setpoint_rad - q) + j.damping_nm_s_per_rad * (j.setpoint_velocity_rad_s - dq)) /
          actuator.torque_per_current_nm_per_a;
      break;
    case Drive::Pwm:
      target = (j.command * kSupplyVoltageV - actuator.back_emf_v_s_per_rad * dq) / actuator.armature_resistance_ohm;
      break;
    case Drive::Current: target = j.command; break;
  }
  return std::clamp(target, -j.current_limit_a, j.current_limit_a);
}

bool ServoArm::advance(double period_s) noexcept {
  const double h = period_s / kSubsteps;
  // i' = (target - i) / tau with the target held over the sub-step: i moves by (1 - decay) of
  // the way, and its mean over the sub-step, which the plant holds as torque, by mean_gain.
  const double decay = std::exp(-h / kCurrentLoopTimeConstantS);
  const double mean_gain = 1.0 - (1.0 - decay) * kCurrentLoopTimeConstantS / h;
  const double thermal_decay = std::exp(-h / kThermalTimeConstantS);
  for (int s = 0; s < kSubsteps; ++s) {
    for (int j = 0; j < kJoints; ++j) {
      Joint& joint = joints_[index(j)];
      if (joint.drive == Drive::Position) move_setpoint(joint, h);
      const double target = current_target(j);
      const double start = joint.current_a;
      const double mean = start + (target - start) * mean_gain;
      joint.current_a = target + (start - target) * decay;
      torque_[j] = model_.actuators[index(j)].torque_per_current_nm_per_a * mean;
      // dT/dt = a i^2 - (T - ambient) / tau_th, exact for the sub-step's mean current.
      const double settles_at = kAmbientC + joint.heating_c_per_s_a2 * mean * mean * kThermalTimeConstantS;
      joint.temperature_c = settles_at + (joint.temperature_c - settles_at) * thermal_decay;
    }
    if (!plant_.advance(torque_, h)) return false;
  }
  return true;
}

void ServoArm::sample(ServoSample& out) const noexcept {
  for (int j = 0; j < kJoints; ++j) {
    const std::size_t k = index(j);
    const Joint& joint = joints_[k];
    const auto& actuator = model_.actuators[k];
    const double rad_per_count = 2.0 * std::numbers::pi / actuator.encoder_counts_per_rev;
    const double dq = true_velocity(j);
    out.position_rad[k] = std::round(true_position(j) / rad_per_count) * rad_per_count;
    out.speed_rad_s[k] = std::trunc(dq / kSpeedStepRadS) * kSpeedStepRadS;
    out.current_a[k] = joint.current_a;
    out.temperature_c[k] = joint.temperature_c;
    // PWM mode applies the duty written; the other modes the duty their loop needs, by the
    // motor model (none without one).
    double duty = joint.command;
    if (joint.drive != Drive::Pwm) {
      duty = has_motor_model(j)
                 ? (actuator.armature_resistance_ohm * joint.current_a + actuator.back_emf_v_s_per_rad * dq) /
                       kSupplyVoltageV
                 : 0.0;
    }
    out.pwm_duty[k] = std::clamp(duty, -1.0, 1.0);
  }
}

}  // namespace qarm::fake_hil
