#pragma once
// qarmd's configuration (config/qarmd.yaml): the files it loads, the backend, the loop's timing
// and real-time set-up, telemetry and the supervisor's safety limits, validated at load.

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <stdexcept>
#include <stop_token>
#include <string>
#include <vector>

#include "qarm/config/scenario.hpp"
#include "qarm/controller/enum_names.hpp"

namespace qarm::config {

enum class BackendKind : std::uint8_t { Simulated, Usb, Hil };
/// How the hil backend drives the joints: PWM duty through the motor model, or current.
enum class HilDrive : std::uint8_t { Pwm, Current };
enum class ClockKind : std::uint8_t { Real, Virtual };
/// What happens when SCHED_FIFO, mlockall or the CPU affinity cannot be had.
enum class RealtimePolicy : std::uint8_t { Required, BestEffort };
/// run: the trajectory starts at launch and the process ends with the run. service: qarmd
/// starts with the torque off and waits for commands; runs, stops and faults come and go
/// until SIGTERM/SIGINT.
enum class DaemonMode : std::uint8_t { Run, Service };

/// The names qarmd.yaml uses.
inline constexpr controller::EnumNames<BackendKind, 3> kBackendNames{
    {{BackendKind::Simulated, "simulated"}, {BackendKind::Usb, "usb"}, {BackendKind::Hil, "hil"}}};
inline constexpr controller::EnumNames<HilDrive, 2> kHilDriveNames{
    {{HilDrive::Pwm, "pwm"}, {HilDrive::Current, "current"}}};
inline constexpr controller::EnumNames<ClockKind, 2> kClockNames{
    {{ClockKind::Real, "real"}, {ClockKind::Virtual, "virtual"}}};
inline constexpr controller::EnumNames<RealtimePolicy, 2> kRealtimePolicyNames{
    {{RealtimePolicy::Required, "required"}, {RealtimePolicy::BestEffort, "best_effort"}}};
inline constexpr controller::EnumNames<DaemonMode, 2> kDaemonModeNames{
    {{DaemonMode::Run, "run"}, {DaemonMode::Service, "service"}}};
constexpr std::string_view to_string(BackendKind v) noexcept { return controller::name_in(kBackendNames, v); }
constexpr std::string_view to_string(HilDrive v) noexcept { return controller::name_in(kHilDriveNames, v); }
constexpr std::string_view to_string(ClockKind v) noexcept { return controller::name_in(kClockNames, v); }
constexpr std::string_view to_string(RealtimePolicy v) noexcept { return controller::name_in(kRealtimePolicyNames, v); }
constexpr std::string_view to_string(DaemonMode v) noexcept { return controller::name_in(kDaemonModeNames, v); }

/// The graded overrun policy: either count reached is a safe stop (torque off).
/// What overruns past the policy do: fault (every real device), or are counted and reported
/// only (the simulated arm, whose time a stall pauses: docs/daemon.md).
enum class OverrunAction : std::uint8_t { Fault, Count };
inline constexpr controller::EnumNames<OverrunAction, 2> kOverrunActionNames{
    {{OverrunAction::Fault, "fault"}, {OverrunAction::Count, "count"}}};
constexpr std::string_view to_string(OverrunAction v) noexcept { return controller::name_in(kOverrunActionNames, v); }

struct OverrunPolicy {
  int max_consecutive = 3;  ///< this many overruns in a row
  int max_in_window = 10;   ///< or this many within window_cycles
  int window_cycles = 500;
  OverrunAction action = OverrunAction::Fault;
};

/// The loop's mode, clock and real-time set-up. Its period and each run's duration are the run's
/// (Scenario::period_ns, duration_s), filled from this section's rate_hz and duration_s.
struct LoopConfig {
  DaemonMode mode = DaemonMode::Run;
  ClockKind clock = ClockKind::Real;
  int priority = 80;  ///< SCHED_FIFO priority, 1..99
  int cpu = -1;       ///< CPU the loop thread is pinned to; -1: any
  RealtimePolicy realtime = RealtimePolicy::BestEffort;
  OverrunPolicy overruns;
};

/// Where telemetry goes. Its decimation is the run's (Scenario::telemetry_decimation).
struct TelemetryConfig {
  std::string directory;      ///< telemetry.csv and summary.json go here
  int queue_capacity = 8192;  ///< samples the loop may be ahead of the writer
};

/// How the run ends on a stop request or at the end of its duration: the reference is slowed
/// to rest along its path over decelerate_s, held for hold_s, then torque goes off. Both 0:
/// torque off at once.
struct StopConfig {
  double decelerate_s = 0.5;
  double hold_s = 0.5;
};

/// What the supervisor checks every cycle.
struct SafetyConfig {
  double velocity_limit_factor = 1.2;   ///< hard limit = factor * c2 (factor * the robot's speed where c2 = inf)
  double position_margin_rad = 0.0;     ///< the position limits, shrunk by this
  double overshoot_margin_rad = 0.004;  ///< goals stay lambda_inf + this inside those limits
  double torque_overload_s = 0.1;       ///< the law above the instantaneous rating longer than this: fault
  double thermal_warning_pct = 90.0;    ///< the motor heat model's warning [% of its limit]
  double thermal_fault_pct = std::numeric_limits<double>::infinity();  ///< held, still heating: fault [%]
  double thermal_start_pct = 50.0;                                     ///< what a fresh start assumes [%]
  double ambient_temperature_c = 25.0;                                 ///< the room
  bool envelope_fault = true;                                          ///< |e| >= lambda after T_p: fault
  double encoder_jump_rad = 0.05;           ///< a position step larger than this in one cycle: fault
  double frozen_sensor_motion_rad = 0.003;  ///< motion the reported velocity implies while the position stays put
  int hal_error_cycles = 1;                 ///< this many failed reads in a row: fault
  double motor_temperature_max_c = 50.0;    ///< a motor hotter than this (where the device reports it): fault
  double current_overload_s = 0.1;          ///< |i| above the instantaneous rating longer than this: fault
  double recover_max_rad = 0.05;            ///< qarmctl recover brings a joint back from at most this far out
  double recover_speed_rad_s = 0.05;        ///< and at most this fast
  StopConfig stop;
  CollisionConfig collision;
};

/// The command socket (qarmctl) and hot reload.
/// Motion on demand (`qarmctl move-to`, `home`) and the acceleration every trajectory keeps.
struct MotionConfig {
  double speed_fraction = 0.5;  ///< a move's peak speed: this x min(c_2, the QArm's rated speed)
  double acceleration_max_rad_s2 = 1.0471975511965976;  ///< every trajectory's, a move's peak (rated: pi/3)
  std::vector<double> home_rad;                         ///< `qarmctl home`'s goal, one per joint
};

struct CommandConfig {
  std::string socket_path;             ///< empty: no socket (SIGHUP still reloads)
  std::string socket_group;            ///< the socket's group, whose members may connect; empty: qarmd's own
  double reload_blend_s = 0.1;         ///< the torque moves from the old law's to the new one's over this
  double client_idle_timeout_s = 5.0;  ///< a client without a whole request this long is closed
  double request_timeout_s = 2.0;      ///< a request must be whole this long after its first byte
  int max_clients = 8;                 ///< the last one is kept for root and qarmd's own user
  int max_tail_clients = 2;            ///< tail streams at once
  std::string stream_socket_path;      ///< the setpoint stream's socket; empty: none
  double stream_timeout_s = 0.1;       ///< no setpoint this long: the stream slows to rest and holds
  /// The only directories a file named by a client (start FILE, reload FILE) is read from;
  /// absolute. Default: gains/ and trajectories/ beside the configuration file.
  std::vector<std::string> allowed_directories;
};

/// The QFLEX-2-style USB device (docs/usb_protocol.md).
struct UsbBackendConfig {
  int vendor_id = 0x1209;   ///< pid.codes test VID
  int product_id = 0x0001;  ///< pid.codes test PID
  std::string serial;       ///< empty: the first matching device
  int transfer_timeout_ms = 1;
  int handshake_timeout_ms = 100;
};

/// A stock QArm through Quanser's HIL SDK (docs/hardware.md): the library, the board, and the
/// options and channels of the board's driver.
struct HilBackendConfig {
  using Channels = std::array<std::uint32_t, 4>;
  std::string library = "libhil.so";
  std::string board_type = "qarm_usb";
  std::string board_identifier = "0";
  HilDrive drive = HilDrive::Pwm;
  std::string pwm_options = "j0_mode=1;j1_mode=1;j2_mode=1;j3_mode=1;gripper_mode=0;";
  std::string current_options;  ///< required for drive: current
  std::string safe_options = "j0_mode=0;j1_mode=0;j2_mode=0;j3_mode=0;gripper_mode=0;";
  double supply_voltage_v = 12.0;
  Channels position_channels{1000, 1001, 1002, 1003};
  Channels speed_channels{3000, 3001, 3002, 3003};
  Channels current_channels{5, 6, 7, 8};
  Channels temperature_channels{10000, 10001, 10002, 10003};
  Channels pwm_channels{11000, 11001, 11002, 11003};
  Channels current_command_channels{};  ///< required for drive: current
  Channels position_command_channels{1000, 1001, 1002, 1003};

  /// The options and the channels of the configured drive.
  [[nodiscard]] const std::string& drive_options() const {
    return drive == HilDrive::Current ? current_options : pwm_options;
  }
  [[nodiscard]] const Channels& drive_channels() const {
    return drive == HilDrive::Current ? current_command_channels : pwm_channels;
  }
};

struct DaemonConfig {
  std::string source_file;
  BackendKind backend = BackendKind::Simulated;
  /// Robot, gains, trajectory, estimator, and for the simulated backend its plant and initial
  /// state; its period_ns, duration_s and telemetry_decimation come from `loop` and `telemetry`.
  Scenario scenario;
  UsbBackendConfig usb;  ///< backend: usb only
  HilBackendConfig hil;  ///< backend: hil only
  LoopConfig loop;
  TelemetryConfig telemetry;
  SafetyConfig safety;
  CommandConfig commands;
  MotionConfig motion;
};

/// Loads config/qarmd.yaml and every file it names (paths relative to it); throws ConfigError.
DaemonConfig load_daemon_config(const std::string& path);

/// The rule a clock and backend must keep, broken: empty when `config` keeps it. A real arm
/// on a time base that jumps would get the trajectory and the law's period wrong, so only
/// the simulated backend may run on the virtual clock. Checked at load and again after the
/// command line's --clock.
std::string clock_rule_broken(const DaemonConfig& config);

/// A trajectory file for `qarmctl start FILE`: `trajectory:`, one entry per joint of the
/// robot or a map of waypoints, as in qarmd.yaml, and optionally the `payload_kg` the arm
/// carries along it (into `payload_kg`, NaN when the file gives none); throws ConfigError.
std::vector<controller::JointTrajectory> load_trajectory_file(const std::string& path, int joint_count,
                                                              double* payload_kg = nullptr);
/// Reads a file a trajectory file names (its waypoints' CSV), given its resolved path.
using TrajectoryFileReader = std::function<std::string(const std::string& path)>;
/// The same from text already read from `path` (a file a client named); a CSV it names is read
/// through `read`, under the same rules. Throws LoadCancelled once `stop` is requested.
std::vector<controller::JointTrajectory> load_trajectory_text(const std::string& path, const std::string& text,
                                                              int joint_count, const TrajectoryFileReader& read,
                                                              const std::stop_token& stop = {},
                                                              double* payload_kg = nullptr);

/// Where the static torque, the gravity of the law's model with `payload_kg` more at the tool,
/// first exceeds a joint's continuous rating along `trajectory`: sampled every 10 ms over each
/// waypoint list, one period of each sinusoid, or the run's duration (at most 10 minutes).
struct StaticTorqueExcess {
  int joint = 0;  ///< 1-based
  double t_s = 0.0;
  double torque_nm = 0.0;
  double limit_nm = 0.0;
  std::string text;  ///< "joint J at t = T s needs N N m to hold against gravity with the P kg payload, ..."
};
std::optional<StaticTorqueExcess> static_torque_excess(const DaemonConfig& config,
                                                       const std::vector<controller::JointTrajectory>& trajectory,
                                                       double payload_kg, const std::stop_token& stop = {});

/// Where a goal may lie for one joint [rad].
struct PositionRange {
  double min_rad = 0.0, max_rad = 0.0;
};
/// How far inside its position limits (less safety.position_margin_rad) every goal, waypoint
/// and setpoint of joint `joint` (0-based) stays [rad]: the tracking error the envelope allows
/// after T_p (lambda_inf_rad) plus safety.overshoot_margin_rad, so that an arm that follows a
/// reference at the edge of this range within its envelope stays inside its limits.
double goal_margin_rad(const DaemonConfig& config, std::size_t joint);
/// The joint's position limits less safety.position_margin_rad and the goal margin.
PositionRange goal_range(const DaemonConfig& config, std::size_t joint);
/// That range and where it comes from, for a refusal: "[-1.5, 1.2] rad: its limits less ...".
std::string goal_range_text(const DaemonConfig& config, std::size_t joint);

/// Thrown by a check or a load that was asked to give up (its std::stop_token).
class LoadCancelled : public std::runtime_error {
 public:
  LoadCancelled();
};

/// What trajectory_violation checks: everything, or (a move, whose ends were checked and
/// between which it runs straight) the speed and acceleration only.
enum class TrajectoryCheck : std::uint8_t { Whole, Motion };

/// Where a trajectory first leaves what the configuration allows.
struct TrajectoryViolation {
  enum class Quantity : std::uint8_t { Position, Speed, Acceleration };
  int joint = 0;  ///< 1-based
  double t_s = 0.0;
  Quantity quantity = Quantity::Position;
  double value = 0.0;  ///< the position there, or the magnitude of its speed or acceleration
  double limit = 0.0;  ///< the bound it crosses: the side of the goal range, c_2 or the rated speed, the acceleration
  int segment = -1;    ///< waypoints: the 1-based segment it is in; -1 for any other kind
  /// "joint J at t = T s: its ... " (waypoints: "joint J in segment K (waypoints K to K+1, t = A
  /// to B s) at t = T s: ..."), with the key that sets the bound.
  std::string text;
};

/// The first place `trajectory` leaves what `config` allows: a joint's goal range
/// (goal_range), c_2, motion.acceleration_max_rad_s2, and on a real device the QArm's rated
/// speed; none when it keeps them all. Over one period of each sinusoid, or the run's duration,
/// or until a ramp has left the limits; waypoints segment by segment. Throws LoadCancelled once
/// `stop` is requested.
std::optional<TrajectoryViolation> trajectory_violation(const DaemonConfig& config,
                                                        const std::vector<controller::JointTrajectory>& trajectory,
                                                        TrajectoryCheck check = TrajectoryCheck::Whole,
                                                        const std::stop_token& stop = {});

/// The limits a move keeps under `config`: per joint, motion.speed_fraction x min(c_2, the
/// QArm's rated speed), and motion.acceleration_max_rad_s2.
controller::MoveLimits move_limits(const DaemonConfig& config);

/// A gain file for a hot reload of the running `config`: valid on its own, the same law, and
/// the same performance section (the envelope and velocity bounds hold for a whole run);
/// given the robot's torque limits and friction and the loop's period. Throws ConfigError.
ControllerConfig load_reload_gains(const DaemonConfig& config, const std::string& path);
/// The same from text already read from `path` (a file a client named).
ControllerConfig load_reload_gains_text(const DaemonConfig& config, const std::string& path, const std::string& text);

}  // namespace qarm::config
