#pragma once

#include <string>

#include "qarm/controller/ppc_controller.hpp"

namespace qarm::config {

/// A validated gain file: which law, its performance specification and its gains.
struct ControllerConfig {
  std::string source_file;
  std::string law = "adaptive_ppc";
  controller::PpcParameters ppc;  ///< control_period_s is set by whoever runs the loop
};

/// Loads and validates a gain file (config/gains/*.yaml) for a robot of `joint_count`
/// joints; throws ConfigError.
ControllerConfig load_gains(const std::string& path, int joint_count);

}  // namespace qarm::config
