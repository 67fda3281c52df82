#pragma once

#include <string>

#include <memory>

#include "qarm/controller/baseline_controllers.hpp"
#include "qarm/controller/ppc_controller.hpp"

namespace qarm::config {

/// A validated gain file: which law, its performance specification and its gains.
struct ControllerConfig {
  std::string source_file;
  std::string law = "adaptive_ppc";  ///< adaptive_ppc, pd_gravity, computed_torque, classic_ppc
  /// ppc.performance is every law's (the run statistics use it); the rest of ppc is the
  /// adaptive PPC's. control_period_s is the loop's, given when the law is built
  /// (daemon/setup's make_law).
  controller::PpcParameters ppc;
  controller::PdGravityGains pd_gravity;
  controller::ComputedTorqueGains computed_torque;
  controller::ClassicPpcGains classic_ppc;
};

/// Loads and validates a gain file (config/gains/*.yaml) for a robot of `joint_count`
/// joints; throws ConfigError.
ControllerConfig load_gains(const std::string& path, int joint_count);
/// The same from text already read from `path` (a file a client named, config/client_file.hpp).
ControllerConfig load_gains_text(const std::string& path, const std::string& text, int joint_count);

/// Gives the law what it takes from the robot file: torque limits and friction.
void attach_robot_data(ControllerConfig& config, const controller::RobotModel& robot);

/// The law the file names, on `nominal` (which must outlive it); throws std::invalid_argument.
std::unique_ptr<controller::JointController> make_controller(const ControllerConfig& config,
                                                             controller::RigidBodyDynamics& nominal);

}  // namespace qarm::config
