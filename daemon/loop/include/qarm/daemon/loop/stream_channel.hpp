#pragma once
// The setpoint stream between the stream thread and the loop (docs/streaming.md): setpoints one
// way and the loop's state every cycle the other, through lock-free single-producer/single-
// consumer queues of fixed-size entries; the loop's verdicts on the setpoints as relaxed
// atomic counters. Neither side ever waits: a full queue drops and counts.

#include <array>
#include <atomic>
#include <cstdint>

#include <boost/lockfree/spsc_queue.hpp>

#include "qarm/controller/enum_names.hpp"
#include "qarm/daemon/loop/supervisor_state.hpp"

namespace qarm::daemon {

inline constexpr int kStreamJoints = 4;
using StreamJoints = std::array<double, kStreamJoints>;

/// A setpoint as the stream thread decoded it (stream_layout.hpp's fields).
struct StreamSetpoint {
  std::uint32_t flags = 0;  ///< bit 0: dq given, bit 1: ddq given
  std::uint64_t sequence = 0;
  double t_s = 0.0;
  std::uint64_t sent_ns = 0;
  StreamJoints q{}, dq{}, ddq{};
};

/// What a stream is doing (stream_layout.hpp's StreamMode).
enum class StreamMode : std::uint32_t { Off = 0, Following = 1, Slowing = 2, Held = 3 };

/// The loop at one cycle, for the stream's subscriber.
struct StreamSample {
  SupervisorState state = SupervisorState::Initialising;
  std::uint64_t cycle = 0;
  std::uint64_t sequence = 0;
  double t_s = 0.0;
  StreamMode mode = StreamMode::Off;
  std::uint32_t rejected = 0;
  StreamJoints q{}, dq{}, q_ref{}, e{}, bound{}, tau{};
};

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
  bool push(const StreamSetpoint& s) noexcept {
    if (setpoints_.push(s)) {
      counters.setpoints_received.fetch_add(1, std::memory_order_release);
      return true;
    }
    counters.setpoints_dropped.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  bool pop(StreamSetpoint& s) noexcept { return setpoints_.pop(s); }
  // Loop -> stream thread.
  void push(const StreamSample& s) noexcept {
    if (!states_.push(s)) counters.states_dropped.fetch_add(1, std::memory_order_relaxed);
  }
  bool pop(StreamSample& s) noexcept { return states_.pop(s); }
  /// Counts one verdict; loop only, real-time safe.
  void count(StreamVerdict v) noexcept {
    counters.verdicts[static_cast<std::size_t>(v)].fetch_add(1, std::memory_order_relaxed);
  }

  StreamCounters counters;
  /// A client is connected: the loop publishes its state only then, so a client that
  /// connects gets fresh states, never ones queued while nobody read them.
  std::atomic<bool> subscribed{false};

 private:
  boost::lockfree::spsc_queue<StreamSetpoint, boost::lockfree::capacity<kSetpointCapacity>> setpoints_;
  boost::lockfree::spsc_queue<StreamSample, boost::lockfree::capacity<256>> states_;
};

}  // namespace qarm::daemon
