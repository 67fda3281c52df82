#include "qarm/controller/ppc_terms.hpp"

#include <gtest/gtest.h>

#include "qarm/controller/performance_envelope.hpp"

namespace qarm::controller {
namespace {

// A smooth closed-loop-like motion: x_1(t), x_2 = xdot_1, x_d(t), with |e| <= 0.01 rad,
// inside the envelope (lambda >= 0.034 rad on [0, 0.95] s).
struct Motion {
  static double x1(double t) { return 0.2 * std::sin(t) + 0.01 * std::sin(3 * t); }
  static double x2(double t) { return 0.2 * std::cos(t) + 0.03 * std::cos(3 * t); }
  static double xd(double t) { return 0.2 * std::sin(t); }
  static double xd_dot(double t) { return 0.2 * std::cos(t); }
};

const EnvelopeParameters kEnvelope{0.2, 0.005, 2.0};
constexpr double kHu = 3.0;
constexpr double kTp = 1.0;

PositionTerms<double> position_at(double t) {
  const TimeSample lambda = performance_envelope(kEnvelope, t);
  const TimeSample h1 = position_shape_parameter(kHu, t, kTp);
  return position_terms<double>(Motion::xd(t) - Motion::x1(t), h1.value, h1.first, lambda.value, lambda.first,
                                Motion::xd_dot(t));
}

TEST(PpcTerms, PsiOneEvolvesAsEquationSeventeen) {
  // (17) psidot_1 = -Omega_1 G_2 psi_2 + beta_1, with G_2 psi_2 = x_2.
  const double h = 1e-6;
  for (double t = 0.05; t < 0.95; t += 0.09) {
    const auto p = position_at(t);
    ASSERT_GT(p.g1, 0.0);
    const double numeric = (position_at(t + h).psi1 - position_at(t - h).psi1) / (2 * h);
    EXPECT_NEAR(numeric, -p.omega1 * Motion::x2(t) + p.beta1, 1e-6 * (1 + std::abs(numeric))) << t;
  }
}

TEST(PpcTerms, OmegaTwoIsTheSlopeOfPsiTwo) {
  const double h = 1e-7;
  for (double x2 = -2.3; x2 < 2.3; x2 += 0.37) {
    const auto v = velocity_terms<double>(x2, 1.5, 2.5);
    const double numeric =
        (velocity_terms<double>(x2 + h, 1.5, 2.5).psi2 - velocity_terms<double>(x2 - h, 1.5, 2.5).psi2) / (2 * h);
    EXPECT_NEAR(v.omega2, numeric, 1e-6) << x2;
    EXPECT_EQ(v.beta2, 0.0);
  }
}

TEST(PpcTerms, InfiniteVelocityBoundRemovesTheConstraint) {
  const auto v = velocity_terms<double>(1e3, 1.0, std::numeric_limits<double>::infinity());
  EXPECT_EQ(v.g2, 1.0);
  EXPECT_EQ(v.omega2, 1.0);
  EXPECT_EQ(v.psi2, 1e3);
  EXPECT_EQ(v.beta2, 0.0);
}

TEST(PpcTerms, VirtualControlMakesZOneDecayAtRateKOne) {
  // (22): with z_2 = 0, zdot_1 = -Omega_1 G_2 alpha_1 + beta_1 = -K_1 z_1.
  const double k1 = 11.0;
  const auto p = position_at(0.4);
  const auto v = velocity_terms<double>(0.7, 1.5, 2.5);
  const double alpha1 = virtual_control(p, v, k1);
  EXPECT_NEAR(-p.omega1 * v.g2 * alpha1 + p.beta1, -k1 * p.psi1, 1e-12);
}

TEST(PpcTerms, PositionTermsReduceToTheErrorAtZero) {
  const auto p = position_terms<double>(0.0, 3.0, -1.0, 0.2, -0.4, 0.5);
  EXPECT_EQ(p.g1, 1.0);
  EXPECT_EQ(p.psi1, 0.0);
  EXPECT_EQ(p.omega1, 1.0);
  EXPECT_EQ(p.beta1, 0.5);  // omega_1 xdot_d
}

}  // namespace
}  // namespace qarm::controller
