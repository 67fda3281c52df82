#pragma once
// Reference trajectories with analytic first and second derivatives, one shape per joint.

#include <string_view>
#include <vector>

#include "qarm/controller/enum_names.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::controller {

enum class TrajectoryKind {
  Constant,         ///< x_d = offset
  Sinusoid,         ///< x_d = offset + slope t + amplitude sin(2 pi t / period + phase)
  PaperExperiment,  ///< x_d = 0.5 sin(2 pi t / 15) - 0.25 (1 - t / 30), the paper's Fig. 8 run
};

/// One joint's reference; all angles [rad], period [s], slope [rad/s].
struct JointTrajectory {
  TrajectoryKind kind = TrajectoryKind::Constant;
  double amplitude_rad = 0.0;
  double period_s = 1.0;
  double phase_rad = 0.0;
  double offset_rad = 0.0;
  double slope_rad_s = 0.0;

  /// The paper's experiment signal expressed as a sinusoid with a ramp.
  static JointTrajectory paper_experiment();
};

/// The names the trajectory files use.
inline constexpr EnumNames<TrajectoryKind, 3> kTrajectoryKindNames{{
    {TrajectoryKind::Constant, "constant"},
    {TrajectoryKind::Sinusoid, "sinusoid"},
    {TrajectoryKind::PaperExperiment, "paper_experiment"},
}};
constexpr std::string_view to_string(TrajectoryKind kind) noexcept { return name_in(kTrajectoryKindNames, kind); }

/// Evaluates every joint's reference at t [s] into `out` (sized by the caller's joint count);
/// real-time safe.
void evaluate_trajectory(const std::vector<JointTrajectory>& joints, double t_s, ReferenceSample& out) noexcept;

/// An upper bound of |xdot_d(t)| over all t [rad/s] (exact for every kind above); real-time safe.
double peak_velocity(const JointTrajectory& joint) noexcept;

}  // namespace qarm::controller
