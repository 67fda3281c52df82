#include "qarm/daemon/service/config_report.hpp"

#include <cmath>
#include <filesystem>

#include "qarm/daemon/loop/supervisor.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"

namespace qarm::daemon::service {
namespace {

nlohmann::json number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
std::string absolute(const std::string& path) { return std::filesystem::absolute(path).lexically_normal().string(); }

nlohmann::json backend_json(const config::DaemonConfig& c) {
  if (c.backend == config::BackendKind::Usb) {
    return {{"kind", config::to_string(c.backend)},
            {"usb",
             {{"vendor_id", c.usb.vendor_id},
              {"product_id", c.usb.product_id},
              {"serial", c.usb.serial},
              {"transfer_timeout_ms", c.usb.transfer_timeout_ms},
              {"handshake_timeout_ms", c.usb.handshake_timeout_ms}}}};
  }
  if (c.backend == config::BackendKind::Hil) {
    const auto& h = c.hil;
    return {{"kind", config::to_string(c.backend)},
            {"hil",
             {{"library", h.library},
              {"board_type", h.board_type},
              {"board_identifier", h.board_identifier},
              {"drive", config::to_string(h.drive)},
              {"drive_options", h.drive_options()},
              {"safe_options", h.safe_options},
              {"supply_voltage_v", h.supply_voltage_v},
              {"position_channels", h.position_channels},
              {"speed_channels", h.speed_channels},
              {"current_channels", h.current_channels},
              {"temperature_channels", h.temperature_channels},
              {"drive_channels", h.drive_channels()},
              {"position_command_channels", h.position_command_channels}}}};
  }
  const auto& plant = c.scenario.plant;
  return {{"kind", config::to_string(c.backend)},
          {"plant",
           {{"substeps", plant.substeps},
            {"seed", plant.seed},
            {"model_error",
             {{"delta_M", plant.delta_mass}, {"delta_C", plant.delta_coriolis}, {"delta_G", plant.delta_gravity}}},
            {"friction", plant.friction},
            {"torque_saturation", plant.torque_saturation},
            {"encoder_quantisation", plant.encoder_quantisation},
            {"rotor_inertia", plant.true_model.include_rotor_inertia},
            {"payload_kg", plant.true_model.payload_kg}}}};
}

nlohmann::json joints_json(const config::DaemonConfig& c, const loop::Supervisor& supervisor) {
  nlohmann::json list = nlohmann::json::array();
  const auto& s = c.scenario;
  for (int i = 0; i < s.robot.joint_count(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const auto& lim = s.robot.limits[k];
    const auto& perf = s.controller.ppc.performance.joints[k];
    const auto& traj = s.trajectory[k];
    nlohmann::json j = {
        {"joint", i + 1},
        {"position_limits_rad",
         {lim.position_min_rad + c.safety.position_margin_rad, lim.position_max_rad - c.safety.position_margin_rad}},
        {"velocity_bound_c2_rad_s", number(perf.velocity_bound_rad_s)},
        {"hard_velocity_limit_rad_s", supervisor.hard_velocity_limit(i)},
        {"torque_instantaneous_nm", lim.torque_instantaneous_nm},
        {"torque_continuous_nm", lim.torque_continuous_nm},
        {"envelope",
         {{"lambda0_rad", perf.envelope.lambda0},
          {"lambda_inf_rad", perf.envelope.lambda_inf},
          {"gamma_per_s", perf.envelope.gamma},
          {"h_u", perf.h_u}}},
        {"trajectory",
         {{"type", controller::to_string(traj.kind)},
          {"amplitude_rad", traj.amplitude_rad},
          {"period_s", traj.period_s},
          {"phase_rad", traj.phase_rad},
          {"offset_rad", traj.offset_rad},
          {"slope_rad_s", traj.slope_rad_s}}},
        {"initial_q_rad",
         c.backend == config::BackendKind::Simulated ? nlohmann::json(s.initial.position[i]) : nlohmann::json()},
    };
    if (s.controller.law == "adaptive_ppc") {
      const auto& g = s.controller.ppc.gains[k];
      j["gains"] = {{"K1", g.k1}, {"K2", g.k2}, {"Kd", g.kd}, {"Bd", g.bd}, {"h2", g.h2}};
    }
    list.push_back(j);
  }
  return list;
}

}  // namespace

nlohmann::json resolved_config_json(const config::DaemonConfig& c) {
  const auto& s = c.scenario;
  const loop::LoopSettings settings = setup::loop_settings(c);
  const loop::Supervisor supervisor(settings.safety, settings.robot, settings.law.performance, settings.period_s());
  const auto& p = s.controller.ppc;
  nlohmann::json law = {{"law", s.controller.law},
                        {"file", absolute(s.controller.source_file)},
                        {"preset_time_s", p.performance.preset_time_s}};
  if (s.controller.law == "adaptive_ppc") {
    law["alphadot"] = controller::to_string(p.alphadot);
    law["adaptive_discretisation"] = controller::to_string(p.adaptive);
    law["velocity_step"] = controller::to_string(p.velocity_step);
    law["anti_windup"] = controller::to_string(p.anti_windup);
    law["clip_at_torque_limits"] = p.clip_at_torque_limits;
  }
  return {
      {"config", absolute(c.source_file)},
      {"robot", {{"name", s.robot.name}, {"file", absolute(s.robot.source_file)}}},
      {"controller", law},
      {"controller_model",
       {{"rotor_inertia", s.controller_model.include_rotor_inertia}, {"payload_kg", s.controller_model.payload_kg}}},
      {"velocity_estimator", controller::to_string(s.velocity_estimator.kind)},
      {"backend", backend_json(c)},
      {"loop",
       {{"mode", config::to_string(c.loop.mode)},
        {"rate_hz", s.rate_hz()},
        {"period_ns", s.period_ns},
        {"clock", config::to_string(c.loop.clock)},
        {"duration_s", s.duration_s},
        {"priority", c.loop.priority},
        {"cpu", c.loop.cpu},
        {"realtime", config::to_string(c.loop.realtime)},
        {"overruns",
         {{"max_consecutive", c.loop.overruns.max_consecutive},
          {"max_in_window", c.loop.overruns.max_in_window},
          {"window_cycles", c.loop.overruns.window_cycles},
          {"action", config::to_string(c.loop.overruns.action)}}}}},
      {"telemetry",
       {{"directory", absolute(c.telemetry.directory)},
        {"decimation", s.telemetry_decimation},
        {"queue_capacity", c.telemetry.queue_capacity}}},
      {"safety",
       {{"velocity_limit_factor", c.safety.velocity_limit_factor},
        {"position_margin_rad", c.safety.position_margin_rad},
        {"torque_overload_s", c.safety.torque_overload_s},
        {"envelope_fault", c.safety.envelope_fault},
        {"encoder_jump_rad", c.safety.encoder_jump_rad},
        {"frozen_sensor_motion_rad", c.safety.frozen_sensor_motion_rad},
        {"hal_error_cycles", c.safety.hal_error_cycles},
        {"stop", {{"decelerate_s", c.safety.stop.decelerate_s}, {"hold_s", c.safety.stop.hold_s}}}}},
      {"commands",
       {{"socket",
         c.commands.socket_path.empty() ? nlohmann::json() : nlohmann::json(absolute(c.commands.socket_path))},
        {"group", c.commands.socket_group.empty() ? nlohmann::json() : nlohmann::json(c.commands.socket_group)},
        {"reload_blend_s", c.commands.reload_blend_s},
        {"client_idle_timeout_s", c.commands.client_idle_timeout_s},
        {"request_timeout_s", c.commands.request_timeout_s},
        {"max_clients", c.commands.max_clients},
        {"max_tail_clients", c.commands.max_tail_clients},
        {"allowed_directories", c.commands.allowed_directories}}},
      {"joints", joints_json(c, supervisor)},
  };
}

}  // namespace qarm::daemon::service
