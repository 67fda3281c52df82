#pragma once
// The one place a configuration becomes hardware: `backend.kind` picks the simulated plant or
// the QFLEX-2-style USB device (docs/usb_protocol.md), and make_backend() builds it, ready for
// the loop's first read. Not real-time: start-up only.

#include <memory>
#include <stdexcept>
#include <string>

#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/ground_truth.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/hal/hil_driver.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace qarm::daemon::backends {

/// The configured device is not there or does not answer as it should (qarmd exits 5).
class HardwareUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The hardware the loop drives, and whatever it needs kept alive (a transport, a plant).
class Backend {
 public:
  Backend() = default;
  virtual ~Backend() = default;
  Backend(const Backend&) = delete;
  Backend& operator=(const Backend&) = delete;

  [[nodiscard]] virtual hal::JointHardware& hardware() noexcept = 0;
  /// What only a simulation knows, for telemetry; null for a real arm.
  [[nodiscard]] virtual loop::GroundTruth* truth() noexcept { return nullptr; }
  /// For the log: "the simulated plant", "USB device 1209:0001".
  [[nodiscard]] virtual std::string description() const = 0;
};

/// The HIL driver's options for `hil`: the drive's options and channels chosen by its drive.
hal::HilDriverOptions hil_driver_options(const config::HilBackendConfig& hil);

/// The backend `config` names; the simulated plant runs on `clock`, which must outlive it.
/// Throws HardwareUnavailable naming the device and why (not found, handshake failed).
std::unique_ptr<Backend> make_backend(const config::DaemonConfig& config, loop::LoopClock& clock);

}  // namespace qarm::daemon::backends
