// The robot model loader: the shipped QArm file, and the structural rules every robot file
// obeys (required and unknown keys, duplicates, joint count, YAML syntax, missing and empty
// files). The numeric and physical rules are in robot_values_test.cpp.

#include "qarm/config/robot_loader.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>

#include "config_test_support.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::test {
namespace {

using config::load_robot_model;

/// The Q1 joint block of the shipped file (from its "- name:" line to the blank line after it),
/// renamed, for building robots of any joint count.
std::string joint_block(const std::string& shipped, const std::string& name) {
  const std::size_t begin = unique_position(shipped, "  - name: Q1 base");
  const std::size_t end = unique_position(shipped, "  - name: Q2 shoulder");
  return replaced(shipped.substr(begin, end - begin), "name: Q1 base", "name: " + name);
}

std::string robot_with_joints(int count) {
  const std::string shipped = shipped_robot_text();
  std::string text = "name: many\ngravity_m_s2: [0.0, 0.0, -9.80665]\njoints:\n";
  for (int i = 1; i <= count; ++i) {
    std::string name = "J";
    name.append(std::to_string(i));
    text += joint_block(shipped, name);
  }
  return text;
}

TEST(RobotLoader, LoadsShippedQarmModel) {
  const std::string path = shipped_robot_path();
  const controller::RobotModel m = load_robot_model(path);
  EXPECT_EQ(m.name, "qarm");
  EXPECT_EQ(m.source_file, path);
  ASSERT_EQ(m.joint_count(), 4);
  ASSERT_EQ(m.limits.size(), 4U);
  ASSERT_EQ(m.friction.size(), 4U);
  ASSERT_EQ(m.actuators.size(), 4U);
  EXPECT_DOUBLE_EQ(m.gravity_m_s2[2], -9.80665);
  EXPECT_DOUBLE_EQ(m.payload_max_kg, 0.35);

  // Masses, centres of mass and inertias of the "Dynamic Parameters" sheet.
  EXPECT_DOUBLE_EQ(m.links[0].mass_kg, 0.7906);
  EXPECT_DOUBLE_EQ(m.links[1].mass_kg, 0.4591);
  EXPECT_DOUBLE_EQ(m.links[2].mass_kg, 0.269);
  EXPECT_DOUBLE_EQ(m.links[3].mass_kg, 0.257);
  EXPECT_DOUBLE_EQ(m.links[1].com_m[0], -0.1071);
  EXPECT_DOUBLE_EQ(m.links[2].com_m[2], 0.1561);
  EXPECT_DOUBLE_EQ(m.links[1].inertia_diag_kg_m2[2], 9.610e-3);

  // Standard DH: d1 = L1, a2 = sqrt(L2^2 + L3^2), d4 = L4 + L5, and the theta offsets
  // -[0, pi/2 - beta, beta, 0] with beta = atan(L3 / L2).
  const double beta = std::atan(0.05 / 0.35);
  EXPECT_DOUBLE_EQ(m.links[0].dh_d_m, 0.14);
  EXPECT_DOUBLE_EQ(m.links[1].dh_a_m, std::hypot(0.35, 0.05));
  EXPECT_DOUBLE_EQ(m.links[3].dh_d_m, 0.40);
  EXPECT_DOUBLE_EQ(m.links[0].dh_alpha_rad, -std::numbers::pi / 2);
  EXPECT_DOUBLE_EQ(m.links[0].theta_offset_rad, 0.0);
  EXPECT_NEAR(m.links[1].theta_offset_rad, -(std::numbers::pi / 2 - beta), 1e-15);
  EXPECT_NEAR(m.links[2].theta_offset_rad, -beta, 1e-15);
  EXPECT_DOUBLE_EQ(m.links[3].theta_offset_rad, 0.0);

  // Limits of the user manual.
  EXPECT_DOUBLE_EQ(m.limits[1].torque_instantaneous_nm, 21.2);
  EXPECT_DOUBLE_EQ(m.limits[1].torque_continuous_nm, 5.3);
  EXPECT_DOUBLE_EQ(m.limits[3].torque_instantaneous_nm, 4.1);
  EXPECT_NEAR(m.limits[0].position_max_rad, 170.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_NEAR(m.limits[2].position_min_rad, -95.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_NEAR(m.limits[2].position_max_rad, 75.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_DOUBLE_EQ(m.limits[1].velocity_max_rad_s, std::numbers::pi / 2);

  // Friction and actuators of Quanser's Simulink model.
  EXPECT_DOUBLE_EQ(m.friction[1].viscous_nm_s_per_rad, 0.0457);
  EXPECT_DOUBLE_EQ(m.friction[1].coulomb_nm, 0.6701);
  EXPECT_DOUBLE_EQ(m.actuators[1].reflected_rotor_inertia_kg_m2, 0.56);
  EXPECT_DOUBLE_EQ(m.actuators[3].torque_per_current_nm_per_a, 1.783);
  for (const auto& a : m.actuators) EXPECT_EQ(a.encoder_counts_per_rev, 4096);
  for (const auto& a : m.actuators) EXPECT_DOUBLE_EQ(a.thermal_time_constant_s, 30.0);
  for (const auto& a : m.actuators) EXPECT_DOUBLE_EQ(a.cooling_time_constant_s, 600.0);
}

TEST(RobotLoader, OptionalKeysDefaultToZero) {
  std::string text = replaced(shipped_robot_text(), "payload_max_kg: 0.35", "");
  text = replaced(text, "    friction: {viscous_nm_s_per_rad: 0.0457, coulomb_nm: 0.6701}\n", "");
  text = replaced(text, "reflected_rotor_inertia_kg_m2: 0.56", "");
  const controller::RobotModel m = load_robot_model(write_file("robot.yaml", text));
  EXPECT_DOUBLE_EQ(m.payload_max_kg, 0.0);
  EXPECT_DOUBLE_EQ(m.friction[1].viscous_nm_s_per_rad, 0.0);
  EXPECT_DOUBLE_EQ(m.friction[1].coulomb_nm, 0.0);
  EXPECT_DOUBLE_EQ(m.friction[2].coulomb_nm, 0.6156);
  EXPECT_DOUBLE_EQ(m.actuators[1].reflected_rotor_inertia_kg_m2, 0.0);
}

TEST(RobotLoader, ErrorMessageNamesFileLineColumnKeyRuleAndValue) {
  const std::string text = replaced(shipped_robot_text(), "mass_kg: 0.4591", "mass_kg: 0");
  const auto e = expect_robot_error(text, "joints[1].link.mass_kg", "must be a finite number > 0", "mass_kg: 0,");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->value(), "'0'");
  EXPECT_EQ(e->column(), column_of(text, "0, com_m: [-0.1071"));
  EXPECT_EQ(std::string(e->what()), e->file() + ":" + std::to_string(line_of(text, "mass_kg: 0,")) + ":" +
                                        std::to_string(e->column()) +
                                        ": key 'joints[1].link.mass_kg': must be a finite number > 0 (got '0')");
}

// ---- Required keys: reported at the map that lacks them.

TEST(RobotLoader, RejectsMissingName) {
  const std::string text = replaced(shipped_robot_text(), "name: qarm\n", "");
  expect_robot_error(text, "name", "is required", "gravity_m_s2:");
}

TEST(RobotLoader, RejectsEmptyName) {
  const std::string text = replaced(shipped_robot_text(), "name: qarm", "name: \"\"");
  expect_robot_error(text, "name", "must be a non-empty string", "name: \"\"");
}

TEST(RobotLoader, RejectsMissingGravity) {
  const std::string text = replaced(shipped_robot_text(), "gravity_m_s2: [0.0, 0.0, -9.80665]", "");
  expect_robot_error(text, "gravity_m_s2", "is required", "name: qarm");
}

TEST(RobotLoader, RejectsMissingJoints) {
  const std::string shipped = shipped_robot_text();
  const std::string text = shipped.substr(0, unique_position(shipped, "joints:"));
  expect_robot_error(text, "joints", "is required", "name: qarm");
}

TEST(RobotLoader, RejectsMissingDh) {
  const std::string text = replaced(shipped_robot_text(),
                                    "    dh: {a_m: 0.35355339059327373, alpha_rad: 0.0, d_m: 0.0, theta_offset_rad: "
                                    "-1.4288992721907325}",
                                    "");
  expect_robot_error(text, "joints[1].dh", "is required", "name: Q2 shoulder");
}

TEST(RobotLoader, RejectsMissingDhParameter) {
  const std::string text = replaced(shipped_robot_text(), ", theta_offset_rad: -0.14189705460416394", "");
  expect_robot_error(text, "joints[2].dh.theta_offset_rad", "is required",
                     "{a_m: 0.0, alpha_rad: -1.5707963267948966, d_m: 0.0}");
}

TEST(RobotLoader, RejectsMissingLinkMass) {
  const std::string text = replaced(shipped_robot_text(), "mass_kg: 0.4591, ", "");
  expect_robot_error(text, "joints[1].link.mass_kg", "is required", "com_m: [-0.1071");
}

TEST(RobotLoader, RejectsMissingLimits) {
  const std::string text = replaced(shipped_robot_text(),
                                    "    limits:\n"
                                    "      position_min_rad: -2.792526803190927    # -160 deg\n"
                                    "      position_max_rad: 2.792526803190927     # +160 deg\n"
                                    "      velocity_max_rad_s: 1.5707963267948966\n"
                                    "      torque_instantaneous_nm: 4.1\n"
                                    "      torque_continuous_nm: 1.0\n",
                                    "");
  expect_robot_error(text, "joints[3].limits", "is required", "name: Q4 wrist");
}

TEST(RobotLoader, RejectsMissingActuator) {
  const std::string text =
      replaced(shipped_robot_text(),
               "    actuator:\n"
               "      torque_per_current_nm_per_a: 2.409       # 10.6 N m / 4.4 A, one XM540-W270-R\n"
               "      reflected_rotor_inertia_kg_m2: 0.14\n"
               "      encoder_counts_per_rev: 4096\n"
               "      armature_resistance_ohm: 2.727          # PWM drive's motor model, through the gear:\n"
               "      back_emf_v_s_per_rad: 3.820             # 12 V / 4.4 A; 12 V / 30 rev/min\n"
               "      thermal_time_constant_s: 30\n"
               "      cooling_time_constant_s: 600\n",
               "");
  expect_robot_error(text, "joints[2].actuator", "is required", "name: Q3 elbow");
}

TEST(RobotLoader, RejectsMissingEncoderCounts) {
  const std::string text =
      replaced(shipped_robot_text(), "# not published for the wrist\n      encoder_counts_per_rev: 4096\n", "\n");
  expect_robot_error(text, "joints[3].actuator.encoder_counts_per_rev", "is required",
                     "torque_per_current_nm_per_a: 1.783");
}

TEST(RobotLoader, ReportsTypoInRequiredKeyAsTheMissingKeyNamingTheMisspelling) {
  const std::string text = replaced(shipped_robot_text(), "mass_kg: 0.4591", "mas_kg: 0.4591");
  const auto e = expect_robot_error(text, "joints[1].link.mass_kg", "is required", "mas_kg: 0.4591");
  ASSERT_TRUE(e.has_value());
  EXPECT_NE(e->rule().find("'mas_kg' is not a known key here, a misspelling?"), std::string::npos) << e->rule();
}

TEST(RobotLoader, ReportsAnEmptyValueAtItsKey) {
  const std::string text = replaced(shipped_robot_text(), "torque_continuous_nm: 5.3", "torque_continuous_nm:");
  expect_robot_error(text, "joints[1].limits.torque_continuous_nm", "has no value", "torque_continuous_nm:\n");
}

TEST(RobotLoader, ReportsADirectoryGivenAsTheFile) {
  const std::string path = scratch_directory().string();
  expect_config_error([&] { (void)load_robot_model(path); }, {path, "", "is a directory", 0});
}

// ---- Unknown and duplicated keys: reported at the key itself.

TEST(RobotLoader, RejectsUnknownKeyNextToTheKnownOnes) {
  const std::string text = replaced(shipped_robot_text(), "mass_kg: 0.4591,", "mass_kg: 0.4591, mas_kg: 0.46,");
  const auto e = expect_robot_error(text, "joints[1].link.mas_kg", "is not a known key here", "mas_kg: 0.46");
  ASSERT_TRUE(e.has_value());
  EXPECT_NE(e->rule().find("mass_kg"), std::string::npos) << "lists the known keys";
}

TEST(RobotLoader, RejectsTypoInOptionalKey) {
  const std::string text = replaced(shipped_robot_text(), "coulomb_nm: 0.6701", "coulomb_mn: 0.6701");
  expect_robot_error(text, "joints[1].friction.coulomb_mn", "is not a known key here", "coulomb_mn");
}

TEST(RobotLoader, RejectsUnknownTopLevelKey) {
  const std::string text = replaced(shipped_robot_text(), "payload_max_kg: 0.35", "payload_max_kgs: 0.35");
  expect_robot_error(text, "payload_max_kgs", "is not a known key here", "payload_max_kgs");
}

TEST(RobotLoader, RejectsUnknownJointKey) {
  const std::string text =
      replaced(shipped_robot_text(), "  - name: Q4 wrist\n", "  - name: Q4 wrist\n    gear_ratio: 270\n");
  expect_robot_error(text, "joints[3].gear_ratio", "is not a known key here", "gear_ratio");
}

TEST(RobotLoader, RejectsDuplicatedKeyInBlockMap) {
  const std::string text = replaced(shipped_robot_text(), "      torque_instantaneous_nm: 21.2\n",
                                    "      torque_instantaneous_nm: 21.2\n"
                                    "      torque_instantaneous_nm: 30.0\n");
  expect_robot_error(text, "joints[1].limits.torque_instantaneous_nm", "appears twice in the same map",
                     "torque_instantaneous_nm: 30.0");
}

TEST(RobotLoader, RejectsDuplicatedKeyInFlowMap) {
  const std::string text = replaced(shipped_robot_text(), "coulomb_nm: 0.0275}", "coulomb_nm: 0.0275, coulomb_nm: 1}");
  expect_robot_error(text, "joints[3].friction.coulomb_nm", "appears twice in the same map", "coulomb_nm: 1}");
}

TEST(RobotLoader, RejectsDuplicatedTopLevelKey) {
  const std::string text = replaced(shipped_robot_text(), "payload_max_kg: 0.35", "payload_max_kg: 0.35\nname: other");
  expect_robot_error(text, "name", "appears twice in the same map", "name: other");
}

TEST(RobotLoader, RejectsKeyThatIsNotPlainText) {
  const std::string text = shipped_robot_text() + "? [a, b]\n: 1\n";
  expect_robot_error(text, "(top level)", "has a key that is not plain text", "? [a, b]");
  const std::string nested =
      replaced(shipped_robot_text(), "{viscous_nm_s_per_rad: 0.008,", "{[0.008]: 1, viscous_nm_s_per_rad: 0.008,");
  expect_robot_error(nested, "joints[3].friction", "has a key that is not plain text", "[0.008]: 1");
}

// ---- Shape of the file.

TEST(RobotLoader, RejectsSectionThatIsNotAMap) {
  const std::string text =
      replaced(shipped_robot_text(), "dh: {a_m: 0.0, alpha_rad: 0.0, d_m: 0.40, theta_offset_rad: 0.0}", "dh: 0.40");
  expect_robot_error(text, "joints[3].dh", "must be a map of keys", "dh: 0.40");
}

TEST(RobotLoader, RejectsJointThatIsNotAMap) {
  const std::string text = "name: x\ngravity_m_s2: [0, 0, -9.8]\njoints: [1, 2]\n";
  expect_robot_error(text, "joints[0]", "must be a map of keys", "joints: [1, 2]");
}

TEST(RobotLoader, RejectsTopLevelThatIsNotAMap) {
  expect_robot_error("- name: qarm\n", "(top level)", "must be a map of keys", "- name: qarm");
}

TEST(RobotLoader, RejectsZeroJoints) {
  const std::string text = "name: x\ngravity_m_s2: [0, 0, -9.8]\njoints: []\n";
  expect_robot_error(text, "joints", "must be a list of 1 to 8 entries", "joints: []");
}

TEST(RobotLoader, AcceptsEightJoints) {
  EXPECT_EQ(load_robot_model(write_file("robot.yaml", robot_with_joints(controller::kMaxJoints))).joint_count(),
            controller::kMaxJoints);
}

TEST(RobotLoader, RejectsMoreThanEightJoints) {
  const std::string text = robot_with_joints(controller::kMaxJoints + 1);
  // A block sequence is reported at its first entry.
  expect_robot_error(text, "joints", "must be a list of 1 to 8 entries", "- name: J1\n");
}

TEST(RobotLoader, ReportsYamlSyntaxErrorAtItsLine) {
  const std::string text = replaced(shipped_robot_text(), "torque_continuous_nm: 5.3", "torque_continuous_nm: 5.3: 2");
  const auto e = expect_robot_error(text, "", "YAML syntax", "5.3: 2");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->column(), column_of(text, "5.3: 2") + 3);  // at the second colon
}

TEST(RobotLoader, ReportsMissingFile) {
  const std::string path = (scratch_directory() / "no_such_robot.yaml").string();
  expect_config_error([&] { (void)load_robot_model(path); }, {path, "", "file does not exist", 0});
}

TEST(RobotLoader, ReportsUnreadableFile) {
  namespace fs = std::filesystem;
  const std::string path = write_file("unreadable.yaml", shipped_robot_text());
  fs::permissions(path, fs::perms::none);
  const bool still_readable = static_cast<bool>(std::ifstream(path));
  if (!still_readable) {
    expect_config_error([&] { (void)load_robot_model(path); }, {path, "", "cannot be read", 0});
  }
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write);
  if (still_readable) GTEST_SKIP() << "this user reads files without read permission (root)";
}

// A FIFO is refused at once, without waiting for a writer (opening one to read blocks until a
// writer comes); so are a device and a directory, and a file larger than 1 MiB is not read.
TEST(RobotLoader, RefusesAFifoADeviceADirectoryAndAnOversizedFileWithoutReadingThem) {
  const std::string fifo = (scratch_directory() / "robot.fifo").string();
  std::filesystem::remove(fifo);
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_config_error([&] { (void)load_robot_model(fifo); }, {fifo, "", "is not a regular file", 0});
  expect_config_error([&] { (void)load_robot_model("/dev/zero"); }, {"/dev/zero", "", "is not a regular file", 0});
  const std::string directory = scratch_directory().string();
  expect_config_error([&] { (void)load_robot_model(directory); }, {directory, "", "is a directory", 0});
  const std::string big = write_file("big.yaml", "name: " + std::string((1U << 20) + 1U, 'x') + "\n");
  expect_config_error([&] { (void)load_robot_model(big); }, {big, "", "is larger than 1 MiB", 0});
  // At the limit it is read (and then judged by its content).
  const std::string padded =
      shipped_robot_text() + "#" + std::string((1U << 20) - shipped_robot_text().size() - 2, ' ') + "\n";
  ASSERT_EQ(padded.size(), 1U << 20);
  EXPECT_NO_THROW((void)load_robot_model(write_file("padded.yaml", padded)));
}

TEST(RobotLoader, ReportsEmptyFile) {
  const std::string path = write_file("robot.yaml", "");
  expect_config_error([&] { (void)load_robot_model(path); }, {path, "", "file is empty", 0});
}

TEST(RobotLoader, ReportsFileOfOnlyCommentsAsEmpty) {
  const std::string path = write_file("robot.yaml", "# name: qarm\n\n# joints: []\n");
  expect_config_error([&] { (void)load_robot_model(path); }, {path, "", "file is empty", 0});
}

}  // namespace
}  // namespace qarm::test
