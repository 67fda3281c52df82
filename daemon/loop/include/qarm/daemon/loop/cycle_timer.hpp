#pragma once
// The loop's time keeping, apart from what a cycle does (as cactus-rt's CyclicThread keeps
// it): absolute deadlines one period apart from the loop's start; a wake-up a whole period or
// more late skips the periods it missed, so the cycle that follows a stall runs at the time it
// ends; and every cycle that ends after the next deadline counts against the graded overrun
// policy. Everything here is real-time safe.

#include <array>
#include <cstdint>

#include "qarm/daemon/loop/latency_histogram.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/daemon/loop/loop_settings.hpp"
#include "qarm/daemon/telemetry/reason.hpp"

namespace qarm::daemon::loop {

struct LoopTiming {
  LatencyHistogram wake_latency;  ///< actual wake minus deadline
  LatencyHistogram compute;       ///< the cycle's work without the HAL calls
  LatencyHistogram hal_io;        ///< read plus write
  long overruns = 0;              ///< cycles that ended after the next deadline
  long missed_periods = 0;        ///< deadlines skipped to get back on the grid
  long stalls_absorbed = 0;       ///< stalls a PausingClock took out of the simulated arm's time
  std::int64_t absorbed_ns = 0;   ///< their total length
  int max_consecutive_overruns = 0;
  static constexpr int kRecordedOverruns = 64;
  std::array<long, kRecordedOverruns> overrun_cycles{};  ///< the first ones
};

class CycleTimer {
 public:
  /// When a cycle runs: its period on the grid since start(), the deadline it slept for and
  /// when the clock woke it [ns].
  struct Wake {
    long index = 0;
    std::int64_t deadline_ns = 0;
    std::int64_t wake_ns = 0;
  };

  /// What a cycle's end cost: whether it overran the next deadline, by how much [s] from the
  /// deadline it slept for, and the policy's finding (None unless judged and broken).
  struct Lateness {
    bool overran = false;
    double late_s = 0.0;
    telemetry::Finding policy;
  };

  /// `clock` and `timing` (which gets the overrun counts) must outlive the timer.
  CycleTimer(LoopClock& clock, std::int64_t period_ns, const OverrunPolicy& policy, LoopTiming& timing) noexcept;

  /// The grid starts now: the first deadline is the current time.
  void start() noexcept;
  /// Sleeps to the next deadline; after a stall, first skips the periods missed (or, on a
  /// clock that absorbs stalls, takes them out of its time: no period is skipped).
  Wake wait() noexcept;
  /// The cycle of `wake` ended at `end_ns`: counts an overrun, and judges the policy when
  /// `judge` (the torque is on; with it off a late cycle endangers nothing).
  Lateness account(const Wake& wake, std::int64_t end_ns, bool judge) noexcept;
  /// Moves the next deadline on a period, or to the first one still ahead of `end_ns`.
  void advance(std::int64_t end_ns) noexcept;

  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_ns_; }

 private:
  LoopClock& clock_;
  std::int64_t period_ns_;
  OverrunPolicy policy_;
  LoopTiming& timing_;
  std::int64_t origin_ns_ = 0;
  std::int64_t deadline_ns_ = 0;
  int consecutive_ = 0;
  std::array<long, 1024> window_{};  ///< cycle indices of recent overruns, a ring
  int window_head_ = 0;
  int window_size_ = 0;
};

}  // namespace qarm::daemon::loop
