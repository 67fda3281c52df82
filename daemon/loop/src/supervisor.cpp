#include "qarm/daemon/loop/supervisor.hpp"

#include <algorithm>
#include <cmath>

namespace qarm::daemon::loop {

std::string_view to_string(SupervisorState state) noexcept {
  switch (state) {
    case SupervisorState::Initialising: return "initialising";
    case SupervisorState::Ready: return "ready";
    case SupervisorState::Running: return "running";
    case SupervisorState::Stopping: return "stopping";
    case SupervisorState::Holding: return "holding";
    case SupervisorState::Fault: return "fault";
    case SupervisorState::Reflex: return "reflex";
  }
  return "unknown";
}

Supervisor::Supervisor(const SafetySettings& safety, const controller::RobotModel& robot,
                       const controller::PerformanceSpec& performance, double period_s)
    : safety_(safety), performance_(performance), period_s_(period_s), n_(robot.joint_count()) {
  for (controller::JointVector* v :
       {&position_min_, &position_max_, &velocity_limit_, &start_velocity_limit_, &torque_instantaneous_,
        &current_instantaneous_a_, &previous_position_, &frozen_motion_, &overload_s_, &current_overload_s_,
        &recovery_min_, &recovery_max_}) {
    v->setZero(n_);
  }
  for (int i = 0; i < n_; ++i) {
    const auto& lim = robot.limits[static_cast<std::size_t>(i)];
    const double c2 = performance.joints[static_cast<std::size_t>(i)].velocity_bound_rad_s;
    position_min_[i] = lim.position_min_rad + safety.position_margin_rad;
    position_max_[i] = lim.position_max_rad - safety.position_margin_rad;
    // Where the law bounds the velocity, the hard limit sits a margin above its bound; where
    // it does not, a margin above the robot's rated speed.
    const double base = std::isfinite(c2) ? c2 : lim.velocity_max_rad_s;
    velocity_limit_[i] = safety.velocity_limit_factor * base;
    start_velocity_limit_[i] = std::isfinite(c2) ? c2 : velocity_limit_[i];
    torque_instantaneous_[i] = lim.torque_instantaneous_nm;
    current_instantaneous_a_[i] = robot.current_instantaneous_a(i);
  }
}

double Supervisor::hard_velocity_limit(int joint) const noexcept { return velocity_limit_[joint]; }

telemetry::Finding Supervisor::begin_recovery(const controller::JointState& state, double max_outside_rad) noexcept {
  bool outside = false;
  for (int i = 0; i < n_; ++i) {
    const double q = state.position[i];
    if (!std::isfinite(q)) return telemetry::Finding::of(telemetry::Reason::NonFiniteState, i, q, 0.0);
    const double out =
        q < position_min_[i] ? position_min_[i] - q : (q > position_max_[i] ? q - position_max_[i] : 0.0);
    if (out > max_outside_rad) {
      return telemetry::Finding::of(telemetry::Reason::RecoverTooFar, i, q,
                                    q < position_min_[i] ? position_min_[i] : position_max_[i]);
    }
    outside = outside || out > 0.0;
  }
  const double slack = safety_.overshoot_margin_rad;
  for (int i = 0; i < n_; ++i) {
    recovery_min_[i] = std::min(position_min_[i], state.position[i] - slack);
    recovery_max_[i] = std::max(position_max_[i], state.position[i] + slack);
  }
  recovering_ = outside;
  return telemetry::Finding::pass();
}

telemetry::Finding Supervisor::check_start(const controller::JointState& state) noexcept {
  // The per-cycle checks start from this reading whatever it is: a loop that only observes the
  // findings goes on after a bad one, and must not judge the next against a stale position.
  previous_position_ = state.position;
  frozen_motion_.setZero();
  overload_s_.setZero();
  current_overload_s_.setZero();
  first_reading_ = true;
  for (int i = 0; i < n_; ++i) {
    const double q = state.position[i];
    const double dq = state.velocity[i];
    if (!std::isfinite(q) || !std::isfinite(dq))
      return telemetry::Finding::of(telemetry::Reason::NonFiniteState, i, q, 0.0);
    if (q < lower(i)) return telemetry::Finding::of(telemetry::Reason::PositionLimit, i, q, lower(i));
    if (q > upper(i)) return telemetry::Finding::of(telemetry::Reason::PositionLimit, i, q, upper(i));
    if (!(std::abs(dq) < start_velocity_limit_[i])) {
      return telemetry::Finding::of(telemetry::Reason::StartVelocity, i, dq, start_velocity_limit_[i]);
    }
  }
  return telemetry::Finding::pass();
}

telemetry::Finding Supervisor::check_reading(double t_s, const controller::JointState& state,
                                             const controller::ReferenceSample& reference, bool envelope) noexcept {
  const bool after_tp = envelope && t_s >= performance_.preset_time_s - 1e-9;
  telemetry::Finding verdict = telemetry::Finding::pass();
  for (int i = 0; i < n_ && verdict.ok(); ++i) {
    const double q = state.position[i];
    const double dq = state.velocity[i];
    const double step = std::abs(q - previous_position_[i]);
    // A reading that did not move while its own velocity says it should have: the sensor
    // (or the link to it) has stopped updating. The velocity is integrated with its sign:
    // a joint dithering inside one encoder count implies no net motion.
    frozen_motion_[i] = step == 0.0 && !first_reading_ ? frozen_motion_[i] + dq * period_s_ : 0.0;
    if (!std::isfinite(q) || !std::isfinite(dq)) {
      verdict = telemetry::Finding::of(telemetry::Reason::NonFiniteState, i, q, 0.0);
    } else if (step > safety_.encoder_jump_rad) {
      verdict = telemetry::Finding::of(telemetry::Reason::EncoderJump, i, step, safety_.encoder_jump_rad);
    } else if (q < lower(i) || q > upper(i)) {
      verdict = telemetry::Finding::of(telemetry::Reason::PositionLimit, i, q, q < lower(i) ? lower(i) : upper(i));
    } else if (!(std::abs(dq) < velocity_limit_[i])) {
      verdict = telemetry::Finding::of(telemetry::Reason::VelocityLimit, i, dq, velocity_limit_[i]);
    } else if (std::abs(frozen_motion_[i]) >= safety_.frozen_sensor_motion_rad) {
      verdict = telemetry::Finding::of(telemetry::Reason::FrozenSensor, i, std::abs(frozen_motion_[i]),
                                       safety_.frozen_sensor_motion_rad);
    } else if (safety_.envelope_fault && after_tp) {
      const double lambda = performance_.envelope(i, t_s);
      const double error = std::abs(reference.position[i] - q);
      if (!(error < lambda)) verdict = telemetry::Finding::of(telemetry::Reason::EnvelopeExit, i, error, lambda);
    }
  }
  if (recovering_) {
    // A joint coming back inside its limits: its outer bound follows it in, never out.
    const double slack = safety_.overshoot_margin_rad;
    for (int i = 0; i < n_; ++i) {
      const double q = state.position[i];
      if (!std::isfinite(q)) continue;
      recovery_min_[i] = std::max(recovery_min_[i], q - slack);
      recovery_max_[i] = std::min(recovery_max_[i], q + slack);
    }
  }
  previous_position_ = state.position;
  first_reading_ = false;
  return verdict;
}

telemetry::Finding Supervisor::check_velocity(const controller::JointState& state) const noexcept {
  for (int i = 0; i < n_; ++i) {
    if (!(std::abs(state.velocity[i]) < velocity_limit_[i])) {
      return telemetry::Finding::of(telemetry::Reason::VelocityLimit, i, state.velocity[i], velocity_limit_[i]);
    }
  }
  return telemetry::Finding::pass();
}

telemetry::Finding Supervisor::check_actuators(const hal::ActuatorReadings& readings) noexcept {
  for (int i = 0; i < n_; ++i) {
    const double temperature = readings.temperature_c[i];
    const double current = readings.current_a[i];
    if (!std::isfinite(temperature) || !std::isfinite(current)) {
      return telemetry::Finding::of(telemetry::Reason::NonFiniteState, i, current, 0.0);
    }
    if (temperature > safety_.motor_temperature_max_c) {
      return telemetry::Finding::of(telemetry::Reason::MotorOverTemperature, i, temperature,
                                    safety_.motor_temperature_max_c);
    }
    current_overload_s_[i] = std::abs(current) > current_instantaneous_a_[i] ? current_overload_s_[i] + period_s_ : 0.0;
    if (current_overload_s_[i] > safety_.current_overload_s + 1e-9) {
      return telemetry::Finding::of(telemetry::Reason::CurrentOverload, i, current_overload_s_[i],
                                    safety_.current_overload_s);
    }
  }
  return telemetry::Finding::pass();
}

telemetry::Finding Supervisor::check_command(controller::JointVector& torque) noexcept {
  for (int i = 0; i < n_; ++i) {
    if (!std::isfinite(torque[i]))
      return telemetry::Finding::of(telemetry::Reason::NonFiniteCommand, i, torque[i], 0.0);
  }
  for (int i = 0; i < n_; ++i) {
    // More than the instantaneous rating is never written; asked for longer than the actuators
    // allow it (torque_overload_s), it is a fault. Between the continuous and the instantaneous
    // rating the motor's heat judges (MotorHeat).
    overload_s_[i] = std::abs(torque[i]) >= torque_instantaneous_[i] ? overload_s_[i] + period_s_ : 0.0;
    torque[i] = std::clamp(torque[i], -torque_instantaneous_[i], torque_instantaneous_[i]);
    if (overload_s_[i] > safety_.torque_overload_s + 1e-9) {
      return telemetry::Finding::of(telemetry::Reason::TorqueOverload, i, overload_s_[i], safety_.torque_overload_s);
    }
  }
  return telemetry::Finding::pass();
}

}  // namespace qarm::daemon::loop
