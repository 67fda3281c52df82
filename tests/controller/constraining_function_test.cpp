#include "qarm/controller/constraining_function.hpp"

#include <gtest/gtest.h>

#include <random>

namespace qarm::controller {
namespace {

TEST(ConstrainingFunction, IsOneAtZero) { EXPECT_DOUBLE_EQ(constraining_function(0.0), 1.0); }

TEST(ConstrainingFunction, IsZeroOnAndOutsideTheBoundary) {
  for (double s : {-1.0, 1.0, -1.5, 1.5, -100.0, 100.0}) {
    EXPECT_EQ(constraining_function(s), 0.0) << "s = " << s;
    EXPECT_EQ(constraining_function_slope(s), 0.0) << "s = " << s;
  }
}

TEST(ConstrainingFunction, ApproachesZeroContinuouslyAtTheBoundary) {
  EXPECT_LT(constraining_function(1.0 - 1e-4), 1e-10);
  EXPECT_LT(constraining_function(-1.0 + 1e-4), 1e-10);
}

TEST(ConstrainingFunction, IsContinuousAcrossZero) {
  EXPECT_NEAR(constraining_function(-1e-9), constraining_function(1e-9), 1e-12);
  EXPECT_NEAR(constraining_function_slope(-1e-9), constraining_function_slope(1e-9), 1e-7);
}

TEST(ConstrainingFunction, StaysWithinZeroAndOneInside) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> s_dist(-0.999999, 0.999999);
  for (int k = 0; k < 10000; ++k) {
    const double s = s_dist(rng);
    const double g = constraining_function(s);
    EXPECT_GT(g, 0.0) << s;
    EXPECT_LE(g, 1.0) << s;
  }
}

TEST(ConstrainingFunction, MatchesEquationEightOnBothSides) {
  const double s = 0.4;
  const double cubic = std::pow(1.0 - s * s, 3);
  EXPECT_DOUBLE_EQ(constraining_function(s), cubic * std::exp(-0.5 * std::pow(s, 5)));
  EXPECT_DOUBLE_EQ(constraining_function(-s), cubic * std::exp(0.5 * std::pow(-s, 5)));
}

TEST(ConstrainingFunction, SlopeMatchesCentralDifference) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> s_dist(-0.995, 0.995);
  const double h = 1e-6;
  for (int k = 0; k < 5000; ++k) {
    const double s = s_dist(rng);
    if (std::abs(s) < 2 * h) continue;  // the branch switch at 0 is not differentiated across
    const double numeric = (constraining_function(s + h) - constraining_function(s - h)) / (2 * h);
    EXPECT_NEAR(constraining_function_slope(s), numeric, 1e-6) << "s = " << s;
  }
}

}  // namespace
}  // namespace qarm::controller
