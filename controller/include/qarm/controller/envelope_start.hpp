#pragma once
// The envelope's start chosen from the measured state (docs/control.md, "Any start"): h_u of
// each joint by Remark 2 with a margin, and one convergence time T_p long enough for each
// joint's velocity and acceleration room to carry its initial error inside the shrinking
// barrier h_1(t) lambda(t). Real-time safe: no allocation, a bounded amount of arithmetic.

#include <vector>

#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/trajectory.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::controller {

/// The initial error sits at most this fraction of the barrier at t = 0: |e(0)| <= 0.5 h_u lambda0.
inline constexpr double kStartBarrierFraction = 0.5;
/// The error the joint's room can carry must stay below this fraction of h_1(t) lambda(t).
inline constexpr double kTrackingBarrierFraction = 0.8;

/// What one joint brings to the start.
struct StartJoint {
  double error_rad = 0.0;                 ///< e(0) = x_1(0) - x_d(0)
  double velocity_room_rad_s = 0.0;       ///< speed left to close it: capped demand minus |xdot_d|
  double acceleration_room_rad_s2 = 0.0;  ///< what the continuous rating leaves, per M_ii
  /// How fast the error first grows [rad/s], >= 0: the reference's speed away from the arm at
  /// t = 0, which the arm, starting at rest, must first overtake.
  double drift_rad_s = 0.0;
};

enum class StartVerdict {
  Accepted,
  NeedsWiderEnvelope,     ///< h_u would exceed performance.h_u_max
  NeedsLongerPresetTime,  ///< T_p would exceed performance.preset_time_max_s
  NoVelocityRoom,         ///< the reference is as fast as the capped velocity demand
  NoAccelerationRoom,     ///< gravity and friction take the continuous torque rating
  OutsideEnvelope,        ///< envelope_start: fixed and |e(0)| >= h_u lambda0 (Remark 2)
};

struct StartPlan {
  StartVerdict verdict = StartVerdict::Accepted;
  int joint = -1;       ///< the joint refused (the first, or the one needing the most)
  double error = 0.0;   ///< its |e(0)| [rad]
  double needed = 0.0;  ///< what it would need: h_u, T_p [s], or the room it lacks
  [[nodiscard]] bool accepted() const noexcept { return verdict == StartVerdict::Accepted; }
};

/// Of the torque the continuous rating leaves over gravity and friction, the share a start may
/// spend accelerating its error away; the rest is for coupling, model error and d_hat.
inline constexpr double kStartAccelerationShare = 0.5;
/// Gravity is taken this much larger than the law's model says (Remark 1's Delta G; the shipped
/// scenarios' plants carry 30 %).
inline constexpr double kStartGravityMargin = 1.3;

/// Each joint's start, from the measured position `q`, the trajectory (its value at t = 0 and
/// its peak speed), the robot file and the law's model:
///   velocity room      v = rho c_2 - max |xdot_d|  (rho the law's velocity_demand_limit, 1 if none)
///   sustained torque   tau_s = 1.3 max(|G(q)|, |G(x_d(0))|) + B_v min(rho c_2, c_2) + B_c
///   acceleration room  a = 0.5 (tau_continuous - tau_s) / M_ii(q), at most the law's
///                      velocity_demand_rate_rad_s2 when it has one
///   drift              w = max(0, the speed of x_d(0) away from q)
/// The continuous rating, not the instantaneous one: above it the motor heats, and closing a
/// large error takes longer than a moment. The plan's acceleration is the one the law then
/// uses until T_p (JointPerformance::start_acceleration_rad_s2). Real-time safe; false if the
/// model refused the state.
bool measure_start(RigidBodyDynamics& model, const PpcParameters& law, const RobotModel& robot,
                   const std::vector<JointTrajectory>& trajectory, const JointVector& q,
                   const ReferenceSample& reference_at_start, StartJoint* out) noexcept;

/// Distance [rad] a joint at rest covers in t [s] with at most `velocity` and `acceleration`.
double coverable_distance(double velocity, double acceleration, double t_s) noexcept;

/// True if a joint with `start` is carried inside kTrackingBarrierFraction of the barrier of
/// `performance` (its h_u) over [0, preset_time_s] and has closed its error by then: its closing
/// speed starts at -drift and grows at the acceleration room up to the velocity room.
bool start_is_carried(const StartJoint& start, const JointPerformance& performance, double preset_time_s) noexcept;

/// Writes the run's h_u and T_p into `run` (same joint count as `configured`, values only, so
/// nothing is allocated) and says whether the start is accepted. With
/// EnvelopeStartRule::Fixed, `run` is `configured` and only Remark 2 is checked.
StartPlan plan_envelope_start(const PerformanceSpec& configured, const StartJoint* joints, int joint_count,
                              PerformanceSpec& run) noexcept;

}  // namespace qarm::controller
