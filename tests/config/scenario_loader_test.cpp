// The scenario loader: every shipped scenario, a scenario using every key, the defaults, the
// robot and gain files it names, and the structural rules (required and unknown keys at every
// level). The rules on values are in scenario_values_test.cpp.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "config_test_support.hpp"
#include "qarm/config/scenario.hpp"
#include "scenario_test_support.hpp"

namespace qarm::test {
namespace {

using config::load_scenario;
using config::Scenario;
using controller::TrajectoryKind;

TEST(ScenarioLoader, LoadsEveryShippedScenario) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(source_path("config/scenarios"))) {
    if (entry.path().extension() == ".yaml") files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    try {
      const Scenario s = load_scenario(file.string());
      EXPECT_EQ(s.name, file.stem().string());
      EXPECT_EQ(s.robot.joint_count(), 4);
      EXPECT_EQ(s.trajectory.size(), 4U);
      EXPECT_EQ(s.controller.ppc.gains.size(), 4U);
      EXPECT_GT(s.duration_s, 0.0);
      EXPECT_GT(s.cycles(), 0);
      EXPECT_GT(s.period_ns, 0);
    } catch (const std::exception& e) {
      ADD_FAILURE() << e.what();
    }
  }
}

TEST(ScenarioLoader, LoadsPaperSimulationS1) {
  const Scenario s = load_scenario(source_path("config/scenarios/paper_sim_s1.yaml"));
  EXPECT_EQ(s.name, "paper_sim_s1");
  EXPECT_EQ(s.robot.name, "qarm");
  EXPECT_EQ(std::filesystem::path(s.robot.source_file),
            std::filesystem::path(source_path("config/robots/qarm.yaml")).lexically_normal());
  EXPECT_EQ(std::filesystem::path(s.controller.source_file),
            std::filesystem::path(source_path("config/gains/paper_sim.yaml")).lexically_normal());
  EXPECT_DOUBLE_EQ(s.duration_s, 60.0);
  ASSERT_EQ(s.initial.position.size(), 4);
  EXPECT_DOUBLE_EQ(s.initial.position[0], 0.0);
  EXPECT_DOUBLE_EQ(s.initial.position[1], 0.3);
  EXPECT_DOUBLE_EQ(s.initial.position[2], 0.3);
  EXPECT_DOUBLE_EQ(s.initial.position[3], 0.0);
  EXPECT_TRUE(s.initial.velocity.isZero(0.0));
  EXPECT_DOUBLE_EQ(s.plant.delta_mass, 0.2);
  EXPECT_DOUBLE_EQ(s.plant.delta_coriolis, 0.1);
  EXPECT_DOUBLE_EQ(s.plant.delta_gravity, 0.3);
  EXPECT_FALSE(s.plant.friction);
  EXPECT_FALSE(s.plant.torque_saturation);
  EXPECT_FALSE(s.plant.encoder_quantisation);
  ASSERT_EQ(s.trajectory.size(), 4U);
  EXPECT_EQ(s.trajectory[0].kind, TrajectoryKind::Constant);
  EXPECT_EQ(s.trajectory[1].kind, TrajectoryKind::Sinusoid);
  EXPECT_DOUBLE_EQ(s.trajectory[1].amplitude_rad, 0.5);
  EXPECT_DOUBLE_EQ(s.trajectory[1].period_s, 7.5);
  EXPECT_EQ(s.trajectory[2].kind, TrajectoryKind::Sinusoid);
  EXPECT_DOUBLE_EQ(s.trajectory[2].period_s, 15.0);
  EXPECT_EQ(s.trajectory[3].kind, TrajectoryKind::Constant);
  EXPECT_DOUBLE_EQ(s.controller.ppc.performance.joints[1].velocity_bound_rad_s, 2.5);
}

TEST(ScenarioLoader, LoadsPaperExperimentRampWithThePaperSignal) {
  const Scenario s = load_scenario(source_path("config/scenarios/paper_exp_ramp.yaml"));
  ASSERT_EQ(s.trajectory.size(), 4U);
  const auto paper = controller::JointTrajectory::paper_experiment();
  for (int j : {1, 2}) {
    const auto& t = s.trajectory[static_cast<std::size_t>(j)];
    EXPECT_EQ(t.kind, paper.kind);
    EXPECT_DOUBLE_EQ(t.amplitude_rad, paper.amplitude_rad);
    EXPECT_DOUBLE_EQ(t.period_s, paper.period_s);
    EXPECT_DOUBLE_EQ(t.slope_rad_s, paper.slope_rad_s);
    EXPECT_DOUBLE_EQ(t.offset_rad, paper.offset_rad);
  }
  EXPECT_TRUE(s.plant.friction);
  EXPECT_TRUE(s.plant.torque_saturation);
  EXPECT_TRUE(s.plant.encoder_quantisation);
  EXPECT_DOUBLE_EQ(s.controller.ppc.performance.joints[2].velocity_bound_rad_s, 1.0);
}

TEST(ScenarioLoader, ReadsEveryKeyOfAFullScenario) {
  const std::string path = write_file("scenario.yaml", full_scenario());
  const Scenario s = load_scenario(path);
  EXPECT_EQ(s.source_file, path);
  EXPECT_EQ(s.name, "full");
  EXPECT_EQ(s.description, "every key a scenario can hold");
  EXPECT_EQ(s.robot.source_file, shipped_robot_path());
  EXPECT_EQ(s.controller.source_file, shipped_gains_path("paper_sim"));
  EXPECT_DOUBLE_EQ(s.duration_s, 2.0);
  EXPECT_EQ(s.period_ns, 1'000'000);
  EXPECT_EQ(s.cycles(), 2000);
  EXPECT_TRUE(s.controller_model.include_rotor_inertia);
  EXPECT_DOUBLE_EQ(s.controller_model.payload_kg, 0.1);
  EXPECT_TRUE(s.plant.nominal_model.include_rotor_inertia);
  EXPECT_DOUBLE_EQ(s.plant.nominal_model.payload_kg, 0.1);
  EXPECT_EQ(s.plant.substeps, 5);
  EXPECT_EQ(s.plant.seed, 42U);
  EXPECT_DOUBLE_EQ(s.plant.delta_mass, 0.2);
  EXPECT_DOUBLE_EQ(s.plant.delta_coriolis, 0.1);
  EXPECT_DOUBLE_EQ(s.plant.delta_gravity, 0.3);
  EXPECT_TRUE(s.plant.friction);
  EXPECT_DOUBLE_EQ(s.plant.coulomb_smoothing_velocity_rad_s, 0.02);
  EXPECT_FALSE(s.plant.true_model.include_rotor_inertia);
  EXPECT_DOUBLE_EQ(s.plant.true_model.payload_kg, 0.25);
  EXPECT_TRUE(s.plant.torque_saturation);
  EXPECT_TRUE(s.plant.encoder_quantisation);
  EXPECT_DOUBLE_EQ(s.plant.position_noise_counts, 0.5);
  EXPECT_DOUBLE_EQ(s.plant.velocity_noise_rad_s, 0.001);
  EXPECT_DOUBLE_EQ(s.initial.position[3], 0.2);
  EXPECT_DOUBLE_EQ(s.initial.velocity[2], -1.0);
  EXPECT_EQ(s.trajectory[0].kind, TrajectoryKind::Constant);
  EXPECT_DOUBLE_EQ(s.trajectory[0].offset_rad, 0.1);
  EXPECT_DOUBLE_EQ(s.trajectory[1].amplitude_rad, 0.5);
  EXPECT_DOUBLE_EQ(s.trajectory[1].period_s, 7.5);
  EXPECT_DOUBLE_EQ(s.trajectory[1].phase_rad, 0.25);
  EXPECT_DOUBLE_EQ(s.trajectory[1].offset_rad, 0.05);
  EXPECT_DOUBLE_EQ(s.trajectory[1].slope_rad_s, 0.01);
  EXPECT_DOUBLE_EQ(s.trajectory[2].amplitude_rad, 0.4);
  EXPECT_DOUBLE_EQ(s.trajectory[2].phase_rad, 0.0);
  EXPECT_EQ(s.trajectory[3].kind, TrajectoryKind::PaperExperiment);
  EXPECT_EQ(s.telemetry_decimation, 4);
}

TEST(ScenarioLoader, AppliesDefaultsToOptionalKeys) {
  const std::string text = "robot: \"" + shipped_robot_path() + "\"\n" + "gains: \"" + shipped_gains_path("paper_sim") +
                           "\"\n" +
                           "duration_s: 1\n"
                           "initial_state: {q_rad: [0, 0, 0, 0]}\n"
                           "trajectory: [{type: constant, value_rad: 0}, {type: constant, "
                           "value_rad: 0}, {type: constant, value_rad: 0}, {type: constant, "
                           "value_rad: 0}]\n";
  const Scenario s = load_scenario(write_file("minimal_run.yaml", text));
  EXPECT_EQ(s.name, "minimal_run");  // the file's stem
  EXPECT_EQ(s.description, "");
  EXPECT_EQ(s.period_ns, 2'000'000);
  EXPECT_EQ(s.cycles(), 500);
  EXPECT_FALSE(s.controller_model.include_rotor_inertia);
  EXPECT_DOUBLE_EQ(s.controller_model.payload_kg, 0.0);
  EXPECT_EQ(s.plant.substeps, 5);
  EXPECT_EQ(s.plant.seed, 1U);
  EXPECT_DOUBLE_EQ(s.plant.delta_mass, 0.0);
  EXPECT_FALSE(s.plant.friction);
  EXPECT_DOUBLE_EQ(s.plant.coulomb_smoothing_velocity_rad_s, 0.01);
  EXPECT_DOUBLE_EQ(s.plant.true_model.payload_kg, 0.0);
  EXPECT_FALSE(s.plant.torque_saturation);
  EXPECT_FALSE(s.plant.encoder_quantisation);
  EXPECT_DOUBLE_EQ(s.plant.position_noise_counts, 0.0);
  EXPECT_TRUE(s.initial.velocity.isZero(0.0));
  EXPECT_EQ(s.telemetry_decimation, 1);
}

// ---- The robot and gain files a scenario names.

TEST(ScenarioLoader, ResolvesRobotAndGainsRelativeToTheScenarioFile) {
  const std::string robot = write_file("robots/arm.yaml", shipped_robot_text());
  const std::string gains = write_file("gains/g.yaml", shipped_gains_text("paper_sim"));
  std::string text = replaced(full_scenario(), shipped_robot_path(), "../robots/arm.yaml");
  text = replaced(text, shipped_gains_path("paper_sim"), "../gains/g.yaml");
  const Scenario s = load_scenario(write_file("scenarios/run.yaml", text));
  EXPECT_EQ(s.robot.source_file, robot);
  EXPECT_EQ(s.controller.source_file, gains);
}

TEST(ScenarioLoader, RejectsRobotNamingMissingFile) {
  expect_full_scenario_rejected(shipped_robot_path(), "../robots/no_such_robot.yaml", "robot",
                                "names a file that does not exist");
  const std::string missing = (scratch_directory() / "no_such_robot.yaml").string();
  expect_full_scenario_rejected(shipped_robot_path(), missing, "robot", "names a file that does not exist: " + missing);
}

TEST(ScenarioLoader, RejectsRobotNamingADirectory) {
  expect_full_scenario_rejected(shipped_robot_path(), scratch_directory().string(), "robot",
                                "names a file that does not exist");
}

TEST(ScenarioLoader, RejectsGainsNamingMissingFile) {
  expect_full_scenario_rejected(shipped_gains_path("paper_sim"), "../gains/no_such_gains.yaml", "gains",
                                "names a file that does not exist");
}

TEST(ScenarioLoader, ReportsErrorInTheNamedRobotFileAtThatFile) {
  const std::string robot_text = replaced(shipped_robot_text(), "mass_kg: 0.4591", "mass_kg: -1");
  const std::string robot = write_file("bad_robot.yaml", robot_text);
  const std::string text = replaced(full_scenario(), shipped_robot_path(), robot);
  const std::string path = write_file("scenario.yaml", text);
  expect_config_error(
      [&] { (void)load_scenario(path); },
      {robot, "joints[1].link.mass_kg", "must be a finite number > 0", line_of(robot_text, "mass_kg: -1")});
}

TEST(ScenarioLoader, ChecksGainsAgainstTheRobotsJointCount) {
  // A three-joint robot (Q4 removed) with the four-joint paper gains.
  const std::string shipped = shipped_robot_text();
  const std::string robot =
      write_file("three_joints.yaml", shipped.substr(0, unique_position(shipped, "\n  - name: Q4 wrist")));
  const std::string gains_text = shipped_gains_text("paper_sim");
  const std::string path = write_file("scenario.yaml", replaced(full_scenario(), shipped_robot_path(), robot));
  expect_config_error([&] { (void)load_scenario(path); },
                      {shipped_gains_path("paper_sim"), "performance.velocity_bound_rad_s",
                       "must be a list of 3 numbers", line_of(gains_text, "velocity_bound_rad_s:")});
}

// ---- Required keys, reported at the map that lacks them.

TEST(ScenarioLoader, RejectsMissingRequiredKeys) {
  const std::string full = full_scenario();
  const std::string robot_line = "robot: \"" + shipped_robot_path() + "\"\n";
  const std::string gains_line = "gains: \"" + shipped_gains_path("paper_sim") + "\"\n";
  expect_scenario_error(replaced(full, robot_line, ""), "robot", "is required", "name: full");
  expect_scenario_error(replaced(full, gains_line, ""), "gains", "is required", "name: full");
  expect_scenario_error(replaced(full, "duration_s: 2.0\n", ""), "duration_s", "is required", "name: full");
  const std::string no_initial =
      replaced(full, "initial_state:\n  q_rad: [0.1, 0.3, -0.3, 0.2]\n  dq_rad_s: [0.5, 1.0, -1.0, 0.0]\n", "");
  expect_scenario_error(no_initial, "initial_state", "is required", "name: full");
  const std::string trajectory = full.substr(unique_position(full, "trajectory:\n"));
  const std::string no_trajectory = replaced(full, trajectory.substr(0, trajectory.find("telemetry:")), "");
  expect_scenario_error(no_trajectory, "trajectory", "is required", "name: full");
  expect_scenario_error(replaced(full, "  q_rad: [0.1, 0.3, -0.3, 0.2]\n", ""), "initial_state.q_rad", "is required",
                        "dq_rad_s:");
}

TEST(ScenarioLoader, RejectsTrajectoryEntryWithoutItsValues) {
  expect_full_scenario_rejected("{type: sinusoid, amplitude_rad: 0.4, period_s: 15.0}",
                                "{type: sinusoid, period_s: 15.0}", "trajectory[2].amplitude_rad", "is required");
  expect_full_scenario_rejected("{type: sinusoid, amplitude_rad: 0.4, period_s: 15.0}",
                                "{type: sinusoid, amplitude_rad: 0.4}", "trajectory[2].period_s", "is required");
  expect_full_scenario_rejected("{type: constant, value_rad: 0.1}", "{type: constant}", "trajectory[0].value_rad",
                                "is required");
  expect_full_scenario_rejected("{type: constant, value_rad: 0.1}", "{value_rad: 0.1}", "trajectory[0].type",
                                "is required");
}

// ---- Unknown and duplicated keys, at every level.

TEST(ScenarioLoader, RejectsUnknownKeysAtEveryLevel) {
  struct Case {
    const char* from;
    const char* to;
    const char* key;
    const char* marker;
  };
  const Case cases[] = {
      {"duration_s: 2.0", "duration_s: 2.0\nrepeat: 3", "repeat", "repeat:"},
      {"period_s: 0.001", "period_s: 0.001\n  jitter_s: 0", "control.jitter_s", "jitter_s:"},
      {"  rotor_inertia: true", "  rotor_inertia: true\n  friction: true", "controller_model.friction",
       "friction: true\n  payload_kg: 0.1"},
      {"substeps: 5", "substep: 5", "plant.substep", "substep:"},
      {"delta_G: 0.3", "delta_g: 0.3", "plant.model_error.delta_g", "delta_g:"},
      {"dq_rad_s:", "dq:", "initial_state.dq", "dq:"},
      {"phase_rad: 0.25", "phase: 0.25", "trajectory[1].phase", "phase:"},
      {"decimation: 4", "decimate: 4", "telemetry.decimate", "decimate:"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key);
    expect_full_scenario_rejected(c.from, c.to, c.key, "is not a known key here", c.marker);
  }
}

TEST(ScenarioLoader, RejectsKeyOfAnotherTrajectoryType) {
  expect_full_scenario_rejected("{type: constant, value_rad: 0.1}", "{type: constant, value_rad: 0.1, period_s: 2.0}",
                                "trajectory[0].period_s", "is not a known key here");
  expect_full_scenario_rejected("{type: paper_experiment}", "{type: paper_experiment, amplitude_rad: 0.5}",
                                "trajectory[3].amplitude_rad", "is not a known key here");
}

TEST(ScenarioLoader, RejectsDuplicatedKey) {
  expect_full_scenario_rejected("duration_s: 2.0", "duration_s: 2.0\nduration_s: 3.0", "duration_s",
                                "appears twice in the same map", "duration_s: 3.0");
  expect_full_scenario_rejected("  seed: 42", "  seed: 42\n  seed: 43", "plant.seed", "appears twice in the same map",
                                "seed: 43");
}

TEST(ScenarioLoader, RejectsSectionThatIsNotAMap) {
  expect_full_scenario_rejected("control:\n  period_s: 0.001", "control: 0.001", "control", "must be a map of keys");
  expect_full_scenario_rejected("  - {type: paper_experiment}", "  - paper_experiment", "trajectory[3]",
                                "must be a map of keys", "- paper_experiment");
}

// ---- The file itself.

TEST(ScenarioLoader, ReportsYamlSyntaxErrorAtItsLine) {
  expect_full_scenario_rejected("  seed: 42", "  seed: 42: 43", "", "YAML syntax");
}

TEST(ScenarioLoader, ReportsMissingFile) {
  const std::string path = (scratch_directory() / "no_such_scenario.yaml").string();
  expect_config_error([&] { (void)load_scenario(path); }, {path, "", "file does not exist", 0});
}

TEST(ScenarioLoader, ReportsEmptyFile) {
  const std::string path = write_file("scenario.yaml", "# nothing here\n");
  expect_config_error([&] { (void)load_scenario(path); }, {path, "", "file is empty", 0});
}

}  // namespace
}  // namespace qarm::test
