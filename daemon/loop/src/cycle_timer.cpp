#include "qarm/daemon/loop/cycle_timer.hpp"

#include <algorithm>

namespace qarm::daemon::loop {

CycleTimer::CycleTimer(LoopClock& clock, std::int64_t period_ns, const OverrunPolicy& policy,
                       LoopTiming& timing) noexcept
    : clock_(clock), period_ns_(period_ns), policy_(policy), timing_(timing) {}

void CycleTimer::start() noexcept {
  origin_ns_ = clock_.now_ns();
  deadline_ns_ = origin_ns_;
}

CycleTimer::Wake CycleTimer::wait() noexcept {
  clock_.sleep_until(deadline_ns_);
  Wake wake;
  wake.wake_ns = clock_.now_ns();
  wake.deadline_ns = deadline_ns_;
  // Woken a whole period or more late (a stall): the periods missed are skipped before the
  // cycle, which then runs at the last deadline passed, so its reading, taken now, is judged
  // against the reference of its own time and not one from before the stall.
  if (wake.wake_ns - deadline_ns_ >= period_ns_) {
    const std::int64_t skipped = (wake.wake_ns - deadline_ns_) / period_ns_;
    const std::int64_t late = wake.wake_ns - deadline_ns_;
    if (clock_.absorb(late)) {
      // The simulated arm's time stood still: the cycle runs as the next one, on time. Exactly
      // the lateness is taken out, so its time never falls behind a period it has already run.
      ++timing_.stalls_absorbed;
      timing_.absorbed_ns += late;
      wake.wake_ns = deadline_ns_;
    } else {
      deadline_ns_ += skipped * period_ns_;
      timing_.missed_periods += static_cast<long>(skipped);
    }
  }
  wake.index = static_cast<long>((deadline_ns_ - origin_ns_) / period_ns_);
  return wake;
}

void CycleTimer::advance(std::int64_t end_ns) noexcept {
  deadline_ns_ += period_ns_;
  if (end_ns > deadline_ns_) {
    // Late past the next deadline: resume on the grid at the first deadline still ahead, or
    // take the lateness out of a pausing clock's time and resume at the next deadline.
    const std::int64_t skipped = (end_ns - deadline_ns_) / period_ns_ + 1;
    if (clock_.absorb(end_ns - deadline_ns_)) {  // the next cycle then starts at its deadline
      ++timing_.stalls_absorbed;
      timing_.absorbed_ns += end_ns - deadline_ns_;
    } else {
      deadline_ns_ += skipped * period_ns_;
      timing_.missed_periods += static_cast<long>(skipped);
    }
  }
}

CycleTimer::Lateness CycleTimer::account(const Wake& wake, std::int64_t end_ns, bool judge) noexcept {
  Lateness out;
  // Lateness counts from the deadline slept for: a stall of k periods is k overruns in a row.
  if (end_ns <= wake.deadline_ns + period_ns_) {
    consecutive_ = 0;
    return out;
  }
  if (timing_.overruns < LoopTiming::kRecordedOverruns) {
    timing_.overrun_cycles[static_cast<std::size_t>(timing_.overruns)] = wake.index;
  }
  ++timing_.overruns;
  consecutive_ += static_cast<int>(std::min<std::int64_t>((end_ns - wake.deadline_ns) / period_ns_, 1'000'000));
  timing_.max_consecutive_overruns = std::max(timing_.max_consecutive_overruns, consecutive_);
  out.overran = true;
  out.late_s = static_cast<double>(end_ns - wake.deadline_ns) * 1e-9;
  if (!judge || policy_.action == OverrunAction::Count) return out;

  window_[static_cast<std::size_t>(window_head_)] = wake.index;
  window_head_ = (window_head_ + 1) % policy_.max_in_window;
  window_size_ = std::min(window_size_ + 1, policy_.max_in_window);
  if (consecutive_ >= policy_.max_consecutive) {
    out.policy =
        telemetry::Finding::of(telemetry::Reason::OverrunConsecutive, -1, consecutive_, policy_.max_consecutive);
  } else if (window_size_ == policy_.max_in_window) {
    // After the write above, the oldest of the last max_in_window overruns sits at head.
    const long oldest = window_[static_cast<std::size_t>(window_head_ % policy_.max_in_window)];
    if (wake.index - oldest < policy_.window_cycles) {
      out.policy =
          telemetry::Finding::of(telemetry::Reason::OverrunWindow, -1, policy_.max_in_window, policy_.window_cycles);
    }
  }
  return out;
}

}  // namespace qarm::daemon::loop
