#pragma once
// The normalisation constraining function g (8) and its derivative g_p (9), written in terms
// of the normalised argument s = x / (a b). Templates so that the controller can evaluate
// them on dual numbers and obtain exact time derivatives; use with double elsewhere.

#include <cmath>

namespace qarm::controller {

/// The plain value of a scalar; overloaded for the dual numbers the controller uses.
inline double value_of(double x) noexcept { return x; }

/// (8) g(s) = (1 - s^2)^3 exp(+0.5 s^5) on (-1, 0), (1 - s^2)^3 exp(-0.5 s^5) on [0, 1), 0
/// outside; g(0) = 1. Dimensionless; real-time safe.
template <typename Scalar>
Scalar constraining_function(const Scalar& s) {
  using std::exp;
  const double s_value = value_of(s);
  if (s_value <= -1.0 || s_value >= 1.0) return Scalar(0.0);
  const Scalar one_minus_s2 = 1.0 - s * s;
  const Scalar cubic = one_minus_s2 * one_minus_s2 * one_minus_s2;
  const Scalar s5 = s * s * s * s * s;
  const double sign = s_value < 0.0 ? 1.0 : -1.0;
  return cubic * exp(0.5 * sign * s5);
}

/// (9) g_p(s) = dg/ds = -6 s (1 - s^2)^2 E + sign 2.5 (1 - s^2)^3 s^4 E, with E the same
/// exponential as in g and sign + for s < 0, - for s >= 0; 0 outside (-1, 1). Real-time safe.
template <typename Scalar>
Scalar constraining_function_slope(const Scalar& s) {
  using std::exp;
  const double s_value = value_of(s);
  if (s_value <= -1.0 || s_value >= 1.0) return Scalar(0.0);
  const Scalar one_minus_s2 = 1.0 - s * s;
  const Scalar s4 = s * s * s * s;
  const double sign = s_value < 0.0 ? 1.0 : -1.0;
  const Scalar exponential = exp(0.5 * sign * s4 * s);
  return -6.0 * s * one_minus_s2 * one_minus_s2 * exponential +
         sign * 2.5 * one_minus_s2 * one_minus_s2 * one_minus_s2 * s4 * exponential;
}

}  // namespace qarm::controller
