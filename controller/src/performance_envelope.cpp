#include "qarm/controller/performance_envelope.hpp"

#include <cmath>
#include <numbers>

namespace qarm::controller {

TimeSample performance_envelope(const EnvelopeParameters& p, double t_s) noexcept {
  const double decaying = (p.lambda0 - p.lambda_inf) * std::exp(-p.gamma * t_s);
  return {decaying + p.lambda_inf, -p.gamma * decaying, p.gamma * p.gamma * decaying};
}

TimeSample time_adjustment(double t_s, double preset_time_s) noexcept {
  if (t_s > preset_time_s) return {0.0, 0.0, 0.0};
  if (t_s < 0.0) return {1.0, 0.0, 0.0};
  const double w = std::numbers::pi / preset_time_s;
  const double c = std::cos(w * t_s);
  const double s = std::sin(w * t_s);
  // mu = 0.25 (1 + c)^2, mu' = -0.5 w s (1 + c), mu'' = -0.5 w^2 (c (1 + c) - s^2)
  return {0.25 * (1.0 + c) * (1.0 + c), -0.5 * w * s * (1.0 + c), -0.5 * w * w * (c * (1.0 + c) - s * s)};
}

TimeSample position_shape_parameter(double h_u, double t_s, double preset_time_s) noexcept {
  const TimeSample mu = time_adjustment(t_s, preset_time_s);
  return {(h_u - 1.0) * mu.value + 1.0, (h_u - 1.0) * mu.first, (h_u - 1.0) * mu.second};
}

}  // namespace qarm::controller
