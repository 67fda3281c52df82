#pragma once
// What the loop hands to the other threads, and the lock-free single-producer/single-consumer
// queues it goes through. The loop pushes and never waits: a full queue drops and counts.

#include <atomic>
#include <cstdint>
#include <string_view>

#include <boost/lockfree/spsc_queue.hpp>

#include "qarm/daemon/loop/supervisor.hpp"
#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon {

/// One cycle's sample with its timing.
struct TelemetryRecord {
  long cycle = 0;
  long run = 1;  ///< which run since qarmd started (loop.mode service writes one file per run)
  SupervisorState state = SupervisorState::Initialising;
  std::int64_t wake_latency_ns = 0;
  std::int64_t compute_ns = 0;
  std::int64_t hal_io_ns = 0;
  TelemetrySample sample;
};

/// Something the log should say: a state transition, an overrun, a failed read.
struct LoopEvent {
  enum class Kind : std::uint8_t { Transition, Overrun, HalError };
  Kind kind = Kind::Transition;
  long cycle = 0;
  double t_s = 0.0;
  SupervisorState from = SupervisorState::Initialising;
  SupervisorState to = SupervisorState::Initialising;
  std::string_view cause;  ///< a static name
  int joint = -1;          ///< 0-based, -1 when not joint-specific
  double value = 0.0;
  double limit = 0.0;
};

class TelemetryChannel {
 public:
  /// Allocates both queues; `joint_count` sizes every record.
  TelemetryChannel(int sample_capacity, int joint_count);

  /// Loop side; returns false (and counts a drop) when the queue is full. Real-time safe.
  /// With `wait_when_full` it yields until there is room instead: for the virtual clock,
  /// which has no deadline to miss, so its telemetry is lossless.
  bool push(const TelemetryRecord& record, bool wait_when_full = false) noexcept;
  bool push(const LoopEvent& event) noexcept;
  /// Loop side: nothing more will be pushed.
  void close() noexcept { closed_.store(true, std::memory_order_release); }

  /// Writer side.
  bool pop(TelemetryRecord& record) noexcept { return samples_.pop(record); }
  bool pop(LoopEvent& event) noexcept { return events_.pop(event); }
  [[nodiscard]] bool closed() const noexcept { return closed_.load(std::memory_order_acquire); }

  [[nodiscard]] long pushed() const noexcept { return pushed_.load(std::memory_order_relaxed); }
  [[nodiscard]] long dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] long events_dropped() const noexcept { return events_dropped_.load(std::memory_order_relaxed); }
  [[nodiscard]] int joint_count() const noexcept { return joint_count_; }

 private:
  boost::lockfree::spsc_queue<TelemetryRecord> samples_;
  boost::lockfree::spsc_queue<LoopEvent> events_;
  std::atomic<long> pushed_{0};
  std::atomic<long> dropped_{0};
  std::atomic<long> events_dropped_{0};
  std::atomic<bool> closed_{false};
  int joint_count_;
};

}  // namespace qarm::daemon
