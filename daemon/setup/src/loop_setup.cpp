#include "qarm/daemon/setup/loop_setup.hpp"

#include <algorithm>
#include <array>

namespace qarm::daemon::setup {
namespace {

// One value a joint: a list shorter than the robot (a configuration built in code) repeats its last.
void per_joint(const std::vector<double>& from, std::array<double, controller::kMaxJoints>& to) {
  for (std::size_t i = 0; i < to.size(); ++i) to[i] = from.empty() ? 0.0 : from[std::min(i, from.size() - 1)];
}

loop::CollisionSettings collision_settings(const config::CollisionConfig& c, int plant_read_delay_cycles) {
  loop::CollisionSettings out;
  out.read_delay_cycles = c.read_delay_cycles >= 0 ? c.read_delay_cycles : plant_read_delay_cycles;
  out.enabled = c.enabled;
  per_joint(c.threshold_nm, out.threshold_nm);
  per_joint(c.stiffness_nm_per_rad, out.stiffness_nm_per_rad);
  per_joint(c.damping_nm_s_per_rad, out.damping_nm_s_per_rad);
  out.preset_time_scale = c.preset_time_scale;
  out.observer_gain_per_s = c.observer_gain_per_s;
  out.reaction = c.reaction == config::CollisionReaction::BackOff ? loop::CollisionReaction::BackOff
                                                                  : loop::CollisionReaction::Hold;
  out.back_off_rad = c.back_off_rad;
  out.back_off_s = c.back_off_s;
  return out;
}

loop::SafetySettings safety_settings(const config::SafetyConfig& s, int plant_read_delay_cycles) {
  loop::SafetySettings out;
  out.velocity_limit_factor = s.velocity_limit_factor;
  out.position_margin_rad = s.position_margin_rad;
  out.overshoot_margin_rad = s.overshoot_margin_rad;
  out.torque_overload_s = s.torque_overload_s;
  out.envelope_fault = s.envelope_fault;
  out.encoder_jump_rad = s.encoder_jump_rad;
  out.frozen_sensor_motion_rad = s.frozen_sensor_motion_rad;
  out.hal_error_cycles = s.hal_error_cycles;
  out.motor_temperature_max_c = s.motor_temperature_max_c;
  out.current_overload_s = s.current_overload_s;
  out.heat.warning = s.thermal_warning_pct / 100.0;
  out.heat.fault = s.thermal_fault_pct / 100.0;
  out.heat.initial = s.thermal_start_pct / 100.0;
  out.heat.ambient_c = s.ambient_temperature_c;
  out.heat.limit_c = s.motor_temperature_max_c;
  out.recover_max_rad = s.recover_max_rad;
  out.stop = {s.stop.decelerate_s, s.stop.hold_s};
  out.collision = collision_settings(s.collision, plant_read_delay_cycles);
  return out;
}

loop::OverrunPolicy overrun_policy(const config::OverrunPolicy& p) {
  return {p.max_consecutive, p.max_in_window, p.window_cycles,
          p.action == config::OverrunAction::Count ? loop::OverrunAction::Count : loop::OverrunAction::Fault};
}

// The stream's setpoints stay in each joint's goal range, at the moves' speeds and the
// trajectories' acceleration limit (docs/streaming.md).
loop::StreamReference::Limits stream_limits(const config::DaemonConfig& config, double period_s) {
  loop::StreamReference::Limits l;
  const controller::MoveLimits move = config::move_limits(config);
  for (std::size_t i = 0; i < l.speed.size() && i < config.scenario.robot.limits.size(); ++i) {
    const config::PositionRange range = config::goal_range(config, i);
    l.position_min[i] = range.min_rad;
    l.position_max[i] = range.max_rad;
    l.speed[i] = move.speed_rad_s[i];
  }
  l.acceleration = config.motion.acceleration_max_rad_s2;
  l.period_s = period_s;
  l.timeout_s = config.commands.stream_timeout_s;
  return l;
}

}  // namespace

loop::LoopSettings loop_settings(const config::DaemonConfig& config) {
  const config::Scenario& scenario = config.scenario;
  loop::LoopSettings s;
  s.period_ns = scenario.period_ns;
  s.service = config.loop.mode == config::DaemonMode::Service;
  s.duration_s = scenario.duration_s;
  s.telemetry_decimation = scenario.telemetry_decimation;
  s.overruns = overrun_policy(config.loop.overruns);
  // The simulated plant's measurement delay is known; a device's is the configuration's to say.
  const int plant_delay = config.backend == config::BackendKind::Simulated ? scenario.plant.read_delay_cycles : 0;
  s.safety = safety_settings(config.safety, plant_delay);
  s.stream = stream_limits(config, s.period_s());
  s.robot = scenario.robot;
  s.law = scenario.controller.ppc;
  s.law.control_period_s = s.period_s();
  s.trajectory = scenario.trajectory;
  s.velocity_estimator = scenario.velocity_estimator;
  s.velocity_estimator.period_s = s.period_s();
  return s;
}

std::unique_ptr<controller::JointController> make_law(config::ControllerConfig law, const loop::LoopSettings& settings,
                                                      controller::RigidBodyDynamics& nominal) {
  law.ppc.control_period_s = settings.period_s();
  return config::make_controller(law, nominal);
}

LoopParts loop_parts(const config::DaemonConfig& config) {
  LoopParts parts;
  parts.settings = loop_settings(config);
  parts.nominal =
      std::make_unique<controller::RigidBodyDynamics>(config.scenario.robot, config.scenario.controller_model);
  parts.law = make_law(config.scenario.controller, parts.settings, *parts.nominal);
  return parts;
}

std::unique_ptr<loop::ControlLoop> make_loop(const config::DaemonConfig& config, hal::JointHardware& hardware,
                                             loop::LoopClock& clock, loop::TelemetrySink& telemetry,
                                             loop::GroundTruth* truth, loop::CommandChannel* commands,
                                             loop::LoopOptions options) {
  LoopParts parts = loop_parts(config);
  return std::make_unique<loop::ControlLoop>(std::move(parts.settings), std::move(parts.nominal), std::move(parts.law),
                                             hardware, clock, telemetry, truth, commands, options);
}

}  // namespace qarm::daemon::setup
