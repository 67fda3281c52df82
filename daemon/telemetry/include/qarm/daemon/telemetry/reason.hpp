#pragma once
// One vocabulary of why things happen in qarmd: a fault, a refused command, what an accepted
// command did, the cause of a state change. One table (reason.cpp) gives each reason its
// machine name (log, JSON, telemetry, summaries) and its explanation for a person; code
// compares reasons as enums, and strings appear only at the edge.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace qarm::daemon::telemetry {

enum class Reason : std::uint8_t {
  None,
  // The supervisor's checks of a reading.
  NonFiniteState,
  EncoderJump,
  PositionLimit,
  VelocityLimit,
  FrozenSensor,
  EnvelopeExit,
  StartVelocity,
  // The supervisor's checks of a command.
  NonFiniteCommand,
  TorqueOverload,
  // The supervisor's checks of what the motors report (usb, hil).
  MotorOverTemperature,
  CurrentOverload,
  // The law's own (controller::FaultReason).
  NonFiniteReference,
  PositionBarrier,
  VelocityBarrier,
  SingularPrediction,
  DynamicsFailure,
  // The hardware (hal::HalStatus).
  HalTimeout,
  HalDisconnected,
  HalDeviceFault,
  HalBadFrame,
  // The loop's timing and its own actions.
  Overrun,
  OverrunConsecutive,
  OverrunWindow,
  TorqueOffUnconfirmed,
  // A command refused.
  StartOutsideEnvelope,
  StartNeedsWiderEnvelope,
  StartNeedsLongerPresetTime,
  StartNoVelocityRoom,
  StartNoAccelerationRoom,
  FaultLatched,
  AlreadyRunning,
  HoldingStopFirst,
  MoveWhileRunning,
  MoveNotFromHold,
  StreamEnded,
  NotRunning,
  NoFault,
  RecoveryFailed,
  BlendInProgress,
  NoLaw,
  // What an accepted command did.
  Started,
  Resumed,
  Stopping,
  Holding,
  Moving,
  Streaming,
  TorqueAlreadyOff,
  Parked,
  Cleared,
  Blending,
  Swapped,
  // Why the state changed.
  StateReadAndChecked,
  Start,
  StartCommand,
  StopRequested,
  StopCommand,
  DurationReached,
  StopComplete,
  TorqueOffRequested,
  Resume,
  HoldCommand,
  MoveCommand,
  MotionComplete,
  StreamStart,
  StreamTimeout,
  FaultCleared,
  // Recovery from a position limit (qarmctl recover).
  RecoverTooFar,
  Recovering,
  RecoverCommand,
  RecoveryComplete,
  // The motor heat model (loop::MotorHeat).
  ThermalWarning,
  ThermalLimit,
  ThermalOverload,
  // The collision reflex (a contact the momentum observer saw).
  Collision,
  CollisionLatched,
  CollisionCleared,
};

/// The machine name: `position_limit`, `hal_timeout`, ...; real-time safe.
std::string_view to_string(Reason reason) noexcept;
/// The reason of a machine name, if it is one.
std::optional<Reason> parse_reason(std::string_view name) noexcept;
/// What it means, for a person, with {joint}, {value}, {limit} and {detail} where a finding
/// fills them in (describe()).
std::string_view explanation(Reason reason) noexcept;
/// The outcome of one check, or what a command came to: the reason (None: it passed), the
/// joint (0-based, -1 when not joint-specific), what was measured and what it was held
/// against, in the check's own units.
struct Finding {
  Reason reason = Reason::None;
  int joint = -1;
  double value = 0.0;
  double limit = 0.0;

  [[nodiscard]] constexpr bool ok() const noexcept { return reason == Reason::None; }
  static constexpr Finding pass() noexcept { return {}; }
  static constexpr Finding of(Reason why, int joint_index = -1, double measured = 0.0,
                              double held_against = 0.0) noexcept {
    return {why, joint_index, measured, held_against};
  }
};

/// The explanation of `finding` with its joint ("joint 2", or "the arm"), value and limit
/// filled in, and `detail` where the explanation asks for it. Not real-time safe.
std::string describe(const Finding& finding, std::string_view detail = {});

}  // namespace qarm::daemon::telemetry
