#include "qarm/hal/joint_hardware.hpp"

namespace qarm::hal {

std::string_view to_string(HalStatus status) noexcept {
  switch (status) {
    case HalStatus::Ok: return "ok";
    case HalStatus::Timeout: return "timeout";
    case HalStatus::Disconnected: return "disconnected";
    case HalStatus::DeviceFault: return "device_fault";
    case HalStatus::BadFrame: return "bad_frame";
  }
  return "unknown";
}

}  // namespace qarm::hal
