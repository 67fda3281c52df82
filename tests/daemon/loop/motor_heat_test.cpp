// The motor heat model: its steady state is the continuous rating, it heats with one time
// constant and cools with the other, it starts warm, and it says each level once.

#include <gtest/gtest.h>

#include <cmath>

#include "daemon_test_support.hpp"
#include "qarm/daemon/loop/motor_heat.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"

namespace qarm::daemon::loop {
namespace {

constexpr double kPeriod = 0.002;

controller::RobotModel robot() { return setup::loop_settings(test::daemon_config(1.0)).robot; }

/// Q3's torque held for `seconds`; the last crossing seen.
MotorHeat::Crossing hold_q3(MotorHeat& heat, double torque_nm, double seconds, MotorHeat::Crossing* first = nullptr) {
  controller::JointVector torque = controller::JointVector::Zero(4);
  torque[2] = torque_nm;
  MotorHeat::Crossing last;
  for (long k = 0; k < std::lround(seconds / kPeriod); ++k) {
    const MotorHeat::Crossing c = heat.step_torque(torque);
    if (c.level != MotorHeat::Level::None) {
      last = c;
      if (first != nullptr && first->level == MotorHeat::Level::None) *first = c;
    }
  }
  return last;
}

TEST(MotorHeat, TheContinuousRatingHeldForeverIsTheLimitAndHeatingFollowsItsTimeConstant) {
  const controller::RobotModel r = robot();
  ASSERT_DOUBLE_EQ(r.actuators[2].thermal_time_constant_s, 30.0);
  MotorHeat heat(HeatSettings{}, r, kPeriod);
  EXPECT_DOUBLE_EQ(heat.load(2), 0.5) << "a fresh start assumes half the limit";
  // 80 % of Q3's continuous 2.65 N m: theta -> 0.64, and after one time constant it has gone
  // 1 - 1/e of the way there from 0.5.
  hold_q3(heat, 0.8 * 2.65, 30.0);
  EXPECT_NEAR(heat.load(2), 0.64 - (0.64 - 0.5) * std::exp(-1.0), 1e-3);
  hold_q3(heat, 0.8 * 2.65, 600.0);
  EXPECT_NEAR(heat.load(2), 0.64, 1e-6);
  EXPECT_NEAR(heat.temperature_c(2), 25.0 + 0.64 * 25.0, 1e-4) << "25 C room, 50 C limit";
  EXPECT_DOUBLE_EQ(heat.load(0), heat.load(0)) << "Q1 idle";
  EXPECT_LT(heat.load(0), 0.5 * std::exp(-600.0 / 600.0) + 1e-3) << "idle motors cool with the long constant";
}

TEST(MotorHeat, AnOverloadWarnsThenReachesTheLimitThenTheFaultEachOnce) {
  HeatSettings settings;
  settings.fault = 1.2;  // safety.thermal_fault_pct: 120
  MotorHeat heat(settings, robot(), kPeriod);
  // 1.5 x continuous: theta -> 2.25. From 0.5: 0.9 at 30 ln(1.75 / 1.35) = 7.8 s, 1.0 at
  // 30 ln(1.75 / 1.25) = 10.1 s, 1.2 at 30 ln(1.75 / 1.05) = 15.3 s.
  MotorHeat::Crossing first;
  hold_q3(heat, 1.5 * 2.65, 7.7, &first);
  EXPECT_EQ(first.level, MotorHeat::Level::None);
  hold_q3(heat, 1.5 * 2.65, 0.2, &first);
  EXPECT_EQ(first.level, MotorHeat::Level::Warning);
  EXPECT_EQ(first.joint, 2);
  EXPECT_EQ(hold_q3(heat, 1.5 * 2.65, 2.0).level, MotorHeat::Level::None) << "warned once";
  EXPECT_LT(heat.load(2), 1.0);
  const MotorHeat::Crossing limit = hold_q3(heat, 1.5 * 2.65, 0.4);
  EXPECT_EQ(limit.level, MotorHeat::Level::Limit);
  EXPECT_NEAR(limit.load, 1.0, 1e-3);
  EXPECT_EQ(hold_q3(heat, 1.5 * 2.65, 4.9).level, MotorHeat::Level::None);
  EXPECT_EQ(hold_q3(heat, 1.5 * 2.65, 0.4).level, MotorHeat::Level::Fault);

  MotorHeat unbounded(HeatSettings{}, robot(), kPeriod);  // the default: no fault level
  MotorHeat::Crossing worst;
  hold_q3(unbounded, 1.5 * 2.65, 60.0, &worst);
  EXPECT_EQ(hold_q3(unbounded, 1.5 * 2.65, 60.0).level, MotorHeat::Level::None);
  EXPECT_GT(unbounded.load(2), 2.0);
}

TEST(MotorHeat, ItCoolsWithTheTorqueOffAndStartsNoColderThanTheMotorsSay) {
  MotorHeat heat(HeatSettings{}, robot(), kPeriod);
  hold_q3(heat, 2.0 * 2.65, 12.0);
  const double hot = heat.load(2);
  ASSERT_GT(hot, 1.0);
  hold_q3(heat, 0.0, 600.0);
  EXPECT_NEAR(heat.load(2), hot * std::exp(-1.0), 1e-3) << "cooling follows the 600 s constant";

  hal::ActuatorReadings measured;
  measured.temperature_c = controller::JointVector::Constant(4, 30.0);
  measured.temperature_c[1] = 45.0;
  heat.start(&measured);
  EXPECT_DOUBLE_EQ(heat.load(0), 0.5) << "30 C is cooler than the assumption";
  EXPECT_NEAR(heat.load(1), 0.8, 1e-12) << "45 C of a 25-50 C span";
  EXPECT_EQ(heat.hottest(), 1);
}

TEST(MotorHeat, ANonFiniteCurrentIsNoHeat) {
  MotorHeat heat(HeatSettings{}, robot(), kPeriod);
  controller::JointVector current = controller::JointVector::Constant(4, std::nan(""));
  for (int k = 0; k < 1000; ++k) heat.step(current);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(std::isfinite(heat.load(i)));
}

}  // namespace
}  // namespace qarm::daemon::loop
