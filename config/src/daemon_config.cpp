#include "qarm/config/daemon_config.hpp"

#include <sys/un.h>
#include <cmath>
#include <filesystem>
#include <limits>

#include <array>
#include <cstdio>

#include "collision_keys.hpp"
#include "hardware_rules.hpp"
#include "key_table.hpp"
#include "parsed_file.hpp"
#include "qarm/config/qarm_ratings.hpp"
#include "qarm/config/robot_loader.hpp"
#include "scenario_sections.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {
namespace {

using namespace keys;  // NOLINT(google-build-using-namespace): the table's vocabulary

const KeyTable<LoopConfig> kLoopKeys{
    choice("mode", &LoopConfig::mode, kDaemonModeNames,
           "`run`: the trajectory starts at launch, the process ends with the run; `service`: torque off until "
           "`qarmctl start`, runs and faults come and go until SIGTERM (docs/commands.md)"),
    choice("clock", &LoopConfig::clock, kClockNames,
           "wall time on CLOCK_MONOTONIC, or a virtual clock that jumps to each deadline"),
    integer("priority", &LoopConfig::priority, in_range(1, 99), "integer", "SCHED_FIFO priority of the loop thread"),
    integer("cpu", &LoopConfig::cpu, in_range(-1, 1023), "integer", "CPU the loop thread is pinned to; -1 none"),
    choice("realtime", &LoopConfig::realtime, kRealtimePolicyNames,
           "when SCHED_FIFO, mlockall or the pinning is refused: exit 4, or warn and run"),
};

const KeyTable<OverrunPolicy> kOverrunKeys{
    integer("max_consecutive", &OverrunPolicy::max_consecutive, in_range(1, 100000), "integer",
            "this many overruns in a row: fault"),
    integer("max_in_window", &OverrunPolicy::max_in_window, in_range(1, 1024), "integer",
            "this many within `window_cycles`: fault", "in [1, 1024], <= window_cycles"),
    integer("window_cycles", &OverrunPolicy::window_cycles, in_range(1, 10000000), "integer", "the window, in cycles"),
    choice("action", &OverrunPolicy::action, kOverrunActionNames,
           "`fault`: past the policy the loop faults; `count`: overruns are counted and reported only, and a stall "
           "pauses the simulated arm's time (simulated backend only; docs/daemon.md)"),
};

// The period, the run's length and the telemetry's decimation have one home each, the run's
// (Scenario), which these keys of `loop:` and `telemetry:` fill: the period in whole nanoseconds.
Key<Scenario> rate_key() {
  const Rule rule = in_range(10.0, 10000.0);
  return {"rate_hz",
          "number, Hz",
          rule.terse(),
          "control rate; the period is 1 / rate, in whole nanoseconds",
          [rule](MapReader& m, Scenario& s) {
            s.period_ns = std::llround(1e9 / m.number_or("rate_hz", 1e9 / static_cast<double>(s.period_ns), rule));
          },
          [](const Scenario& s) { return number_text(1e9 / static_cast<double>(s.period_ns)); }};
}

const KeyTable<Scenario> kLoopRunKeys{
    rate_key(),
    number("duration_s", &Scenario::duration_s, non_negative(), "number, s",
           "run length (each run's, in `service`); 0 runs until SIGTERM / SIGINT or `qarmctl stop`"),
};

const KeyTable<Scenario> kTelemetryRunKeys{
    integer("decimation", &Scenario::telemetry_decimation, in_range(1, 1000000), "integer",
            "every k-th cycle is written (the fault cycle always)"),
};

const KeyTable<TelemetryConfig> kTelemetryKeys{
    integer("queue_capacity", &TelemetryConfig::queue_capacity, in_range(16, 1048576), "integer",
            "samples the loop may be ahead of the writer before it drops (and counts)"),
};

// The hard limit must sit above the law's own bound c2, or it would fault a run the law keeps
// inside its guarantee.
Rule above_one() {
  Rule factor = greater_than(1.0);
  factor.extra = "must be a finite number > 1 (the hard limit sits above c2)";
  return factor;
}

const KeyTable<SafetyConfig> kSafetyKeys{
    number("velocity_limit_factor", &SafetyConfig::velocity_limit_factor, above_one(), "number",
           "hard velocity limit = factor x c_2 (x the robot's rated speed where c_2 = inf)"),
    number("position_margin_rad", &SafetyConfig::position_margin_rad, in_range(0.0, 0.5), "number, rad",
           "the robot's position limits, shrunk by this: outside them the arm faults `position_limit`"),
    number("overshoot_margin_rad", &SafetyConfig::overshoot_margin_rad, in_range(0.0, 0.1), "number, rad",
           "every goal, waypoint and setpoint stays lambda_inf_rad + this inside those limits (the goal margin: the "
           "error the envelope allows after T_p, and the servo's overshoot beyond it); at least 2 encoder counts on "
           "usb and hil"),
    number("torque_overload_s", &SafetyConfig::torque_overload_s, in_range(0.0, 0.1), "number, s",
           "the law asking for the instantaneous rating or more (never more written: clamped) for longer than this: "
           "fault (the actuators allow the instantaneous rating 0.1 s); between the continuous and the "
           "instantaneous rating the motor heat model judges"),
    number("thermal_warning_pct", &SafetyConfig::thermal_warning_pct, in_range(10.0, 100.0), "number, %",
           "a motor's modelled heat at this % of its limit: a warning"),
    number("thermal_fault_pct", &SafetyConfig::thermal_fault_pct, Rule{100.0, true, std::nullopt, true, true, {}},
           "number, %",
           "at 100 % a running arm slows to rest and holds (`thermal_limit`, not a fault) and stays holding; a "
           "finite value faults a hold that still heats the motor to it (`thermal_overload`: torque off, and an arm "
           "without brakes falls); .inf: never (on usb and hil the measured motor_temperature_max_c is the fault)"),
    number("thermal_start_pct", &SafetyConfig::thermal_start_pct, in_range(0.0, 100.0), "number, %",
           "the heat a freshly started qarmd assumes of each motor (warmer where the device reports a higher "
           "temperature); a service keeps its model from run to run"),
    number("ambient_temperature_c", &SafetyConfig::ambient_temperature_c, in_range(-10.0, 45.0), "number, C",
           "the room's temperature: the modelled winding temperature is this + heat x (motor_temperature_max_c - "
           "this)"),
    flag("envelope_fault", &SafetyConfig::envelope_fault, "|e| >= lambda(t) after T_p: fault"),
    number("encoder_jump_rad", &SafetyConfig::encoder_jump_rad, positive(), "number, rad",
           "a position step larger than this in one cycle: fault"),
    number("frozen_sensor_motion_rad", &SafetyConfig::frozen_sensor_motion_rad, positive(), "number, rad",
           "net motion the reported velocity implies (integrated with its sign) while the position has not changed: "
           "fault"),
    integer("hal_error_cycles", &SafetyConfig::hal_error_cycles, in_range(1, 1000), "integer",
            "this many failed reads in a row: fault"),
    number("motor_temperature_max_c", &SafetyConfig::motor_temperature_max_c, in_range(1.0, 50.0), "number, C",
           "a motor hotter than this, where the device reports temperatures (usb, hil): fault (the QArm's limit is "
           "50 C)"),
    number("current_overload_s", &SafetyConfig::current_overload_s, in_range(0.0, 0.1), "number, s",
           "a motor current above the instantaneous rating (torque_instantaneous_nm / torque_per_current_nm_per_a) "
           "for longer than this, where the device reports currents: fault (the actuators allow 0.1 s)"),
    number("recover_max_rad", &SafetyConfig::recover_max_rad, in_range(0.0, 0.2), "number, rad",
           "`qarmctl recover` brings a joint back inside its limits from at most this far outside them; further "
           "out, it is moved by hand"),
    number("recover_speed_rad_s", &SafetyConfig::recover_speed_rad_s, in_range(0.005, 0.2), "number, rad/s",
           "the peak speed of `qarmctl recover`'s move back inside the limits"),
};

const KeyTable<StopConfig> kStopKeys{
    number("decelerate_s", &StopConfig::decelerate_s, in_range(0.0, 10.0), "number, s",
           "on a stop, the reference slows to rest along its path over this time"),
    number("hold_s", &StopConfig::hold_s, in_range(0.0, 60.0), "number, s",
           "then holds for this long before the torque goes off; both 0: torque off at once"),
};

const KeyTable<CommandConfig> kCommandKeys{
    text("socket", &CommandConfig::socket_path, "path", "shorter than 108 bytes",
         "qarmctl's Unix socket (relative to the working directory)", "absent: no socket"),
    text("group", &CommandConfig::socket_group, "string", "an existing group, checked at start (exit 2)",
         "the socket's group; root, qarmd's user and this group's members may connect", "absent: qarmd's own group"),
    number("reload_blend_s", &CommandConfig::reload_blend_s, in_range(0.0, 10.0), "number, s",
           "a reload moves the torque from the old law's to the new one's over this; 0 swaps at once"),
    number("client_idle_timeout_s", &CommandConfig::client_idle_timeout_s, in_range(0.01, 3600.0), "number, s",
           "a client that sends no whole request for this long is closed (bytes without a newline do not count)"),
    number("request_timeout_s", &CommandConfig::request_timeout_s, in_range(0.01, 60.0), "number, s",
           "a request must end in its newline this long after its first byte, or the client is closed"),
    integer("max_clients", &CommandConfig::max_clients, in_range(2, 256), "integer",
            "connections at once; the last is kept for root and qarmd's own user, who also push out the client "
            "idle longest when all are taken"),
    integer("max_tail_clients", &CommandConfig::max_tail_clients, in_range(1, 256), "integer",
            "`qarmctl tail` streams at once"),
    text("stream_socket", &CommandConfig::stream_socket_path, "path", "shorter than 108 bytes",
         "the setpoint stream's Unix socket (SOCK_SEQPACKET, the command socket's mode, group and peer rules; "
         "docs/streaming.md)",
         "absent: no stream"),
    number("stream_timeout_s", &CommandConfig::stream_timeout_s, in_range(0.004, 10.0), "number, s",
           "no setpoint this long: the stream's reference slows to rest at motion.acceleration_max_rad_s2 and "
           "holds"),
};

const KeyTable<MotionConfig> kMotionKeys{
    number("speed_fraction", &MotionConfig::speed_fraction, in_range(0.05, 0.9), "number",
           "`qarmctl move-to` and `home` move each joint at most this fraction of min(c_2, the QArm's rated "
           "speed)"),
    number("acceleration_max_rad_s2", &MotionConfig::acceleration_max_rad_s2, in_range(0.01, 100.0), "number, rad/s^2",
           "every trajectory (at load and at `qarmctl start FILE`) and every move keeps each joint's acceleration "
           "within this; at most the QArm's rated pi/3 on usb and hil"),
};

const KeyTable<UsbBackendConfig> kUsbKeys{
    integer("vendor_id", &UsbBackendConfig::vendor_id, in_range(0, 0xFFFF), "integer",
            "the device's vendor ID (the pid.codes test ID by default, docs/usb_protocol.md)",
            "in [0, 0xFFFF]; `usb` only", true),
    integer("product_id", &UsbBackendConfig::product_id, in_range(0, 0xFFFF), "integer",
            "the device's product ID (the pid.codes test ID by default)", "in [0, 0xFFFF]; `usb` only", true),
    text("serial", &UsbBackendConfig::serial, "string", "",
         "pick the device with this serial; \"\" the first one found", "\"\""),
    integer("transfer_timeout_ms", &UsbBackendConfig::transfer_timeout_ms, in_range(1, 1000), "integer, ms",
            "per bulk transfer in the cycle"),
    integer("handshake_timeout_ms", &UsbBackendConfig::handshake_timeout_ms, in_range(1, 10000), "integer, ms",
            "per transfer while connecting"),
};

// Four channel numbers of the HIL board, one a joint.
Key<HilBackendConfig> channels(std::string_view name, HilBackendConfig::Channels HilBackendConfig::*member,
                               std::string_view meaning) {
  return {name,
          "4 integers",
          "in [0, 2^32 - 1]",
          meaning,
          [name, member](MapReader& m, HilBackendConfig& s) {
            if (!m.has(name)) return;
            const std::vector<double> v = m.numbers(name, 4, in_range(0.0, 4294967295.0));
            for (std::size_t i = 0; i < 4; ++i) {
              if (v[i] != std::floor(v[i])) m.fail(name, "must be 4 integer channel numbers");
              (s.*member)[i] = static_cast<std::uint32_t>(v[i]);
            }
          },
          [member](const HilBackendConfig& s) {
            const auto& c = s.*member;
            if (c == HilBackendConfig::Channels{}) return std::string("required for `drive: current`");
            return "[" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) + ", " +
                   std::to_string(c[3]) + "]";
          }};
}

const KeyTable<HilBackendConfig> kHilKeys{
    text("library", &HilBackendConfig::library, "path", "",
         "the HIL SDK's shared library, loaded when the backend opens (a name without `/` is searched as the dynamic "
         "loader does); never needed to build or for `--check-config`",
         "`libhil.so`"),
    text("board_type", &HilBackendConfig::board_type, "string", "", "the board type hil_open is given", "`qarm_usb`"),
    text("board_identifier", &HilBackendConfig::board_identifier, "string", "", "which board: \"0\" the first arm",
         "`\"0\"`"),
    choice("drive", &HilBackendConfig::drive, kHilDriveNames,
           "`pwm`: duty = (R tau / k_t + k_e dq) / supply, through the robot file's motor model; `current`: "
           "tau / k_t"),
    text("pwm_options", &HilBackendConfig::pwm_options, "string", "",
         "card-specific options that put joints 0-3 in PWM mode (mode 1 in Quanser's driver)",
         "`j0_mode=1;j1_mode=1;j2_mode=1;j3_mode=1;gripper_mode=0;`"),
    text("current_options", &HilBackendConfig::current_options, "string", "required for `drive: current`",
         "card-specific options that put joints 0-3 in current mode (its code is not in Quanser's public material)",
         "none"),
    text("safe_options", &HilBackendConfig::safe_options, "string", "",
         "card-specific options torque off leaves the joints in (mode 0, position: the servos hold the last "
         "position read)",
         "`j0_mode=0;j1_mode=0;j2_mode=0;j3_mode=0;gripper_mode=0;`"),
    number("supply_voltage_v", &HilBackendConfig::supply_voltage_v, in_range(1.0, 48.0), "number, V",
           "the servos' supply, full duty"),
    channels("position_channels", &HilBackendConfig::position_channels, "other channels read: joint positions [rad]"),
    channels("speed_channels", &HilBackendConfig::speed_channels, "other channels read: joint speeds [rad/s]"),
    channels("current_channels", &HilBackendConfig::current_channels, "analog channels read: motor currents [A]"),
    channels("temperature_channels", &HilBackendConfig::temperature_channels,
             "other channels read: motor temperatures [C]"),
    channels("pwm_channels", &HilBackendConfig::pwm_channels, "other channels written in PWM drive: duty in [-1, 1]"),
    channels("current_command_channels", &HilBackendConfig::current_command_channels,
             "other channels written in current drive [A]"),
    channels("position_command_channels", &HilBackendConfig::position_command_channels,
             "other channels written at torque off: the last position read [rad], for the safe mode to hold"),
};

// The board's option string: "key=value;" pairs, as hil_set_card_specific_options takes them.
void check_options(MapReader& m, std::string_view key, const std::string& options) {
  if (options.empty() || options.size() > 1024 || options.find('=') == std::string::npos ||
      options.find_first_of(std::string("\n\r\0", 3)) != std::string::npos) {
    m.fail(key, "must be the board's options, \"key=value;...\", at most 1024 characters on one line");
  }
}

void read_hil(MapReader& backend, const controller::RobotModel& robot, HilBackendConfig& h) {
  MapReader m = backend.map_or_empty("hil");
  read_keys(m, kHilKeys, h);
  if (h.library.empty()) m.fail("library", "must name the HIL SDK's library");
  if (h.board_type.empty()) m.fail("board_type", "must not be empty");
  check_options(m, "pwm_options", h.pwm_options);
  check_options(m, "safe_options", h.safe_options);
  if (h.drive == HilDrive::Current) {
    if (!m.has("current_options")) {
      m.fail("current_options",
             "is required for drive: current (the current mode's code is not in Quanser's public material: confirm it "
             "on the arm, docs/hardware.md)");
    }
    check_options(m, "current_options", h.current_options);
    if (!m.has("current_command_channels")) {
      m.fail("current_command_channels", "is required for drive: current (docs/hardware.md)");
    }
  }
  if (robot.joint_count() != 4) {
    backend.fail("kind", "hil drives the QArm's 4 joints; the robot file " + robot.source_file + " has " +
                             std::to_string(robot.joint_count()));
  }
  if (h.drive == HilDrive::Pwm) {
    for (std::size_t i = 0; i < robot.actuators.size(); ++i) {
      const auto& a = robot.actuators[i];
      if (a.armature_resistance_ohm <= 0.0 || a.back_emf_v_s_per_rad <= 0.0) {
        m.fail("drive", "pwm needs the motor model of every joint: joint " + std::to_string(i + 1) + " of " +
                            robot.source_file + " has no actuator.armature_resistance_ohm or back_emf_v_s_per_rad");
      }
    }
  }
  m.finish();
}

void read_loop(MapReader& top, DaemonConfig& c) {
  LoopConfig& loop = c.loop;
  MapReader l = top.map_or_empty("loop");
  read_keys(l, kLoopKeys, loop);
  read_keys(l, kLoopRunKeys, c.scenario);
  MapReader o = l.map_or_empty("overruns");
  read_keys(o, kOverrunKeys, loop.overruns);
  if (loop.overruns.max_in_window > loop.overruns.window_cycles) {
    o.fail("max_in_window", "must not exceed window_cycles");
  }
  o.finish();
  l.finish();
}

void read_telemetry(MapReader& top, DaemonConfig& c) {
  TelemetryConfig& t = c.telemetry;
  MapReader m = top.map("telemetry");
  t.directory = m.text("directory");
  read_keys(m, kTelemetryKeys, t);
  read_keys(m, kTelemetryRunKeys, c.scenario);
  m.finish();
}

void read_safety(MapReader& top, SafetyConfig& s, int joint_count) {
  MapReader m = top.map_or_empty("safety");
  read_keys(m, kSafetyKeys, s);
  MapReader stop = m.map_or_empty("stop");
  read_keys(stop, kStopKeys, s.stop);
  stop.finish();
  read_collision(m, s.collision, joint_count);
  m.finish();
}

void read_commands(MapReader& top, CommandConfig& c) {
  MapReader m = top.map_or_empty("commands");
  read_keys(m, kCommandKeys, c);
  const std::filesystem::path base = std::filesystem::absolute(top.file()).parent_path();
  c.allowed_directories.clear();
  for (const std::string& d : m.texts_or("allowed_directories", {"gains", "trajectories"}, 1, 16)) {
    std::filesystem::path dir = (base / d).lexically_normal();
    if (!dir.has_filename() && dir.has_parent_path() && dir != dir.root_path()) dir = dir.parent_path();  // "gains/"
    c.allowed_directories.push_back(dir.string());
  }
  if (c.stream_socket_path.size() >= sizeof(sockaddr_un::sun_path)) {
    m.fail("stream_socket",
           "must be shorter than " + std::to_string(sizeof(sockaddr_un::sun_path)) + " bytes (a Unix socket address)");
  }
  if (!c.stream_socket_path.empty() && c.stream_socket_path == c.socket_path) {
    m.fail("stream_socket", "must differ from commands.socket");
  }
  if (c.socket_path.size() >= sizeof(sockaddr_un::sun_path)) {
    m.fail("socket",
           "must be shorter than " + std::to_string(sizeof(sockaddr_un::sun_path)) + " bytes (a Unix socket address)");
  }
  m.finish();
}

void read_motion(MapReader& top, DaemonConfig& c) {
  MapReader m = top.map_or_empty("motion");
  read_keys(m, kMotionKeys, c.motion);
  const controller::RobotModel& robot = c.scenario.robot;
  const auto n = static_cast<std::size_t>(robot.joint_count());
  c.motion.home_rad = m.numbers_or_zero("home_rad", n, finite());
  for (std::size_t i = 0; i < n; ++i) {
    const PositionRange range = goal_range(c, i);
    if (c.motion.home_rad[i] < range.min_rad || c.motion.home_rad[i] > range.max_rad) {
      m.fail("home_rad", "joint " + std::to_string(i + 1) + " must lie in " + goal_range_text(c, i));
    }
  }
  if (c.backend != BackendKind::Simulated &&
      c.motion.acceleration_max_rad_s2 > kQarmRatings[0].acceleration_max_rad_s2) {
    m.fail("acceleration_max_rad_s2", "must be at most the QArm's rated pi/3 rad/s^2 on a real device (usb, hil)");
  }
  m.finish();
}

/// The first key of the performance section in which `b` differs from `a` (and the 1-based
/// joint, 0 when not per joint); empty when they are the same.
std::string performance_difference(const controller::PerformanceSpec& a, const controller::PerformanceSpec& b,
                                   std::size_t& joint) {
  joint = 0;
  if (a.preset_time_s != b.preset_time_s) return "preset_time_s";
  if (a.start_rule != b.start_rule) return "envelope_start";
  if (a.h_u_max != b.h_u_max) return "h_u_max";
  if (a.preset_time_max_s != b.preset_time_max_s) return "preset_time_max_s";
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

void document_daemon_keys(std::vector<DocumentedKey>& out) {
  out.push_back({"telemetry.directory", "path", "required", "",
                 "where `telemetry.csv` (in `service`: `telemetry-0001.csv` ... one per run) and `summary.json` go"});
  document_keys(kLoopKeys, "loop.", out);
  document_keys(kLoopRunKeys, "loop.", out);
  document_keys(kOverrunKeys, "loop.overruns.", out);
  document_keys(kTelemetryRunKeys, "telemetry.", out);
  document_keys(kTelemetryKeys, "telemetry.", out);
  document_keys(kSafetyKeys, "safety.", out);
  document_keys(kStopKeys, "safety.stop.", out);
  document_collision_keys("safety.collision.", out);
  document_keys(kCommandKeys, "commands.", out);
  out.push_back({"commands.allowed_directories", "list of paths", "`[gains, trajectories]`", "1 to 16 entries",
                 "the only directories `qarmctl start FILE` and `reload FILE` read from (relative to this file); no "
                 "symbolic link below them is followed (docs/security.md)"});
  document_keys(kMotionKeys, "motion.", out);
  out.push_back({"motion.home_rad", "list of numbers, rad", "all 0",
                 "one per joint, inside its goal range (the position limits less `safety.position_margin_rad` and "
                 "the goal margin)",
                 "where `qarmctl home` moves the arm"});
  document_keys(kUsbKeys, "backend.usb.", out);
  document_keys(kHilKeys, "backend.hil.", out);
}

namespace {

std::vector<controller::JointTrajectory> read_trajectory_file(const YAML::Node& root, const std::string& path,
                                                              int joint_count, const FileReader& read,
                                                              const std::stop_token& stop, double* payload_kg) {
  MapReader top(root, path, "");
  top.text_or("name", "");
  const double payload = top.number_or("payload_kg", std::nan(""), in_range(0.0, 10.0));
  if (payload_kg != nullptr) *payload_kg = payload;
  auto trajectory = read_trajectory(top, joint_count, read, stop);
  top.finish();
  return trajectory;
}

}  // namespace

std::vector<controller::JointTrajectory> load_trajectory_file(const std::string& path, int joint_count,
                                                              double* payload_kg) {
  return read_trajectory_file(load_yaml_file(path), path, joint_count, read_config_file, {}, payload_kg);
}

std::vector<controller::JointTrajectory> load_trajectory_text(const std::string& path, const std::string& text,
                                                              int joint_count, const TrajectoryFileReader& read,
                                                              const std::stop_token& stop, double* payload_kg) {
  return read_trajectory_file(parse_yaml_text(text, path), path, joint_count, read, stop, payload_kg);
}

ControllerConfig load_reload_gains(const DaemonConfig& config, const std::string& path) {
  return load_reload_gains_text(config, path, read_config_file(path));
}

ControllerConfig load_reload_gains_text(const DaemonConfig& config, const std::string& path, const std::string& text) {
  const ParsedFile file{path, parse_yaml_text(text, path)};
  ControllerConfig next = read_gains(file, config.scenario.robot.joint_count());
  attach_robot_data(next, config.scenario.robot);
  if (next.law != config.scenario.controller.law) {
    fail_at(path, node_at(file.root, {"controller"}), "controller",
            "must stay " + config.scenario.controller.law + " in a reload (a different law needs a restart)", next.law);
  }
  std::size_t joint = 0;
  const std::string key =
      performance_difference(config.scenario.controller.ppc.performance, next.ppc.performance, joint);
  if (!key.empty()) {
    const YAML::Node node = node_at(file.root, {"performance", key});
    fail_at(path, node, "performance." + key,
            "must equal the running value in a reload" +
                (joint > 0 ? " (joint " + std::to_string(joint) + " differs)" : std::string()) +
                ": the envelope and velocity bounds hold for a whole run; change them with a restart",
            describe_value(node));
  }
  return next;
}

std::string clock_rule_broken(const DaemonConfig& config) {
  if (config.backend != BackendKind::Simulated && config.loop.clock == ClockKind::Virtual) {
    return "clock: virtual is for the simulated backend only; a real device (usb, hil) needs clock: real";
  }
  return {};
}

namespace {

// The configured trajectory is checked as a client's would be at `qarmctl start`.
void check_configured_trajectory(MapReader& top, const DaemonConfig& c) {
  if (const auto v = trajectory_violation(c, c.scenario.trajectory)) {
    top.fail("trajectory", "must stay inside the joint limits, c_2 and rated speed and acceleration: " + v->text);
  }
}

}  // namespace

DaemonConfig load_daemon_config(const std::string& path) {
  MapReader top(load_yaml_file(path), path, "");
  DaemonConfig c;
  c.source_file = path;
  Scenario& s = c.scenario;
  s.source_file = path;
  s.name = top.text_or("name", "qarmd");
  const ParsedFile robot_file = parse_file(referenced_file(top, "robot"));
  s.robot = read_robot_model(robot_file);
  const int n = s.robot.joint_count();
  const ParsedFile gains_file = parse_file(referenced_file(top, "gains"));
  s.controller = read_gains(gains_file, n);
  attach_robot_data(s.controller, s.robot);

  read_loop(top, c);
  read_controller_model(top, s.controller_model);
  s.trajectory = read_trajectory(top, n, read_config_file);
  s.velocity_estimator = read_velocity_estimator(top, s.period_s());

  MapReader backend = top.map("backend");
  c.backend = backend.choice("kind", kBackendNames, std::nullopt);
  if (c.backend == BackendKind::Simulated) {
    if (backend.has("usb")) backend.fail("usb", "applies only to kind: usb");
    if (backend.has("hil")) backend.fail("hil", "applies only to kind: hil");
    MapReader simulated = backend.map("simulated");
    read_plant(simulated, s.robot, s.plant);
    s.plant.nominal_model = s.controller_model;
    read_initial_state(simulated, s, s.initial);
    simulated.finish();
  } else {
    if (backend.has("simulated")) backend.fail("simulated", "applies only to kind: simulated");
    if (c.backend == BackendKind::Usb) {
      if (backend.has("hil")) backend.fail("hil", "applies only to kind: hil");
      MapReader usb = backend.map_or_empty("usb");
      read_keys(usb, kUsbKeys, c.usb);
      usb.finish();
    } else {
      if (backend.has("usb")) backend.fail("usb", "applies only to kind: usb");
      read_hil(backend, s.robot, c.hil);
    }
    check_robot_ratings(s.robot, robot_file);
    check_robot_describes_a_qarm(s.robot, robot_file);
    check_hardware_velocity_bounds(s, gains_file);
    check_hardware_envelope_start(s, gains_file);
    check_hardware_envelope_floor(s, gains_file);
    // The arm's state comes from the device; the loop reads it before any torque.
    s.initial.set_zero(n);
  }
  backend.finish();
  if (const std::string broken = clock_rule_broken(c); !broken.empty()) top.fail("loop", broken);

  read_telemetry(top, c);
  read_safety(top, c.safety, c.scenario.robot.joint_count());
  read_commands(top, c.commands);
  read_motion(top, c);
  if (c.backend != BackendKind::Simulated) check_hardware_safety(top, c);
  check_configured_trajectory(top, c);
  top.finish();
  return c;
}

}  // namespace qarm::config
