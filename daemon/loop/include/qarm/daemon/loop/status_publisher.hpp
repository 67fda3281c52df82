#pragma once
// What the loop tells the other threads about itself: a LoopStatus to the command thread every
// kStatusDecimation cycles and at every change of state (its timing percentiles refreshed
// every kTimingRefreshCycles), and a stream::State to the stream's subscriber every cycle. It
// reads the loop's own data, which outlives it, through the references it is built with; each
// cycle adds what changes. Everything is real-time safe.

#include <optional>

#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/momentum_observer.hpp"
#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/types.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/cycle_timer.hpp"
#include "qarm/daemon/loop/latency_histogram.hpp"
#include "qarm/daemon/loop/motor_heat.hpp"
#include "qarm/daemon/loop/stream_channel.hpp"
#include "qarm/daemon/loop/stream_reference.hpp"
#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon::loop {

/// The loop's counts since it started.
struct LoopCounters {
  long runs = 0;
  long faults = 0;
  long faults_cleared = 0;
  long hal_errors = 0;
  long reloads = 0;
  long collisions = 0;
};

/// The loop's data the status is made from, by reference: the reading, the cycle's sample (its
/// reference, error and bound), the torque written, the run's envelope, the latest fault, the
/// counts, the timing and the stream's latency.
struct StatusSources {
  const controller::JointState& reading;
  const telemetry::TelemetrySample& sample;
  const controller::JointVector& torque;
  const controller::ReferenceSample& reference;
  const controller::PerformanceSpec& envelope;
  const std::optional<telemetry::FaultRecord>& fault;
  const LoopCounters& counters;
  const LoopTiming& timing;
  const LatencyHistogram& stream_latency;
  const MotorHeat& heat;
  const controller::MomentumObserver& observer;
  const controller::RigidBodyDynamics& nominal;  ///< the law's model, with the run's declared payload
};

/// What changes cycle by cycle.
struct CycleStatus {
  long index = 0;
  double t_s = 0.0;          ///< run time
  double reference_s = 0.0;  ///< the reference's own time
  SupervisorState state = SupervisorState::Initialising;
  bool torque_on = false;
  const controller::JointVector* dhat = nullptr;  ///< the law's estimate
  bool blending = false;
  bool hardware_parked = false;
  stream::StreamMode stream = stream::StreamMode::Off;
};

class StatusPublisher {
 public:
  static constexpr int kStatusDecimation = 10;      ///< a LoopStatus every this many cycles
  static constexpr int kTimingRefreshCycles = 250;  ///< its percentiles refreshed this often

  /// To `commands` and `stream` (either may be null: nothing goes there), at `period_s`, from
  /// `sources`; `configured` gives each joint's velocity bound.
  StatusPublisher(CommandChannel* commands, StreamChannel* stream, double period_s,
                  const controller::PerformanceSpec& configured, StatusSources sources) noexcept;

  /// A LoopStatus for this cycle, if it is due (or the state changed).
  void publish(const CycleStatus& cycle) noexcept;
  /// The next publish() goes out whatever the cycle (a command was answered).
  void publish_next() noexcept { published_state_ = SupervisorState::Initialising; }
  /// The cycle's state to the stream's subscriber, if one listens.
  void publish_stream(const CycleStatus& cycle, const StreamReference& reference) noexcept;

 private:
  CommandChannel* commands_;
  StreamChannel* stream_;
  double period_s_;
  StatusSources sources_;
  LoopStatus status_;
  stream::State stream_state_;
  SupervisorState published_state_ = SupervisorState::Initialising;
};

}  // namespace qarm::daemon::loop
