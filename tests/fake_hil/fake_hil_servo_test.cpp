// The servos behind libqarm_fake_hil.so's C API, where a wrong fake would read otherwise: the
// quantised, one-cycle-old readings, the current loop, PWM through the motor model, heating,
// and position mode's hold.

#include <algorithm>
#include <cmath>
#include <utility>

#include "fake_hil_fixture.hpp"

namespace qarm::fake_hil {
namespace {

TEST_F(FakeHil, PositionIsQuantisedTo4096CountsATurn) {
  setenv(kInitialPositionVariable, "0.1,0.2,-0.3,0.05", 1);
  open();
  const BoardReading r = read_ok();
  const std::array<double, kJoints> q{0.1, 0.2, -0.3, 0.05};
  for (std::size_t j = 0; j < kJoints; ++j) {
    EXPECT_DOUBLE_EQ(r.position[j], quantised_position(q[j])) << "joint " << j;
    EXPECT_NE(r.position[j], q[j]);
    EXPECT_LE(std::abs(r.position[j] - q[j]), 0.5 * kRadPerCount + 1e-12);
  }
}

TEST_F(FakeHil, SpeedIsReportedInStepsOf0229RevPerMinuteTowardZero) {
  open();
  ASSERT_EQ(options("j0_mode=2;j3_mode=2;"), 0);
  ASSERT_EQ(write(12000, 0.3), 0);
  ASSERT_EQ(write(12003, -0.03), 0);
  int rounding_would_differ = 0;
  int moving = 0;
  std::array<double, 2> before{0.0, 0.0};
  for (int k = 0; k < 300; ++k) {
    const BoardReading r = read_ok();
    for (const auto& [joint, slot] : {std::pair{0, 0}, std::pair{3, 1}}) {
      const double v = before[static_cast<std::size_t>(slot)];
      const double reported = r.speed[static_cast<std::size_t>(joint)];
      EXPECT_NEAR(reported, std::trunc(v / kSpeedStep) * kSpeedStep, 1e-12) << "read " << k << " joint " << joint;
      EXPECT_NEAR(reported / kSpeedStep, std::round(reported / kSpeedStep), 1e-9);
      EXPECT_LE(std::abs(reported), std::abs(v) + 1e-12) << "toward zero";
      const double steps = std::abs(v) / kSpeedStep;
      rounding_would_differ += steps - std::floor(steps) > 0.5 ? 1 : 0;
      moving += std::abs(reported) > 0.0 ? 1 : 0;
      before[static_cast<std::size_t>(slot)] = api().true_velocity(joint);
    }
  }
  EXPECT_GT(rounding_would_differ, 50) << "the run must tell truncation from rounding";
  EXPECT_GT(moving, 300);
}

TEST_F(FakeHil, ReadingsAreTheSampleTakenAtThePreviousRead) {
  open();
  ASSERT_EQ(options("j0_mode=2;"), 0);
  ASSERT_EQ(write(12000, 1.0), 0);
  const BoardReading first = read_ok();
  EXPECT_DOUBLE_EQ(api().time_s(), 0.002);
  EXPECT_EQ(first.position[0], 0.0) << "the first read reports the arm as hil_open found it";
  EXPECT_EQ(first.current[0], 0.0);
  double previous_q = api().true_position(0);
  double previous_i = api().current_a(0);
  int behind = 0;
  for (int k = 0; k < 200; ++k) {
    const BoardReading r = read_ok();
    EXPECT_DOUBLE_EQ(r.position[0], quantised_position(previous_q)) << "read " << k;
    EXPECT_DOUBLE_EQ(r.current[0], previous_i) << "read " << k;
    behind += r.position[0] != quantised_position(api().true_position(0)) ? 1 : 0;
    previous_q = api().true_position(0);
    previous_i = api().current_a(0);
  }
  EXPECT_GT(behind, 100) << "moving, the reading is a period behind the arm";
  EXPECT_NEAR(api().time_s(), 201 * 0.002, 1e-12);
}

TEST_F(FakeHil, CurrentFollowsAFirstOrderLoopOfOneMillisecond) {
  setenv(kPeriodVariable, "0.001", 1);
  open();
  ASSERT_EQ(options("j0_mode=2;"), 0);
  ASSERT_EQ(write(12000, 1.0), 0);
  read_ok();
  EXPECT_NEAR(api().current_a(0), 1.0 - std::exp(-1.0), 1e-9) << "63 % of the step after one time constant";
  const BoardReading second = read_ok();
  EXPECT_NEAR(second.current[0], 1.0 - std::exp(-1.0), 1e-9);
  EXPECT_NEAR(api().current_a(0), 1.0 - std::exp(-2.0), 1e-9);
  run(3);
  EXPECT_NEAR(api().current_a(0), 1.0 - std::exp(-5.0), 1e-9);
  ASSERT_EQ(write(12000, 0.0), 0);
  read_ok();
  EXPECT_NEAR(api().current_a(0), (1.0 - std::exp(-5.0)) * std::exp(-1.0), 1e-9) << "and back down";
}

TEST_F(FakeHil, CurrentIsClampedAtTheInstantaneousRating) {
  open();
  ASSERT_EQ(options("j1_mode=2;j2_mode=2;"), 0);
  ASSERT_EQ(write(12001, 100.0), 0);
  ASSERT_EQ(write(12002, -100.0), 0);
  run(15);
  EXPECT_NEAR(api().current_a(1), robot().limits[1].torque_instantaneous_nm / kt(1), 1e-3);
  EXPECT_NEAR(api().current_a(2), -robot().limits[2].torque_instantaneous_nm / kt(2), 1e-3);
}

TEST_F(FakeHil, PwmDrawsTheStallCurrentAtRestAndLessAsBackEmfBuilds) {
  open();
  ASSERT_EQ(options("j0_mode=1;"), 0);
  const auto& motor = robot().actuators[0];
  const double duty = 0.5;
  const double stall_a = duty * 12.0 / motor.armature_resistance_ohm;
  const auto model_current = [&] {
    return (duty * 12.0 - motor.back_emf_v_s_per_rad * api().true_velocity(0)) / motor.armature_resistance_ohm;
  };
  ASSERT_EQ(write(11000, duty), 0);
  run(3);  // 6 ms: the loop has settled, the base has barely moved
  EXPECT_NEAR(api().current_a(0), stall_a, 0.1 * stall_a);
  EXPECT_NEAR(api().current_a(0), model_current(), 0.05);
  EXPECT_DOUBLE_EQ(read_ok().pwm[0], duty) << "the duty applied";
  run(250);
  EXPECT_LT(api().current_a(0), 0.6 * stall_a) << "back-EMF at " << api().true_velocity(0) << " rad/s";
  EXPECT_NEAR(api().current_a(0), model_current(), 0.05);
  ASSERT_EQ(write(11000, -1.5), 0);
  run(2);
  EXPECT_DOUBLE_EQ(read_ok().pwm[0], -1.0) << "clamped to [-1, 1]";
  EXPECT_GE(api().current_a(0), -robot().limits[0].torque_instantaneous_nm / kt(0) - 1e-9);
}

TEST_F(FakeHil, TemperatureRisesWithTheSquareOfTheCurrentAndCools) {
  open();
  ASSERT_EQ(options("j0_mode=2;"), 0);
  const double continuous_a = robot().limits[0].torque_continuous_nm / kt(0);
  const double current = 2.0 * continuous_a;
  // +i, -i, +i: the base comes back near rest; i^2 is the same throughout.
  for (const auto& [sign, reads] : {std::pair{1.0, 125}, std::pair{-1.0, 250}, std::pair{1.0, 125}}) {
    ASSERT_EQ(write(12000, sign * current), 0);
    run(reads);
  }
  const double heated = read_ok().temperature[0];
  // dT/dt = a i^2 - (T - 25) / 600 with a i_c^2 600 = 20: at 2 i_c over 1 s, 80 (1 - e^(-1/600)).
  EXPECT_NEAR(heated - 25.0, 80.0 * (1.0 - std::exp(-1.0 / 600.0)), 0.02 * 80.0 / 600.0);
  ASSERT_EQ(write(12000, 0.0), 0);
  const double off = run(10).temperature[0];  // the current gone, and the reading caught up
  const double cooled = run(500).temperature[0];
  EXPECT_LT(cooled, off);
  EXPECT_NEAR(off - cooled, (off - 25.0) * (1.0 - std::exp(-1.0 / 600.0)), 0.1 * (off - 25.0) / 600.0);
}

TEST_F(FakeHil, PositionModeHoldsTheArmAgainstGravityWithoutOscillation) {
  setenv(kInitialPositionVariable, "0.5,0.6,-0.4,0.3", 1);
  open();
  const std::array<double, kJoints> q0{0.5, 0.6, -0.4, 0.3};
  for (int k = 0; k < 1000; ++k) {
    const BoardReading r = read_ok();
    for (int j = 0; j < kJoints; ++j) {
      EXPECT_NEAR(api().true_position(j), q0[static_cast<std::size_t>(j)], 2.0 * kRadPerCount) << "t = " << k;
      if (k > 250) {
        EXPECT_EQ(r.speed[static_cast<std::size_t>(j)], 0.0) << "joint " << j << " still moving";
      }
    }
  }
  // A step of the elbow's command: there within the servo's velocity limit, without overshoot.
  ASSERT_EQ(write(1002, -0.1), 0);
  double beyond = 0.0;  // from -0.4 up to -0.1
  double fastest = 0.0;
  for (int k = 0; k < 500; ++k) {
    fastest = std::max(fastest, read_ok().speed[2]);
    beyond = std::max(beyond, api().true_position(2) - (-0.1));
  }
  EXPECT_NEAR(api().true_position(2), -0.1, 2.0 * kRadPerCount);
  EXPECT_LT(beyond, 2.0 * kRadPerCount) << "overshoot";
  EXPECT_LE(fastest, robot().limits[2].velocity_max_rad_s + kSpeedStep);
  EXPECT_GT(fastest, 0.9 * robot().limits[2].velocity_max_rad_s);
}

TEST_F(FakeHil, EnteringPositionModeHoldsThePresentPosition) {
  open();
  ASSERT_EQ(options("j0_mode=2;"), 0);
  ASSERT_EQ(write(12000, 0.5), 0);
  run(100);
  ASSERT_EQ(write(1000, 0.0), 0) << "a position command in current mode: accepted, ignored";
  const double switched_at = api().true_position(0);
  EXPECT_GT(switched_at, 0.02);
  ASSERT_EQ(options("j0_mode=0;"), 0);
  EXPECT_EQ(api().mode(0), kPositionMode);
  run(500);
  EXPECT_NEAR(api().true_position(0), switched_at, 0.01) << "held where it was, not at an older command";
  EXPECT_NEAR(api().true_velocity(0), 0.0, 1e-3);
}

}  // namespace
}  // namespace qarm::fake_hil
