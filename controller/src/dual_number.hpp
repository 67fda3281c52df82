#pragma once
// Forward-mode dual numbers: a value and its time derivative. Evaluating the virtual control
// alpha_1 on them gives its exact total time derivative alphadot_1 in one pass.

#include <cmath>

namespace qarm::controller {

struct Dual {
  double value = 0.0;
  double derivative = 0.0;

  constexpr Dual() = default;
  constexpr Dual(double v) : value(v) {}  // NOLINT(google-explicit-constructor): constants
  constexpr Dual(double v, double d) : value(v), derivative(d) {}
};

inline double value_of(const Dual& x) noexcept { return x.value; }

constexpr Dual operator+(Dual a, Dual b) { return {a.value + b.value, a.derivative + b.derivative}; }
constexpr Dual operator-(Dual a, Dual b) { return {a.value - b.value, a.derivative - b.derivative}; }
constexpr Dual operator-(Dual a) { return {-a.value, -a.derivative}; }
constexpr Dual operator*(Dual a, Dual b) {
  return {a.value * b.value, a.derivative * b.value + a.value * b.derivative};
}
constexpr Dual operator/(Dual a, Dual b) {
  return {a.value / b.value, (a.derivative * b.value - a.value * b.derivative) / (b.value * b.value)};
}
constexpr Dual operator+(double a, Dual b) { return Dual(a) + b; }
constexpr Dual operator-(double a, Dual b) { return Dual(a) - b; }
constexpr Dual operator*(double a, Dual b) { return {a * b.value, a * b.derivative}; }
constexpr Dual operator/(Dual a, double b) { return {a.value / b, a.derivative / b}; }
inline Dual exp(Dual a) {
  const double e = std::exp(a.value);
  return {e, e * a.derivative};
}

}  // namespace qarm::controller
