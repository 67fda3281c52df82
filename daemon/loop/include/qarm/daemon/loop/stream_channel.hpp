#pragma once
// The setpoint stream between the stream thread and the loop (docs/streaming.md): setpoints one
// way and the loop's state every cycle the other, through lock-free single-producer/single-
// consumer queues of fixed-size entries, each of the wire layout's own type (stream_layout.hpp);
// the loop's verdicts on the setpoints as relaxed atomic counters. Neither side ever waits: a
// full queue drops and counts.

#include <array>
#include <atomic>
#include <cstdint>

#include <boost/lockfree/spsc_queue.hpp>

#include "qarm/controller/enum_names.hpp"
#include "qarm/controller/types.hpp"
#include "qarm/daemon/loop/supervisor_state.hpp"
#include "qarm/stream/stream_layout.hpp"

namespace qarm::daemon::loop {

static_assert(stream::kJoints <= controller::kMaxJoints, "the stream's joints fit the loop's vectors");

/// The state a stream::State carries for `state`: the layout's own numbering (0 initialising,
/// 1 ready, 2 running, 3 holding, 4 stopping, 5 fault, 6 reflex); real-time safe.
constexpr std::uint32_t stream_state_number(SupervisorState state) noexcept {
  switch (state) {
    case SupervisorState::Initialising: return 0;
    case SupervisorState::Ready: return 1;
    case SupervisorState::Running: return 2;
    case SupervisorState::Holding: return 3;
    case SupervisorState::Stopping: return 4;
    case SupervisorState::Fault: return 5;
    case SupervisorState::Reflex: return 6;
  }
  return 0;
}

/// Why the loop did not take a setpoint.
enum class StreamVerdict : std::uint8_t {
  Accepted,
  NotStreaming,  ///< no stream follows: not started with --stream, or it slowed to rest
  NonFinite,
  Stale,          ///< sequence or t_s not after the last one taken
  TooFast,        ///< t_s less than half a control period after the last one taken
  OutsideLimits,  ///< a joint outside its position limits less safety.position_margin_rad
  Velocity,       ///< given, or implied by the positions, above the stream's speed limit
  Acceleration,   ///< given, or implied by the velocities, above motion.acceleration_max_rad_s2
  CannotStop,     ///< coasting a timeout and braking would leave the limits
  Jump,           ///< more than two periods' motion at the speed limit from where the reference is
  Superseded,     ///< a newer one arrived in the same cycle (the loop takes one a cycle)
};
inline constexpr int kStreamVerdicts = 11;
/// The names `qarmctl stats` and the state's counters use.
inline constexpr controller::EnumNames<StreamVerdict, kStreamVerdicts> kStreamVerdictNames{{
    {StreamVerdict::Accepted, "accepted"},
    {StreamVerdict::NotStreaming, "not_streaming"},
    {StreamVerdict::NonFinite, "non_finite"},
    {StreamVerdict::Stale, "stale"},
    {StreamVerdict::TooFast, "too_fast"},
    {StreamVerdict::OutsideLimits, "outside_limits"},
    {StreamVerdict::Velocity, "velocity"},
    {StreamVerdict::Acceleration, "acceleration"},
    {StreamVerdict::CannotStop, "cannot_stop"},
    {StreamVerdict::Jump, "jump"},
    {StreamVerdict::Superseded, "superseded"},
}};

struct StreamCounters {
  std::array<std::atomic<long>, kStreamVerdicts> verdicts{};  ///< by StreamVerdict
  std::atomic<long> timeouts{0};                              ///< streams that went silent
  std::atomic<long> setpoints_received{0};                    ///< handed to the loop
  std::atomic<long> setpoints_dropped{0};                     ///< the queue to the loop was full
  std::atomic<long> states_dropped{0};                        ///< the queue from the loop was full
  // The stream thread's.
  std::atomic<long> clients{0};          ///< connections taken
  std::atomic<long> clients_refused{0};  ///< refused: not allowed, or the one slot taken
  std::atomic<long> malformed{0};        ///< messages that are not a version 1 setpoint
  std::atomic<long> states_sent{0};
  std::atomic<long> states_unsent{0};  ///< the subscriber was not reading: dropped
};

class StreamChannel {
 public:
  static constexpr std::size_t kSetpointCapacity = 64;

  // Stream thread -> loop.
  bool push(const stream::Setpoint& s) noexcept {
    if (setpoints_.push(s)) {
      counters.setpoints_received.fetch_add(1, std::memory_order_release);
      return true;
    }
    counters.setpoints_dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  bool pop(stream::Setpoint& s) noexcept { return setpoints_.pop(s); }
  // Loop -> stream thread.
  void push(const stream::State& s) noexcept {
    if (!states_.push(s)) counters.states_dropped.fetch_add(1, std::memory_order_relaxed);
  }
  bool pop(stream::State& s) noexcept { return states_.pop(s); }
  /// Counts one verdict; loop only, real-time safe.
  void count(StreamVerdict v) noexcept {
    counters.verdicts[static_cast<std::size_t>(v)].fetch_add(1, std::memory_order_relaxed);
  }

  StreamCounters counters;
  /// A client is connected: the loop publishes its state only then, so a client that
  /// connects gets fresh states, never ones queued while nobody read them.
  std::atomic<bool> subscribed{false};

 private:
  boost::lockfree::spsc_queue<stream::Setpoint, boost::lockfree::capacity<kSetpointCapacity>> setpoints_;
  boost::lockfree::spsc_queue<stream::State, boost::lockfree::capacity<256>> states_;
};

}  // namespace qarm::daemon::loop
