#pragma once
// Real-time set-up: memory locked and pre-faulted, the loop thread on SCHED_FIFO at a fixed
// priority, pinned to a CPU. Each step reports what it got; the policy decides what a refusal
// means. Not real-time safe (set-up only).

#include <string>
#include <vector>

namespace qarm::daemon::loop {

struct RealtimeReport {
  bool memory_locked = false;
  bool sched_fifo = false;
  bool pinned = false;
  int priority = 0;
  int cpu = -1;
  std::vector<std::string> problems;  ///< one line for each thing that could not be had

  [[nodiscard]] bool complete(bool want_pinning) const {
    return memory_locked && sched_fifo && (pinned || !want_pinning);
  }
};

/// mlockall(MCL_CURRENT | MCL_FUTURE), the heap kept (no trimming, no mmap'd chunks) and
/// `heap_bytes` of it touched once. Call before the threads start.
void lock_and_prefault_memory(std::size_t heap_bytes, RealtimeReport& report);

/// On the calling thread: SCHED_FIFO at `priority`, pinned to `cpu` (-1: not pinned), and
/// `stack_bytes` of stack touched.
void make_this_thread_realtime(int priority, int cpu, std::size_t stack_bytes, RealtimeReport& report);

}  // namespace qarm::daemon::loop
