#pragma once
// The prescribed performance: envelope lambda(t) (3), time adjustment mu(t) (13) and the
// time-varying shape parameter h_1(t) (12), each with its first two time derivatives
// (the second is needed to differentiate beta_1 when alphadot_1 is taken analytically).

namespace qarm::controller {

/// A scalar function of time with its first and second derivatives.
struct TimeSample {
  double value = 0.0;
  double first = 0.0;   ///< d/dt
  double second = 0.0;  ///< d^2/dt^2
};

/// Per-joint envelope parameters; lambda0 >= lambda_inf > 0 [rad], gamma > 0 [1/s].
struct EnvelopeParameters {
  double lambda0 = 0.0;
  double lambda_inf = 0.0;
  double gamma = 0.0;
};

/// (3) lambda(t) = (lambda0 - lambda_inf) exp(-gamma t) + lambda_inf [rad]; real-time safe.
TimeSample performance_envelope(const EnvelopeParameters& p, double t_s) noexcept;

/// (13) mu(t) = 0.25 (1 + cos(pi t / Tp))^2 on [0, Tp], 0 after; real-time safe.
TimeSample time_adjustment(double t_s, double preset_time_s) noexcept;

/// (12) h_1(t) = (h_u - 1) mu(t) + 1, falling from h_u to 1 at Tp; real-time safe.
TimeSample position_shape_parameter(double h_u, double t_s, double preset_time_s) noexcept;

}  // namespace qarm::controller
