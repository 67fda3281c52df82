#pragma once
// What the loop records for the other threads, where it goes (a TelemetrySink), and the
// lock-free single-producer/single-consumer queues that carry it to qarmd's writer thread.

#include <atomic>
#include <cstdint>

#include <boost/lockfree/spsc_queue.hpp>

#include "qarm/daemon/loop/supervisor_state.hpp"
#include "qarm/daemon/telemetry/reason.hpp"
#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon::loop {

/// One cycle's sample with its timing.
struct TelemetryRecord {
  long cycle = 0;
  long run = 1;  ///< which run since qarmd started (loop.mode service writes one file per run)
  SupervisorState state = SupervisorState::Initialising;
  std::int64_t wake_latency_ns = 0;
  std::int64_t compute_ns = 0;
  std::int64_t hal_io_ns = 0;
  telemetry::TelemetrySample sample;
};

/// Something the log should say: a state transition and its cause, an overrun, a failed read,
/// a supervisor finding the loop only observed.
struct LoopEvent {
  enum class Kind : std::uint8_t { Transition, Overrun, HalError, Observed, StartRefused, Notice };
  Kind kind = Kind::Transition;
  long cycle = 0;
  double t_s = 0.0;
  SupervisorState from = SupervisorState::Initialising;
  SupervisorState to = SupervisorState::Initialising;
  telemetry::Finding finding;  ///< the cause, with its joint, value and limit
};

/// Where the loop's records and events go. An implementation the real clock's loop uses must
/// never block and never allocate; qarmd's is the TelemetryChannel.
class TelemetrySink {
 public:
  TelemetrySink() = default;
  virtual ~TelemetrySink() = default;
  TelemetrySink(const TelemetrySink&) = delete;
  TelemetrySink& operator=(const TelemetrySink&) = delete;

  /// One record; false when it was dropped (and counted). Real-time safe.
  virtual bool push(const TelemetryRecord& record) noexcept = 0;
  /// One event; false when it was dropped (and counted). Real-time safe.
  virtual bool push(const LoopEvent& event) noexcept = 0;
  /// Nothing more will be pushed; real-time safe.
  virtual void close() noexcept = 0;
};

class TelemetryChannel final : public TelemetrySink {
 public:
  /// Allocates both queues; `joint_count` sizes every record. With `wait_when_full` a full
  /// sample queue makes the loop yield until there is room: for the virtual clock, which has
  /// no deadline to miss, so its telemetry is lossless. Otherwise a full queue drops and counts.
  TelemetryChannel(int sample_capacity, int joint_count, bool wait_when_full);

  bool push(const TelemetryRecord& record) noexcept override;
  bool push(const LoopEvent& event) noexcept override;
  void close() noexcept override { closed_.store(true, std::memory_order_release); }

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
  bool wait_when_full_;
};

}  // namespace qarm::daemon::loop
