#include "qarm/hal/libusb_transport.hpp"

#include <libusb.h>

#include <cstdio>
#include <stdexcept>

namespace qarm::hal {
namespace {

TransferStatus map(int rc) noexcept {
  switch (rc) {
    case LIBUSB_SUCCESS: return TransferStatus::Ok;
    case LIBUSB_ERROR_TIMEOUT: return TransferStatus::Timeout;
    case LIBUSB_ERROR_NO_DEVICE: return TransferStatus::Disconnected;
    case LIBUSB_ERROR_PIPE: return TransferStatus::Stall;
    default: return TransferStatus::Error;
  }
}

std::string serial_of(libusb_device_handle* handle, const libusb_device_descriptor& d) {
  if (d.iSerialNumber == 0) return {};
  unsigned char text[128] = {};
  const int n = libusb_get_string_descriptor_ascii(handle, d.iSerialNumber, text, sizeof(text));
  return n > 0 ? std::string(reinterpret_cast<char*>(text), static_cast<std::size_t>(n)) : std::string();
}

}  // namespace

LibusbTransport::LibusbTransport(UsbDeviceSelector selector) : selector_(std::move(selector)) {
  if (const int rc = libusb_init(&context_); rc != LIBUSB_SUCCESS) {
    throw std::runtime_error(std::string("libusb_init failed: ") + libusb_error_name(rc));
  }
}

LibusbTransport::~LibusbTransport() {
  close();
  if (context_ != nullptr) libusb_exit(context_);
}

bool LibusbTransport::open() {
  close();
  libusb_device** list = nullptr;
  const ssize_t count = libusb_get_device_list(context_, &list);
  if (count < 0) {
    last_error_ = std::string("listing USB devices failed: ") + libusb_error_name(static_cast<int>(count));
    return false;
  }
  char id[16];
  std::snprintf(id, sizeof(id), "%04x:%04x", selector_.vendor_id, selector_.product_id);
  last_error_ =
      std::string("no USB device ") + id + (selector_.serial.empty() ? "" : " with serial " + selector_.serial);
  for (ssize_t i = 0; i < count && handle_ == nullptr; ++i) {
    libusb_device_descriptor d{};
    if (libusb_get_device_descriptor(list[i], &d) != LIBUSB_SUCCESS) continue;
    if (d.idVendor != selector_.vendor_id || d.idProduct != selector_.product_id) continue;
    libusb_device_handle* h = nullptr;
    if (const int rc = libusb_open(list[i], &h); rc != LIBUSB_SUCCESS) {
      last_error_ = std::string("opening the USB device failed: ") + libusb_error_name(rc);
      continue;
    }
    if (!selector_.serial.empty() && serial_of(h, d) != selector_.serial) {
      libusb_close(h);
      continue;
    }
    libusb_set_auto_detach_kernel_driver(h, 1);
    if (const int rc = libusb_claim_interface(h, selector_.interface_number); rc != LIBUSB_SUCCESS) {
      last_error_ = std::string("claiming the USB interface failed: ") + libusb_error_name(rc);
      libusb_close(h);
      continue;
    }
    handle_ = h;
  }
  libusb_free_device_list(list, 1);
  if (handle_ != nullptr) last_error_.clear();
  return handle_ != nullptr;
}

void LibusbTransport::close() noexcept {
  if (handle_ == nullptr) return;
  libusb_release_interface(handle_, selector_.interface_number);
  libusb_close(handle_);
  handle_ = nullptr;
}

TransferStatus LibusbTransport::send(std::span<const std::uint8_t> frame, int timeout_ms) noexcept {
  if (handle_ == nullptr) return TransferStatus::Disconnected;
  int transferred = 0;
  // libusb takes a non-const buffer for both directions; an OUT transfer does not write it.
  const int rc = libusb_bulk_transfer(handle_, selector_.endpoint_out, const_cast<std::uint8_t*>(frame.data()),
                                      static_cast<int>(frame.size()), &transferred, static_cast<unsigned>(timeout_ms));
  if (rc == LIBUSB_SUCCESS && static_cast<std::size_t>(transferred) != frame.size()) return TransferStatus::Error;
  return map(rc);
}

TransferStatus LibusbTransport::receive(std::span<std::uint8_t> buffer, std::size_t& received,
                                        int timeout_ms) noexcept {
  received = 0;
  if (handle_ == nullptr) return TransferStatus::Disconnected;
  int transferred = 0;
  const int rc = libusb_bulk_transfer(handle_, selector_.endpoint_in, buffer.data(), static_cast<int>(buffer.size()),
                                      &transferred, static_cast<unsigned>(timeout_ms));
  if (rc == LIBUSB_SUCCESS) received = static_cast<std::size_t>(transferred);
  return map(rc);
}

}  // namespace qarm::hal
