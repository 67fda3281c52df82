#include "qarm/daemon/loop/telemetry_channel.hpp"

#include <thread>

namespace qarm::daemon {

TelemetryChannel::TelemetryChannel(int sample_capacity, int joint_count)
    : samples_(static_cast<std::size_t>(sample_capacity)), events_(1024), joint_count_(joint_count) {}

bool TelemetryChannel::push(const TelemetryRecord& record, bool wait_when_full) noexcept {
  if (wait_when_full) {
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

}  // namespace qarm::daemon
