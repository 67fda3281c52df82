#include "qarm/config/scenario.hpp"

#include <cmath>
#include <filesystem>
#include <utility>

#include "collision_keys.hpp"
#include "key_table.hpp"
#include "qarm/config/robot_loader.hpp"
#include "scenario_sections.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {

std::string resolve(const std::string& scenario_path, const std::string& relative) {
  const std::filesystem::path p(relative);
  if (p.is_absolute()) return relative;
  return (std::filesystem::path(scenario_path).parent_path() / p).lexically_normal().string();
}

std::string referenced_file(MapReader& top, std::string_view key) {
  std::string path = resolve(top.file(), top.text(key));
  if (!std::filesystem::is_regular_file(path)) top.fail(key, "names a file that does not exist: " + path);
  return path;
}

namespace {

using namespace keys;  // NOLINT(google-build-using-namespace): the table's vocabulary

Rule above_minus_one() {
  Rule delta = greater_than(-1.0);
  delta.extra = "must be a finite number > -1 (the true term is (1 + delta) times the nominal)";
  return delta;
}

const KeyTable<sim::PlantOptions> kPlantKeys{
    integer("substeps", &sim::PlantOptions::substeps, in_range(1, 1000), "integer", "RK4 steps per control period"),
    integer("seed", &sim::PlantOptions::seed, non_negative(), "integer", "noise seed"),
    flag("friction", &sim::PlantOptions::friction, "Quanser's viscous and Coulomb friction"),
    number("coulomb_smoothing_velocity_rad_s", &sim::PlantOptions::coulomb_smoothing_velocity_rad_s, positive(),
           "number, rad/s", "v_s of Bc tanh(dq / v_s)"),
    flag("torque_saturation", &sim::PlantOptions::torque_saturation, "clamp at the instantaneous torque limit"),
    flag("encoder_quantisation", &sim::PlantOptions::encoder_quantisation, "report whole encoder counts"),
    number("position_noise_counts", &sim::PlantOptions::position_noise_counts, non_negative(), "number, counts",
           "std. dev. of encoder noise"),
    number("velocity_noise_rad_s", &sim::PlantOptions::velocity_noise_rad_s, non_negative(), "number, rad/s",
           "std. dev. of velocity-channel noise"),
    per_joint("friction_scale", &sim::PlantOptions::friction_scale, in_range(0.0, 10.0), "number or per joint",
              "the plant's Bv and Bc over the robot file's (the law keeps the robot file's)"),
    per_joint("stiction_nm", &sim::PlantOptions::stiction_nm, in_range(0.0, 10.0), "number or per joint, N m",
              "breakaway torque above Coulomb, S exp(-(dq / v_S)^2) tanh(dq / v_s)"),
    number("stiction_velocity_rad_s", &sim::PlantOptions::stiction_velocity_rad_s, in_range(1e-4, 1.0), "number, rad/s",
           "v_S, the Stribeck velocity over which the breakaway fades"),
    number("velocity_resolution_rad_s", &sim::PlantOptions::velocity_resolution_rad_s, in_range(0.0, 1.0),
           "number, rad/s", "the velocity channel reports whole multiples of this (0: continuous)"),
    integer("read_delay_cycles", &sim::PlantOptions::read_delay_cycles, in_range(0, sim::kMaxReadDelayCycles),
            "integer", "the measurement is this many control periods old"),
    number("current_lag_s", &sim::PlantOptions::current_lag_s, in_range(0.0, 0.1), "number, s",
           "time constant of a first-order current loop between command and torque (0: none)"),
    per_joint("torque_constant_scale", &sim::PlantOptions::torque_constant_scale, in_range(0.1, 10.0),
              "number or per joint", "torque produced over torque commanded (the true torque constant's error)"),
};

const KeyTable<sim::PlantOptions> kModelErrorKeys{
    number("delta_M", &sim::PlantOptions::delta_mass, above_minus_one(), "number",
           "the plant's M is (1 + delta_M) times the nominal one"),
    number("delta_C", &sim::PlantOptions::delta_coriolis, above_minus_one(), "number",
           "the plant's C dq is (1 + delta_C) times the nominal one"),
    number("delta_G", &sim::PlantOptions::delta_gravity, above_minus_one(), "number",
           "the plant's G is (1 + delta_G) times the nominal one"),
};

const KeyTable<controller::DynamicsOptions> kControllerModelKeys{
    flag("rotor_inertia", &controller::DynamicsOptions::include_rotor_inertia,
         "the law's nominal model includes the reflected rotor inertia"),
    number("payload_kg", &controller::DynamicsOptions::payload_kg, non_negative(), "number, kg",
           "payload in the law's nominal model"),
};

}  // namespace

void document_scenario_keys(std::vector<DocumentedKey>& out) {
  document_keys(kControllerModelKeys, "controller_model.", out);
  document_keys(kPlantKeys, "plant.", out);
  document_keys(kModelErrorKeys, "plant.model_error.", out);
  out.push_back(
      {"collision", "map", "qarmd's defaults", "the keys of `safety.collision`",
       "the collision reflex qarm-sim and qarm-sweep run with, as qarmd's `safety.collision` (docs/safety.md)"});
  out.push_back(
      {"plant.walls", "list of maps", "none", "at most 8",
       "obstacles in the joints' way: `{joint: J, position_rad: P, side: above or below, stiffness_nm_per_rad: "
       "K (1000), damping_nm_s_per_rad: D (0)}`, a spring-damper that only pushes, met past P (docs/safety.md)"});
}

void read_plant(MapReader& top, const controller::RobotModel& robot, sim::PlantOptions& plant) {
  MapReader p = top.map_or_empty("plant");
  read_keys(p, kPlantKeys, plant);
  MapReader error = p.map_or_empty("model_error");
  read_keys(error, kModelErrorKeys, plant);
  error.finish();
  plant.true_model.include_rotor_inertia = p.boolean_or("rotor_inertia", plant.true_model.include_rotor_inertia);
  plant.true_model.rotor_inertia_scale =
      p.number_or("rotor_inertia_scale", plant.true_model.rotor_inertia_scale, in_range(0.0, 10.0));
  plant.true_model.payload_kg = p.number_or("payload_kg", plant.true_model.payload_kg, non_negative());
  const auto n = static_cast<std::size_t>(robot.joint_count());
  for (const auto& [key, values] :
       {std::pair<std::string_view, const std::vector<double>*>{"friction_scale", &plant.friction_scale},
        {"stiction_nm", &plant.stiction_nm},
        {"torque_constant_scale", &plant.torque_constant_scale}}) {
    if (values->size() != 1 && values->size() != n) {
      p.fail(key, "must be one number, or a list of " + std::to_string(n) + " (one per joint; got " +
                      std::to_string(values->size()) + ")");
    }
  }
  if (p.has("walls")) {
    plant.walls.clear();
    for (MapReader& w : p.map_sequence("walls", 1, static_cast<std::size_t>(sim::kMaxWalls))) {
      sim::JointWall wall;
      wall.joint = static_cast<int>(w.integer("joint", in_range(1, robot.joint_count()))) - 1;
      wall.position_rad = w.number("position_rad", finite());
      wall.above = w.choice("side", {"above", "below"}, "above") == "above";
      wall.stiffness_nm_per_rad = w.number_or("stiffness_nm_per_rad", wall.stiffness_nm_per_rad, in_range(0.0, 1e5));
      wall.damping_nm_s_per_rad = w.number_or("damping_nm_s_per_rad", wall.damping_nm_s_per_rad, in_range(0.0, 100.0));
      w.finish();
      plant.walls.push_back(wall);
    }
  }
  if (plant.true_model.payload_kg > robot.payload_max_kg) {
    p.fail("payload_kg", "must not exceed the robot's payload_max_kg of " + std::to_string(robot.payload_max_kg) +
                             " (" + robot.source_file + ")");
  }
  p.finish();
}

void set_plant_option(Scenario& scenario, const std::string& key, double value, const std::string& origin) {
  YAML::Node top(YAML::NodeType::Map);
  YAML::Node at = top["plant"];
  std::string rest = key;
  for (std::size_t dot = rest.find('.'); dot != std::string::npos; dot = rest.find('.')) {
    at.reset(at[rest.substr(0, dot)]);  // reset: rebinds (operator= would assign the content)
    rest = rest.substr(dot + 1);
  }
  at[rest] = value;
  MapReader reader(top, origin, "");
  read_plant(reader, scenario.robot, scenario.plant);
}

void read_initial_state(MapReader& top, const Scenario& s, controller::JointState& initial) {
  const auto n = static_cast<std::size_t>(s.robot.joint_count());
  MapReader init = top.map("initial_state");
  const auto q = init.numbers("q_rad", n, finite());
  const auto dq = init.numbers_or_zero("dq_rad_s", n, finite());
  initial.position.resize(static_cast<Eigen::Index>(n));
  initial.velocity.resize(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    const auto& lim = s.robot.limits[i];
    if (q[i] < lim.position_min_rad || q[i] > lim.position_max_rad) {
      init.fail("q_rad", "joint " + std::to_string(i + 1) + " must start inside its position limits [" +
                             std::to_string(lim.position_min_rad) + ", " + std::to_string(lim.position_max_rad) +
                             "] rad");
    }
    const double c2 = s.controller.ppc.performance.joints[i].velocity_bound_rad_s;
    if (std::abs(dq[i]) >= c2) {
      init.fail("dq_rad_s", "joint " + std::to_string(i + 1) + " must start below its velocity bound c2 = " +
                                std::to_string(c2) + " rad/s (Theorem 1 needs |x2(0)| < c2)");
    }
    initial.position[static_cast<Eigen::Index>(i)] = q[i];
    initial.velocity[static_cast<Eigen::Index>(i)] = dq[i];
  }
  init.finish();
}

namespace {

controller::JointTrajectory read_joint_trajectory(MapReader& j) {
  controller::JointTrajectory t;
  const controller::TrajectoryKind kind = j.choice("type", controller::kTrajectoryKindNames, std::nullopt);
  if (kind == controller::TrajectoryKind::Constant) {
    t.kind = kind;
    t.offset_rad = j.number("value_rad", finite());
  } else if (kind == controller::TrajectoryKind::Sinusoid) {
    t.kind = kind;
    t.amplitude_rad = j.number("amplitude_rad", finite());
    t.period_s = j.number("period_s", positive());
    t.phase_rad = j.number_or("phase_rad", 0.0, finite());
    t.offset_rad = j.number_or("offset_rad", 0.0, finite());
    t.slope_rad_s = j.number_or("slope_rad_s", 0.0, finite());
  } else if (kind == controller::TrajectoryKind::PaperExperiment) {
    t = controller::JointTrajectory::paper_experiment();
  } else {
    j.fail("type", "waypoints are the whole trajectory's, not one joint's: trajectory: {type: waypoints, points: ...}");
  }
  j.finish();
  return t;
}

}  // namespace

std::vector<controller::JointTrajectory> read_trajectory(MapReader& top, int joint_count, const FileReader& read,
                                                         const std::stop_token& stop) {
  if (top.has("trajectory") && top.node()["trajectory"].IsMap()) {
    MapReader waypoints = top.map("trajectory");
    return read_waypoints(waypoints, joint_count, read, stop);
  }
  std::vector<controller::JointTrajectory> out;
  for (MapReader& j :
       top.map_sequence("trajectory", static_cast<std::size_t>(joint_count), static_cast<std::size_t>(joint_count))) {
    out.push_back(read_joint_trajectory(j));
  }
  return out;
}

controller::VelocityEstimatorOptions read_velocity_estimator(MapReader& top, double control_period_s) {
  MapReader estimator = top.map_or_empty("velocity_estimator");
  controller::VelocityEstimatorOptions ve;
  ve.kind = estimator.choice("kind", controller::kVelocityEstimatorKindNames, ve.kind);
  ve.period_s = control_period_s;
  ve.filter_cutoff_hz = estimator.number_or("filter_cutoff_hz", 0.0, non_negative());
  Rule bandwidth = positive();
  bandwidth.max = 0.5 / control_period_s;
  bandwidth.extra = "must be > 0 and <= 0.5 / control.period_s (the observer's stability)";
  ve.bandwidth_rad_s = estimator.number_or("bandwidth_rad_s", 100.0, bandwidth);
  ve.damping = estimator.number_or("damping", 1.0, in_range(0.1, 2.0));
  // Options of another kind would be silently ignored: refuse them.
  if (ve.kind != controller::VelocityEstimatorKind::Difference && estimator.has("filter_cutoff_hz")) {
    estimator.fail("filter_cutoff_hz", "applies only to kind: difference");
  }
  for (const char* key : {"bandwidth_rad_s", "damping"}) {
    if (ve.kind != controller::VelocityEstimatorKind::TrackingObserver && estimator.has(key)) {
      estimator.fail(key, "applies only to kind: tracking_observer");
    }
  }
  estimator.finish();
  return ve;
}

void read_controller_model(MapReader& top, controller::DynamicsOptions& model_options) {
  MapReader model = top.map_or_empty("controller_model");
  read_keys(model, kControllerModelKeys, model_options);
  model.finish();
}

long Scenario::cycles() const { return std::lround(duration_s / period_s()); }

Scenario load_scenario(const std::string& path) {
  MapReader top(load_yaml_file(path), path, "");
  Scenario s;
  s.source_file = path;
  s.name = top.text_or("name", std::filesystem::path(path).stem().string());
  s.description = top.text_or("description", "");
  s.robot = load_robot_model(referenced_file(top, "robot"));
  const int n = s.robot.joint_count();
  s.controller = load_gains(referenced_file(top, "gains"), n);
  attach_robot_data(s.controller, s.robot);

  s.duration_s = top.number("duration_s", positive());
  MapReader control = top.map_or_empty("control");
  s.period_ns = std::llround(control.number_or("period_s", 0.002, in_range(1e-5, 0.1)) * 1e9);
  if (s.period_s() > s.duration_s) control.fail("period_s", "must not exceed duration_s");
  control.finish();

  read_controller_model(top, s.controller_model);
  read_plant(top, s.robot, s.plant);
  s.plant.nominal_model = s.controller_model;
  read_initial_state(top, s, s.initial);

  s.trajectory = read_trajectory(top, n, read_config_file);
  s.velocity_estimator = read_velocity_estimator(top, s.period_s());

  read_collision(top, s.collision, n);

  MapReader telemetry = top.map_or_empty("telemetry");
  s.telemetry_decimation = static_cast<int>(telemetry.integer_or("decimation", 1, in_range(1, 1000000)));
  telemetry.finish();
  top.finish();
  return s;
}

void use_gains(Scenario& scenario, const std::string& path) {
  scenario.controller = load_gains(path, scenario.robot.joint_count());
  attach_robot_data(scenario.controller, scenario.robot);
}

}  // namespace qarm::config
