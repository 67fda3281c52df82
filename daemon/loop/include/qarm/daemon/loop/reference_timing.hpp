#pragma once
// Where the reference's own time s stands against the run's time t. In a plain run s = t; a
// stop, a hold or a resume changes the rate ds/dt linearly (s'' constant) from r0 to r1 over a
// given time, so the reference stays on its path and its velocity changes linearly: to rest
// for a stop or hold, back to full speed for a resume. Everything here is real-time safe.

#include <vector>

#include "qarm/controller/trajectory.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::daemon::loop {

class ReferenceTiming {
 public:
  /// s = t again, for a new run.
  void reset() noexcept { scaling_ = Scaling{}; }
  /// s = t - t_s from `t_s` on: a new trajectory begins there, in the same run.
  void restart(double t_s) noexcept { scaling_ = Scaling{true, t_s, 0.0, 1.0, 1.0, 0.0}; }
  /// From `t_s` on, the rate moves linearly from its value now to `to_rate` over `over_s`.
  void change_rate(double t_s, double to_rate, double over_s) noexcept;
  /// s at run time `t_s` [s], with its rate ds/dt and that rate's derivative [1/s].
  double time(double t_s, double& rate, double& rate_dot) const noexcept;
  /// The trajectory at s(t_s), its velocity and acceleration carried through the rate.
  void evaluate(const std::vector<controller::JointTrajectory>& trajectory, double t_s,
                controller::ReferenceSample& out) const noexcept;

 private:
  // s(t) = s0 + the integral of a rate moving linearly from r0 to r1 over duration_s from t0.
  struct Scaling {
    bool active = false;  ///< false: s = t
    double t0 = 0.0, s0 = 0.0, r0 = 1.0, r1 = 1.0, duration_s = 0.0;
  };
  Scaling scaling_;
};

}  // namespace qarm::daemon::loop
