#pragma once

#include <string>

#include "qarm/controller/robot_model.hpp"

namespace qarm::config {

/// Loads and validates a robot model file (config/robots/*.yaml); throws ConfigError.
controller::RobotModel load_robot_model(const std::string& path);

}  // namespace qarm::config
