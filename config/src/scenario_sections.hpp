#pragma once
// The sections a scenario file and the daemon's configuration have in common, each read from
// the map that holds it. Every reader throws ConfigError at the offending key.

#include <functional>
#include <stop_token>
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
/// Reads a file a trajectory names (a waypoint CSV) under the rules of the file naming it.
using FileReader = std::function<std::string(const std::string& path)>;

inline constexpr std::size_t kMaxWaypoints = 20000;
inline constexpr double kMinWaypointGapS = 1e-3;
inline constexpr double kMaxWaypointTimeS = 86400.0;

/// `trajectory:`: exactly one entry per joint, or a map of `type: waypoints` (read_waypoints).
/// Throws LoadCancelled once `stop` is requested (a file a client named, loading).
std::vector<controller::JointTrajectory> read_trajectory(MapReader& top, int joint_count, const FileReader& read,
                                                         const std::stop_token& stop = {});
/// `trajectory: {type: waypoints, points: [{t_s, q_rad}, ...]}` or `{type: waypoints, csv: FILE}`
/// (FILE relative to this file: `t_s,q1_rad,...` per line, a header line and # comments allowed):
/// from t_s = 0, each at least 1 ms after the one before, at most kMaxWaypoints.
std::vector<controller::JointTrajectory> read_waypoints(MapReader& trajectory, int joint_count, const FileReader& read,
                                                        const std::stop_token& stop = {});
/// `velocity_estimator:` (optional, default: the velocity channel).
controller::VelocityEstimatorOptions read_velocity_estimator(MapReader& top, double control_period_s);
/// `controller_model:` (optional): what the law's nominal model includes.
void read_controller_model(MapReader& top, controller::DynamicsOptions& model_options);

}  // namespace qarm::config
