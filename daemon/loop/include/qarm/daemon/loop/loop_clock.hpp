#pragma once
// The loop's time source. The real clock sleeps on CLOCK_MONOTONIC to absolute deadlines; the
// virtual clock jumps to each deadline at once, so a run takes as long as its computation.

#include <atomic>
#include <cstdint>

namespace qarm::daemon::loop {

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
  /// A clock whose time may stop with the process (PausingClock) takes `ns` of a stall out of
  /// its time and returns true; any other clock returns false and keeps time; real-time safe.
  virtual bool absorb(std::int64_t /*ns*/) noexcept { return false; }
};

/// CLOCK_MONOTONIC; clock_nanosleep with TIMER_ABSTIME, resumed after signals.
class MonotonicClock final : public LoopClock {
 public:
  [[nodiscard]] std::int64_t now_ns() noexcept override;
  void sleep_until(std::int64_t deadline_ns) noexcept override;
  [[nodiscard]] bool is_real() const noexcept override { return true; }
};

/// The simulated arm's time on a real clock: `inner`'s, less every stall absorbed. The plant is
/// part of qarmd, and cannot move while qarmd is stopped or starved; with this clock its time,
/// and the reference's, stop too, so a stall pauses the simulated run instead of leaving the
/// arm unattended for its length (docs/daemon.md, "Over a stall"). Never for a real device.
class PausingClock final : public LoopClock {
 public:
  explicit PausingClock(LoopClock& inner) noexcept : inner_(inner) {}
  [[nodiscard]] std::int64_t now_ns() noexcept override {
    return inner_.now_ns() - paused_.load(std::memory_order_acquire);
  }
  void sleep_until(std::int64_t deadline_ns) noexcept override {
    inner_.sleep_until(deadline_ns + paused_.load(std::memory_order_acquire));
  }
  [[nodiscard]] bool is_real() const noexcept override { return inner_.is_real(); }
  bool absorb(std::int64_t ns) noexcept override {
    paused_.fetch_add(ns, std::memory_order_acq_rel);
    return true;
  }
  /// All the time taken out so far [ns].
  [[nodiscard]] std::int64_t paused_ns() const noexcept { return paused_.load(std::memory_order_acquire); }

 private:
  LoopClock& inner_;
  std::atomic<std::int64_t> paused_{0};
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

}  // namespace qarm::daemon::loop
