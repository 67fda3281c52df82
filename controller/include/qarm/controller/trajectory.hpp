#pragma once
// Reference trajectories with analytic first and second derivatives, one shape per joint:
// constants, sinusoids with a ramp, and waypoints joined by quintic segments (continuous
// velocity and acceleration, at rest at both ends), of which a joint-space move is the
// two-point case.

#include <array>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include "qarm/controller/enum_names.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::controller {

enum class TrajectoryKind {
  Constant,         ///< x_d = offset
  Sinusoid,         ///< x_d = offset + slope t + amplitude sin(2 pi t / period + phase)
  PaperExperiment,  ///< x_d = 0.5 sin(2 pi t / 15) - 0.25 (1 - t / 30), the paper's Fig. 8 run
  Waypoints,        ///< quintic segments through given points; after the last one, at rest there
};

/// One quintic piece of a waypoint trajectory: x_d(t) = sum_k c[k] (t - t0)^k on [t0, t0 + duration].
struct QuinticSegment {
  double t0_s = 0.0;
  double duration_s = 0.0;
  std::array<double, 6> c{};
};

/// One joint's reference; all angles [rad], period [s], slope [rad/s].
struct JointTrajectory {
  TrajectoryKind kind = TrajectoryKind::Constant;
  double amplitude_rad = 0.0;
  double period_s = 1.0;
  double phase_rad = 0.0;
  double offset_rad = 0.0;  ///< Waypoints: the last point
  double slope_rad_s = 0.0;
  std::vector<QuinticSegment> segments;  ///< Waypoints: contiguous, from t = 0
  double peak_speed_rad_s = 0.0;         ///< Waypoints: max |xdot_d|, found when built

  /// The paper's experiment signal expressed as a sinusoid with a ramp.
  static JointTrajectory paper_experiment();
};

/// The names the trajectory files use.
inline constexpr EnumNames<TrajectoryKind, 4> kTrajectoryKindNames{{
    {TrajectoryKind::Constant, "constant"},
    {TrajectoryKind::Sinusoid, "sinusoid"},
    {TrajectoryKind::PaperExperiment, "paper_experiment"},
    {TrajectoryKind::Waypoints, "waypoints"},
}};
constexpr std::string_view to_string(TrajectoryKind kind) noexcept { return name_in(kTrajectoryKindNames, kind); }

/// Evaluates every joint's reference at t [s] into `out` (sized by the caller's joint count);
/// real-time safe.
void evaluate_trajectory(const std::vector<JointTrajectory>& joints, double t_s, ReferenceSample& out) noexcept;

/// One joint's reference at one time: position [rad], velocity [rad/s], acceleration [rad/s^2].
struct JointSample {
  double position = 0.0, velocity = 0.0, acceleration = 0.0;
};

/// Segment `s` at `u` [s] after its start; real-time safe.
JointSample evaluate_segment(const QuinticSegment& s, double u) noexcept;

/// A waypoint joint at `t` [s] within its segment `k` (t0 <= t <= t0 + duration), exactly as
/// evaluate_trajectory gives it (at a segment's end the next one's start; past the last, at
/// rest there), without searching the segments; real-time safe.
JointSample evaluate_waypoint_segment(const JointTrajectory& joint, std::size_t k, double t) noexcept;

/// An upper bound of |xdot_d(t)| over all t [rad/s] (exact for the analytic kinds; for
/// waypoints the largest of 256 samples a segment, raised by 0.1 %); real-time safe.
double peak_velocity(const JointTrajectory& joint) noexcept;

/// When every joint has come to rest for good [s]: the last waypoint's time; infinity when a
/// joint keeps moving (a sinusoid) or none has waypoints. Real-time safe.
double trajectory_end(const std::vector<JointTrajectory>& joints) noexcept;

/// Waypoints at `times_s` (strictly increasing, from 0) and `points[k]` (one angle per joint at
/// times_s[k]), one JointTrajectory per joint. Each joint passes through its points with
/// continuous velocity and acceleration, at rest at the first and last: at an interior point the
/// velocity is 0 where the joint turns (the slopes on either side differ in sign or one is 0),
/// else Fritsch and Butland's weighted harmonic mean of the two slopes (as PCHIP's); the
/// acceleration there is the central difference of the neighbouring points' velocities. Throws
/// std::invalid_argument on fewer than 2 points, unequal rows or times not increasing. Once `stop`
/// is requested (a load given up) it returns early, with no use: the caller checks `stop`.
std::vector<JointTrajectory> waypoint_trajectory(const std::vector<double>& times_s,
                                                 const std::vector<std::vector<double>>& points,
                                                 const std::stop_token& stop = {});

/// The limits a joint-space move keeps, per joint.
struct MoveLimits {
  std::vector<double> speed_rad_s;
  std::vector<double> acceleration_rad_s2;
};

/// The peak speed and acceleration of a minimum-jerk move of distance D over T:
/// 1.875 D / T and (10 / sqrt 3) D / T^2.
inline constexpr double kMinimumJerkPeakSpeed = 1.875;
inline constexpr double kMinimumJerkPeakAcceleration = 5.773502691896258;

/// The shortest duration [s] in which a minimum-jerk move from `from` to `to` keeps every
/// joint within `limits`, and the 0-based joint that sets it (-1 when nothing moves: 0 s).
struct MoveDuration {
  double duration_s = 0.0;
  int joint = -1;
};
MoveDuration shortest_move(const std::vector<double>& from, const std::vector<double>& to, const MoveLimits& limits);

/// A time-synchronised minimum-jerk move from `from` to `to` over `duration_s` (> 0): every
/// joint starts and ends at rest with zero acceleration and arrives at the same time.
std::vector<JointTrajectory> joint_move(const std::vector<double>& from, const std::vector<double>& to,
                                        double duration_s);

}  // namespace qarm::controller
