#include "qarm/controller/trajectory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace qarm::controller {
namespace {

TEST(Trajectory, PaperExperimentSignalMatchesItsFormula) {
  const std::vector<JointTrajectory> joints{JointTrajectory::paper_experiment()};
  ReferenceSample r;
  for (double t : {0.0, 1.3, 7.5, 29.9, 59.0}) {
    evaluate_trajectory(joints, t, r);
    EXPECT_NEAR(r.position[0], 0.5 * std::sin(2 * std::numbers::pi * t / 15) - 0.25 * (1 - t / 30), 1e-13) << t;
  }
}

TEST(Trajectory, DerivativesMatchCentralDifferences) {
  JointTrajectory sine;
  sine.kind = TrajectoryKind::Sinusoid;
  sine.amplitude_rad = 0.5;
  sine.period_s = 7.5;
  sine.phase_rad = 0.3;
  sine.offset_rad = -0.1;
  sine.slope_rad_s = 0.01;
  JointTrajectory constant;
  constant.offset_rad = 0.25;
  const std::vector<JointTrajectory> joints{sine, constant, JointTrajectory::paper_experiment()};
  ReferenceSample r, plus, minus;
  const double h = 1e-6;
  for (double t = 0.0; t < 20.0; t += 0.731) {
    evaluate_trajectory(joints, t, r);
    evaluate_trajectory(joints, t + h, plus);
    evaluate_trajectory(joints, t - h, minus);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(r.velocity[i], (plus.position[i] - minus.position[i]) / (2 * h), 1e-8);
      EXPECT_NEAR(r.acceleration[i], (plus.velocity[i] - minus.velocity[i]) / (2 * h), 1e-7);
    }
  }
  EXPECT_DOUBLE_EQ(r.position[1], 0.25);
  EXPECT_DOUBLE_EQ(r.velocity[1], 0.0);
}

// Waypoints: through every point, at rest at both ends, with position, velocity and acceleration
// continuous at every interior point, and at rest where a joint turns.
TEST(Trajectory, WaypointsPassThroughTheirPointsWithContinuousVelocityAndAcceleration) {
  const std::vector<double> times{0.0, 1.0, 2.5, 3.0, 5.0};
  const std::vector<std::vector<double>> points{{0.0, 0.3}, {0.4, 0.2}, {0.8, -0.1}, {0.5, -0.2}, {0.5, 0.0}};
  const std::vector<JointTrajectory> joints = waypoint_trajectory(times, points);
  ASSERT_EQ(joints.size(), 2u);
  ReferenceSample r, before, after;
  for (std::size_t k = 0; k < times.size(); ++k) {
    evaluate_trajectory(joints, times[k], r);
    for (int i = 0; i < 2; ++i) EXPECT_NEAR(r.position[i], points[k][static_cast<std::size_t>(i)], 1e-12) << k;
    const double eps = 1e-9;
    evaluate_trajectory(joints, times[k] - eps, before);
    evaluate_trajectory(joints, times[k] + eps, after);
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(before.position[i], after.position[i], 1e-8) << k;
      EXPECT_NEAR(before.velocity[i], after.velocity[i], 1e-7) << k;
      EXPECT_NEAR(before.acceleration[i], after.acceleration[i], 1e-6) << k;
    }
  }
  for (double t : {-1.0, 0.0, 5.0, 9.0}) {
    evaluate_trajectory(joints, t, r);
    EXPECT_EQ(r.velocity[0], 0.0) << t;
    EXPECT_EQ(r.acceleration[1], 0.0) << t;
  }
  evaluate_trajectory(joints, 9.0, r);
  EXPECT_EQ(r.position[0], 0.5);
  // Joint 1 turns at t = 2.5 (up, then down) and joint 2 at t = 3 (down, then up).
  evaluate_trajectory(joints, 2.5, r);
  EXPECT_NEAR(r.velocity[0], 0.0, 1e-12);
  evaluate_trajectory(joints, 3.0, r);
  EXPECT_NEAR(r.velocity[1], 0.0, 1e-12);
  // Between t = 0 and 1 joint 1 rises, then keeps rising: the velocity at t = 1 is the
  // weighted harmonic mean of the slopes 0.4 (over 1 s) and 0.4 / 1.5 (over 1.5 s).
  evaluate_trajectory(joints, 1.0, r);
  EXPECT_NEAR(r.velocity[0], 3.0 * 2.5 / ((2.0 * 1.5 + 1.0) / 0.4 + (1.5 + 2.0) / (0.4 / 1.5)), 1e-12);
  EXPECT_DOUBLE_EQ(trajectory_end(joints), 5.0);
  // The derivatives are the position's, inside the segments too.
  const double h = 1e-6;
  for (double t = 0.05; t < 5.0; t += 0.173) {
    evaluate_trajectory(joints, t, r);
    evaluate_trajectory(joints, t + h, after);
    evaluate_trajectory(joints, t - h, before);
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(r.velocity[i], (after.position[i] - before.position[i]) / (2 * h), 1e-7) << t;
      EXPECT_NEAR(r.acceleration[i], (after.velocity[i] - before.velocity[i]) / (2 * h), 1e-6) << t;
    }
  }
  EXPECT_GE(peak_velocity(joints[0]), 0.4);
}

TEST(Trajectory, WaypointsRefuseTooFewPointsUnequalRowsAndTimesThatDoNotIncrease) {
  EXPECT_THROW((void)waypoint_trajectory({0.0}, {{0.0}}), std::invalid_argument);
  EXPECT_THROW((void)waypoint_trajectory({0.0, 1.0}, {{0.0, 1.0}, {0.0}}), std::invalid_argument);
  EXPECT_THROW((void)waypoint_trajectory({0.0, 1.0, 1.0}, {{0.0}, {1.0}, {2.0}}), std::invalid_argument);
  EXPECT_THROW((void)joint_move({0.0}, {1.0}, 0.0), std::invalid_argument);
  EXPECT_THROW((void)joint_move({0.0}, {1.0}, std::numeric_limits<double>::infinity()), std::invalid_argument);
}

// A move is minimum-jerk on every joint, all arriving together: peak speed 1.875 D / T, peak
// acceleration (10 / sqrt 3) D / T^2, at rest at both ends.
TEST(Trajectory, AMoveIsMinimumJerkAndTimeSynchronised) {
  const std::vector<double> from{0.1, -0.2, 0.0};
  const std::vector<double> to{0.9, 0.2, 0.0};
  const double T = 2.0;
  const std::vector<JointTrajectory> move = joint_move(from, to, T);
  ReferenceSample r;
  std::array<double, 3> peak_v{}, peak_a{};
  for (int k = 0; k <= 20000; ++k) {
    const double t = T * k / 20000.0;
    evaluate_trajectory(move, t, r);
    for (int i = 0; i < 3; ++i) {
      peak_v[static_cast<std::size_t>(i)] = std::max(peak_v[static_cast<std::size_t>(i)], std::abs(r.velocity[i]));
      peak_a[static_cast<std::size_t>(i)] = std::max(peak_a[static_cast<std::size_t>(i)], std::abs(r.acceleration[i]));
    }
  }
  for (std::size_t i = 0; i < 3; ++i) {
    const double d = std::abs(to[i] - from[i]);
    EXPECT_NEAR(peak_v[i], kMinimumJerkPeakSpeed * d / T, 1e-6) << i;
    EXPECT_NEAR(peak_a[i], kMinimumJerkPeakAcceleration * d / (T * T), 1e-5) << i;
  }
  evaluate_trajectory(move, T / 2, r);
  EXPECT_NEAR(r.position[0], 0.5, 1e-12);  // half way at half time, every joint
  EXPECT_NEAR(r.position[1], 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(trajectory_end(move), T);
}

// The shortest move keeps every joint within its speed and acceleration, and the joint named
// is the one at its limit.
TEST(Trajectory, TheShortestMoveMeetsOneLimitExactlyAndKeepsTheOthers) {
  const MoveLimits limits{{1.0, 0.5, 1.0}, {1.0, 1.0, 0.2}};
  const std::vector<double> from{0.0, 0.0, 0.0};
  const std::vector<double> to{0.5, 1.2, 0.3};
  const MoveDuration d = shortest_move(from, to, limits);
  // Joint 2 by speed: 1.875 x 1.2 / 0.5 = 4.5 s; joint 3 by acceleration: sqrt(5.77 x 0.3 / 0.2) = 2.94 s.
  EXPECT_EQ(d.joint, 1);
  EXPECT_NEAR(d.duration_s, 4.5, 1e-12);
  const std::vector<JointTrajectory> move = joint_move(from, to, d.duration_s);
  ReferenceSample r;
  for (int k = 0; k <= 4000; ++k) {
    evaluate_trajectory(move, d.duration_s * k / 4000.0, r);
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(std::abs(r.velocity[i]), limits.speed_rad_s[static_cast<std::size_t>(i)] + 1e-9);
      EXPECT_LE(std::abs(r.acceleration[i]), limits.acceleration_rad_s2[static_cast<std::size_t>(i)] + 1e-9);
    }
  }
  EXPECT_EQ(shortest_move(from, from, limits).joint, -1);
  EXPECT_EQ(shortest_move(from, from, limits).duration_s, 0.0);
  // A sinusoid never ends; constants alone never end either.
  JointTrajectory sine;
  sine.kind = TrajectoryKind::Sinusoid;
  EXPECT_EQ(trajectory_end({sine, move[0]}), std::numeric_limits<double>::infinity());
  EXPECT_EQ(trajectory_end({JointTrajectory{}}), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace qarm::controller
