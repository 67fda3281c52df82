#include "qarm/daemon/loop/telemetry_channel.hpp"

#include <thread>

namespace qarm::daemon::loop {

TelemetryChannel::TelemetryChannel(int sample_capacity, int joint_count, bool wait_when_full)
    : samples_(static_cast<std::size_t>(sample_capacity)),
      events_(1024),
      joint_count_(joint_count),
      wait_when_full_(wait_when_full) {}

bool TelemetryChannel::push(const TelemetryRecord& record) noexcept {
  if (wait_when_full_) {
    while (!samples_.push(record)) std::this_thread::yield();
  } else if (!samples_.push(record)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  pushed_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

bool TelemetryChannel::push(const LoopEvent& event) noexcept {
  if (!events_.push(event)) {
    events_dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  return true;
}

}  // namespace qarm::daemon::loop
