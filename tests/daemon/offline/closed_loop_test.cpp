// Closed-loop behaviour of the paper's scenarios on the simulated plant.

#include <gtest/gtest.h>

#include <memory>

#include "qarm/config/scenario.hpp"
#include "qarm/daemon/offline/simulation.hpp"
#include "test_paths.hpp"
#include "torque_recorder.hpp"

namespace qarm::daemon::offline {
namespace {

config::Scenario scenario(const std::string& name) {
  return config::load_scenario(test::source_path("config/scenarios/" + name + ".yaml"));
}

TEST(ClosedLoop, PaperScenarioS2StaysInsideTheEnvelopeAfterTpWithNoFault) {
  const config::Scenario s = scenario("paper_sim_s2");
  const SimulationResult r = run_simulation(s);
  ASSERT_FALSE(r.fault.has_value()) << to_string(r.fault->finding.reason) << " at " << r.fault->t_s;
  EXPECT_EQ(r.cycles, s.cycles());
  EXPECT_EQ(r.samples, 30000);
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    EXPECT_EQ(r.joints[i].envelope_violations_after_tp, 0) << "joint " << i + 1;
    EXPECT_LT(r.joints[i].max_error_ratio_after_tp, 1.0) << "joint " << i + 1;
    EXPECT_EQ(r.joints[i].velocity_bound_violations, 0) << "joint " << i + 1;
  }
  // Q2 and Q3 track the paper's sinusoids, so they move and need torque.
  EXPECT_GT(r.joints[1].peak_abs_velocity, 0.3);
  EXPECT_GT(r.joints[2].peak_abs_torque, 0.5);
}

TEST(ClosedLoop, SampledAt500HzThePaperGainsHitTheVelocityBarrierInS1AndReportIt) {
  // CONTROL_NOTES: the paper's gains, sampled at 500 Hz, drive a velocity state onto its
  // barrier in S1. The law must say so, with zero torque, never emit inf or NaN. The
  // supervisor only observes, so what ends the run is the law's own report.
  config::Scenario s = scenario("paper_sim_s1");
  s.period_ns = 2'000'000;
  s.controller.ppc.control_period_s = 0.002;
  s.plant.substeps = 10;
  s.telemetry_decimation = 1;
  std::unique_ptr<test::TorqueRecorder> written;
  SimulationOptions options;
  options.supervisor = loop::SupervisorMode::Observe;
  options.hardware = [&](hal::JointHardware& backend) -> hal::JointHardware& {
    written = std::make_unique<test::TorqueRecorder>(backend);
    return *written;
  };
  const SimulationResult r = run_simulation(s, options);
  ASSERT_TRUE(r.fault.has_value());
  EXPECT_EQ(r.fault->finding.reason, telemetry::Reason::VelocityBarrier);
  EXPECT_EQ(r.fault->finding.joint, 2);
  EXPECT_LT(r.fault->t_s, 0.5);
  EXPECT_EQ(written->non_finite, 0) << "every torque written was finite";
  EXPECT_GT(written->writes, 10);
  EXPECT_TRUE(written->last.isZero()) << "the fault's cycle writes zero";
}

TEST(ClosedLoop, RunsAreDeterministicForASeed) {
  // S2 sampled at 500 Hz with every sensor and actuator effect on, noise included.
  config::Scenario s = scenario("paper_sim_s2");
  s.duration_s = 2.0;
  s.period_ns = 2'000'000;
  s.controller.ppc.control_period_s = 0.002;
  s.plant.substeps = 10;
  s.plant.friction = true;
  s.plant.torque_saturation = true;
  s.plant.encoder_quantisation = true;
  s.plant.position_noise_counts = 0.3;
  s.plant.velocity_noise_rad_s = 0.002;
  const SimulationResult a = run_simulation(s);
  const SimulationResult b = run_simulation(s);
  ASSERT_FALSE(a.fault.has_value()) << to_string(a.fault->finding.reason);
  EXPECT_EQ(a.cycles, 1000);
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t i = 0; i < a.joints.size(); ++i) {
    EXPECT_EQ(a.joints[i].peak_abs_torque, b.joints[i].peak_abs_torque);
    EXPECT_EQ(a.joints[i].mean_abs_uncertainty_error, b.joints[i].mean_abs_uncertainty_error);
  }
}

}  // namespace
}  // namespace qarm::daemon::offline

namespace qarm::daemon::offline {
namespace {

// The start keeps to its plan: until T_p the law's demand accelerates no faster than the room
// the planner measured under the continuous ratings, so no joint runs far above its continuous
// torque while closing its initial error. The plan keeps half that room for coupling, model
// error and d_hat; 25 % over the rating is what that margin allows here (the plant's M is 20 %
// off the law's). The law slewing at its configured 10 rad/s^2 instead ran Q1, Q2, Q3 at 1.45,
// 1.74 and 1.49 x continuous.
TEST(ClosedLoop, AStartOnTheHardwareGainsStaysNearItsContinuousTorqueUntilTp) {
  config::Scenario s = scenario("qarm_hw");
  s.initial.position = Eigen::Vector4d(-0.3, -0.4, 0.4, -0.3);
  s.duration_s = 1.5;
  const SimulationResult r = run_simulation(s);
  ASSERT_FALSE(r.fault.has_value()) << to_string(r.fault->finding.reason);
  ASSERT_GT(r.envelope_start["preset_time_s"].get<double>(), s.duration_s) << "the run ends before T_p";
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    EXPECT_LE(r.joints[i].peak_abs_torque, 1.25 * s.robot.limits[i].torque_continuous_nm) << "joint " << i + 1;
  }
}

}  // namespace
}  // namespace qarm::daemon::offline
