// The gain file's choice of law and the adaptive PPC's options beyond the paper: the defaults
// (the paper's law), the shipped sampled-rate and baseline gain files with their values, and
// one test per rule. Each bad file is a shipped gain file with one substring replaced. The
// robot data and the controller a loaded file leads to are in estimator_options_test.cpp.

#include <gtest/gtest.h>

#include <source_location>
#include <string>
#include <vector>

#include "config_test_support.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/controller/ppc_controller.hpp"

namespace qarm::test {
namespace {

using config::ControllerConfig;
using config::load_gains;
using controller::AntiWindup;
using controller::FrictionVelocity;
using controller::VelocityStep;

/// The last key of paper_sim.yaml's adaptive_ppc section, after which options are added.
const std::string kPaperLastKey = "adaptive_discretisation: exponential";

/// Replaces `from` by `to` in the shipped gain file `gains` and expects `key` to fail with
/// `rule` on the line holding `marker` (by default `to` itself).
void expect_replacement_rejected(const std::string& gains, const std::string& from, const std::string& to,
                                 const std::string& key, const std::string& rule, const std::string& marker = "",
                                 std::source_location where = std::source_location::current()) {
  expect_gains_error(replaced(shipped_gains_text(gains), from, to), key, rule, marker.empty() ? to : marker, 4, where);
}

ControllerConfig load_with(const std::string& gains, const std::string& from, const std::string& to) {
  return load_gains(write_file("gains.yaml", replaced(shipped_gains_text(gains), from, to)), 4);
}

/// paper_sim.yaml with `option` (one line) added to its adaptive_ppc section.
std::string paper_sim_with(const std::string& option) {
  return replaced(shipped_gains_text("paper_sim"), kPaperLastKey, kPaperLastKey + "\n  " + option);
}

ControllerConfig load_paper_sim_with(const std::string& option) {
  return load_gains(write_file("gains.yaml", paper_sim_with(option)), 4);
}

// ---- The adaptive PPC's options beyond the paper.

TEST(GainsLoader, LeavesLawOptionsAtThePapersLawByDefault) {
  const ControllerConfig c = load_gains(shipped_gains_path("paper_sim"), 4);
  EXPECT_EQ(c.ppc.velocity_step, VelocityStep::Tangent);
  EXPECT_DOUBLE_EQ(c.ppc.velocity_demand_limit, 0.0);
  EXPECT_DOUBLE_EQ(c.ppc.velocity_demand_rate_rad_s2, 0.0);
  EXPECT_FALSE(c.ppc.clip_at_torque_limits);
  EXPECT_EQ(c.ppc.anti_windup, AntiWindup::None);
  EXPECT_FALSE(c.ppc.friction_compensation);
  EXPECT_DOUBLE_EQ(c.ppc.friction_smoothing_velocity_rad_s, 0.01);
  // The robot's data comes only with attach_robot_data().
  EXPECT_TRUE(c.ppc.torque_limits_nm.empty());
  EXPECT_TRUE(c.ppc.friction.empty());
}

TEST(GainsLoader, LoadsShippedSampledRateGainsWithTheirLawOptions) {
  struct Shipped {
    const char* name;
    double demand_limit, gamma, lambda_inf, h_u, c2;
    std::vector<double> k1, k2, kd;
    FrictionVelocity friction_velocity;
    double demand_rate;
  };
  const std::vector<double> sampled_k1{5, 11, 10, 5}, sampled_k2{50, 150, 150, 50}, paper_kd{1, 2000, 5000, 1};
  for (const Shipped& f : {Shipped{"qarm_sim_500hz", 0.6, 2.0, 0.005, 5.0, 2.5, sampled_k1, sampled_k2, paper_kd,
                                   FrictionVelocity::Reference, 0.0},
                           Shipped{"qarm_hw",
                                   0.5,
                                   0.5,
                                   0.05,
                                   10.0,
                                   1.0,
                                   {5, 11, 10, 5},
                                   {50, 150, 150, 150},
                                   {1, 500, 500, 1},
                                   FrictionVelocity::Demand,
                                   10.0}}) {
    SCOPED_TRACE(f.name);
    const ControllerConfig c = load_gains(shipped_gains_path(f.name), 4);
    EXPECT_EQ(c.law, "adaptive_ppc");
    EXPECT_EQ(c.ppc.velocity_step, VelocityStep::Tangent);
    EXPECT_DOUBLE_EQ(c.ppc.velocity_demand_limit, f.demand_limit);
    EXPECT_TRUE(c.ppc.clip_at_torque_limits);
    EXPECT_EQ(c.ppc.anti_windup, AntiWindup::ConditionalIntegration);
    EXPECT_TRUE(c.ppc.friction_compensation);
    EXPECT_EQ(c.ppc.friction_velocity, f.friction_velocity);
    EXPECT_DOUBLE_EQ(c.ppc.velocity_demand_rate_rad_s2, f.demand_rate);
    EXPECT_DOUBLE_EQ(c.ppc.friction_smoothing_velocity_rad_s, 0.01);
    ASSERT_EQ(c.ppc.gains.size(), 4U);
    ASSERT_EQ(c.ppc.performance.joints.size(), 4U);
    for (std::size_t i = 0; i < 4; ++i) {
      EXPECT_DOUBLE_EQ(c.ppc.gains[i].k1, f.k1[i]);
      EXPECT_DOUBLE_EQ(c.ppc.gains[i].k2, f.k2[i]);
      EXPECT_DOUBLE_EQ(c.ppc.gains[i].kd, f.kd[i]);
      EXPECT_DOUBLE_EQ(c.ppc.performance.joints[i].envelope.gamma, f.gamma);
      EXPECT_DOUBLE_EQ(c.ppc.performance.joints[i].envelope.lambda_inf, f.lambda_inf);
      EXPECT_DOUBLE_EQ(c.ppc.performance.joints[i].h_u, f.h_u);
    }
    EXPECT_DOUBLE_EQ(c.ppc.performance.joints[1].velocity_bound_rad_s, f.c2);
    EXPECT_DOUBLE_EQ(c.ppc.performance.joints[2].velocity_bound_rad_s, f.c2);
  }
}

TEST(GainsLoader, ReadsEveryVelocityStep) {
  EXPECT_EQ(load_paper_sim_with("velocity_step: secant").ppc.velocity_step, VelocityStep::Secant);
  EXPECT_EQ(load_paper_sim_with("velocity_step: tangent").ppc.velocity_step, VelocityStep::Tangent);
}

TEST(GainsLoader, RejectsUnknownVelocityStep) {
  expect_replacement_rejected("qarm_sim_500hz", "velocity_step: tangent", "velocity_step: midpoint",
                              "adaptive_ppc.velocity_step", "must be one of: tangent, secant");
}

TEST(GainsLoader, ReadsVelocityDemandLimitInsideItsRange) {
  const std::string from = "velocity_demand_limit: 0.6";
  EXPECT_DOUBLE_EQ(load_with("qarm_sim_500hz", from, "velocity_demand_limit: 0").ppc.velocity_demand_limit, 0.0);
  EXPECT_DOUBLE_EQ(load_with("qarm_sim_500hz", from, "velocity_demand_limit: 0.999").ppc.velocity_demand_limit, 0.999);
}

TEST(GainsLoader, RejectsVelocityDemandLimitOutsideHalfOpenUnitInterval) {
  for (const char* bad : {"1", "1.5", "-0.1", ".inf", "[0.6, 0.6, 0.6, 0.6]"}) {
    SCOPED_TRACE(bad);
    expect_replacement_rejected("qarm_sim_500hz", "velocity_demand_limit: 0.6",
                                std::string("velocity_demand_limit: ") + bad, "adaptive_ppc.velocity_demand_limit",
                                "must be a fraction of c2 in [0, 1)");
  }
}

TEST(GainsLoader, ReadsTheVelocityDemandRateAndRefusesOneOutsideItsRule) {
  const std::string from = "velocity_demand_rate_rad_s2: 10.0";
  EXPECT_DOUBLE_EQ(load_with("qarm_hw", from, "velocity_demand_rate_rad_s2: 0").ppc.velocity_demand_rate_rad_s2, 0.0);
  EXPECT_DOUBLE_EQ(load_with("qarm_hw", from, "velocity_demand_rate_rad_s2: 2.5").ppc.velocity_demand_rate_rad_s2, 2.5);
  for (const char* bad : {"-1", "1e308", ".nan", ".inf", "fast", "[10, 10, 10, 10]"}) {
    SCOPED_TRACE(bad);
    expect_replacement_rejected("qarm_hw", from, std::string("velocity_demand_rate_rad_s2: ") + bad,
                                "adaptive_ppc.velocity_demand_rate_rad_s2", "in [0, 1000]");
  }
}

TEST(GainsLoader, RejectsLawFlagThatIsNotABoolean) {
  expect_replacement_rejected("qarm_sim_500hz", "clip_at_torque_limits: true", "clip_at_torque_limits: maybe",
                              "adaptive_ppc.clip_at_torque_limits", "must be true or false");
  expect_replacement_rejected("qarm_sim_500hz", "friction_compensation: true", "friction_compensation: 1",
                              "adaptive_ppc.friction_compensation", "must be true or false");
  expect_replacement_rejected("qarm_sim_500hz", "friction_compensation: true", "friction_compensation: [true]",
                              "adaptive_ppc.friction_compensation", "must be true or false");
}

TEST(GainsLoader, ReadsEveryAntiWindupWithClipping) {
  const std::string from = "anti_windup: conditional_integration";
  const auto none = load_with("qarm_sim_500hz", from, "anti_windup: none");
  EXPECT_EQ(none.ppc.anti_windup, AntiWindup::None);
  EXPECT_TRUE(none.ppc.clip_at_torque_limits);
  const auto clip_only = load_paper_sim_with("clip_at_torque_limits: true");
  EXPECT_TRUE(clip_only.ppc.clip_at_torque_limits);
  EXPECT_EQ(clip_only.ppc.anti_windup, AntiWindup::None);
  EXPECT_EQ(load_paper_sim_with("anti_windup: none").ppc.anti_windup, AntiWindup::None);
}

TEST(GainsLoader, RejectsUnknownAntiWindup) {
  expect_replacement_rejected("qarm_sim_500hz", "anti_windup: conditional_integration", "anti_windup: back_calculation",
                              "adaptive_ppc.anti_windup", "must be one of: none, conditional_integration");
}

TEST(GainsLoader, RejectsAntiWindupWithoutClipping) {
  const std::string rule = "needs clip_at_torque_limits: true";
  // Clipping switched off, or left at its default, under conditional integration.
  const auto e = expect_gains_error(
      replaced(shipped_gains_text("qarm_sim_500hz"), "clip_at_torque_limits: true", "clip_at_torque_limits: false"),
      "adaptive_ppc.anti_windup", rule, "anti_windup:");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->value(), "'conditional_integration'");
  expect_gains_error(replaced(shipped_gains_text("qarm_sim_500hz"), "clip_at_torque_limits: true", ""),
                     "adaptive_ppc.anti_windup", rule, "anti_windup:");
  expect_gains_error(paper_sim_with("anti_windup: conditional_integration"), "adaptive_ppc.anti_windup", rule,
                     "anti_windup:");
}

TEST(GainsLoader, ReadsFrictionCompensationAndItsSmoothingVelocity) {
  const auto c = load_with("qarm_sim_500hz", "friction_compensation: true",
                           "friction_compensation: false\n  friction_smoothing_velocity_rad_s: 0.05");
  EXPECT_FALSE(c.ppc.friction_compensation);
  EXPECT_DOUBLE_EQ(c.ppc.friction_smoothing_velocity_rad_s, 0.05);
  EXPECT_TRUE(load_paper_sim_with("friction_compensation: true").ppc.friction_compensation);
}

TEST(GainsLoader, ReadsWhereTheFrictionIsEvaluatedAndRefusesItWithoutCompensation) {
  EXPECT_EQ(load_paper_sim_with("friction_compensation: true").ppc.friction_velocity, FrictionVelocity::Reference);
  EXPECT_EQ(load_paper_sim_with("friction_compensation: true\n  friction_velocity: demand").ppc.friction_velocity,
            FrictionVelocity::Demand);
  EXPECT_EQ(load_paper_sim_with("friction_compensation: true\n  friction_velocity: reference").ppc.friction_velocity,
            FrictionVelocity::Reference);
  expect_replacement_rejected("qarm_hw", "friction_velocity: demand", "friction_velocity: measured",
                              "adaptive_ppc.friction_velocity", "must be one of: reference, demand");
  // Without the compensation the key would change nothing: refused, not ignored.
  const auto e = expect_gains_error(
      replaced(shipped_gains_text("qarm_hw"), "friction_compensation: true", "friction_compensation: false"),
      "adaptive_ppc.friction_velocity", "applies only with friction_compensation: true", "friction_velocity:");
  ASSERT_TRUE(e.has_value());
}

TEST(GainsLoader, RejectsNonPositiveFrictionSmoothingVelocity) {
  for (const char* bad : {"0", "-0.01", ".inf", "slow"}) {
    SCOPED_TRACE(bad);
    expect_gains_error(paper_sim_with(std::string("friction_smoothing_velocity_rad_s: ") + bad),
                       "adaptive_ppc.friction_smoothing_velocity_rad_s", "must be a finite number > 0",
                       "friction_smoothing_velocity_rad_s:");
  }
}

TEST(GainsLoader, RejectsBaselineGainInAdaptivePpcSection) {
  expect_gains_error(paper_sim_with("Kp: 10"), "adaptive_ppc.Kp", "is not a known key here", "Kp:");
}

// ---- The law the file names, and its section.

TEST(GainsLoader, ListsEveryLawWhenControllerIsUnknown) {
  expect_replacement_rejected("paper_sim", "controller: adaptive_ppc", "controller: pid", "controller",
                              "must be one of: adaptive_ppc, pd_gravity, computed_torque, classic_ppc");
}

TEST(GainsLoader, LoadsPdGravityBaseline) {
  const std::string path = shipped_gains_path("baseline_pd_gravity");
  const ControllerConfig c = load_gains(path, 4);
  EXPECT_EQ(c.source_file, path);
  EXPECT_EQ(c.law, "pd_gravity");
  EXPECT_EQ(c.pd_gravity.kp, (std::vector<double>{20, 100, 30, 5}));
  EXPECT_EQ(c.pd_gravity.kd, (std::vector<double>{1.0, 6.0, 1.5, 0.1}));
  // The performance section is read for every law (the run statistics use it).
  ASSERT_EQ(c.ppc.performance.joints.size(), 4U);
  EXPECT_DOUBLE_EQ(c.ppc.performance.joints[0].envelope.lambda_inf, 0.005);
  EXPECT_DOUBLE_EQ(c.ppc.performance.joints[1].velocity_bound_rad_s, 2.5);
  EXPECT_TRUE(c.ppc.gains.empty());
}

TEST(GainsLoader, LoadsComputedTorqueBaseline) {
  const ControllerConfig c = load_gains(shipped_gains_path("baseline_computed_torque"), 4);
  EXPECT_EQ(c.law, "computed_torque");
  EXPECT_EQ(c.computed_torque.kp, (std::vector<double>(4, 900.0)));
  EXPECT_EQ(c.computed_torque.kv, (std::vector<double>(4, 60.0)));
  EXPECT_DOUBLE_EQ(c.ppc.performance.preset_time_s, 1.0);
}

TEST(GainsLoader, LoadsClassicPpcBaseline) {
  const ControllerConfig c = load_gains(shipped_gains_path("baseline_classic_ppc"), 4);
  EXPECT_EQ(c.law, "classic_ppc");
  EXPECT_EQ(c.classic_ppc.k1, (std::vector<double>(4, 5.0)));
  EXPECT_EQ(c.classic_ppc.k2, (std::vector<double>{1, 10, 4, 0.05}));
  EXPECT_EQ(c.classic_ppc.rho2_0_rad_s, (std::vector<double>(4, 40.0)));
  EXPECT_EQ(c.classic_ppc.rho2_inf_rad_s, (std::vector<double>(4, 20.0)));
  EXPECT_EQ(c.classic_ppc.rho2_decay_per_s, (std::vector<double>(4, 2.0)));
  EXPECT_TRUE(c.classic_ppc.gravity_compensation);
  ASSERT_EQ(c.ppc.performance.joints.size(), 4U);
  EXPECT_DOUBLE_EQ(c.ppc.performance.joints[2].envelope.lambda0, 0.2);
}

TEST(GainsLoader, RejectsNonPositivePdGravityKp) {
  expect_replacement_rejected("baseline_pd_gravity", "Kp: [20, 100, 30, 5]", "Kp: [20, 0, 30, 5]", "pd_gravity.Kp[1]",
                              "must be a finite number in (0, ");
  expect_replacement_rejected("baseline_pd_gravity", "Kp: [20, 100, 30, 5]", "Kp: -20", "pd_gravity.Kp",
                              "must be a finite number in (0, ");
}

TEST(GainsLoader, AcceptsZeroPdGravityKd) {
  const auto c = load_with("baseline_pd_gravity", "Kd: [1.0, 6.0, 1.5, 0.1]", "Kd: 0");
  EXPECT_EQ(c.pd_gravity.kd, (std::vector<double>(4, 0.0)));
}

TEST(GainsLoader, RejectsNegativePdGravityKd) {
  expect_replacement_rejected("baseline_pd_gravity", "Kd: [1.0, 6.0, 1.5, 0.1]", "Kd: [1.0, 6.0, -1.5, 0.1]",
                              "pd_gravity.Kd[2]", "must be a finite number in [0, 1000]");
}

TEST(GainsLoader, RejectsNonPositiveComputedTorqueGains) {
  expect_replacement_rejected("baseline_computed_torque", "Kp: 900", "Kp: 0", "computed_torque.Kp",
                              "must be a finite number in (0, ");
  expect_replacement_rejected("baseline_computed_torque", "Kv: 60", "Kv: [60, 60, 0, 60]", "computed_torque.Kv[2]",
                              "must be a finite number in (0, ");
  expect_replacement_rejected("baseline_computed_torque", "Kv: 60", "Kv: -60", "computed_torque.Kv",
                              "must be a finite number in (0, ");
}

TEST(GainsLoader, RejectsNonPositiveClassicPpcGains) {
  const std::string file = "baseline_classic_ppc";
  expect_replacement_rejected(file, "k1: 5", "k1: 0", "classic_ppc.k1", "must be a finite number in (0, ");
  expect_replacement_rejected(file, "k2: [1, 10, 4, 0.05]", "k2: [1, 10, 4, -0.05]", "classic_ppc.k2[3]",
                              "must be a finite number in (0, ");
  expect_replacement_rejected(file, "rho2_inf_rad_s: 20", "rho2_inf_rad_s: 0", "classic_ppc.rho2_inf_rad_s",
                              "must be a finite number in (0, ");
  expect_replacement_rejected(file, "rho2_decay_per_s: 2", "rho2_decay_per_s: 0", "classic_ppc.rho2_decay_per_s",
                              "must be a finite number in (0, ");
}

TEST(GainsLoader, RejectsClassicRho2StartBelowItsFinalValue) {
  const std::string rule = "must be >= rho2_inf_rad_s for every joint";
  expect_replacement_rejected("baseline_classic_ppc", "rho2_0_rad_s: 40", "rho2_0_rad_s: 10",
                              "classic_ppc.rho2_0_rad_s", rule);
  expect_replacement_rejected("baseline_classic_ppc", "rho2_0_rad_s: 40", "rho2_0_rad_s: [40, 40, 19.5, 40]",
                              "classic_ppc.rho2_0_rad_s", rule);
}

TEST(GainsLoader, AcceptsClassicRho2StartEqualToItsFinalValue) {
  const auto c = load_with("baseline_classic_ppc", "rho2_0_rad_s: 40", "rho2_0_rad_s: 20");
  EXPECT_EQ(c.classic_ppc.rho2_0_rad_s, (std::vector<double>(4, 20.0)));
}

TEST(GainsLoader, ReadsClassicGravityCompensationDefaultingToOn) {
  const std::string from = "gravity_compensation: true";
  EXPECT_FALSE(load_with("baseline_classic_ppc", from, "gravity_compensation: false").classic_ppc.gravity_compensation);
  EXPECT_TRUE(load_with("baseline_classic_ppc", from, "").classic_ppc.gravity_compensation);
  expect_replacement_rejected("baseline_classic_ppc", from, "gravity_compensation: maybe",
                              "classic_ppc.gravity_compensation", "must be true or false");
}

TEST(GainsLoader, RejectsBaselineListOfWrongLength) {
  const auto e = expect_gains_error(
      replaced(shipped_gains_text("baseline_pd_gravity"), "Kp: [20, 100, 30, 5]", "Kp: [20, 100, 30]"), "pd_gravity.Kp",
      "must be a list of 4 numbers", "Kp:");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->value(), "a list of 3");
  expect_replacement_rejected("baseline_computed_torque", "Kv: 60", "Kv: [60, 60]", "computed_torque.Kv",
                              "must be a list of 4 numbers");
  expect_replacement_rejected("baseline_classic_ppc", "k2: [1, 10, 4, 0.05]", "k2: [1, 10, 4, 0.05, 1]",
                              "classic_ppc.k2", "must be a list of 4 numbers");
}

TEST(GainsLoader, RejectsMissingSectionOfTheNamedLaw) {
  for (const char* law : {"pd_gravity", "computed_torque", "classic_ppc"}) {
    SCOPED_TRACE(law);
    const std::string shipped = shipped_gains_text(std::string("baseline_") + law);
    const std::string text = shipped.substr(0, unique_position(shipped, std::string(law) + ":"));
    expect_gains_error(text, law, "is required", "controller:");
  }
  // The file names pd_gravity but still holds only the adaptive PPC's section.
  expect_replacement_rejected("paper_sim", "controller: adaptive_ppc", "controller: pd_gravity", "pd_gravity",
                              "is required", "controller:");
}

TEST(GainsLoader, RejectsAdaptivePpcSectionLeftInPdGravityFile) {
  const std::string text =
      replaced(shipped_gains_text("paper_sim"), "controller: adaptive_ppc", "controller: pd_gravity") +
      "pd_gravity: {Kp: 10, Kd: 1}\n";
  const auto e = expect_gains_error(text, "adaptive_ppc", "is not a known key here", "adaptive_ppc:");
  ASSERT_TRUE(e.has_value());
  EXPECT_NE(e->rule().find("pd_gravity"), std::string::npos) << e->rule();
}

TEST(GainsLoader, RejectsSectionOfAnotherLaw) {
  expect_gains_error(shipped_gains_text("paper_sim") + "pd_gravity: {Kp: 10, Kd: 1}\n", "pd_gravity",
                     "is not a known key here", "pd_gravity:");
  expect_gains_error(shipped_gains_text("baseline_pd_gravity") + "computed_torque: {Kp: 900, Kv: 60}\n",
                     "computed_torque", "is not a known key here", "computed_torque:");
}

TEST(GainsLoader, RejectsKeyOfAnotherLawInABaselineSection) {
  expect_replacement_rejected("baseline_pd_gravity", "Kd: [1.0, 6.0, 1.5, 0.1]", "Kd: [1.0, 6.0, 1.5, 0.1]\n  Kv: 60",
                              "pd_gravity.Kv", "is not a known key here", "Kv:");
  expect_replacement_rejected("baseline_computed_torque", "Kv: 60", "Kv: 60\n  Kd: 60", "computed_torque.Kd",
                              "is not a known key here", "Kd:");
  expect_replacement_rejected("baseline_classic_ppc", "k1: 5", "k1: 5\n  Bd: 2.0", "classic_ppc.Bd",
                              "is not a known key here", "Bd:");
}

}  // namespace
}  // namespace qarm::test
