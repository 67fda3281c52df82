#include "qarm/config/gains_loader.hpp"

#include "yaml_reader.hpp"

namespace qarm::config {
namespace {

controller::PerformanceSpec read_performance(MapReader& top, std::size_t n) {
  MapReader perf = top.map("performance");
  controller::PerformanceSpec spec;
  spec.preset_time_s = perf.number("preset_time_s", positive());
  const auto gamma = perf.numbers("gamma_per_s", n, positive(), true);
  const auto lambda0 = perf.numbers("lambda0_rad", n, positive(), true);
  const auto lambda_inf = perf.numbers("lambda_inf_rad", n, positive(), true);
  const auto h_u = perf.numbers("h_u", n, at_least(1.0), true);
  const auto c2 = perf.numbers("velocity_bound_rad_s", n, positive_or_infinity(), true);
  for (std::size_t i = 0; i < n; ++i) {
    if (lambda0[i] < lambda_inf[i]) {
      perf.fail("lambda0_rad", "lambda0 must be >= lambda_inf for every joint (3); joint " + std::to_string(i + 1) +
                                   " has " + std::to_string(lambda0[i]) + " < " + std::to_string(lambda_inf[i]));
    }
    spec.joints.push_back({{lambda0[i], lambda_inf[i], gamma[i]}, h_u[i], c2[i]});
  }
  perf.finish();
  return spec;
}

void read_adaptive_ppc(MapReader& law, std::size_t n, ControllerConfig& config) {
  const auto k1 = law.numbers("K1", n, positive(), true);
  const auto k2 = law.numbers("K2", n, positive(), true);
  const auto kd = law.numbers("Kd", n, positive(), true);
  Rule bd_rule = greater_than(1.0);
  bd_rule.extra = "must be a finite number > 1 (B_d - I positive definite, (24))";
  const auto bd = law.numbers("Bd", n, bd_rule, true);
  const auto h2 = law.numbers("h2", n, at_least(1.0), true);
  for (std::size_t i = 0; i < n; ++i) config.ppc.gains.push_back({k1[i], k2[i], kd[i], bd[i], h2[i]});

  const std::string alphadot = law.choice(
      "alphadot", {"consistent_prediction", "model_prediction", "backward_difference"}, "consistent_prediction");
  config.ppc.alphadot = alphadot == "backward_difference" ? controller::AlphaDotMethod::BackwardDifference
                        : alphadot == "model_prediction"  ? controller::AlphaDotMethod::ModelPrediction
                                                          : controller::AlphaDotMethod::ConsistentPrediction;
  config.ppc.alphadot_filter_time_constant_s = law.number_or("alphadot_filter_time_constant_s", 0.0, non_negative());
  if (config.ppc.alphadot_filter_time_constant_s > 0.0 &&
      config.ppc.alphadot != controller::AlphaDotMethod::BackwardDifference) {
    law.fail("alphadot_filter_time_constant_s", "applies only to alphadot: backward_difference");
  }
  const std::string adaptive =
      law.choice("adaptive_discretisation", {"exponential", "implicit_euler", "explicit_euler"}, "exponential");
  config.ppc.adaptive = adaptive == "explicit_euler"   ? controller::AdaptiveDiscretisation::ExplicitEuler
                        : adaptive == "implicit_euler" ? controller::AdaptiveDiscretisation::ImplicitEuler
                                                       : controller::AdaptiveDiscretisation::Exponential;
  const std::string step = law.choice("velocity_step", {"tangent", "secant"}, "tangent");
  config.ppc.velocity_step = step == "secant" ? controller::VelocityStep::Secant : controller::VelocityStep::Tangent;
  config.ppc.clip_at_torque_limits = law.boolean_or("clip_at_torque_limits", false);
  const std::string windup = law.choice("anti_windup", {"none", "conditional_integration"}, "none");
  config.ppc.anti_windup = windup == "conditional_integration" ? controller::AntiWindup::ConditionalIntegration
                                                               : controller::AntiWindup::None;
  if (config.ppc.anti_windup != controller::AntiWindup::None && !config.ppc.clip_at_torque_limits) {
    law.fail("anti_windup", "needs clip_at_torque_limits: true (the law only knows of clipping it does itself)");
  }
  Rule fraction{0.0, true, 1.0, false, false, {}};
  fraction.extra = "must be a fraction of c2 in [0, 1) (0 = no cap, the paper's law)";
  config.ppc.velocity_demand_limit = law.number_or("velocity_demand_limit", 0.0, fraction);
  config.ppc.friction_compensation = law.boolean_or("friction_compensation", false);
  config.ppc.friction_smoothing_velocity_rad_s = law.number_or("friction_smoothing_velocity_rad_s", 0.01, positive());
  Rule threshold{0.0, false, 1.0, false, false, {}};
  config.ppc.barrier_threshold = law.number_or("barrier_threshold", 1e-6, threshold);
  law.finish();
}

void read_pd_gravity(MapReader& law, std::size_t n, ControllerConfig& config) {
  config.pd_gravity.kp = law.numbers("Kp", n, positive(), true);
  config.pd_gravity.kd = law.numbers("Kd", n, non_negative(), true);
  law.finish();
}

void read_computed_torque(MapReader& law, std::size_t n, ControllerConfig& config) {
  config.computed_torque.kp = law.numbers("Kp", n, positive(), true);
  config.computed_torque.kv = law.numbers("Kv", n, positive(), true);
  law.finish();
}

void read_classic_ppc(MapReader& law, std::size_t n, ControllerConfig& config) {
  auto& g = config.classic_ppc;
  g.k1 = law.numbers("k1", n, positive(), true);
  g.k2 = law.numbers("k2", n, positive(), true);
  g.rho2_0_rad_s = law.numbers("rho2_0_rad_s", n, positive(), true);
  g.rho2_inf_rad_s = law.numbers("rho2_inf_rad_s", n, positive(), true);
  g.rho2_decay_per_s = law.numbers("rho2_decay_per_s", n, positive(), true);
  for (std::size_t i = 0; i < n; ++i) {
    if (g.rho2_0_rad_s[i] < g.rho2_inf_rad_s[i]) {
      law.fail("rho2_0_rad_s", "must be >= rho2_inf_rad_s for every joint; joint " + std::to_string(i + 1) + " has " +
                                   std::to_string(g.rho2_0_rad_s[i]) + " < " + std::to_string(g.rho2_inf_rad_s[i]));
    }
  }
  g.gravity_compensation = law.boolean_or("gravity_compensation", true);
  law.finish();
}

}  // namespace

ControllerConfig load_gains(const std::string& path, int joint_count) {
  const auto n = static_cast<std::size_t>(joint_count);
  MapReader top(load_yaml_file(path), path, "");
  ControllerConfig config;
  config.source_file = path;
  config.law = top.choice("controller", {"adaptive_ppc", "pd_gravity", "computed_torque", "classic_ppc"});
  config.ppc.performance = read_performance(top, n);
  MapReader law = top.map(config.law);
  if (config.law == "adaptive_ppc") read_adaptive_ppc(law, n, config);
  if (config.law == "pd_gravity") read_pd_gravity(law, n, config);
  if (config.law == "computed_torque") read_computed_torque(law, n, config);
  if (config.law == "classic_ppc") read_classic_ppc(law, n, config);
  top.finish();
  return config;
}

void attach_robot_data(ControllerConfig& config, const controller::RobotModel& robot) {
  config.ppc.torque_limits_nm.clear();
  for (const auto& limit : robot.limits) config.ppc.torque_limits_nm.push_back(limit.torque_instantaneous_nm);
  config.ppc.friction = robot.friction;
}

std::unique_ptr<controller::JointController> make_controller(const ControllerConfig& config,
                                                             controller::RigidBodyDynamics& nominal) {
  if (config.law == "pd_gravity") {
    return std::make_unique<controller::PdGravityController>(config.pd_gravity, nominal);
  }
  if (config.law == "computed_torque") {
    return std::make_unique<controller::ComputedTorqueController>(config.computed_torque, nominal);
  }
  if (config.law == "classic_ppc") {
    return std::make_unique<controller::ClassicPpcController>(config.classic_ppc, config.ppc.performance, nominal);
  }
  return std::make_unique<controller::AdaptivePpcController>(config.ppc, nominal);
}

}  // namespace qarm::config
