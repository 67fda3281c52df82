#include "qarm/daemon/loop/reference_timing.hpp"

#include <algorithm>

namespace qarm::daemon::loop {

double ReferenceTiming::time(double t_s, double& rate, double& rate_dot) const noexcept {
  if (!scaling_.active) {
    rate = 1.0;
    rate_dot = 0.0;
    return t_s;
  }
  const Scaling& c = scaling_;
  const double d = c.duration_s;
  const double tau = t_s - c.t0;
  const double ramp = d > 0.0 ? std::min(tau, d) : 0.0;
  const bool ramping = d > 0.0 && tau < d;
  rate = ramping ? c.r0 + (c.r1 - c.r0) * ramp / d : c.r1;
  rate_dot = ramping ? (c.r1 - c.r0) / d : 0.0;
  const double during = d > 0.0 ? c.r0 * ramp + (c.r1 - c.r0) * ramp * ramp / (2.0 * d) : 0.0;
  return c.s0 + during + c.r1 * (tau - ramp);
}

void ReferenceTiming::change_rate(double t_s, double to_rate, double over_s) noexcept {
  double rate = 1.0;
  double rate_dot = 0.0;
  const double s = time(t_s, rate, rate_dot);
  scaling_ = Scaling{true, t_s, s, rate, to_rate, over_s};
}

void ReferenceTiming::evaluate(const std::vector<controller::JointTrajectory>& trajectory, double t_s,
                               controller::ReferenceSample& out) const noexcept {
  double rate = 1.0;
  double rate_dot = 0.0;
  const double s = time(t_s, rate, rate_dot);
  controller::evaluate_trajectory(trajectory, s, out);
  if (!scaling_.active) return;
  out.acceleration = out.acceleration * (rate * rate) + out.velocity * rate_dot;
  out.velocity *= rate;
}

}  // namespace qarm::daemon::loop
