#pragma once
// The USB transport to the device emulator, in the same process: what the driver sends goes
// straight to the emulator, at the time the given clock says. A transfer the emulator delays
// beyond the timeout is a timeout.

#include <cstdint>
#include <functional>

#include "qarm/hal/usb_transport.hpp"
#include "qarm/sim_backend/qflex_device_emulator.hpp"

namespace qarm::sim {

class InProcessTransport final : public hal::UsbTransport {
 public:
  /// `now_us` gives the device-clock time of each transfer; both must outlive the transport.
  InProcessTransport(QflexDeviceEmulator& device, std::function<std::int64_t()> now_us)
      : device_(device), now_us_(std::move(now_us)) {}

  bool open() override { return device_.connected(); }
  void close() noexcept override {}
  hal::TransferStatus send(std::span<const std::uint8_t> frame, int /*timeout_ms*/) noexcept override {
    return device_.host_sends(frame, now_us_());
  }
  hal::TransferStatus receive(std::span<std::uint8_t> buffer, std::size_t& received, int timeout_ms) noexcept override {
    received = 0;
    if (device_.delay_us() > std::int64_t{timeout_ms} * 1000) return hal::TransferStatus::Timeout;
    return device_.host_receives(buffer, received, now_us_() + device_.delay_us());
  }

 private:
  QflexDeviceEmulator& device_;
  std::function<std::int64_t()> now_us_;
};

}  // namespace qarm::sim
