#pragma once
// The USB transport on libusb-1.0: finds the device by VID/PID (and serial), claims its
// interface and does one synchronous bulk transfer per frame with a short timeout.

#include <cstdint>
#include <string>

#include "qarm/hal/usb_transport.hpp"

struct libusb_context;
struct libusb_device_handle;

namespace qarm::hal {

struct UsbDeviceSelector {
  std::uint16_t vendor_id = 0x1209;   ///< pid.codes test VID (docs/usb_protocol.md)
  std::uint16_t product_id = 0x0001;  ///< pid.codes test PID
  std::string serial;                 ///< empty: the first matching device
  int interface_number = 0;
  std::uint8_t endpoint_out = 0x01;
  std::uint8_t endpoint_in = 0x81;
};

class LibusbTransport final : public UsbTransport {
 public:
  /// Initialises a libusb context; throws std::runtime_error if libusb cannot start.
  explicit LibusbTransport(UsbDeviceSelector selector);
  ~LibusbTransport() override;

  bool open() override;
  void close() noexcept override;
  TransferStatus send(std::span<const std::uint8_t> frame, int timeout_ms) noexcept override;
  TransferStatus receive(std::span<std::uint8_t> buffer, std::size_t& received, int timeout_ms) noexcept override;

  /// Why the last open() failed, for the log.
  [[nodiscard]] const std::string& last_error() const noexcept { return last_error_; }

 private:
  UsbDeviceSelector selector_;
  libusb_context* context_ = nullptr;
  libusb_device_handle* handle_ = nullptr;
  std::string last_error_;
};

}  // namespace qarm::hal
