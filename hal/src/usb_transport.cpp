#include "qarm/hal/usb_transport.hpp"

namespace qarm::hal {

std::string_view to_string(TransferStatus status) noexcept {
  switch (status) {
    case TransferStatus::Ok: return "ok";
    case TransferStatus::Timeout: return "timeout";
    case TransferStatus::Disconnected: return "disconnected";
    case TransferStatus::Stall: return "stall";
    case TransferStatus::Error: return "error";
  }
  return "unknown";
}

}  // namespace qarm::hal
