// The scenario's velocity_estimator section (where the law's velocity comes from): the defaults,
// the shipped encoder-velocity scenario, and one test per rule; each bad file is full_scenario()
// with a velocity_estimator section added. Then the robot data a scenario or attach_robot_data()
// hands to the law, and the law make_controller() builds from a loaded gain file.

#include <gtest/gtest.h>

#include <memory>
#include <source_location>
#include <stdexcept>
#include <string>
#include <vector>

#include "config_test_support.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/config/scenario.hpp"
#include "qarm/controller/baseline_controllers.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/velocity_estimator.hpp"
#include "scenario_test_support.hpp"

namespace qarm::test {
namespace {

using config::ControllerConfig;
using config::load_gains;
using config::load_scenario;
using config::Scenario;
using controller::AntiWindup;
using controller::VelocityEstimatorKind;
using controller::VelocityStep;

/// The full scenario (control.period_s 0.001) with a velocity_estimator section holding
/// `body` (indented lines, each ending in a newline).
std::string with_estimator(const std::string& body) {
  return replaced(full_scenario(), "telemetry:\n", "velocity_estimator:\n" + body + "telemetry:\n");
}

controller::RobotModel shipped_robot() { return config::load_robot_model(shipped_robot_path()); }

Scenario load_with_estimator(const std::string& body) {
  return load_scenario(write_file("scenario.yaml", with_estimator(body)));
}

/// Expects the full scenario with a velocity_estimator section of `body` to fail at `key`
/// with `rule` on the line holding `marker`.
void expect_estimator_rejected(const std::string& body, const std::string& key, const std::string& rule,
                               const std::string& marker,
                               std::source_location where = std::source_location::current()) {
  expect_scenario_error(with_estimator(body), key, rule, marker, where);
}

// ---- The defaults and the shipped scenario.

TEST(ScenarioLoader, DefaultsVelocityEstimatorToTheVelocityChannel) {
  const Scenario s = load_scenario(write_file("scenario.yaml", full_scenario()));
  EXPECT_EQ(s.velocity_estimator.kind, VelocityEstimatorKind::Channel);
  EXPECT_DOUBLE_EQ(s.velocity_estimator.period_s, 0.001);
  EXPECT_DOUBLE_EQ(s.velocity_estimator.filter_cutoff_hz, 0.0);
  EXPECT_DOUBLE_EQ(s.velocity_estimator.bandwidth_rad_s, 100.0);
  EXPECT_DOUBLE_EQ(s.velocity_estimator.damping, 1.0);
}

TEST(ScenarioLoader, LoadsEncoderVelocityScenarioWithATrackingObserver) {
  const Scenario s = load_scenario(source_path("config/scenarios/qarm_sim_500hz_encoder_velocity.yaml"));
  EXPECT_EQ(s.name, "qarm_sim_500hz_encoder_velocity");
  EXPECT_EQ(s.velocity_estimator.kind, VelocityEstimatorKind::TrackingObserver);
  EXPECT_DOUBLE_EQ(s.velocity_estimator.bandwidth_rad_s, 200.0);
  EXPECT_DOUBLE_EQ(s.velocity_estimator.damping, 1.0);
  EXPECT_DOUBLE_EQ(s.velocity_estimator.filter_cutoff_hz, 0.0);
  EXPECT_DOUBLE_EQ(s.velocity_estimator.period_s, 0.002);
  EXPECT_EQ(s.period_ns, 2'000'000);
}

TEST(ScenarioLoader, LeavesShippedScenariosWithoutEstimatorOnTheVelocityChannel) {
  for (const char* name : {"paper_sim_s1", "qarm_sim_500hz", "qarm_hw"}) {
    SCOPED_TRACE(name);
    const Scenario s = load_scenario(source_path(std::string("config/scenarios/") + name + ".yaml"));
    EXPECT_EQ(s.velocity_estimator.kind, VelocityEstimatorKind::Channel);
  }
}

// ---- Keys and their rules.

TEST(ScenarioLoader, ReadsEveryVelocityEstimatorKind) {
  EXPECT_EQ(load_with_estimator("  kind: channel\n").velocity_estimator.kind, VelocityEstimatorKind::Channel);
  EXPECT_EQ(load_with_estimator("  kind: difference\n").velocity_estimator.kind, VelocityEstimatorKind::Difference);
  EXPECT_EQ(load_with_estimator("  kind: tracking_observer\n").velocity_estimator.kind,
            VelocityEstimatorKind::TrackingObserver);
  EXPECT_EQ(load_with_estimator("  filter_cutoff_hz: 0\n  kind: difference\n").velocity_estimator.kind,
            VelocityEstimatorKind::Difference);
}

TEST(ScenarioLoader, ReadsEveryVelocityEstimatorKey) {
  const Scenario d = load_with_estimator("  kind: difference\n  filter_cutoff_hz: 50\n");
  EXPECT_EQ(d.velocity_estimator.kind, VelocityEstimatorKind::Difference);
  EXPECT_DOUBLE_EQ(d.velocity_estimator.filter_cutoff_hz, 50.0);
  EXPECT_DOUBLE_EQ(d.velocity_estimator.period_s, 0.001);
  const Scenario o = load_with_estimator("  kind: tracking_observer\n  bandwidth_rad_s: 300\n  damping: 0.7\n");
  EXPECT_DOUBLE_EQ(o.velocity_estimator.bandwidth_rad_s, 300.0);
  EXPECT_DOUBLE_EQ(o.velocity_estimator.damping, 0.7);
}

TEST(ScenarioLoader, RejectsOptionsOfAnotherEstimatorKind) {
  expect_estimator_rejected("  kind: tracking_observer\n  filter_cutoff_hz: 50\n",
                            "velocity_estimator.filter_cutoff_hz", "applies only to kind: difference",
                            "filter_cutoff_hz:");
  expect_estimator_rejected("  kind: difference\n  bandwidth_rad_s: 200\n", "velocity_estimator.bandwidth_rad_s",
                            "applies only to kind: tracking_observer", "bandwidth_rad_s:");
  expect_estimator_rejected("  damping: 0.7\n", "velocity_estimator.damping", "applies only to kind: tracking_observer",
                            "damping:");
}

TEST(ScenarioLoader, RejectsUnknownVelocityEstimatorKind) {
  expect_estimator_rejected("  kind: kalman\n", "velocity_estimator.kind",
                            "must be one of: channel, difference, tracking_observer", "kind:");
}

TEST(ScenarioLoader, RejectsNegativeFilterCutoff) {
  for (const char* bad : {"-1", ".inf", "low"}) {
    SCOPED_TRACE(bad);
    expect_estimator_rejected("  kind: difference\n  filter_cutoff_hz: " + std::string(bad) + "\n",
                              "velocity_estimator.filter_cutoff_hz", "must be a finite number >= 0",
                              "filter_cutoff_hz:");
  }
}

TEST(ScenarioLoader, AcceptsZeroFilterCutoff) {
  EXPECT_DOUBLE_EQ(
      load_with_estimator("  kind: difference\n  filter_cutoff_hz: 0\n").velocity_estimator.filter_cutoff_hz, 0.0);
}

TEST(ScenarioLoader, RejectsObserverBandwidthOutOfRange) {
  // control.period_s 0.001: the bound is 0.5 / 0.001 = 500 rad/s.
  for (const char* bad : {"0", "-200", "500.5", "1000", ".inf"}) {
    SCOPED_TRACE(bad);
    expect_estimator_rejected("  kind: tracking_observer\n  bandwidth_rad_s: " + std::string(bad) + "\n",
                              "velocity_estimator.bandwidth_rad_s", "must be > 0 and <= 0.5 / control.period_s",
                              "bandwidth_rad_s:");
  }
}

TEST(ScenarioLoader, AcceptsObserverBandwidthAtItsBound) {
  EXPECT_DOUBLE_EQ(
      load_with_estimator("  kind: tracking_observer\n  bandwidth_rad_s: 500\n").velocity_estimator.bandwidth_rad_s,
      500.0);
}

TEST(ScenarioLoader, ChecksObserverBandwidthAgainstTheControlPeriod) {
  // 300 rad/s is inside 0.5 / 0.001 but outside 0.5 / 0.002 = 250.
  const std::string body = "  kind: tracking_observer\n  bandwidth_rad_s: 300\n";
  EXPECT_DOUBLE_EQ(load_with_estimator(body).velocity_estimator.bandwidth_rad_s, 300.0);
  const auto e = expect_scenario_error(replaced(with_estimator(body), "period_s: 0.001", "period_s: 0.002"),
                                       "velocity_estimator.bandwidth_rad_s",
                                       "must be > 0 and <= 0.5 / control.period_s", "bandwidth_rad_s:");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->value(), "'300'");
}

TEST(ScenarioLoader, RejectsObserverDampingOutsideItsRange) {
  for (const char* bad : {"0", "0.09", "2.01", "-1", ".nan"}) {
    SCOPED_TRACE(bad);
    expect_estimator_rejected("  kind: tracking_observer\n  damping: " + std::string(bad) + "\n",
                              "velocity_estimator.damping", "must be a finite number in [0.1, 2]", "damping:");
  }
}

TEST(ScenarioLoader, AcceptsObserverDampingAtTheEndsOfItsRange) {
  EXPECT_DOUBLE_EQ(load_with_estimator("  kind: tracking_observer\n  damping: 0.1\n").velocity_estimator.damping, 0.1);
  EXPECT_DOUBLE_EQ(load_with_estimator("  kind: tracking_observer\n  damping: 2\n").velocity_estimator.damping, 2.0);
}

TEST(ScenarioLoader, RejectsUnknownKeyInVelocityEstimator) {
  expect_estimator_rejected("  kind: tracking_observer\n  gain: 3\n", "velocity_estimator.gain",
                            "is not a known key here", "gain:");
  // A misspelt optional key is unknown, not silently ignored.
  expect_estimator_rejected("  kind: tracking_observer\n  bandwith_rad_s: 200\n", "velocity_estimator.bandwith_rad_s",
                            "is not a known key here", "bandwith_rad_s:");
}

TEST(ScenarioLoader, RejectsVelocityEstimatorThatIsNotAMap) {
  const std::string text =
      replaced(full_scenario(), "telemetry:\n", "velocity_estimator: tracking_observer\ntelemetry:\n");
  expect_scenario_error(text, "velocity_estimator", "must be a map of keys", "tracking_observer");
}

// ---- The robot's data handed to the law.

TEST(ScenarioLoader, GivesTheLawTheRobotsInstantaneousTorqueLimits) {
  const Scenario full = load_scenario(write_file("scenario.yaml", full_scenario()));
  EXPECT_EQ(full.controller.ppc.torque_limits_nm, (std::vector<double>{10.6, 21.2, 10.6, 4.1}));
  EXPECT_EQ(full.controller.ppc.friction.size(), 4U);
  const Scenario shipped = load_scenario(source_path("config/scenarios/qarm_sim_500hz.yaml"));
  EXPECT_TRUE(shipped.controller.ppc.clip_at_torque_limits);
  EXPECT_EQ(shipped.controller.ppc.torque_limits_nm, (std::vector<double>{10.6, 21.2, 10.6, 4.1}));
  ASSERT_EQ(shipped.controller.ppc.friction.size(), 4U);
  EXPECT_DOUBLE_EQ(shipped.controller.ppc.friction[1].coulomb_nm, 0.6701);
}

TEST(ScenarioLoader, LoadsScenarioNamingABaselineLaw) {
  for (const char* law : {"pd_gravity", "computed_torque", "classic_ppc"}) {
    SCOPED_TRACE(law);
    const Scenario s = load_scenario(write_file("scenario.yaml", full_scenario(std::string("baseline_") + law)));
    EXPECT_EQ(s.controller.law, law);
    EXPECT_EQ(s.period_ns, 1'000'000);
    EXPECT_DOUBLE_EQ(s.controller.ppc.performance.joints[1].velocity_bound_rad_s, 2.5);
  }
}

// ---- The robot's data and the law made from a loaded gain file.

TEST(GainsLoader, AttachesTorqueLimitsAndFrictionFromTheRobot) {
  ControllerConfig c = load_gains(shipped_gains_path("qarm_sim_500hz"), 4);
  const controller::RobotModel robot = shipped_robot();
  config::attach_robot_data(c, robot);
  config::attach_robot_data(c, robot);  // replaces, does not append
  EXPECT_EQ(c.ppc.torque_limits_nm, (std::vector<double>{10.6, 21.2, 10.6, 4.1}));
  ASSERT_EQ(c.ppc.friction.size(), 4U);
  const std::vector<double> viscous{0.2119, 0.0457, 0.001, 0.008};
  const std::vector<double> coulomb{0.0838, 0.6701, 0.6156, 0.0275};
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(c.ppc.friction[i].viscous_nm_s_per_rad, viscous[i]);
    EXPECT_DOUBLE_EQ(c.ppc.friction[i].coulomb_nm, coulomb[i]);
  }
}

TEST(GainsLoader, MakesTheLawTheFileNames) {
  const controller::RobotModel robot = shipped_robot();
  controller::RigidBodyDynamics nominal(robot, {});
  const auto make = [&](const std::string& name) {
    ControllerConfig c = load_gains(shipped_gains_path(name), 4);
    config::attach_robot_data(c, robot);
    return config::make_controller(c, nominal);
  };
  for (const char* name : {"paper_sim", "qarm_sim_500hz", "qarm_hw"}) {
    SCOPED_TRACE(name);
    const auto law = make(name);
    EXPECT_NE(dynamic_cast<controller::AdaptivePpcController*>(law.get()), nullptr);
  }
  const auto pd = make("baseline_pd_gravity");
  EXPECT_NE(dynamic_cast<controller::PdGravityController*>(pd.get()), nullptr);
  EXPECT_EQ(dynamic_cast<controller::AdaptivePpcController*>(pd.get()), nullptr);
  const auto ct = make("baseline_computed_torque");
  EXPECT_NE(dynamic_cast<controller::ComputedTorqueController*>(ct.get()), nullptr);
  const auto classic = make("baseline_classic_ppc");
  EXPECT_NE(dynamic_cast<controller::ClassicPpcController*>(classic.get()), nullptr);
}

TEST(GainsLoader, MadeAdaptivePpcCarriesTheFilesOptionsAndTheRobotsData) {
  const controller::RobotModel robot = shipped_robot();
  controller::RigidBodyDynamics nominal(robot, {});
  ControllerConfig c = load_gains(shipped_gains_path("qarm_hw"), 4);
  config::attach_robot_data(c, robot);
  const auto law = config::make_controller(c, nominal);
  const auto* ppc = dynamic_cast<controller::AdaptivePpcController*>(law.get());
  ASSERT_NE(ppc, nullptr);
  EXPECT_EQ(ppc->parameters().velocity_step, VelocityStep::Tangent);
  EXPECT_DOUBLE_EQ(ppc->parameters().velocity_demand_limit, 0.5);
  EXPECT_EQ(ppc->parameters().anti_windup, AntiWindup::ConditionalIntegration);
  EXPECT_EQ(ppc->parameters().torque_limits_nm, (std::vector<double>{10.6, 21.2, 10.6, 4.1}));
  EXPECT_EQ(ppc->parameters().friction.size(), 4U);
}

TEST(GainsLoader, MakeControllerRefusesClippingGainsWithoutTheRobotsData) {
  const controller::RobotModel robot = shipped_robot();
  controller::RigidBodyDynamics nominal(robot, {});
  const ControllerConfig c = load_gains(shipped_gains_path("qarm_sim_500hz"), 4);
  EXPECT_THROW((void)config::make_controller(c, nominal), std::invalid_argument);
}

}  // namespace
}  // namespace qarm::test
