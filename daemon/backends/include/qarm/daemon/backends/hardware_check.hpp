#pragma once
// `qarmd --check-hardware`: the first thing to run on a new arm. Reads the opened device a few
// times with the torque never enabled and reports, per joint, position, speed, current and
// temperature against the robot file's limits. Not real-time.

#include <string>

#include "qarm/config/daemon_config.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace qarm::daemon::backends {

struct HardwareCheck {
  bool device_ok = false;    ///< every read answered
  bool readings_ok = false;  ///< ... and every reading is inside the limits
  std::string report;        ///< the table, and the reason when not ok
};

/// `reads` reads of `hardware` (already opened: make_backend), `interval_s` apart on the
/// monotonic clock; the torque is never enabled. `name` is what the log calls the device.
HardwareCheck check_hardware(hal::JointHardware& hardware, const std::string& name, const config::DaemonConfig& config,
                             int reads = 5, double interval_s = 0.01);

}  // namespace qarm::daemon::backends
