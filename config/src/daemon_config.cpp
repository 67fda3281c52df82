#include "qarm/config/daemon_config.hpp"

#include <sys/un.h>
#include <cmath>

#include "qarm/config/robot_loader.hpp"
#include "scenario_sections.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {
namespace {

void read_loop(MapReader& top, LoopConfig& loop) {
  MapReader l = top.map_or_empty("loop");
  loop.mode = l.choice("mode", {"run", "service"}, "run") == "service" ? DaemonMode::Service : DaemonMode::Run;
  loop.rate_hz = l.number_or("rate_hz", 500.0, in_range(10.0, 10000.0));
  loop.clock = l.choice("clock", {"real", "virtual"}, "real") == "virtual" ? ClockKind::Virtual : ClockKind::Real;
  loop.duration_s = l.number_or("duration_s", 0.0, non_negative());
  loop.priority = static_cast<int>(l.integer_or("priority", 80, in_range(1, 99)));
  loop.cpu = static_cast<int>(l.integer_or("cpu", -1, in_range(-1, 1023)));
  loop.realtime = l.choice("realtime", {"required", "best_effort"}, "best_effort") == "required"
                      ? RealtimePolicy::Required
                      : RealtimePolicy::BestEffort;
  MapReader o = l.map_or_empty("overruns");
  loop.overruns.max_consecutive = static_cast<int>(o.integer_or("max_consecutive", 3, in_range(1, 100000)));
  loop.overruns.max_in_window = static_cast<int>(o.integer_or("max_in_window", 10, in_range(1, 1024)));
  loop.overruns.window_cycles = static_cast<int>(o.integer_or("window_cycles", 500, in_range(1, 10000000)));
  if (loop.overruns.max_in_window > loop.overruns.window_cycles) {
    o.fail("max_in_window", "must not exceed window_cycles");
  }
  o.finish();
  l.finish();
}

void read_telemetry(MapReader& top, TelemetryConfig& t) {
  MapReader m = top.map("telemetry");
  t.directory = m.text("directory");
  t.decimation = static_cast<int>(m.integer_or("decimation", 1, in_range(1, 1000000)));
  t.queue_capacity = static_cast<int>(m.integer_or("queue_capacity", 8192, in_range(16, 1048576)));
  m.finish();
}

void read_safety(MapReader& top, SafetyConfig& s) {
  MapReader m = top.map_or_empty("safety");
  // The hard limit must sit above the law's own bound c2, or it would fault a run the law
  // keeps inside its guarantee.
  Rule factor = greater_than(1.0);
  factor.extra = "must be a finite number > 1 (the hard limit sits above c2)";
  s.velocity_limit_factor = m.number_or("velocity_limit_factor", 1.2, factor);
  s.position_margin_rad = m.number_or("position_margin_rad", 0.0, in_range(0.0, 0.5));
  s.torque_overload_s = m.number_or("torque_overload_s", 0.1, in_range(0.0, 0.1));
  s.envelope_fault = m.boolean_or("envelope_fault", true);
  s.encoder_jump_rad = m.number_or("encoder_jump_rad", 0.05, positive());
  s.frozen_sensor_motion_rad = m.number_or("frozen_sensor_motion_rad", 0.003, positive());
  s.hal_error_cycles = static_cast<int>(m.integer_or("hal_error_cycles", 1, in_range(1, 1000)));
  MapReader stop = m.map_or_empty("stop");
  s.stop.decelerate_s = stop.number_or("decelerate_s", 0.5, in_range(0.0, 10.0));
  s.stop.hold_s = stop.number_or("hold_s", 0.5, in_range(0.0, 60.0));
  stop.finish();
  m.finish();
}

void read_commands(MapReader& top, CommandConfig& c) {
  MapReader m = top.map_or_empty("commands");
  c.socket_path = m.text_or("socket", "");
  if (c.socket_path.size() >= sizeof(sockaddr_un::sun_path)) {
    m.fail("socket",
           "must be shorter than " + std::to_string(sizeof(sockaddr_un::sun_path)) + " bytes (a Unix socket address)");
  }
  c.socket_group = m.text_or("group", "");
  c.reload_blend_s = m.number_or("reload_blend_s", 0.1, in_range(0.0, 10.0));
  c.client_idle_timeout_s = m.number_or("client_idle_timeout_s", 5.0, in_range(0.01, 3600.0));
  c.max_clients = static_cast<int>(m.integer_or("max_clients", 8, in_range(1, 256)));
  m.finish();
}

/// The first key of the performance section in which `b` differs from `a` (and the 1-based
/// joint, 0 when not per joint); empty when they are the same.
std::string performance_difference(const controller::PerformanceSpec& a, const controller::PerformanceSpec& b,
                                   std::size_t& joint) {
  joint = 0;
  if (a.preset_time_s != b.preset_time_s) return "preset_time_s";
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    const auto& x = a.joints[i];
    const auto& y = b.joints[i];
    joint = i + 1;
    if (x.envelope.lambda0 != y.envelope.lambda0) return "lambda0_rad";
    if (x.envelope.lambda_inf != y.envelope.lambda_inf) return "lambda_inf_rad";
    if (x.envelope.gamma != y.envelope.gamma) return "gamma_per_s";
    if (x.h_u != y.h_u) return "h_u";
    if (x.velocity_bound_rad_s != y.velocity_bound_rad_s) return "velocity_bound_rad_s";
  }
  joint = 0;
  return {};
}

}  // namespace

std::vector<controller::JointTrajectory> load_trajectory_file(const std::string& path, int joint_count) {
  MapReader top(load_yaml_file(path), path, "");
  top.text_or("name", "");
  auto trajectory = read_trajectory(top, joint_count);
  top.finish();
  return trajectory;
}

ControllerConfig load_reload_gains(const DaemonConfig& config, const std::string& path) {
  ControllerConfig next = load_gains(path, config.run.robot.joint_count());
  attach_robot_data(next, config.run.robot);
  next.ppc.control_period_s = config.run.control_period_s;
  const YAML::Node root = load_yaml_file(path);
  if (next.law != config.run.controller.law) {
    fail_at(path, root["controller"], "controller",
            "must stay " + config.run.controller.law + " in a reload (a different law needs a restart)", next.law);
  }
  std::size_t joint = 0;
  const std::string key = performance_difference(config.run.controller.ppc.performance, next.ppc.performance, joint);
  if (!key.empty()) {
    const YAML::Node node = root["performance"][key];
    fail_at(path, node, "performance." + key,
            "must equal the running value in a reload" +
                (joint > 0 ? " (joint " + std::to_string(joint) + " differs)" : std::string()) +
                ": the envelope and velocity bounds hold for a whole run; change them with a restart",
            describe_value(node));
  }
  return next;
}

std::int64_t LoopConfig::period_ns() const { return std::llround(1e9 / rate_hz); }

std::string clock_rule_broken(const DaemonConfig& config) {
  if (config.backend != Backend::Simulated && config.loop.clock == ClockKind::Virtual) {
    return "clock: virtual is for the simulated backend only; a USB device needs clock: real";
  }
  return {};
}

DaemonConfig load_daemon_config(const std::string& path) {
  MapReader top(load_yaml_file(path), path, "");
  DaemonConfig c;
  c.source_file = path;
  Scenario& s = c.run;
  s.source_file = path;
  s.name = top.text_or("name", "qarmd");
  s.robot = load_robot_model(referenced_file(top, "robot"));
  const int n = s.robot.joint_count();
  s.controller = load_gains(referenced_file(top, "gains"), n);
  attach_robot_data(s.controller, s.robot);

  read_loop(top, c.loop);
  s.control_period_s = 1.0 / c.loop.rate_hz;
  s.duration_s = c.loop.duration_s;
  s.controller.ppc.control_period_s = s.control_period_s;
  read_controller_model(top, s.controller_model);
  s.trajectory = read_trajectory(top, n);
  s.velocity_estimator = read_velocity_estimator(top, s.control_period_s);

  MapReader backend = top.map("backend");
  c.backend = backend.choice("kind", {"simulated", "usb"}) == "usb" ? Backend::Usb : Backend::Simulated;
  if (c.backend == Backend::Simulated) {
    if (backend.has("usb")) backend.fail("usb", "applies only to kind: usb");
    MapReader simulated = backend.map("simulated");
    read_plant(simulated, s.robot, s.plant);
    s.plant.nominal_model = s.controller_model;
    read_initial_state(simulated, s, s.initial);
    simulated.finish();
  } else {
    if (backend.has("simulated")) backend.fail("simulated", "applies only to kind: simulated");
    MapReader usb = backend.map_or_empty("usb");
    c.usb.vendor_id = static_cast<int>(usb.integer_or("vendor_id", 0x1209, in_range(0, 0xFFFF)));
    c.usb.product_id = static_cast<int>(usb.integer_or("product_id", 0x0001, in_range(0, 0xFFFF)));
    c.usb.serial = usb.text_or("serial", "");
    c.usb.transfer_timeout_ms = static_cast<int>(usb.integer_or("transfer_timeout_ms", 1, in_range(1, 1000)));
    c.usb.handshake_timeout_ms = static_cast<int>(usb.integer_or("handshake_timeout_ms", 100, in_range(1, 10000)));
    usb.finish();
    // The arm's state comes from the device; the loop reads it before any torque.
    s.initial.set_zero(n);
  }
  backend.finish();
  if (const std::string broken = clock_rule_broken(c); !broken.empty()) top.fail("loop", broken);

  read_telemetry(top, c.telemetry);
  s.telemetry_decimation = c.telemetry.decimation;
  read_safety(top, c.safety);
  read_commands(top, c.commands);
  top.finish();
  return c;
}

}  // namespace qarm::config
