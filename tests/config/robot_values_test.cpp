// The robot model loader's rules on values: types, finiteness, signs, the rigid-body triangle
// inequality, limit ordering, actuator data and vector shapes. Each bad file is the shipped
// config/robots/qarm.yaml with one substring replaced.

#include <gtest/gtest.h>

#include <string>

#include "config_test_support.hpp"
#include "qarm/config/robot_loader.hpp"

namespace qarm::test {
namespace {

using config::load_robot_model;

/// Replaces `from` by `to` in the shipped file and expects `key` to fail with `rule` on the
/// line holding `marker` (by default `to` itself).
void expect_replacement_rejected(const std::string& from, const std::string& to, const std::string& key,
                                 const std::string& rule, const std::string& marker = "",
                                 std::source_location where = std::source_location::current()) {
  expect_robot_error(replaced(shipped_robot_text(), from, to), key, rule, marker.empty() ? to : marker, where);
}

controller::RobotModel load_with(const std::string& from, const std::string& to) {
  return load_robot_model(write_file("robot.yaml", replaced(shipped_robot_text(), from, to)));
}

// ---- Types and finiteness.

TEST(RobotLoader, RejectsTextWhereNumberExpected) {
  const std::string text = replaced(shipped_robot_text(), "mass_kg: 0.4591", "mass_kg: heavy");
  const auto e = expect_robot_error(text, "joints[1].link.mass_kg", "must be a finite number > 0", "heavy");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->value(), "'heavy'");
}

TEST(RobotLoader, RejectsListWhereNumberExpected) {
  expect_replacement_rejected("d_m: 0.40", "d_m: [0.40]", "joints[3].dh.d_m", "must be a finite number");
}

TEST(RobotLoader, RejectsEmptyValueWhereNumberExpected) {
  // Reported at the key: yaml-cpp marks an empty value at the next token.
  const std::string text = replaced(shipped_robot_text(), "coulomb_nm: 0.0275}", "coulomb_nm: }");
  const auto e = expect_robot_error(text, "joints[3].friction.coulomb_nm", "has no value", "coulomb_nm: }");
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->column(), column_of(text, "coulomb_nm: }"));
}

TEST(RobotLoader, RejectsInfiniteDhParameter) {
  expect_replacement_rejected("d_m: 0.40", "d_m: .inf", "joints[3].dh.d_m", "must be a finite number");
}

TEST(RobotLoader, RejectsNotANumberDhParameter) {
  expect_replacement_rejected("theta_offset_rad: -1.4288992721907325", "theta_offset_rad: .nan",
                              "joints[1].dh.theta_offset_rad", "must be a finite number");
}

TEST(RobotLoader, RejectsInfiniteLinkMass) {
  expect_replacement_rejected("mass_kg: 0.269", "mass_kg: .inf", "joints[2].link.mass_kg",
                              "must be a finite number > 0");
}

TEST(RobotLoader, RejectsInfiniteGravity) {
  expect_replacement_rejected("[0.0, 0.0, -9.80665]", "[0.0, 0.0, -.inf]", "gravity_m_s2[2]",
                              "must be a finite number");
}

// ---- Link bodies.

TEST(RobotLoader, RejectsNonPositiveLinkMass) {
  expect_replacement_rejected("mass_kg: 0.4591", "mass_kg: 0", "joints[1].link.mass_kg", "must be a finite number > 0",
                              "mass_kg: 0,");
  expect_replacement_rejected("mass_kg: 0.7906", "mass_kg: -0.7906", "joints[0].link.mass_kg",
                              "must be a finite number > 0");
}

TEST(RobotLoader, RejectsNegativeInertia) {
  expect_replacement_rejected("[1.922e-4, 9.541e-3, 9.610e-3]", "[1.922e-4, -9.541e-3, 9.610e-3]",
                              "joints[1].link.inertia_kg_m2[1]", "must be a finite number >= 0");
}

TEST(RobotLoader, RejectsInertiaViolatingTriangleInequality) {
  // Ixx + Iyy = 9.7332e-3 < Izz.
  expect_replacement_rejected("[1.922e-4, 9.541e-3, 9.610e-3]", "[1.922e-4, 9.541e-3, 9.8e-3]",
                              "joints[1].link.inertia_kg_m2", "triangle inequality");
  // The cyclic forms: Iyy + Izz < Ixx, Ixx + Izz < Iyy.
  expect_replacement_rejected("[1.120e-3, 9.994e-4, 6.528e-4]", "[2.0e-3, 9.994e-4, 6.528e-4]",
                              "joints[3].link.inertia_kg_m2", "triangle inequality");
  expect_replacement_rejected("[1.556e-3, 1.489e-3, 9.624e-4]", "[1.556e-3, 2.6e-3, 9.624e-4]",
                              "joints[0].link.inertia_kg_m2", "triangle inequality");
}

TEST(RobotLoader, AcceptsInertiaOnTheTriangleBoundary) {
  // A thin plate: Izz = Ixx + Iyy exactly (binary-exact values).
  const auto m = load_with("[1.922e-4, 9.541e-3, 9.610e-3]", "[0.25, 0.5, 0.75]");
  EXPECT_DOUBLE_EQ(m.links[1].inertia_diag_kg_m2[2], 0.75);
}

TEST(RobotLoader, RejectsCentreOfMassThatIsNotThreeNumbers) {
  expect_replacement_rejected("com_m: [-0.1071, -0.0154, -0.0001]", "com_m: [-0.1071, -0.0154]", "joints[1].link.com_m",
                              "must be a list of 3 numbers");
  expect_replacement_rejected("com_m: [-0.1071, -0.0154, -0.0001]", "com_m: [-0.1071, -0.0154, -0.0001, 0.0]",
                              "joints[1].link.com_m", "must be a list of 3 numbers");
  expect_replacement_rejected("com_m: [-0.1071, -0.0154, -0.0001]", "com_m: -0.1071", "joints[1].link.com_m",
                              "must be a list of 3 numbers");
  expect_replacement_rejected("com_m: [-0.1071, -0.0154, -0.0001]", "com_m: [-0.1071, x, -0.0001]",
                              "joints[1].link.com_m[1]", "must be a finite number");
}

TEST(RobotLoader, RejectsGravityThatIsNotThreeNumbers) {
  expect_replacement_rejected("[0.0, 0.0, -9.80665]", "[0.0, -9.80665]", "gravity_m_s2", "must be a list of 3 numbers");
}

// ---- Joint limits.

TEST(RobotLoader, RejectsPositionMinNotBelowMax) {
  // Equal limits: Q3's minimum moved up to its maximum.
  std::string text =
      replaced(shipped_robot_text(), "position_min_rad: -1.6580627893946132", "position_min_rad: 1.3089969389957472");
  expect_robot_error(text, "joints[2].limits.position_max_rad", "must be greater than position_min_rad",
                     "position_max_rad: 1.3089969389957472");
  // Swapped limits.
  text =
      replaced(shipped_robot_text(), "position_min_rad: -1.4835298641951802", "position_min_rad: 1.4835298641951802");
  text = replaced(text, "position_max_rad: 1.4835298641951802", "position_max_rad: -1.4835298641951802");
  expect_robot_error(text, "joints[1].limits.position_max_rad", "must be greater than position_min_rad",
                     "position_max_rad: -1.48");
}

TEST(RobotLoader, RejectsNonPositiveVelocityLimit) {
  expect_replacement_rejected("velocity_max_rad_s: 1.5707963267948966  # pi/2", "velocity_max_rad_s: 0",
                              "joints[0].limits.velocity_max_rad_s", "must be a finite number > 0");
  expect_replacement_rejected("velocity_max_rad_s: 1.5707963267948966  # pi/2", "velocity_max_rad_s: -1.5",
                              "joints[0].limits.velocity_max_rad_s", "must be a finite number > 0");
}

TEST(RobotLoader, RejectsNonPositiveTorqueLimits) {
  expect_replacement_rejected("torque_instantaneous_nm: 21.2", "torque_instantaneous_nm: 0",
                              "joints[1].limits.torque_instantaneous_nm", "must be a finite number > 0");
  expect_replacement_rejected("torque_continuous_nm: 5.3", "torque_continuous_nm: -5.3",
                              "joints[1].limits.torque_continuous_nm", "must be a finite number > 0");
}

TEST(RobotLoader, RejectsContinuousTorqueAboveInstantaneous) {
  expect_replacement_rejected("torque_continuous_nm: 5.3", "torque_continuous_nm: 21.3",
                              "joints[1].limits.torque_continuous_nm", "must not exceed torque_instantaneous_nm");
}

TEST(RobotLoader, AcceptsContinuousTorqueEqualToInstantaneous) {
  EXPECT_DOUBLE_EQ(load_with("torque_continuous_nm: 5.3", "torque_continuous_nm: 21.2").limits[1].torque_continuous_nm,
                   21.2);
}

// ---- Friction and actuators.

TEST(RobotLoader, RejectsNegativeFriction) {
  expect_replacement_rejected("viscous_nm_s_per_rad: 0.0457", "viscous_nm_s_per_rad: -0.0457",
                              "joints[1].friction.viscous_nm_s_per_rad", "must be a finite number >= 0");
  expect_replacement_rejected("coulomb_nm: 0.6156", "coulomb_nm: -0.6156", "joints[2].friction.coulomb_nm",
                              "must be a finite number >= 0");
}

TEST(RobotLoader, RejectsNegativeReflectedRotorInertia) {
  expect_replacement_rejected("reflected_rotor_inertia_kg_m2: 0.28", "reflected_rotor_inertia_kg_m2: -0.28",
                              "joints[0].actuator.reflected_rotor_inertia_kg_m2", "must be a finite number >= 0");
}

TEST(RobotLoader, RejectsNonPositiveTorquePerCurrent) {
  expect_replacement_rejected("torque_per_current_nm_per_a: 1.783", "torque_per_current_nm_per_a: 0",
                              "joints[3].actuator.torque_per_current_nm_per_a", "must be a finite number > 0");
  expect_replacement_rejected("torque_per_current_nm_per_a: 1.783", "torque_per_current_nm_per_a: -1.783",
                              "joints[3].actuator.torque_per_current_nm_per_a", "must be a finite number > 0");
}

TEST(RobotLoader, RejectsEncoderCountsBelowTwo) {
  const std::string wrist = "# not published for the wrist\n      encoder_counts_per_rev: ";
  for (const char* bad : {"1", "0", "-4096"}) {
    SCOPED_TRACE(std::string("encoder_counts_per_rev: ") + bad);
    expect_replacement_rejected(wrist + "4096", wrist + bad, "joints[3].actuator.encoder_counts_per_rev",
                                "must be an integer in [2, 1073741824]", std::string("encoder_counts_per_rev: ") + bad);
  }
}

TEST(RobotLoader, AcceptsEncoderCountsOfTwo) {
  const std::string wrist = "# not published for the wrist\n      encoder_counts_per_rev: ";
  EXPECT_EQ(load_with(wrist + "4096", wrist + "2").actuators[3].encoder_counts_per_rev, 2);
}

TEST(RobotLoader, RejectsNonIntegerEncoderCounts) {
  const std::string wrist = "# not published for the wrist\n      encoder_counts_per_rev: ";
  for (const char* bad : {"4096.5", "4096.0", "many", "[4096]"}) {
    SCOPED_TRACE(std::string("encoder_counts_per_rev: ") + bad);
    expect_replacement_rejected(wrist + "4096", wrist + bad, "joints[3].actuator.encoder_counts_per_rev",
                                "must be an integer", std::string("encoder_counts_per_rev: ") + bad);
  }
}

}  // namespace
}  // namespace qarm::test
