// The supervisor's checks one by one, on hand-made readings and commands.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/supervisor.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"
#include "qarm/hal/joint_hardware.hpp"
#include "test_paths.hpp"

namespace qarm::daemon::loop {
namespace {

class SupervisorChecks : public ::testing::Test {
 protected:
  SupervisorChecks()
      : config_(config::load_daemon_config(test::source_path("config/qarmd.yaml"))),
        settings_(setup::loop_settings(config_)),
        supervisor_(settings_.safety, settings_.robot, settings_.law.performance, settings_.period_s()) {
    state_.position.setZero(4);
    state_.velocity.setZero(4);
    reference_.position.setZero(4);
    reference_.velocity.setZero(4);
    reference_.acceleration.setZero(4);
    torque_.setZero(4);
    EXPECT_TRUE(supervisor_.check_start(state_).ok());
  }

  config::DaemonConfig config_;
  LoopSettings settings_;
  Supervisor supervisor_;
  controller::JointState state_;
  controller::ReferenceSample reference_;
  controller::JointVector torque_;
};

TEST_F(SupervisorChecks, PassesAQuietReading) {
  EXPECT_TRUE(supervisor_.check_reading(2.0, state_, reference_).ok());
  EXPECT_TRUE(supervisor_.check_command(torque_).ok());
}

TEST_F(SupervisorChecks, RefusesPositionsPastTheLimits) {
  state_.position[2] = 1.32;  // Q3 max is +75 deg = 1.309 rad
  reference_.position[2] = 1.32;
  // Move there in small steps, so the encoder-jump check does not fire first.
  telemetry::Finding v;
  controller::JointState s = state_;
  for (double q = 0.0; q <= 1.32 && v.ok(); q += 0.01) {
    s.position[2] = q;
    reference_.position[2] = q;
    v = supervisor_.check_reading(0.5, s, reference_);
  }
  EXPECT_FALSE(v.ok());
  EXPECT_EQ(v.reason, telemetry::Reason::PositionLimit);
  EXPECT_EQ(v.joint, 2);
  EXPECT_NEAR(v.limit, 1.3089969389957472, 1e-12);
}

// qarmctl recover: a joint a little outside may come back, never go further out. Its outer bound
// starts safety.overshoot_margin_rad (4 mrad) beyond where it stands and follows it in.
TEST_F(SupervisorChecks, ARecoveringJointMayComeBackInsideButNeverGoFurtherOut) {
  const double limit = 1.3089969389957472;
  controller::JointState s = state_;
  s.position[2] = limit + 0.02;
  EXPECT_EQ(supervisor_.check_start(s).reason, telemetry::Reason::PositionLimit) << "outside, without a recovery";
  s.position[2] = limit + 0.06;
  const telemetry::Finding far = supervisor_.begin_recovery(s, 0.05);
  EXPECT_EQ(far.reason, telemetry::Reason::RecoverTooFar);
  EXPECT_EQ(far.joint, 2);
  EXPECT_FALSE(supervisor_.recovering());
  s.position[2] = limit + 0.02;
  ASSERT_TRUE(supervisor_.begin_recovery(s, 0.05).ok());
  EXPECT_TRUE(supervisor_.recovering());
  ASSERT_TRUE(supervisor_.check_start(s).ok());
  s.position[2] = limit + 0.023;  // within 4 mrad further out: noise, the law's first cycles
  EXPECT_TRUE(supervisor_.check_reading(0.002, s, reference_).ok());
  for (double q = limit + 0.02; q >= limit + 0.005; q -= 0.001) {
    s.position[2] = q;
    ASSERT_TRUE(supervisor_.check_reading(0.004, s, reference_).ok()) << q;
  }
  // It came in to limit + 0.005: limit + 0.010 is further out than its bound now.
  s.position[2] = limit + 0.010;
  const telemetry::Finding out = supervisor_.check_reading(0.006, s, reference_);
  EXPECT_EQ(out.reason, telemetry::Reason::PositionLimit);
  EXPECT_NEAR(out.limit, limit + 0.005 + 0.004, 1e-9);
  // Back inside, the plain limit again; a joint that never was outside was held to it all along.
  supervisor_.end_recovery();
  s.position[2] = limit + 0.001;
  EXPECT_EQ(supervisor_.check_start(s).reason, telemetry::Reason::PositionLimit);
}

TEST_F(SupervisorChecks, RefusesVelocitiesAtTheHardLimit) {
  EXPECT_DOUBLE_EQ(supervisor_.hard_velocity_limit(1), 3.0);        // 1.2 c2
  EXPECT_DOUBLE_EQ(supervisor_.hard_velocity_limit(0), 1.2 * 1.5);  // 1.2 c2 on Q1 too
  controller::PerformanceSpec unbounded = config_.scenario.controller.ppc.performance;
  unbounded.joints[0].velocity_bound_rad_s = INFINITY;
  const Supervisor without_c2(settings_.safety, settings_.robot, unbounded, 0.002);
  EXPECT_DOUBLE_EQ(without_c2.hard_velocity_limit(0), 1.2 * M_PI / 2);  // c2 = inf: the rated speed
  state_.velocity[1] = 2.99;
  state_.position[1] = 0.006;
  EXPECT_TRUE(supervisor_.check_reading(0.5, state_, reference_).ok());
  state_.velocity[1] = -3.0;
  state_.position[1] = 0.0;
  const telemetry::Finding v = supervisor_.check_reading(0.5, state_, reference_);
  EXPECT_EQ(v.reason, telemetry::Reason::VelocityLimit);
  EXPECT_EQ(v.joint, 1);
}

TEST_F(SupervisorChecks, SeesAnEncoderJump) {
  state_.position[3] = 0.06;
  const telemetry::Finding v = supervisor_.check_reading(0.5, state_, reference_);
  EXPECT_EQ(v.reason, telemetry::Reason::EncoderJump);
  EXPECT_EQ(v.joint, 3);
}

TEST_F(SupervisorChecks, SeesAReadingThatStopsMovingWhileItsVelocitySaysItMoves) {
  state_.velocity[1] = 0.5;  // 1 mrad a cycle, yet the position stays put
  telemetry::Finding v;
  int cycles = 0;
  while (v.ok() && cycles < 100) {
    v = supervisor_.check_reading(0.5, state_, reference_);
    ++cycles;
  }
  EXPECT_EQ(v.reason, telemetry::Reason::FrozenSensor);
  EXPECT_EQ(cycles, 4);  // the first reading may repeat the start frame; then 3 x 1 mrad
  // Dithering inside one count, with a velocity that changes sign, is not frozen.
  ASSERT_TRUE(supervisor_.check_start(state_).ok());
  for (int k = 0; k < 1000; ++k) {
    state_.velocity[1] = k % 2 == 0 ? 0.5 : -0.5;
    ASSERT_TRUE(supervisor_.check_reading(0.5, state_, reference_).ok()) << k;
  }
  // Standing still with zero velocity is not frozen.
  state_.velocity.setZero();
  EXPECT_TRUE(supervisor_.check_start(state_).ok());
  for (int k = 0; k < 1000; ++k) ASSERT_TRUE(supervisor_.check_reading(0.5, state_, reference_).ok());
}

TEST_F(SupervisorChecks, UsesTheEnvelopeAsAFaultDetectorOnlyAfterThePresetTime) {
  reference_.position[1] = 0.05;  // lambda(1 s) = 0.031 rad; before T_p the law's barrier governs
  EXPECT_TRUE(supervisor_.check_reading(0.5, state_, reference_).ok());
  const telemetry::Finding v = supervisor_.check_reading(1.0, state_, reference_);
  EXPECT_EQ(v.reason, telemetry::Reason::EnvelopeExit);
  EXPECT_EQ(v.joint, 1);
  EXPECT_NEAR(v.value, 0.05, 1e-12);
  EXPECT_NEAR(v.limit, 0.195 * std::exp(-2.0) + 0.005, 1e-12);
}

TEST_F(SupervisorChecks, RefusesNonFiniteReadingsAndCommands) {
  state_.velocity[0] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(supervisor_.check_reading(0.5, state_, reference_).reason, telemetry::Reason::NonFiniteState);
  torque_[2] = std::nan("");
  EXPECT_EQ(supervisor_.check_command(torque_).reason, telemetry::Reason::NonFiniteCommand);
}

TEST_F(SupervisorChecks, ClampsTorqueToTheInstantaneousRating) {
  torque_ << 50.0, -50.0, 1.0, 0.0;
  EXPECT_TRUE(supervisor_.check_command(torque_).ok());
  EXPECT_DOUBLE_EQ(torque_[0], 10.6);
  EXPECT_DOUBLE_EQ(torque_[1], -21.2);
  EXPECT_DOUBLE_EQ(torque_[2], 1.0);
}

hal::ActuatorReadings quiet_motors() {
  hal::ActuatorReadings a;
  a.current_a.setZero(4);
  a.temperature_c.setConstant(4, 30.0);
  return a;
}

TEST_F(SupervisorChecks, AMotorAboveFiftyDegreesIsAFault) {
  hal::ActuatorReadings a = quiet_motors();
  EXPECT_TRUE(supervisor_.check_actuators(a).ok());
  a.temperature_c[3] = 50.0;
  EXPECT_TRUE(supervisor_.check_actuators(a).ok()) << "at the limit, not above it";
  a.temperature_c[3] = 50.2;
  const telemetry::Finding v = supervisor_.check_actuators(a);
  EXPECT_EQ(v.reason, telemetry::Reason::MotorOverTemperature);
  EXPECT_EQ(v.joint, 3);
  EXPECT_DOUBLE_EQ(v.limit, 50.0);
  a.temperature_c[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(supervisor_.check_actuators(a).reason, telemetry::Reason::NonFiniteState);
}

TEST_F(SupervisorChecks, AllowsTheInstantaneousCurrentForATenthOfASecondOnly) {
  // Q2's rating: 21.2 N m / 2.409 N m/A = 8.8 A; a current of either sign above it.
  hal::ActuatorReadings a = quiet_motors();
  int cycles = 0;
  telemetry::Finding v;
  while (v.ok() && cycles < 1000) {
    a.current_a[1] = cycles % 2 == 0 ? 9.0 : -9.0;
    v = supervisor_.check_actuators(a);
    ++cycles;
  }
  EXPECT_EQ(v.reason, telemetry::Reason::CurrentOverload);
  EXPECT_EQ(v.joint, 1);
  EXPECT_EQ(cycles, 51);  // 50 cycles are 0.1 s: the 51st is beyond it
  // Below the rating resets the allowance; at 8.7 A it never trips.
  for (int k = 0; k < 500; ++k) {
    a.current_a[1] = k % 40 == 0 ? 8.7 : 9.0;
    ASSERT_TRUE(supervisor_.check_actuators(a).ok()) << k;
  }
}

TEST_F(SupervisorChecks, AllowsTheInstantaneousRatingForATenthOfASecondOnly) {
  int cycles = 0;
  telemetry::Finding v;
  while (v.ok() && cycles < 1000) {
    torque_ << 0.0, 30.0, 0.0, 0.0;  // above Q2's instantaneous 21.2 N m
    v = supervisor_.check_command(torque_);
    EXPECT_DOUBLE_EQ(torque_[1], 21.2) << "never written above the rating";
    ++cycles;
  }
  EXPECT_EQ(v.reason, telemetry::Reason::TorqueOverload);
  EXPECT_EQ(v.joint, 1);
  EXPECT_EQ(cycles, 51);  // 50 cycles are 0.1 s: the 51st is beyond it
  // A cycle within the rating resets the allowance.
  for (int k = 0; k < 500; ++k) {
    torque_ << 0.0, k % 40 == 0 ? 1.0 : 30.0, 0.0, 0.0;
    ASSERT_TRUE(supervisor_.check_command(torque_).ok()) << k;
  }
}

TEST_F(SupervisorChecks, BetweenTheContinuousAndTheInstantaneousRatingTheHeatJudgesNotATimer) {
  // Twice Q2's continuous 5.3 N m for 10 s: the old 0.1 s rule faulted this after 51 cycles.
  for (int k = 0; k < 5000; ++k) {
    torque_ << 0.0, 10.6, 0.0, 0.0;
    ASSERT_TRUE(supervisor_.check_command(torque_).ok()) << k;
    ASSERT_DOUBLE_EQ(torque_[1], 10.6);
  }
}

TEST_F(SupervisorChecks, TheFirstReadingMayRepeatTheStartUpFrame) {
  state_.velocity[1] = 2.0;  // 4 mrad a cycle: two repeats would be frozen
  ASSERT_TRUE(supervisor_.check_start(state_).ok());
  EXPECT_TRUE(supervisor_.check_reading(0.0, state_, reference_).ok());
  EXPECT_EQ(supervisor_.check_reading(0.002, state_, reference_).reason, telemetry::Reason::FrozenSensor);
}

TEST_F(SupervisorChecks, AtStartRequiresVelocityBelowC2) {
  state_.velocity[2] = 2.5;
  EXPECT_EQ(supervisor_.check_start(state_).reason, telemetry::Reason::StartVelocity);
}

}  // namespace
}  // namespace qarm::daemon::loop
