#include "qarm/controller/constraining_function.hpp"
#include "randomizer.hpp"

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
  test::Randomizer random(7, 10000);
  for (long k = 0; k < random.count(); ++k) {
    const double s = random.uniform(-0.999999, 0.999999);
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
  test::Randomizer random(42, 5000);
  const double h = 1e-6;
  for (long k = 0; k < random.count(); ++k) {
    const double s = random.uniform(-0.995, 0.995);
    if (std::abs(s) < 2 * h) continue;  // the branch switch at 0 is not differentiated across
    const double numeric = (constraining_function(s + h) - constraining_function(s - h)) / (2 * h);
    EXPECT_NEAR(constraining_function_slope(s), numeric, 1e-6) << "s = " << s;
  }
}

}  // namespace
}  // namespace qarm::controller
