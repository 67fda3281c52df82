#pragma once
// The configuration qarmd resolved, every default filled in, for --check-config.

#include <nlohmann/json.hpp>

#include "qarm/config/daemon_config.hpp"

namespace qarm::daemon::service {

/// Files as absolute paths; angles [rad], times [s], torques [N m]. JSON has no infinity:
/// an unbounded value is null.
nlohmann::json resolved_config_json(const config::DaemonConfig& config);

}  // namespace qarm::daemon::service
