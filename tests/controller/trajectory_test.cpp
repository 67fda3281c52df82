#include "qarm/controller/trajectory.hpp"

#include <gtest/gtest.h>

#include <numbers>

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

}  // namespace
}  // namespace qarm::controller
