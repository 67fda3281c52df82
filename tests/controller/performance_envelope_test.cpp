#include "qarm/controller/performance_envelope.hpp"

#include <gtest/gtest.h>

namespace qarm::controller {
namespace {

constexpr double kTp = 1.0;

TEST(TimeAdjustment, FallsMonotonicallyFromOneToZeroOnThePresetTime) {
  EXPECT_DOUBLE_EQ(time_adjustment(0.0, kTp).value, 1.0);
  EXPECT_NEAR(time_adjustment(kTp, kTp).value, 0.0, 1e-15);
  double previous = 1.0;
  for (int k = 1; k <= 1000; ++k) {
    const double mu = time_adjustment(kTp * k / 1000.0, kTp).value;
    EXPECT_LE(mu, previous) << "t = " << kTp * k / 1000.0;
    previous = mu;
  }
}

TEST(TimeAdjustment, IsZeroAfterThePresetTime) {
  for (double t : {1.0001, 2.0, 100.0}) {
    const TimeSample mu = time_adjustment(t, kTp);
    EXPECT_EQ(mu.value, 0.0);
    EXPECT_EQ(mu.first, 0.0);
    EXPECT_EQ(mu.second, 0.0);
  }
}

TEST(TimeAdjustment, DerivativesMatchCentralDifferences) {
  const double h = 1e-6;
  for (double t = 0.01; t < kTp - 0.01; t += 0.0497) {
    const double numeric_first = (time_adjustment(t + h, kTp).value - time_adjustment(t - h, kTp).value) / (2 * h);
    const double numeric_second = (time_adjustment(t + h, kTp).first - time_adjustment(t - h, kTp).first) / (2 * h);
    EXPECT_NEAR(time_adjustment(t, kTp).first, numeric_first, 1e-7) << t;
    EXPECT_NEAR(time_adjustment(t, kTp).second, numeric_second, 1e-6) << t;
  }
}

TEST(PositionShapeParameter, StartsAtHuAndEndsAtOne) {
  EXPECT_DOUBLE_EQ(position_shape_parameter(3.0, 0.0, kTp).value, 3.0);
  EXPECT_NEAR(position_shape_parameter(3.0, kTp, kTp).value, 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(position_shape_parameter(3.0, 5.0, kTp).value, 1.0);
  EXPECT_DOUBLE_EQ(position_shape_parameter(3.0, 0.5, kTp).first, 2.0 * time_adjustment(0.5, kTp).first);
}

TEST(PerformanceEnvelope, StartsAtLambdaZeroAndDecaysToLambdaInfinity) {
  const EnvelopeParameters p{0.2, 0.005, 2.0};
  EXPECT_DOUBLE_EQ(performance_envelope(p, 0.0).value, 0.2);
  EXPECT_NEAR(performance_envelope(p, 60.0).value, 0.005, 1e-12);
  EXPECT_DOUBLE_EQ(performance_envelope(p, 0.0).first, -2.0 * 0.195);
  const double h = 1e-6;
  for (double t : {0.0, 0.3, 1.0, 4.0}) {
    const double numeric = (performance_envelope(p, t + h).first - performance_envelope(p, t - h).first) / (2 * h);
    EXPECT_NEAR(performance_envelope(p, t).second, numeric, 1e-6) << t;
  }
}

}  // namespace
}  // namespace qarm::controller
