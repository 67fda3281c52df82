// What daemon/setup gives the loop: its settings from a validated configuration, with the one
// period everyone runs at.

#include <gtest/gtest.h>

#include "daemon_test_support.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"

namespace qarm::daemon::setup {
namespace {

TEST(LoopSetup, TheLawTheEstimatorAndTheStreamRunAtTheLoopsOnePeriod) {
  config::DaemonConfig c = test::daemon_config(1.0);
  c.scenario.period_ns = 1'000'000;  // 1 kHz, as `loop.rate_hz: 1000` says
  c.commands.stream_timeout_s = 0.25;
  const LoopParts parts = loop_parts(c);
  const loop::LoopSettings& s = parts.settings;
  EXPECT_EQ(s.period_ns, 1'000'000);
  EXPECT_DOUBLE_EQ(s.period_s(), 0.001);
  EXPECT_DOUBLE_EQ(s.law.control_period_s, 0.001) << "the law's period is the loop's";
  EXPECT_DOUBLE_EQ(s.velocity_estimator.period_s, 0.001);
  EXPECT_DOUBLE_EQ(s.stream.period_s, 0.001);
  EXPECT_DOUBLE_EQ(s.stream.timeout_s, 0.25);
  EXPECT_DOUBLE_EQ(s.duration_s, 1.0);
  EXPECT_EQ(s.telemetry_decimation, c.scenario.telemetry_decimation);
  ASSERT_TRUE(parts.law);
  ASSERT_TRUE(parts.nominal);
  // The stream is held to the goal ranges, and the supervisor to the limits less the margin.
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(s.stream.position_max[i], config::goal_range(c, i).max_rad);
    EXPECT_DOUBLE_EQ(s.stream.position_min[i], config::goal_range(c, i).min_rad);
  }
  EXPECT_DOUBLE_EQ(s.safety.position_margin_rad, c.safety.position_margin_rad);
  EXPECT_DOUBLE_EQ(s.safety.stop.decelerate_s, c.safety.stop.decelerate_s);
  EXPECT_EQ(s.overruns.action, loop::OverrunAction::Fault);
  c.loop.overruns.action = config::OverrunAction::Count;
  EXPECT_EQ(loop_settings(c).overruns.action, loop::OverrunAction::Count);
}

}  // namespace
}  // namespace qarm::daemon::setup
