#pragma once
// The per-joint pieces of the law, one function per equation, templated on the scalar so the
// controller can also evaluate them on dual numbers (exact time derivatives). All maps of the
// paper are diagonal, so each piece is a scalar function of one joint's quantities.

#include <algorithm>
#include <cmath>

#include "qarm/controller/constraining_function.hpp"

namespace qarm::controller {

/// The position-side transformation of one joint: (10), (11), (15), (16).
template <typename Scalar>
struct PositionTerms {
  Scalar g1, gp1, psi1, omega1, beta1;
};

/// The velocity-side transformation of one joint: (10), (11), (15), (16).
template <typename Scalar>
struct VelocityTerms {
  Scalar g2, gp2, psi2, omega2, beta2;
};

/// Position terms from the error e = x_d - x_1 [rad], h_1 and its rate, lambda [rad] and its
/// rate, and xdot_d [rad/s]. Callers check g1 > 0 before using psi1, omega1, beta1.
template <typename Scalar>
PositionTerms<Scalar> position_terms(const Scalar& e, const Scalar& h1, const Scalar& h1_dot, const Scalar& lambda,
                                     const Scalar& lambda_dot, const Scalar& xd_dot) {
  PositionTerms<Scalar> t;
  const Scalar s = e / (h1 * lambda);
  t.g1 = constraining_function(s);         // (11) g_1 = g(e, h_1, lambda)
  t.gp1 = constraining_function_slope(s);  // (16)
  t.psi1 = e / t.g1;                       // (10)
  const Scalar g1_sq = t.g1 * t.g1;
  // (15) omega_1 = 1/g_1 - g_p1 e / (h_1 lambda g_1^2)
  t.omega1 = 1.0 / t.g1 - t.gp1 * e / (h1 * lambda * g1_sq);
  // (15) beta_1 = g_p1 hdot_1 e^2 / (lambda h_1^2 g_1^2) + g_p1 lambdadot e^2 / (h_1 lambda^2 g_1^2)
  //             + omega_1 xdot_d
  t.beta1 = t.gp1 * h1_dot * e * e / (lambda * h1 * h1 * g1_sq) +
            t.gp1 * lambda_dot * e * e / (h1 * lambda * lambda * g1_sq) + t.omega1 * xd_dot;
  return t;
}

/// Velocity terms from x_2 [rad/s] with constant h_2 and c_2 [rad/s] (so hdot_2 = cdot_2 = 0
/// and beta_2 = 0). A non-finite c_2 removes the constraint: g_2 = 1, omega_2 = 1.
template <typename Scalar>
VelocityTerms<Scalar> velocity_terms(const Scalar& x2, double h2, double c2) {
  VelocityTerms<Scalar> t;
  if (!std::isfinite(c2)) {
    t.g2 = Scalar(1.0);
    t.gp2 = Scalar(0.0);
    t.psi2 = x2;
    t.omega2 = Scalar(1.0);
    t.beta2 = Scalar(0.0);
    return t;
  }
  const Scalar s = x2 / (h2 * c2);
  t.g2 = constraining_function(s);         // (11) g_2 = g(x_2, h_2, c_2)
  t.gp2 = constraining_function_slope(s);  // (16)
  t.psi2 = x2 / t.g2;                      // (10)
  const Scalar g2_sq = t.g2 * t.g2;
  // (15) omega_2 = 1/g_2 - g_p2 x_2 / (h_2 c_2 g_2^2)
  t.omega2 = 1.0 / t.g2 - t.gp2 * x2 / (h2 * c2 * g2_sq);
  // (15) beta_2 = g_p2 hdot_2 x_2^2 / (c_2 h_2^2 g_2^2) + g_p2 cdot_2 x_2^2 / (h_2 c_2^2 g_2^2),
  // zero for the constant h_2 and c_2 this implementation takes from the gain file.
  constexpr double h2_dot = 0.0;
  constexpr double c2_dot = 0.0;
  t.beta2 = t.gp2 * h2_dot * x2 * x2 / (c2 * h2 * h2 * g2_sq) + t.gp2 * c2_dot * x2 * x2 / (h2 * c2 * c2 * g2_sq);
  return t;
}

/// The x_2 [rad/s] whose psi_2 = x_2 / g(x_2 / (h_2 c_2)) is `psi2`: the inverse of (10),
/// always strictly inside (-h_2 c_2, h_2 c_2). psi_2 is strictly increasing in x_2, so a
/// safeguarded Newton iteration on u = x_2 / (h_2 c_2) converges; at most 60 steps, no heap.
inline double inverse_velocity_transform(double psi2, double h2, double c2) noexcept {
  if (!std::isfinite(c2)) return psi2;
  const double bound = h2 * c2;
  const double target = psi2 / bound;  // u / g(u) = target
  double lo = -1.0;
  double hi = 1.0;
  double u = std::clamp(target, -0.5, 0.5);
  for (int k = 0; k < 60; ++k) {
    const double g = constraining_function(u);
    const double residual = u / g - target;
    if (residual > 0.0)
      hi = u;
    else
      lo = u;
    // d(u/g)/du = (g - u g') / g^2
    const double slope = (g - u * constraining_function_slope(u)) / (g * g);
    double next = u - residual / slope;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - u) < 1e-15) return next * bound;
    u = next;
  }
  return u * bound;
}

/// (20) alpha_1 = (Omega_1 G_2)^-1 (K_1 z_1 + beta_1), one joint, with z_1 = psi_1 (18).
template <typename Scalar>
Scalar virtual_control(const PositionTerms<Scalar>& p, const VelocityTerms<Scalar>& v, double k1) {
  return (k1 * p.psi1 + p.beta1) / (p.omega1 * v.g2);
}

/// (24) d_hat' = K_d Omega_2 z_2 - B_d d_hat, one joint [rad/s^3].
inline double adaptive_law_rate(double kd, double bd, double omega2, double z2, double d_hat) noexcept {
  return kd * omega2 * z2 - bd * d_hat;
}

/// The bracket of (25) divided by Omega_2, one joint:
/// Omega_2^-1 (alphadot_1 - beta_2 - K_2 z_2 + G_2 Omega_1 z_1) [rad/s^2]. The torque is then
/// tau = -M (f + d_hat) + M (this) = C dq + G + M (this - d_hat).
inline double commanded_acceleration(double alphadot1, double beta2, double k2, double z2, double g2, double omega1,
                                     double z1, double omega2) noexcept {
  return (alphadot1 - beta2 - k2 * z2 + g2 * omega1 * z1) / omega2;
}

}  // namespace qarm::controller
