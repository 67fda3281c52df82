// The scenario loader's rules on values: run length, control period, plant options, the rules
// across files (payload rating, joint limits, Theorem 1's velocity bound), trajectories and
// telemetry. Each bad file is full_scenario() with one substring replaced.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "config_test_support.hpp"
#include "qarm/config/scenario.hpp"
#include "scenario_test_support.hpp"

namespace qarm::test {
namespace {

// ---- Run length and control period.

TEST(ScenarioLoader, RejectsNonPositiveDuration) {
  expect_full_scenario_rejected("duration_s: 2.0", "duration_s: 0", "duration_s", "must be a finite number > 0");
  expect_full_scenario_rejected("duration_s: 2.0", "duration_s: -2", "duration_s", "must be a finite number > 0");
  expect_full_scenario_rejected("duration_s: 2.0", "duration_s: .inf", "duration_s", "must be a finite number > 0");
}

TEST(ScenarioLoader, RejectsControlPeriodOutOfRange) {
  for (const char* bad : {"0", "0.000001", "0.2", "-0.001"}) {
    SCOPED_TRACE(bad);
    expect_full_scenario_rejected("period_s: 0.001", std::string("period_s: ") + bad, "control.period_s",
                                  "must be a finite number in [1e-05, 0.1]");
  }
}

TEST(ScenarioLoader, AcceptsControlPeriodAtTheEndsOfItsRange) {
  EXPECT_DOUBLE_EQ(load_full_scenario_with("period_s: 0.001", "period_s: 0.00001").period_s(), 1e-5);
  EXPECT_DOUBLE_EQ(load_full_scenario_with("period_s: 0.001", "period_s: 0.1").period_s(), 0.1);
}

TEST(ScenarioLoader, RejectsControlPeriodLongerThanDuration) {
  const std::string text = replaced(full_scenario(), "duration_s: 2.0", "duration_s: 0.0005");
  expect_scenario_error(text, "control.period_s", "must not exceed duration_s", "period_s: 0.001");
}

// ---- Plant options.

TEST(ScenarioLoader, RejectsSubstepsOutOfRangeOrNotAnInteger) {
  for (const char* bad : {"0", "1001", "-1", "2.5", "ten"}) {
    SCOPED_TRACE(bad);
    expect_full_scenario_rejected("substeps: 5", std::string("substeps: ") + bad, "plant.substeps",
                                  "must be an integer in [1, 1000]");
  }
}

TEST(ScenarioLoader, AcceptsThousandSubsteps) {
  EXPECT_EQ(load_full_scenario_with("substeps: 5", "substeps: 1000").plant.substeps, 1000);
}

TEST(ScenarioLoader, ReadsWhatARealArmAddsAsPlantOptions) {
  const config::Scenario s = load_full_scenario_with(
      "substeps: 5",
      "substeps: 5\n  friction_scale: [0.5, 1, 1.5, 1]\n  stiction_nm: 0.1\n  velocity_resolution_rad_s: 0.024\n"
      "  read_delay_cycles: 2\n  current_lag_s: 0.002\n  torque_constant_scale: 0.85\n  rotor_inertia_scale: 1.2");
  EXPECT_EQ(s.plant.friction_scale, (std::vector<double>{0.5, 1.0, 1.5, 1.0}));
  EXPECT_EQ(s.plant.stiction_nm, std::vector<double>{0.1});
  EXPECT_DOUBLE_EQ(s.plant.velocity_resolution_rad_s, 0.024);
  EXPECT_EQ(s.plant.read_delay_cycles, 2);
  EXPECT_DOUBLE_EQ(s.plant.current_lag_s, 0.002);
  EXPECT_EQ(s.plant.torque_constant_scale, std::vector<double>{0.85});
  EXPECT_DOUBLE_EQ(s.plant.true_model.rotor_inertia_scale, 1.2);
}

TEST(ScenarioLoader, RejectsPlantOptionsOutsideTheirRules) {
  auto rejected = [](const std::string& line, const std::string& key, const std::string& rule) {
    SCOPED_TRACE(line);
    expect_scenario_error(replaced(full_scenario(), "substeps: 5", "substeps: 5\n  " + line), key, rule, line);
  };
  rejected("friction_scale: [0.5, 1]", "plant.friction_scale",
           "must be one number, or a list of 4 (one per joint; got 2)");
  rejected("friction_scale: -1", "plant.friction_scale", "must be a finite number in [0, 10]");
  rejected("stiction_nm: [0, .nan, 0, 0]", "plant.stiction_nm[1]", "must be a finite number in [0, 10]");
  rejected("read_delay_cycles: 11", "plant.read_delay_cycles", "must be an integer in [0, 10]");
  rejected("current_lag_s: 1", "plant.current_lag_s", "must be a finite number in [0, 0.1]");
  rejected("torque_constant_scale: 0", "plant.torque_constant_scale", "must be a finite number in [0.1, 10]");
  rejected("friction_scale: {a: 1}", "plant.friction_scale", "must be a number, or a list of numbers (one per joint)");
}

TEST(ScenarioLoader, SetsOnePlantOptionByTheFilesRules) {
  config::Scenario s = load_full_scenario_with("substeps: 5", "substeps: 5");
  config::set_plant_option(s, "payload_kg", 0.2, "--grid plant.payload_kg");
  EXPECT_DOUBLE_EQ(s.plant.true_model.payload_kg, 0.2);
  config::set_plant_option(s, "model_error.delta_M", 0.3, "--grid");
  EXPECT_DOUBLE_EQ(s.plant.delta_mass, 0.3);
  config::set_plant_option(s, "friction_scale", 1.5, "--grid");
  EXPECT_EQ(s.plant.friction_scale, std::vector<double>{1.5});
  EXPECT_EQ(s.plant.substeps, 5);  // the others keep their values
  EXPECT_DOUBLE_EQ(s.plant.true_model.payload_kg, 0.2);
  auto message = [&](const std::string& key, double value) {
    try {
      config::set_plant_option(s, key, value, "--grid plant." + key);
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("payload_kg", 5.0).find("payload_max_kg"), std::string::npos);
  EXPECT_NE(message("payload_kgs", 0.1).find("payload_kgs"), std::string::npos);
  EXPECT_NE(message("read_delay_cycles", 2.5).find("must be an integer"), std::string::npos);
}

TEST(ScenarioLoader, RejectsNegativeOrNonIntegerSeed) {
  expect_full_scenario_rejected("seed: 42", "seed: -1", "plant.seed", "must be an integer >= 0");
  expect_full_scenario_rejected("seed: 42", "seed: 4.2", "plant.seed", "must be an integer >= 0");
}

TEST(ScenarioLoader, RejectsModelErrorAtOrBelowMinusOne) {
  expect_full_scenario_rejected("delta_M: 0.2", "delta_M: -1", "plant.model_error.delta_M",
                                "must be a finite number > -1");
  expect_full_scenario_rejected("delta_C: 0.1", "delta_C: -1.5", "plant.model_error.delta_C",
                                "must be a finite number > -1");
  expect_full_scenario_rejected("delta_G: 0.3", "delta_G: .inf", "plant.model_error.delta_G",
                                "must be a finite number > -1");
}

TEST(ScenarioLoader, AcceptsModelErrorJustAboveMinusOne) {
  EXPECT_DOUBLE_EQ(load_full_scenario_with("delta_M: 0.2", "delta_M: -0.9").plant.delta_mass, -0.9);
}

TEST(ScenarioLoader, RejectsPayloadAboveTheRobotsRating) {
  // config/robots/qarm.yaml: payload_max_kg 0.35.
  const auto e =
      expect_scenario_error(replaced(full_scenario(), "payload_kg: 0.25", "payload_kg: 0.36"), "plant.payload_kg",
                            "must not exceed the robot's payload_max_kg", "payload_kg: 0.36");
  ASSERT_TRUE(e.has_value());
  EXPECT_NE(e->rule().find("0.35"), std::string::npos) << e->rule();
}

TEST(ScenarioLoader, AcceptsPayloadAtTheRobotsRating) {
  EXPECT_DOUBLE_EQ(load_full_scenario_with("payload_kg: 0.25", "payload_kg: 0.35").plant.true_model.payload_kg, 0.35);
}

TEST(ScenarioLoader, RejectsNegativePayload) {
  expect_full_scenario_rejected("payload_kg: 0.25", "payload_kg: -0.25", "plant.payload_kg",
                                "must be a finite number >= 0");
  expect_full_scenario_rejected("payload_kg: 0.1", "payload_kg: -0.1", "controller_model.payload_kg",
                                "must be a finite number >= 0");
}

TEST(ScenarioLoader, RejectsNegativeNoise) {
  expect_full_scenario_rejected("position_noise_counts: 0.5", "position_noise_counts: -0.5",
                                "plant.position_noise_counts", "must be a finite number >= 0");
  expect_full_scenario_rejected("velocity_noise_rad_s: 0.001", "velocity_noise_rad_s: -0.001",
                                "plant.velocity_noise_rad_s", "must be a finite number >= 0");
}

TEST(ScenarioLoader, RejectsNonPositiveCoulombSmoothingVelocity) {
  expect_full_scenario_rejected("coulomb_smoothing_velocity_rad_s: 0.02", "coulomb_smoothing_velocity_rad_s: 0",
                                "plant.coulomb_smoothing_velocity_rad_s", "must be a finite number > 0");
}

TEST(ScenarioLoader, RejectsFlagThatIsNotABoolean) {
  expect_full_scenario_rejected("  friction: true", "  friction: maybe", "plant.friction", "must be true or false");
  expect_full_scenario_rejected("torque_saturation: true", "torque_saturation: 1", "plant.torque_saturation",
                                "must be true or false");
  expect_full_scenario_rejected("encoder_quantisation: true", "encoder_quantisation: [true]",
                                "plant.encoder_quantisation", "must be true or false");
  expect_full_scenario_rejected("  rotor_inertia: true", "  rotor_inertia: 2", "controller_model.rotor_inertia",
                                "must be true or false");
}

// ---- Initial state, checked against the robot's limits and the gains' velocity bounds.

TEST(ScenarioLoader, RejectsInitialPositionOutsideJointLimits) {
  const std::string from = "q_rad: [0.1, 0.3, -0.3, 0.2]";
  auto e = expect_scenario_error(replaced(full_scenario(), from, "q_rad: [0.1, 1.5, -0.3, 0.2]"), "initial_state.q_rad",
                                 "joint 2 must start inside its position limits", "q_rad:");
  ASSERT_TRUE(e.has_value());
  EXPECT_NE(e->rule().find("1.483530"), std::string::npos) << e->rule();
  expect_full_scenario_rejected(from, "q_rad: [-3.0, 0.3, -0.3, 0.2]", "initial_state.q_rad",
                                "joint 1 must start inside its position limits");
}

TEST(ScenarioLoader, AcceptsInitialPositionOnTheJointLimit) {
  const auto s = load_full_scenario_with("q_rad: [0.1, 0.3, -0.3, 0.2]", "q_rad: [0.1, 0.3, 1.3089969389957472, 0.2]");
  EXPECT_DOUBLE_EQ(s.initial.position[2], 1.3089969389957472);
}

TEST(ScenarioLoader, RejectsInitialVelocityAtOrAboveTheVelocityBound) {
  // paper_sim.yaml: c2 = 2.5 rad/s on Q2 and Q3; |x2(0)| < c2 is strict.
  const std::string from = "dq_rad_s: [0.5, 1.0, -1.0, 0.0]";
  const auto e =
      expect_scenario_error(replaced(full_scenario(), from, "dq_rad_s: [0.5, 1.0, -2.5, 0.0]"),
                            "initial_state.dq_rad_s", "joint 3 must start below its velocity bound c2", "dq_rad_s:");
  ASSERT_TRUE(e.has_value());
  EXPECT_NE(e->rule().find("Theorem 1"), std::string::npos) << e->rule();
  expect_full_scenario_rejected(from, "dq_rad_s: [0.5, 3.0, -1.0, 0.0]", "initial_state.dq_rad_s",
                                "joint 2 must start below its velocity bound c2");
}

TEST(ScenarioLoader, AcceptsAnyInitialVelocityOnAnUnboundedJoint) {
  // c2 = .inf on Q1 and Q4.
  const auto s = load_full_scenario_with("dq_rad_s: [0.5, 1.0, -1.0, 0.0]", "dq_rad_s: [100.0, 1.0, -1.0, -100.0]");
  EXPECT_DOUBLE_EQ(s.initial.velocity[0], 100.0);
}

TEST(ScenarioLoader, ChecksInitialVelocityAgainstTheNamedGains) {
  // paper_experiment.yaml bounds Q2 and Q3 at 1.0 rad/s, which the full scenario's dq reaches.
  expect_scenario_error(full_scenario("paper_experiment"), "initial_state.dq_rad_s",
                        "joint 2 must start below its velocity bound c2", "dq_rad_s:");
}

TEST(ScenarioLoader, RejectsInitialStateOfWrongLength) {
  expect_full_scenario_rejected("q_rad: [0.1, 0.3, -0.3, 0.2]", "q_rad: [0.1, 0.3, -0.3]", "initial_state.q_rad",
                                "must be a list of 4 numbers (one per joint)");
  expect_full_scenario_rejected("dq_rad_s: [0.5, 1.0, -1.0, 0.0]", "dq_rad_s: [0.5, 1.0, -1.0, 0.0, 0.0]",
                                "initial_state.dq_rad_s", "must be a list of 4 numbers (one per joint)");
  // No broadcast for an initial state.
  expect_full_scenario_rejected("q_rad: [0.1, 0.3, -0.3, 0.2]", "q_rad: 0.1", "initial_state.q_rad",
                                "must be a list of 4 numbers (one per joint)");
}

TEST(ScenarioLoader, RejectsNonFiniteInitialState) {
  expect_full_scenario_rejected("q_rad: [0.1, 0.3, -0.3, 0.2]", "q_rad: [0.1, .nan, -0.3, 0.2]",
                                "initial_state.q_rad[1]", "must be a finite number");
}

// ---- Trajectory.

TEST(ScenarioLoader, RejectsTrajectoryWithWrongNumberOfEntries) {
  // A block sequence is reported at its first entry.
  expect_full_scenario_rejected("  - {type: paper_experiment}\n", "", "trajectory", "must be a list of 4 to 4 entries",
                                "- {type: constant, value_rad: 0.1}");
  expect_full_scenario_rejected("  - {type: paper_experiment}\n",
                                "  - {type: paper_experiment}\n  - {type: paper_experiment}\n", "trajectory",
                                "must be a list of 4 to 4 entries", "- {type: constant, value_rad: 0.1}");
}

TEST(ScenarioLoader, RejectsUnknownTrajectoryType) {
  expect_full_scenario_rejected("{type: paper_experiment}", "{type: ramp}", "trajectory[3].type",
                                "must be one of: constant, sinusoid, paper_experiment");
}

TEST(ScenarioLoader, RejectsNonPositiveSinusoidPeriod) {
  expect_full_scenario_rejected("period_s: 15.0", "period_s: 0", "trajectory[2].period_s",
                                "must be a finite number > 0", "period_s: 0}");
  expect_full_scenario_rejected("period_s: 7.5", "period_s: -7.5", "trajectory[1].period_s",
                                "must be a finite number > 0");
}

TEST(ScenarioLoader, RejectsNonFiniteTrajectoryValues) {
  expect_full_scenario_rejected("value_rad: 0.1", "value_rad: .inf", "trajectory[0].value_rad",
                                "must be a finite number");
  expect_full_scenario_rejected("slope_rad_s: 0.01", "slope_rad_s: fast", "trajectory[1].slope_rad_s",
                                "must be a finite number");
}

// ---- Telemetry.

TEST(ScenarioLoader, RejectsTelemetryDecimationOutOfRange) {
  for (const char* bad : {"0", "-1", "1000001", "1.5"}) {
    SCOPED_TRACE(bad);
    expect_full_scenario_rejected("decimation: 4", std::string("decimation: ") + bad, "telemetry.decimation",
                                  "must be an integer in [1, 1000000]");
  }
}

}  // namespace
}  // namespace qarm::test
