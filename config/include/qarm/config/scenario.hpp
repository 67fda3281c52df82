#pragma once
// A closed-loop run on the simulated plant: robot, gains, plant, initial state, trajectory.

#include <cstdint>
#include <string>
#include <vector>

#include "qarm/config/collision_config.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/trajectory.hpp"
#include "qarm/controller/types.hpp"
#include "qarm/controller/velocity_estimator.hpp"
#include "qarm/sim_backend/plant.hpp"

namespace qarm::config {

struct Scenario {
  std::string source_file;
  std::string name;
  std::string description;
  controller::RobotModel robot;
  ControllerConfig controller;
  controller::DynamicsOptions controller_model;  ///< what the law's nominal model includes
  double duration_s = 0.0;
  /// The control period: its one home, in whole nanoseconds. Whoever needs it in seconds takes
  /// period_s(); the loop's settings, the law and the estimator are given it from here.
  std::int64_t period_ns = 2'000'000;
  sim::PlantOptions plant;
  controller::JointState initial;
  std::vector<controller::JointTrajectory> trajectory;
  controller::VelocityEstimatorOptions velocity_estimator;  ///< where the law's velocity comes from
  int telemetry_decimation = 1;                             ///< write every k-th control period
  CollisionConfig collision;  ///< the reflex qarm-sim and qarm-sweep run with (qarmd: safety.collision)

  /// Number of control periods the run lasts.
  [[nodiscard]] long cycles() const;
  /// The control period [s].
  [[nodiscard]] double period_s() const noexcept { return static_cast<double>(period_ns) / 1e9; }
  /// The control rate [Hz].
  [[nodiscard]] double rate_hz() const noexcept { return 1e9 / static_cast<double>(period_ns); }
};

/// Loads a scenario and the robot and gain files it names (paths relative to the scenario
/// file), validating each and the rules across them; throws ConfigError.
Scenario load_scenario(const std::string& path);

/// Replaces the scenario's gain file by `path` (validated for its robot, given the robot's
/// torque limits and friction and the scenario's control period); throws ConfigError.
void use_gains(Scenario& scenario, const std::string& path);

/// Sets one key of the scenario's `plant:` section ("payload_kg", "model_error.delta_M") to
/// `value` by the rules a scenario file's key obeys; throws ConfigError naming `origin` (what
/// asked for it, "--grid") and the rule on an unknown key or a value outside its rule.
void set_plant_option(Scenario& scenario, const std::string& key, double value, const std::string& origin);

}  // namespace qarm::config
