#pragma once
// Waiting for an event in a test: a passing test waits only as long as the event takes; the
// timeout only bounds a failing one, so it is long enough for a slow machine under a sanitizer.

#include <chrono>
#include <functional>
#include <thread>

namespace qarm::test {

/// Wall time after which a test stops waiting for an event that has not come [s].
inline constexpr double kEventTimeoutS = 60.0;

/// Polls `done` every `poll` until it holds or `timeout_s` pass; whether it held.
inline bool wait_until(const std::function<bool()>& done, double timeout_s = kEventTimeoutS,
                       std::chrono::milliseconds poll = std::chrono::milliseconds(1)) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (!done()) {
    if (std::chrono::steady_clock::now() >= until) return false;
    std::this_thread::sleep_for(poll);
  }
  return true;
}

}  // namespace qarm::test
