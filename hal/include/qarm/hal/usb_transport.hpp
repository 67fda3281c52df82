#pragma once
// One bulk OUT and one bulk IN endpoint, a frame per transfer. The libusb transport and the
// tests' in-process transport to the device emulator implement it; the driver uses only this.

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace qarm::hal {

enum class TransferStatus : std::uint8_t {
  Ok,
  Timeout,       ///< nothing within the transfer timeout
  Disconnected,  ///< the device is gone
  Stall,         ///< the endpoint halted
  Error,         ///< any other transfer failure
};

std::string_view to_string(TransferStatus status) noexcept;

class UsbTransport {
 public:
  UsbTransport() = default;
  virtual ~UsbTransport() = default;
  UsbTransport(const UsbTransport&) = delete;
  UsbTransport& operator=(const UsbTransport&) = delete;

  /// Finds, opens and claims the device (again, after a disconnection); false if it is not
  /// there. Not real-time safe.
  virtual bool open() = 0;
  virtual void close() noexcept = 0;
  /// One frame out, within `timeout_ms`; real-time safe (beyond the transfer itself).
  virtual TransferStatus send(std::span<const std::uint8_t> frame, int timeout_ms) noexcept = 0;
  /// One frame in, up to buffer.size() bytes; `received` is its length. Real-time safe.
  virtual TransferStatus receive(std::span<std::uint8_t> buffer, std::size_t& received, int timeout_ms) noexcept = 0;
};

}  // namespace qarm::hal
