#include "qarm/daemon/telemetry/reason.hpp"

#include <array>
#include <cstdio>

namespace qarm::daemon::telemetry {
namespace {

struct ReasonEntry {
  Reason reason;
  std::string_view name;
  std::string_view text;
};

// In the enum's order: a reason's entry is at its own index (checked below).
constexpr std::array kReasons{
    ReasonEntry{Reason::None, "none", "nothing"},
    ReasonEntry{Reason::NonFiniteState, "non_finite_state", "{joint} reads a non-finite state"},
    ReasonEntry{Reason::EncoderJump, "encoder_jump",
                "{joint}'s position moved {value} rad in one cycle, more than {limit} rad"},
    ReasonEntry{Reason::PositionLimit, "position_limit", "{joint} is at {value} rad, outside its limit {limit} rad"},
    ReasonEntry{Reason::VelocityLimit, "velocity_limit",
                "{joint} moves at {value} rad/s, beyond its hard limit {limit} rad/s"},
    ReasonEntry{Reason::FrozenSensor, "frozen_sensor",
                "{joint}'s position stopped changing while its velocity implies {value} rad of motion "
                "(at most {limit} rad)"},
    ReasonEntry{Reason::EnvelopeExit, "envelope_exit",
                "{joint}'s error {value} rad is outside the envelope lambda = {limit} rad after T_p"},
    ReasonEntry{Reason::StartVelocity, "start_velocity", "{joint} moves at {value} rad/s, not below {limit} rad/s"},
    ReasonEntry{Reason::NonFiniteCommand, "non_finite_command", "the law's torque for {joint} is not finite"},
    ReasonEntry{Reason::TorqueOverload, "torque_overload",
                "the law asked {joint} for more than its instantaneous rating (clamped to it) for {value} s, longer "
                "than {limit} s"},
    ReasonEntry{Reason::MotorOverTemperature, "motor_over_temperature",
                "{joint}'s motor is at {value} C, above its limit {limit} C"},
    ReasonEntry{Reason::CurrentOverload, "current_overload",
                "{joint}'s motor current stayed above its instantaneous rating for {value} s, longer than {limit} s"},
    ReasonEntry{Reason::NonFiniteReference, "non_finite_reference", "the trajectory gave a non-finite reference"},
    ReasonEntry{Reason::PositionBarrier, "position_barrier",
                "{joint}'s error reached the law's barrier h_1 lambda (g_1 = 0)"},
    ReasonEntry{Reason::VelocityBarrier, "velocity_barrier",
                "{joint}'s velocity reached the law's barrier h_2 c_2 (g_2 = 0)"},
    ReasonEntry{Reason::SingularPrediction, "singular_prediction",
                "the law's prediction of alphadot_1 became singular ({joint})"},
    ReasonEntry{Reason::DynamicsFailure, "dynamics_failure", "the rigid-body dynamics refused the state"},
    ReasonEntry{Reason::HalTimeout, "hal_timeout", "the hardware did not answer within its timeout (timeout)"},
    ReasonEntry{Reason::HalDisconnected, "hal_disconnected", "the hardware is gone (disconnected)"},
    ReasonEntry{Reason::HalDeviceFault, "hal_device_fault",
                "the hardware reports a fault (device_fault: an e-stop, its watchdog, or a joint's status)"},
    ReasonEntry{Reason::HalBadFrame, "hal_bad_frame", "the hardware's answers were malformed (bad_frame)"},
    ReasonEntry{Reason::Overrun, "overrun", "a cycle ended {value} s after its deadline (period {limit} s)"},
    ReasonEntry{Reason::OverrunConsecutive, "overrun_consecutive",
                "{value} cycles in a row ended after their deadline ({limit} allowed)"},
    ReasonEntry{Reason::OverrunWindow, "overrun_window", "{value} overruns came within {limit} cycles"},
    ReasonEntry{Reason::TorqueOffUnconfirmed, "torque_off_unconfirmed", "the hardware did not confirm the torque off"},
    ReasonEntry{Reason::StartOutsideEnvelope, "start_outside_envelope",
                "{joint}: the initial error {value} rad is not inside the envelope's start h_u lambda0 = {limit} rad; "
                "bring the arm nearer the trajectory's start or choose another trajectory"},
    ReasonEntry{Reason::StartNeedsWiderEnvelope, "start_needs_wider_envelope",
                "{joint}: the initial error {value} rad needs h_u = {limit}, above performance.h_u_max; "
                "bring the arm nearer the trajectory's start or raise h_u_max"},
    ReasonEntry{Reason::StartNeedsLongerPresetTime, "start_needs_longer_preset_time",
                "{joint}: the initial error {value} rad needs T_p = {limit} s to close within its velocity bound "
                "and torque, above performance.preset_time_max_s; bring the arm nearer the trajectory's start "
                "or raise preset_time_max_s"},
    ReasonEntry{Reason::StartNoVelocityRoom, "start_no_velocity_room",
                "{joint}: the reference moves as fast as the velocity bound lets the law ask for ({limit} rad/s "
                "left); slow the trajectory or raise c_2"},
    ReasonEntry{Reason::StartNoAccelerationRoom, "start_no_acceleration_room",
                "{joint}: gravity (taken 30 % above the model) and friction at speed leave {limit} rad/s^2 of "
                "the continuous torque rating at the start; the arm cannot be carried from there within its "
                "ratings"},
    ReasonEntry{Reason::FaultLatched, "fault_latched", "a fault is latched: qarmctl clear-fault first"},
    ReasonEntry{Reason::AlreadyRunning, "already_running", "a run is under way: qarmctl stop first"},
    ReasonEntry{Reason::HoldingStopFirst, "holding_stop_first",
                "holding: qarmctl start without a trajectory resumes; a new trajectory needs qarmctl stop first"},
    ReasonEntry{Reason::MoveWhileRunning, "move_while_running",
                "a run is under way: qarmctl hold first, then move-to or home from where it holds"},
    ReasonEntry{Reason::MoveNotFromHold, "move_not_from_hold",
                "{joint}: the move starts {value} rad from where the reference holds (the reference was still "
                "slowing to rest); try again"},
    ReasonEntry{Reason::StreamEnded, "stream_ended",
                "the stream slowed to rest and holds: qarmctl start --stream to stream again, move-to, or stop"},
    ReasonEntry{Reason::NotRunning, "not_running", "nothing is running to hold"},
    ReasonEntry{Reason::NoFault, "no_fault", "no fault is latched"},
    ReasonEntry{Reason::RecoveryFailed, "recovery_failed", "the hardware could not be recovered: {detail}"},
    ReasonEntry{Reason::BlendInProgress, "blend_in_progress", "the previous reload is still blending in; try again"},
    ReasonEntry{Reason::NoLaw, "no_law", "the reload carried no law"},
    ReasonEntry{Reason::Started, "started", "a run started"},
    ReasonEntry{Reason::Resumed, "resumed", "the run resumed along its path"},
    ReasonEntry{Reason::Stopping, "stopping", "the controlled stop is under way"},
    ReasonEntry{Reason::Holding, "holding", "the reference slows to rest along its path and holds"},
    ReasonEntry{Reason::Moving, "moving", "the arm moves to the goal, then holds there"},
    ReasonEntry{Reason::Streaming, "streaming", "the reference follows the setpoint stream"},
    ReasonEntry{Reason::TorqueAlreadyOff, "torque_already_off", "the torque was off already"},
    ReasonEntry{Reason::Parked, "parked", "the loop leaves the hardware alone while it is recovered"},
    ReasonEntry{Reason::Cleared, "cleared", "the fault is cleared; the torque stays off"},
    ReasonEntry{Reason::Blending, "blending", "the new gains are blended in"},
    ReasonEntry{Reason::Swapped, "swapped", "the new gains are in use"},
    ReasonEntry{Reason::StateReadAndChecked, "state_read_and_checked", "the first reading passed its checks"},
    ReasonEntry{Reason::Start, "start", "the run started with qarmd"},
    ReasonEntry{Reason::StartCommand, "start_command", "qarmctl start"},
    ReasonEntry{Reason::StopRequested, "stop_requested", "a stop was asked for (a signal)"},
    ReasonEntry{Reason::StopCommand, "stop_command", "qarmctl stop"},
    ReasonEntry{Reason::DurationReached, "duration_reached", "the run reached its duration"},
    ReasonEntry{Reason::StopComplete, "stop_complete", "the controlled stop ended"},
    ReasonEntry{Reason::TorqueOffRequested, "torque_off_requested", "the torque off was asked for (a second signal)"},
    ReasonEntry{Reason::Resume, "resume", "qarmctl start while holding"},
    ReasonEntry{Reason::HoldCommand, "hold_command", "qarmctl hold"},
    ReasonEntry{Reason::MoveCommand, "move_command", "qarmctl move-to or home"},
    ReasonEntry{Reason::MotionComplete, "motion_complete", "the trajectory reached its last waypoint; holding there"},
    ReasonEntry{Reason::StreamStart, "stream_start", "qarmctl start --stream"},
    ReasonEntry{Reason::StreamTimeout, "stream_timeout",
                "no setpoint for commands.stream_timeout_s: the reference slows to rest and holds"},
    ReasonEntry{Reason::FaultCleared, "fault_cleared", "qarmctl clear-fault"},
    ReasonEntry{Reason::RecoverTooFar, "recover_too_far",
                "{joint} is at {value} rad, further outside its limit {limit} rad than safety.recover_max_rad: "
                "move it back inside by hand with the torque off, then qarmctl clear-fault"},
    ReasonEntry{Reason::Recovering, "recovering",
                "the arm moves back inside its limits at safety.recover_speed_rad_s, then stops"},
    ReasonEntry{Reason::RecoverCommand, "recover_command", "qarmctl recover"},
    ReasonEntry{Reason::RecoveryComplete, "recovery_complete", "the arm is back inside its limits"},
    ReasonEntry{Reason::ThermalWarning, "thermal_warning",
                "{joint}'s motor heat model is at {value} % of its limit, past the warning at {limit} %"},
    ReasonEntry{Reason::ThermalLimit, "thermal_limit",
                "{joint}'s motor heat model is at {value} % of its limit ({limit} %): the arm slows to rest and holds "
                "until it cools; qarmctl stop takes the torque off"},
    ReasonEntry{
        Reason::ThermalOverload, "thermal_overload",
        "{joint}'s motor heat model reached {value} % of its limit while holding (at most {limit} %): torque off"},
    ReasonEntry{Reason::Collision, "collision",
                "{joint} met something: an external torque of {value} N m estimated, past the threshold {limit} N m; "
                "the run is abandoned and the arm held compliantly (safety.collision.reaction) until qarmctl "
                "clear-fault"},
    ReasonEntry{Reason::CollisionLatched, "collision_latched",
                "a collision is latched: the arm is held compliantly; clear what it met, then qarmctl clear-fault"},
    ReasonEntry{Reason::CollisionCleared, "collision_cleared",
                "qarmctl clear-fault after a collision: the law holds the arm where it stands"},
};

constexpr bool in_enum_order() {
  for (std::size_t i = 0; i < kReasons.size(); ++i) {
    if (static_cast<std::size_t>(kReasons[i].reason) != i) return false;
  }
  return static_cast<std::size_t>(Reason::CollisionCleared) + 1 == kReasons.size();
}
static_assert(in_enum_order(), "kReasons lists every reason once, in the enum's order");

const ReasonEntry& entry(Reason reason) noexcept {
  const auto i = static_cast<std::size_t>(reason);
  return i < kReasons.size() ? kReasons[i] : kReasons[0];
}

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

}  // namespace

std::string_view to_string(Reason reason) noexcept { return entry(reason).name; }

std::string_view explanation(Reason reason) noexcept { return entry(reason).text; }

std::optional<Reason> parse_reason(std::string_view name) noexcept {
  for (const ReasonEntry& e : kReasons) {
    if (e.name == name) return e.reason;
  }
  return std::nullopt;
}

std::string describe(const Finding& finding, std::string_view detail) {
  const std::string_view text = explanation(finding.reason);
  const std::string joint = finding.joint >= 0 ? "joint " + std::to_string(finding.joint + 1) : "the arm";
  std::string out;
  for (std::size_t i = 0; i < text.size();) {
    const auto fill = [&](std::string_view field, const std::string& with) {
      if (text.substr(i, field.size()) != field) return false;
      out += with;
      i += field.size();
      return true;
    };
    if (fill("{joint}", joint) || fill("{value}", number(finding.value)) || fill("{limit}", number(finding.limit)) ||
        fill("{detail}", std::string(detail))) {
      continue;
    }
    out += text[i++];
  }
  return out;
}

}  // namespace qarm::daemon::telemetry
