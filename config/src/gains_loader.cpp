#include "qarm/config/gains_loader.hpp"

#include <algorithm>
#include <string>

#include "key_table.hpp"
#include "parsed_file.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {
namespace {

// envelope_start: planned widens h_u and T_p from the measured start up to these
// (docs/control.md, "Any start"); a gain file may narrow or widen them within the ceilings.
constexpr double kDefaultPlannedHu = 100.0;
constexpr double kMaxPlannedHu = 1000.0;
constexpr double kDefaultPlannedPresetTimeS = 30.0;
constexpr double kMaxPlannedPresetTimeS = 600.0;

// Every gain and envelope number has a ceiling, far above any working value and far below what
// would make the law's torque a matter of its clipping alone (a reload takes the same rules).
Rule up_to(double ceiling) { return {0.0, false, ceiling, true, false, {}}; }

controller::PerformanceSpec read_performance(MapReader& top, std::size_t n) {
  MapReader perf = top.map("performance");
  controller::PerformanceSpec spec;
  spec.preset_time_s = perf.number("preset_time_s", up_to(kMaxPlannedPresetTimeS));
  const auto gamma = perf.numbers("gamma_per_s", n, up_to(100.0), true);
  const auto lambda0 = perf.numbers("lambda0_rad", n, up_to(10.0), true);
  const auto lambda_inf = perf.numbers("lambda_inf_rad", n, up_to(10.0), true);
  const auto h_u = perf.numbers("h_u", n, in_range(1.0, kMaxPlannedHu), true);
  const auto c2 = perf.numbers("velocity_bound_rad_s", n, positive_or_infinity(), true);
  for (std::size_t i = 0; i < n; ++i) {
    if (lambda0[i] < lambda_inf[i]) {
      perf.fail("lambda0_rad",
                "lambda0 must be >= lambda_inf for every joint (3); joint " + std::to_string(i + 1) + "'s is smaller");
    }
    spec.joints.push_back({{lambda0[i], lambda_inf[i], gamma[i]}, h_u[i], c2[i]});
  }
  spec.start_rule =
      perf.choice("envelope_start", controller::kEnvelopeStartRuleNames, controller::EnvelopeStartRule::Planned);
  double widest = 1.0;
  for (const double h : h_u) widest = std::max(widest, h);
  Rule h_u_max = at_least(widest);
  h_u_max.max = kMaxPlannedHu;
  h_u_max.extra = "must be at least every joint's h_u and at most " + std::to_string(static_cast<int>(kMaxPlannedHu));
  spec.h_u_max = perf.number_or("h_u_max", std::max(widest, kDefaultPlannedHu), h_u_max);
  Rule longest = at_least(spec.preset_time_s);
  longest.max = kMaxPlannedPresetTimeS;
  longest.extra =
      "must be at least preset_time_s and at most " + std::to_string(static_cast<int>(kMaxPlannedPresetTimeS)) + " s";
  spec.preset_time_max_s =
      perf.number_or("preset_time_max_s", std::max(spec.preset_time_s, kDefaultPlannedPresetTimeS), longest);
  perf.finish();
  return spec;
}

using namespace keys;  // NOLINT(google-build-using-namespace): the table's vocabulary

Rule fraction_of_c2() {
  Rule fraction{0.0, true, 1.0, false, false, {}};
  fraction.extra = "must be a fraction of c2 in [0, 1) (0 = no cap, the paper's law)";
  return fraction;
}

// The adaptive PPC law's options, beyond its per-joint gains; their defaults are the paper's law.
const KeyTable<controller::PpcParameters> kAdaptivePpcOptions{
    choice("alphadot", &controller::PpcParameters::alphadot, controller::kAlphaDotMethodNames,
           "how alphadot_1 is obtained (`docs/control.md`)"),
    number("alphadot_filter_time_constant_s", &controller::PpcParameters::alphadot_filter_time_constant_s,
           non_negative(), "number, s", "first-order filter on the difference; 0 = none",
           ">= 0; only with `backward_difference`"),
    choice("adaptive_discretisation", &controller::PpcParameters::adaptive, controller::kAdaptiveDiscretisationNames,
           "how (24) is stepped over a period"),
    number("barrier_threshold", &controller::PpcParameters::barrier_threshold, Rule{0.0, false, 1.0, false, false, {}},
           "number", "g_1 or g_2 at or below this is a barrier fault"),
    choice("velocity_step", &controller::PpcParameters::velocity_step, controller::kVelocityStepNames,
           "how the psi_2 rate becomes an acceleration: `tangent` is the paper's (`docs/control.md`)"),
    number("velocity_demand_limit", &controller::PpcParameters::velocity_demand_limit, fraction_of_c2(), "number",
           "cap on the velocity alpha_1 stands for, as a fraction of c_2; 0 = none (the paper)"),
    number("velocity_demand_rate_rad_s2", &controller::PpcParameters::velocity_demand_rate_rad_s2,
           Rule{0.0, true, 1000.0, true, false, {}}, "number, rad/s^2",
           "slew rate of that velocity: it changes by at most this much a second; 0 = none (the paper)"),
    flag("clip_at_torque_limits", &controller::PpcParameters::clip_at_torque_limits,
         "the law clips its torque at the robot file's instantaneous limits, coupling-aware"),
    choice("anti_windup", &controller::PpcParameters::anti_windup, controller::kAntiWindupNames,
           "hold d_hat of a clipped joint", "the latter needs clipping on"),
    flag("friction_compensation", &controller::PpcParameters::friction_compensation,
         "add the robot file's friction at `friction_velocity` to C dq + G"),
    choice("friction_velocity", &controller::PpcParameters::friction_velocity, controller::kFrictionVelocityNames,
           "where that friction is evaluated: `reference`, xdot_d; `demand`, psi_2^-1(alpha_1), the velocity the "
           "law asks for (`docs/control.md`)",
           "`demand` needs friction_compensation: true"),
    number("friction_smoothing_velocity_rad_s", &controller::PpcParameters::friction_smoothing_velocity_rad_s,
           positive(), "number, rad/s", "v_s of Bc tanh(v / v_s)"),
};

void read_adaptive_ppc(MapReader& law, std::size_t n, ControllerConfig& config) {
  const auto k1 = law.numbers("K1", n, up_to(1000.0), true);
  const auto k2 = law.numbers("K2", n, up_to(1000.0), true);
  const auto kd = law.numbers("Kd", n, up_to(100000.0), true);
  Rule bd_rule{1.0, false, 100.0, true, false, {}};
  bd_rule.extra = "must be a finite number in (1, 100] (B_d - I positive definite, (24))";
  const auto bd = law.numbers("Bd", n, bd_rule, true);
  const auto h2 = law.numbers("h2", n, in_range(1.0, 100.0), true);
  for (std::size_t i = 0; i < n; ++i) config.ppc.gains.push_back({k1[i], k2[i], kd[i], bd[i], h2[i]});

  read_keys(law, kAdaptivePpcOptions, config.ppc);
  if (config.ppc.alphadot_filter_time_constant_s > 0.0 &&
      config.ppc.alphadot != controller::AlphaDotMethod::BackwardDifference) {
    law.fail("alphadot_filter_time_constant_s", "applies only to alphadot: backward_difference");
  }
  if (config.ppc.friction_velocity != controller::FrictionVelocity::Reference && !config.ppc.friction_compensation) {
    law.fail("friction_velocity", "applies only with friction_compensation: true");
  }
  if (config.ppc.anti_windup != controller::AntiWindup::None && !config.ppc.clip_at_torque_limits) {
    law.fail("anti_windup", "needs clip_at_torque_limits: true (the law only knows of clipping it does itself)");
  }
  law.finish();
}

void read_pd_gravity(MapReader& law, std::size_t n, ControllerConfig& config) {
  config.pd_gravity.kp = law.numbers("Kp", n, up_to(10000.0), true);
  config.pd_gravity.kd = law.numbers("Kd", n, in_range(0.0, 1000.0), true);
  law.finish();
}

void read_computed_torque(MapReader& law, std::size_t n, ControllerConfig& config) {
  config.computed_torque.kp = law.numbers("Kp", n, up_to(100000.0), true);
  config.computed_torque.kv = law.numbers("Kv", n, up_to(1000.0), true);
  law.finish();
}

void read_classic_ppc(MapReader& law, std::size_t n, ControllerConfig& config) {
  auto& g = config.classic_ppc;
  g.k1 = law.numbers("k1", n, up_to(1000.0), true);
  g.k2 = law.numbers("k2", n, up_to(1000.0), true);
  g.rho2_0_rad_s = law.numbers("rho2_0_rad_s", n, up_to(100.0), true);
  g.rho2_inf_rad_s = law.numbers("rho2_inf_rad_s", n, up_to(100.0), true);
  g.rho2_decay_per_s = law.numbers("rho2_decay_per_s", n, up_to(100.0), true);
  for (std::size_t i = 0; i < n; ++i) {
    if (g.rho2_0_rad_s[i] < g.rho2_inf_rad_s[i]) {
      law.fail("rho2_0_rad_s",
               "must be >= rho2_inf_rad_s for every joint; joint " + std::to_string(i + 1) + "'s is smaller");
    }
  }
  g.gravity_compensation = law.boolean_or("gravity_compensation", true);
  law.finish();
}

}  // namespace

void document_gain_keys(std::vector<DocumentedKey>& out) { document_keys(kAdaptivePpcOptions, "adaptive_ppc.", out); }

namespace {

ControllerConfig read_gains(const YAML::Node& root, const std::string& path, int joint_count) {
  const auto n = static_cast<std::size_t>(joint_count);
  MapReader top(root, path, "");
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

}  // namespace

ControllerConfig read_gains(const ParsedFile& file, int joint_count) {
  return read_gains(file.root, file.path, joint_count);
}

ControllerConfig load_gains(const std::string& path, int joint_count) {
  return read_gains(load_yaml_file(path), path, joint_count);
}

ControllerConfig load_gains_text(const std::string& path, const std::string& text, int joint_count) {
  return read_gains(parse_yaml_text(text, path), path, joint_count);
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
