#include "qarm/controller/velocity_estimator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace qarm::controller {
namespace {

JointState at(double q) {
  JointState s;
  s.position = JointVector::Constant(1, q);
  s.velocity = JointVector::Constant(1, 99.0);  // what a channel would say; must be replaced
  return s;
}

TEST(VelocityEstimator, ChannelLeavesTheReportedVelocity) {
  VelocityEstimator e({VelocityEstimatorKind::Channel, 0.002, 0, 100, 1}, 1);
  JointState s = at(0.3);
  e.update(s);
  EXPECT_EQ(s.velocity[0], 99.0);
}

TEST(VelocityEstimator, DifferenceIsExactOnARamp) {
  VelocityEstimator e({VelocityEstimatorKind::Difference, 0.002, 0, 100, 1}, 1);
  e.reset(JointVector::Constant(1, 0.0));
  for (int k = 1; k <= 10; ++k) {
    JointState s = at(0.5 * 0.002 * k);
    e.update(s);
    EXPECT_NEAR(s.velocity[0], 0.5, 1e-12);
  }
}

TEST(VelocityEstimator, TrackingObserverConvergesOnARampWithoutOffset) {
  VelocityEstimator e({VelocityEstimatorKind::TrackingObserver, 0.002, 0, 200, 1}, 1);
  e.reset(JointVector::Constant(1, 0.0));
  JointState s;
  for (int k = 1; k <= 500; ++k) {
    s = at(0.8 * 0.002 * k);
    e.update(s);
  }
  EXPECT_NEAR(s.velocity[0], 0.8, 1e-6);
}

TEST(VelocityEstimator, TrackingObserverSmoothsQuantisation) {
  // 4096-count encoder, true velocity 0.3 rad/s: the raw difference jumps by whole counts per
  // period (0.77 rad/s), the observer stays near the truth.
  const double count = 2 * std::numbers::pi / 4096;
  VelocityEstimator observer({VelocityEstimatorKind::TrackingObserver, 0.002, 0, 200, 1}, 1);
  VelocityEstimator raw({VelocityEstimatorKind::Difference, 0.002, 0, 100, 1}, 1);
  observer.reset(JointVector::Constant(1, 0.0));
  raw.reset(JointVector::Constant(1, 0.0));
  double worst_observer = 0, worst_raw = 0;
  for (int k = 1; k <= 2000; ++k) {
    const double q = std::round(0.3 * 0.002 * k / count) * count;
    JointState a = at(q), b = at(q);
    observer.update(a);
    raw.update(b);
    if (k > 200) {
      worst_observer = std::max(worst_observer, std::abs(a.velocity[0] - 0.3));
      worst_raw = std::max(worst_raw, std::abs(b.velocity[0] - 0.3));
    }
  }
  EXPECT_GT(worst_raw, 0.3);
  EXPECT_LT(worst_observer, 0.5 * worst_raw);
}

}  // namespace
}  // namespace qarm::controller
