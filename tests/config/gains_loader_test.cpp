// The gain file loader: both shipped gain files with the paper's values, scalar broadcast, and
// one test per rule. Each bad file is config/gains/paper_sim.yaml with one substring replaced.

#include "qarm/config/gains_loader.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

#include "config_test_support.hpp"

namespace qarm::test {
namespace {

using config::ControllerConfig;
using config::load_gains;
using controller::AdaptiveDiscretisation;
using controller::AlphaDotMethod;

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string paper_sim() { return shipped_gains_text("paper_sim"); }

/// Replaces `from` by `to` in paper_sim.yaml and expects `key` to fail with `rule` on the line
/// holding `marker` (by default `to` itself).
void expect_replacement_rejected(const std::string& from, const std::string& to, const std::string& key,
                                 const std::string& rule, const std::string& marker = "",
                                 std::source_location where = std::source_location::current()) {
  expect_gains_error(replaced(paper_sim(), from, to), key, rule, marker.empty() ? to : marker, 4, where);
}

ControllerConfig load_with(const std::string& from, const std::string& to) {
  return load_gains(write_file("gains.yaml", replaced(paper_sim(), from, to)), 4);
}

std::vector<double> k1_of(const ControllerConfig& c) {
  std::vector<double> v;
  for (const auto& g : c.ppc.gains) v.push_back(g.k1);
  return v;
}
std::vector<double> k2_of(const ControllerConfig& c) {
  std::vector<double> v;
  for (const auto& g : c.ppc.gains) v.push_back(g.k2);
  return v;
}
std::vector<double> kd_of(const ControllerConfig& c) {
  std::vector<double> v;
  for (const auto& g : c.ppc.gains) v.push_back(g.kd);
  return v;
}
std::vector<double> c2_of(const ControllerConfig& c) {
  std::vector<double> v;
  for (const auto& j : c.ppc.performance.joints) v.push_back(j.velocity_bound_rad_s);
  return v;
}

TEST(GainsLoader, LoadsPaperSimulationGains) {
  const std::string path = shipped_gains_path("paper_sim");
  const ControllerConfig c = load_gains(path, 4);
  EXPECT_EQ(c.source_file, path);
  EXPECT_EQ(c.law, "adaptive_ppc");
  ASSERT_EQ(c.ppc.gains.size(), 4U);
  ASSERT_EQ(c.ppc.performance.joints.size(), 4U);
  EXPECT_DOUBLE_EQ(c.ppc.performance.preset_time_s, 1.0);
  for (const auto& j : c.ppc.performance.joints) {
    EXPECT_DOUBLE_EQ(j.envelope.gamma, 2.0);
    EXPECT_DOUBLE_EQ(j.envelope.lambda0, 0.2);
    EXPECT_DOUBLE_EQ(j.envelope.lambda_inf, 0.005);
    EXPECT_DOUBLE_EQ(j.h_u, 3.0);
  }
  EXPECT_EQ(c2_of(c), (std::vector<double>{kInf, 2.5, 2.5, kInf}));
  EXPECT_EQ(k1_of(c), (std::vector<double>{1, 11, 10, 1}));
  EXPECT_EQ(k2_of(c), (std::vector<double>{1, 19, 21, 1}));
  EXPECT_EQ(kd_of(c), (std::vector<double>{1, 2000, 5000, 1}));
  for (const auto& g : c.ppc.gains) {
    EXPECT_DOUBLE_EQ(g.bd, 2.0);
    EXPECT_DOUBLE_EQ(g.h2, 1.5);
  }
  EXPECT_EQ(c.ppc.alphadot, AlphaDotMethod::ConsistentPrediction);
  EXPECT_EQ(c.ppc.adaptive, AdaptiveDiscretisation::Exponential);
  EXPECT_DOUBLE_EQ(c.ppc.alphadot_filter_time_constant_s, 0.0);
  EXPECT_DOUBLE_EQ(c.ppc.barrier_threshold, 1e-6);
}

TEST(GainsLoader, LoadsPaperExperimentGains) {
  const ControllerConfig c = load_gains(shipped_gains_path("paper_experiment"), 4);
  ASSERT_EQ(c.ppc.gains.size(), 4U);
  EXPECT_DOUBLE_EQ(c.ppc.performance.preset_time_s, 1.0);
  for (const auto& j : c.ppc.performance.joints) {
    EXPECT_DOUBLE_EQ(j.envelope.gamma, 0.5);
    EXPECT_DOUBLE_EQ(j.envelope.lambda0, 0.2);
    EXPECT_DOUBLE_EQ(j.envelope.lambda_inf, 0.05);
    EXPECT_DOUBLE_EQ(j.h_u, 3.0);
  }
  EXPECT_EQ(c2_of(c), (std::vector<double>{kInf, 1.0, 1.0, kInf}));
  EXPECT_EQ(k1_of(c), (std::vector<double>{1, 25, 70, 1}));
  EXPECT_EQ(k2_of(c), (std::vector<double>{1, 30, 55, 1}));
  EXPECT_EQ(kd_of(c), (std::vector<double>{1, 15, 15, 1}));
  EXPECT_EQ(c.ppc.alphadot, AlphaDotMethod::ConsistentPrediction);
  EXPECT_EQ(c.ppc.adaptive, AdaptiveDiscretisation::Exponential);
}

TEST(GainsLoader, BroadcastsScalarToEveryJoint) {
  const std::string text =
      "controller: adaptive_ppc\n"
      "performance: {preset_time_s: 0.5, gamma_per_s: 1.0, lambda0_rad: 0.3,\n"
      "              lambda_inf_rad: 0.01, h_u: 2.0, velocity_bound_rad_s: 4.0}\n"
      "adaptive_ppc: {K1: 3, K2: 4, Kd: 5, Bd: 1.5, h2: 1.0}\n";
  const ControllerConfig c = load_gains(write_file("gains.yaml", text), 6);
  ASSERT_EQ(c.ppc.gains.size(), 6U);
  ASSERT_EQ(c.ppc.performance.joints.size(), 6U);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_DOUBLE_EQ(c.ppc.gains[i].k1, 3.0);
    EXPECT_DOUBLE_EQ(c.ppc.gains[i].kd, 5.0);
    EXPECT_DOUBLE_EQ(c.ppc.gains[i].bd, 1.5);
    EXPECT_DOUBLE_EQ(c.ppc.performance.joints[i].velocity_bound_rad_s, 4.0);
    EXPECT_DOUBLE_EQ(c.ppc.performance.joints[i].envelope.lambda0, 0.3);
  }
}

TEST(GainsLoader, AcceptsInfiniteVelocityBound) {
  const auto c = load_with("velocity_bound_rad_s: [.inf, 2.5, 2.5, .inf]", "velocity_bound_rad_s: .inf");
  EXPECT_EQ(c2_of(c), (std::vector<double>(4, kInf)));
}

// ---- Lists and their length.

TEST(GainsLoader, RejectsListOfWrongLength) {
  const auto e = expect_gains_error(replaced(paper_sim(), "K1: [1, 11, 10, 1]", "K1: [1, 11, 10]"), "adaptive_ppc.K1",
                                    "must be a list of 4 numbers", "K1:");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->value(), "a list of 3");
}

TEST(GainsLoader, RejectsShippedGainsForAnotherJointCount) {
  expect_gains_error(paper_sim(), "performance.velocity_bound_rad_s", "must be a list of 3 numbers",
                     "velocity_bound_rad_s:", 3);
}

TEST(GainsLoader, RejectsMapWhereListExpected) {
  expect_replacement_rejected("K2: [1, 19, 21, 1]", "K2: {q1: 1}", "adaptive_ppc.K2", "must be a list of 4 numbers");
}

// ---- Gains.

TEST(GainsLoader, RejectsBdNotAboveOne) {
  const auto e = expect_gains_error(replaced(paper_sim(), "Bd: 2.0", "Bd: [2.0, 2.0, 1.0, 2.0]"), "adaptive_ppc.Bd[2]",
                                    "B_d - I positive definite", "Bd:");
  ASSERT_TRUE(e.has_value());
  EXPECT_NE(e->rule().find("in (1, 100]"), std::string::npos);
  expect_replacement_rejected("Bd: 2.0", "Bd: 0.5", "adaptive_ppc.Bd", "B_d - I");
}

TEST(GainsLoader, RejectsNonPositiveK1) {
  expect_replacement_rejected("K1: [1, 11, 10, 1]", "K1: [1, 0, 10, 1]", "adaptive_ppc.K1[1]",
                              "must be a finite number in (0, ");
}

TEST(GainsLoader, RejectsNonPositiveK2) {
  expect_replacement_rejected("K2: [1, 19, 21, 1]", "K2: -1", "adaptive_ppc.K2", "must be a finite number in (0, ");
}

TEST(GainsLoader, RejectsNonPositiveKd) {
  expect_replacement_rejected("Kd: [1, 2000, 5000, 1]", "Kd: [1, 2000, 5000, 0]", "adaptive_ppc.Kd[3]",
                              "must be a finite number in (0, ");
  expect_replacement_rejected("Kd: [1, 2000, 5000, 1]", "Kd: [1, 2000, .inf, 1]", "adaptive_ppc.Kd[2]",
                              "must be a finite number in (0, ");
}

// Probe 6 of docs/security.md: every gain and envelope number has a ceiling, so neither a
// file nor a reload can ask for a law whose torque only its clipping bounds.
TEST(GainsLoader, GainsAndTheEnvelopeHaveCeilings) {
  expect_replacement_rejected("K1: [1, 11, 10, 1]", "K1: 1e6", "adaptive_ppc.K1", "in (0, 1000]");
  expect_replacement_rejected("K2: [1, 19, 21, 1]", "K2: [1, 19, 1e6, 1]", "adaptive_ppc.K2[2]", "in (0, 1000]");
  expect_replacement_rejected("Kd: [1, 2000, 5000, 1]", "Kd: 1e308", "adaptive_ppc.Kd", "in (0, 100000]");
  expect_replacement_rejected("h2: 1.5", "h2: 1e9", "adaptive_ppc.h2", "in [1, 100]");
  expect_replacement_rejected("preset_time_s: 1.0", "preset_time_s: 1e308", "performance.preset_time_s", "in (0, 600]");
  expect_replacement_rejected("h_u: 3.0", "h_u: 1e4", "performance.h_u", "in [1, 1000]");
}

TEST(GainsLoader, RejectsH2BelowOne) {
  expect_replacement_rejected("h2: 1.5", "h2: 0.99", "adaptive_ppc.h2", "must be a finite number in [1, ");
}

// ---- Performance specification.

TEST(GainsLoader, RejectsHuBelowOne) {
  expect_replacement_rejected("h_u: 3.0", "h_u: 0.5", "performance.h_u", "must be a finite number in [1, ");
}

TEST(GainsLoader, RejectsLambda0BelowLambdaInf) {
  const auto e = expect_gains_error(replaced(paper_sim(), "lambda0_rad: 0.2", "lambda0_rad: [0.2, 0.2, 0.001, 0.2]"),
                                    "performance.lambda0_rad", "lambda0 must be >= lambda_inf", "lambda0_rad:");
  ASSERT_TRUE(e.has_value());
  EXPECT_NE(e->rule().find("joint 3"), std::string::npos) << e->rule();
}

TEST(GainsLoader, AcceptsLambda0EqualToLambdaInf) {
  const auto c = load_with("lambda0_rad: 0.2", "lambda0_rad: 0.005");
  EXPECT_DOUBLE_EQ(c.ppc.performance.joints[0].envelope.lambda0, 0.005);
}

TEST(GainsLoader, RejectsNonPositiveLambdaInf) {
  expect_replacement_rejected("lambda_inf_rad: 0.005", "lambda_inf_rad: 0", "performance.lambda_inf_rad",
                              "must be a finite number in (0, ");
}

TEST(GainsLoader, RejectsNonPositiveLambda0) {
  expect_replacement_rejected("lambda0_rad: 0.2", "lambda0_rad: -0.2", "performance.lambda0_rad",
                              "must be a finite number in (0, ");
}

TEST(GainsLoader, RejectsNonPositiveGamma) {
  expect_replacement_rejected("gamma_per_s: 2.0", "gamma_per_s: 0", "performance.gamma_per_s",
                              "must be a finite number in (0, ");
  expect_replacement_rejected("gamma_per_s: 2.0", "gamma_per_s: [2, 2, -2, 2]", "performance.gamma_per_s[2]",
                              "must be a finite number in (0, ");
}

TEST(GainsLoader, RejectsNonPositivePresetTime) {
  expect_replacement_rejected("preset_time_s: 1.0", "preset_time_s: 0", "performance.preset_time_s",
                              "must be a finite number in (0, ");
  expect_replacement_rejected("preset_time_s: 1.0", "preset_time_s: .inf", "performance.preset_time_s",
                              "must be a finite number in (0, ");
}

TEST(GainsLoader, RejectsNonPositiveVelocityBound) {
  const std::string from = "velocity_bound_rad_s: [.inf, 2.5, 2.5, .inf]";
  expect_replacement_rejected(from, "velocity_bound_rad_s: [.inf, 0, 2.5, .inf]", "performance.velocity_bound_rad_s[1]",
                              "must be a number > 0 or .inf");
  expect_replacement_rejected(from, "velocity_bound_rad_s: [.inf, 2.5, -2.5, .inf]",
                              "performance.velocity_bound_rad_s[2]", "must be a number > 0 or .inf");
  expect_replacement_rejected(from, "velocity_bound_rad_s: [-.inf, 2.5, 2.5, .inf]",
                              "performance.velocity_bound_rad_s[0]", "must be a number > 0 or .inf");
}

// ---- Choices and options.

TEST(GainsLoader, RejectsUnknownController) {
  expect_replacement_rejected("controller: adaptive_ppc", "controller: pid", "controller",
                              "must be one of: adaptive_ppc");
}

TEST(GainsLoader, RejectsMissingController) {
  expect_gains_error(replaced(paper_sim(), "controller: adaptive_ppc\n", ""), "controller", "is required",
                     "performance:");
}

TEST(GainsLoader, ReadsEveryAlphadotMethod) {
  const std::string from = "alphadot: consistent_prediction";
  EXPECT_EQ(load_with(from, "alphadot: model_prediction").ppc.alphadot, AlphaDotMethod::ModelPrediction);
  EXPECT_EQ(load_with(from, "alphadot: backward_difference").ppc.alphadot, AlphaDotMethod::BackwardDifference);
  EXPECT_EQ(load_with(from, "").ppc.alphadot, AlphaDotMethod::ConsistentPrediction);
}

TEST(GainsLoader, RejectsUnknownAlphadotMethod) {
  expect_replacement_rejected("alphadot: consistent_prediction", "alphadot: exact", "adaptive_ppc.alphadot",
                              "must be one of: consistent_prediction, model_prediction, backward_difference");
}

TEST(GainsLoader, ReadsEveryAdaptiveDiscretisation) {
  const std::string from = "adaptive_discretisation: exponential";
  EXPECT_EQ(load_with(from, "adaptive_discretisation: implicit_euler").ppc.adaptive,
            AdaptiveDiscretisation::ImplicitEuler);
  EXPECT_EQ(load_with(from, "adaptive_discretisation: explicit_euler").ppc.adaptive,
            AdaptiveDiscretisation::ExplicitEuler);
  EXPECT_EQ(load_with(from, "").ppc.adaptive, AdaptiveDiscretisation::Exponential);
}

TEST(GainsLoader, RejectsUnknownAdaptiveDiscretisation) {
  expect_replacement_rejected("adaptive_discretisation: exponential", "adaptive_discretisation: rk4",
                              "adaptive_ppc.adaptive_discretisation",
                              "must be one of: exponential, implicit_euler, explicit_euler");
}

TEST(GainsLoader, AcceptsAlphadotFilterWithBackwardDifference) {
  const auto c = load_with("alphadot: consistent_prediction",
                           "alphadot: backward_difference\n"
                           "  alphadot_filter_time_constant_s: 0.01");
  EXPECT_EQ(c.ppc.alphadot, AlphaDotMethod::BackwardDifference);
  EXPECT_DOUBLE_EQ(c.ppc.alphadot_filter_time_constant_s, 0.01);
}

TEST(GainsLoader, RejectsAlphadotFilterWithOtherMethods) {
  for (const char* method : {"consistent_prediction", "model_prediction"}) {
    SCOPED_TRACE(method);
    expect_replacement_rejected("alphadot: consistent_prediction",
                                std::string("alphadot: ") + method + "\n  alphadot_filter_time_constant_s: 0.01",
                                "adaptive_ppc.alphadot_filter_time_constant_s",
                                "applies only to alphadot: backward_difference", "alphadot_filter_time_constant_s:");
  }
}

TEST(GainsLoader, RejectsNegativeAlphadotFilterTimeConstant) {
  expect_replacement_rejected("alphadot: consistent_prediction",
                              "alphadot: backward_difference\n"
                              "  alphadot_filter_time_constant_s: -0.01",
                              "adaptive_ppc.alphadot_filter_time_constant_s", "must be a finite number >= 0",
                              "alphadot_filter_time_constant_s:");
}

TEST(GainsLoader, ReadsBarrierThresholdInsideOpenUnitInterval) {
  const auto c = load_with("h2: 1.5", "h2: 1.5\n  barrier_threshold: 0.5");
  EXPECT_DOUBLE_EQ(c.ppc.barrier_threshold, 0.5);
}

TEST(GainsLoader, RejectsBarrierThresholdOutsideOpenUnitInterval) {
  for (const char* bad : {"0", "1", "-0.1", "1.5", ".inf"}) {
    SCOPED_TRACE(bad);
    expect_replacement_rejected("h2: 1.5", std::string("h2: 1.5\n  barrier_threshold: ") + bad,
                                "adaptive_ppc.barrier_threshold", "must be a finite number in (0, 1)",
                                "barrier_threshold:");
  }
}

// ---- Unknown keys and missing sections.

TEST(GainsLoader, RejectsUnknownKeys) {
  expect_replacement_rejected("h2: 1.5", "h2: 1.5\n  K3: 1", "adaptive_ppc.K3", "is not a known key here", "K3:");
  expect_replacement_rejected("h_u: 3.0", "h_u: 3.0\n  h_l: 1.0", "performance.h_l", "is not a known key here", "h_l:");
  expect_replacement_rejected("controller: adaptive_ppc", "controller: adaptive_ppc\ncontrol_period_s: 0.002",
                              "control_period_s", "is not a known key here", "control_period_s:");
}

TEST(GainsLoader, RejectsDuplicatedKey) {
  expect_replacement_rejected("Bd: 2.0", "Bd: 2.0\n  Bd: 3.0", "adaptive_ppc.Bd", "appears twice in the same map",
                              "Bd: 3.0");
}

TEST(GainsLoader, RejectsMissingPerformanceSection) {
  const std::string shipped = paper_sim();
  const std::size_t begin = unique_position(shipped, "performance:");
  const std::size_t end = unique_position(shipped, "adaptive_ppc:\n");
  const std::string text = shipped.substr(0, begin) + shipped.substr(end);
  expect_gains_error(text, "performance", "is required", "controller:");
}

TEST(GainsLoader, RejectsMissingAdaptivePpcSection) {
  const std::string shipped = paper_sim();
  const std::string text = shipped.substr(0, unique_position(shipped, "adaptive_ppc:\n"));
  expect_gains_error(text, "adaptive_ppc", "is required", "controller:");
}

TEST(GainsLoader, RejectsMissingPerJointGain) {
  expect_gains_error(replaced(paper_sim(), "  Kd: [1, 2000, 5000, 1]", ""), "adaptive_ppc.Kd", "is required", "K1:");
}

TEST(GainsLoader, ReportsMissingFile) {
  const std::string path = (scratch_directory() / "no_such_gains.yaml").string();
  expect_config_error([&] { (void)load_gains(path, 4); }, {path, "", "file does not exist", 0});
}

TEST(GainsLoader, ReportsEmptyFile) {
  const std::string path = write_file("gains.yaml", "\n");
  expect_config_error([&] { (void)load_gains(path, 4); }, {path, "", "file is empty", 0});
}

}  // namespace
}  // namespace qarm::test
