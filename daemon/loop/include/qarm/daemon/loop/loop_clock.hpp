#pragma once
// The loop's time source. The real clock sleeps on CLOCK_MONOTONIC to absolute deadlines; the
// virtual clock jumps to each deadline at once, so a run takes as long as its computation.

#include <atomic>
#include <cstdint>

namespace qarm::daemon {

class LoopClock {
 public:
  LoopClock() = default;
  virtual ~LoopClock() = default;
  LoopClock(const LoopClock&) = delete;
  LoopClock& operator=(const LoopClock&) = delete;

  /// Current time [ns]; real-time safe.
  [[nodiscard]] virtual std::int64_t now_ns() noexcept = 0;
  /// Returns at or after the absolute time `deadline_ns`; real-time safe.
  virtual void sleep_until(std::int64_t deadline_ns) noexcept = 0;
  /// Whether this clock is wall time (so real-time scheduling matters).
  [[nodiscard]] virtual bool is_real() const noexcept = 0;
};

/// CLOCK_MONOTONIC; clock_nanosleep with TIMER_ABSTIME, resumed after signals.
class MonotonicClock final : public LoopClock {
 public:
  [[nodiscard]] std::int64_t now_ns() noexcept override;
  void sleep_until(std::int64_t deadline_ns) noexcept override;
  [[nodiscard]] bool is_real() const noexcept override { return true; }
};

/// Time that moves only when slept on: sleep_until(d) sets now to d (never backwards). The loop
/// thread moves it; any thread may read it (a device emulator serving USB from its own thread).
class VirtualClock : public LoopClock {
 public:
  [[nodiscard]] std::int64_t now_ns() noexcept override { return now_.load(std::memory_order_acquire); }
  void sleep_until(std::int64_t deadline_ns) noexcept override {
    if (deadline_ns > now_.load(std::memory_order_relaxed)) now_.store(deadline_ns, std::memory_order_release);
  }
  [[nodiscard]] bool is_real() const noexcept override { return false; }
  /// Moves time on by `ns` (a test's late wake-up or a slow transfer).
  void advance(std::int64_t ns) noexcept { now_.fetch_add(ns, std::memory_order_acq_rel); }

 private:
  std::atomic<std::int64_t> now_{0};
};

/// CLOCK_MONOTONIC [ns], for measuring how long work takes whatever the loop clock; real-time safe.
std::int64_t monotonic_now_ns() noexcept;

}  // namespace qarm::daemon
