#include "qarm/hal/timed_hardware.hpp"

#include <ctime>

namespace qarm::hal {
namespace {

std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

HalStatus TimedHardware::read(controller::JointState& state) noexcept {
  const std::int64_t start = now_ns();
  const HalStatus status = hardware_.read(state);
  last_read_ns_ = now_ns() - start;
  return status;
}

HalStatus TimedHardware::write(const controller::JointVector& torque) noexcept {
  const std::int64_t start = now_ns();
  const HalStatus status = hardware_.write(torque);
  last_write_ns_ = now_ns() - start;
  return status;
}

}  // namespace qarm::hal
