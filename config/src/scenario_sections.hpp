#pragma once
// The sections a scenario file and the daemon's configuration have in common, each read from
// the map that holds it. Every reader throws ConfigError at the offending key.

#include <string>
#include <string_view>
#include <vector>

#include "qarm/config/scenario.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {

/// `relative` resolved against the directory of the file `referring_file`.
std::string resolve(const std::string& referring_file, const std::string& relative);
/// The file `key` names (relative to the reader's file); fails if it is not a regular file.
std::string referenced_file(MapReader& top, std::string_view key);

/// `plant:` (optional) of the map `top`.
void read_plant(MapReader& top, const controller::RobotModel& robot, sim::PlantOptions& plant);
/// `initial_state:` (required); positions inside the limits, velocities below c2.
void read_initial_state(MapReader& top, const Scenario& s, controller::JointState& initial);
/// `trajectory:`, exactly one entry per joint.
std::vector<controller::JointTrajectory> read_trajectory(MapReader& top, int joint_count);
/// `velocity_estimator:` (optional, default: the velocity channel).
controller::VelocityEstimatorOptions read_velocity_estimator(MapReader& top, double control_period_s);
/// `controller_model:` (optional): what the law's nominal model includes.
void read_controller_model(MapReader& top, controller::DynamicsOptions& model_options);

}  // namespace qarm::config
