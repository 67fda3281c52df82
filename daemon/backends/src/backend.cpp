#include "qarm/daemon/backends/backend.hpp"

#include <cstdio>

#include "qarm/daemon/backends/simulated_backend.hpp"
#include "qarm/hal/hil_driver.hpp"
#include "qarm/hal/hil_library.hpp"
#include "qarm/hal/libusb_transport.hpp"
#include "qarm/hal/qflex_driver.hpp"

namespace qarm::daemon::backends {
namespace {

class SimulatedPlantBackend final : public Backend {
 public:
  SimulatedPlantBackend(const config::Scenario& scenario, loop::LoopClock& clock) : plant_(scenario, clock) {}
  hal::JointHardware& hardware() noexcept override { return plant_; }
  loop::GroundTruth* truth() noexcept override { return &plant_; }
  [[nodiscard]] std::string description() const override { return "simulated plant"; }

 private:
  SimulatedBackend plant_;
};

class UsbBackend final : public Backend {
 public:
  explicit UsbBackend(const config::DaemonConfig& config)
      : name_(device_name(config.usb)),
        transport_(selector(config.usb)),
        driver_(transport_, config.scenario.robot, driver_options(config.usb)) {
    try {
      driver_.connect();
    } catch (const std::runtime_error& e) {
      const std::string detail = transport_.last_error().empty() ? "" : " (" + transport_.last_error() + ")";
      throw HardwareUnavailable(name_ + ": " + e.what() + detail);
    }
  }
  hal::JointHardware& hardware() noexcept override { return driver_; }
  [[nodiscard]] std::string description() const override { return name_; }

 private:
  static std::string device_name(const config::UsbBackendConfig& usb) {
    char text[32];
    std::snprintf(text, sizeof text, "USB device %04x:%04x", static_cast<unsigned>(usb.vendor_id),
                  static_cast<unsigned>(usb.product_id));
    return text;
  }
  static hal::UsbDeviceSelector selector(const config::UsbBackendConfig& usb) {
    hal::UsbDeviceSelector s;
    s.vendor_id = static_cast<std::uint16_t>(usb.vendor_id);
    s.product_id = static_cast<std::uint16_t>(usb.product_id);
    s.serial = usb.serial;
    return s;
  }
  static hal::QflexDriverOptions driver_options(const config::UsbBackendConfig& usb) {
    hal::QflexDriverOptions o;
    o.transfer_timeout_ms = usb.transfer_timeout_ms;
    o.handshake_timeout_ms = usb.handshake_timeout_ms;
    o.expected_serial = usb.serial;
    return o;
  }

  std::string name_;
  hal::LibusbTransport transport_;
  hal::QflexDriver driver_;
};

class HilBackend final : public Backend {
 public:
  explicit HilBackend(const config::DaemonConfig& config)
      : library_(load(config.hil)), driver_(*library_, config.scenario.robot, hil_driver_options(config.hil)) {
    try {
      driver_.connect();
    } catch (const std::runtime_error& e) {
      throw HardwareUnavailable(e.what());
    }
  }
  hal::JointHardware& hardware() noexcept override { return driver_; }
  [[nodiscard]] std::string description() const override { return driver_.identity(); }

 private:
  static std::unique_ptr<hal::HilLibrary> load(const config::HilBackendConfig& hil) {
    try {
      return std::make_unique<hal::HilLibrary>(hil.library);
    } catch (const hal::HilLoadError& e) {
      throw HardwareUnavailable(e.what());
    }
  }

  std::unique_ptr<hal::HilLibrary> library_;  // outlives the driver, which closes the board
  hal::HilDriver driver_;
};

}  // namespace

hal::HilDriverOptions hil_driver_options(const config::HilBackendConfig& hil) {
  hal::HilDriverOptions o;
  o.board_type = hil.board_type;
  o.board_identifier = hil.board_identifier;
  o.drive = hil.drive == config::HilDrive::Current ? hal::HilDrive::Current : hal::HilDrive::Pwm;
  o.drive_options = hil.drive_options();
  o.safe_options = hil.safe_options;
  o.supply_voltage_v = hil.supply_voltage_v;
  o.position_channels = hil.position_channels;
  o.speed_channels = hil.speed_channels;
  o.current_channels = hil.current_channels;
  o.temperature_channels = hil.temperature_channels;
  o.drive_channels = hil.drive_channels();
  o.position_command_channels = hil.position_command_channels;
  return o;
}

std::unique_ptr<Backend> make_backend(const config::DaemonConfig& config, loop::LoopClock& clock) {
  switch (config.backend) {
    case config::BackendKind::Simulated: return std::make_unique<SimulatedPlantBackend>(config.scenario, clock);
    case config::BackendKind::Usb: return std::make_unique<UsbBackend>(config);
    case config::BackendKind::Hil: return std::make_unique<HilBackend>(config);
  }
  throw HardwareUnavailable("backend.kind: unknown");
}

}  // namespace qarm::daemon::backends
