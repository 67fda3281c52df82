#include "qarm/controller/envelope_start.hpp"

#include <algorithm>
#include <cmath>

namespace qarm::controller {
namespace {

/// Points at which a candidate T_p is checked: dense enough that the barrier (a smooth cosine
/// and exponential) cannot dip between two of them by more than the margin left.
constexpr int kSamples = 128;
/// Bisection steps on T_p: the interval shrinks to 2^-40 of its width.
constexpr int kBisections = 40;

/// The shortest T_p in (low, high] that carries `s`, given that `high` does and `low` does not.
double shortest_carrying(const StartJoint& s, const JointPerformance& p, double low, double high) noexcept {
  for (int k = 0; k < kBisections; ++k) {
    const double mid = 0.5 * (low + high);
    (start_is_carried(s, p, mid) ? high : low) = mid;
  }
  return high;
}

}  // namespace

bool measure_start(RigidBodyDynamics& model, const PpcParameters& law, const RobotModel& robot,
                   const std::vector<JointTrajectory>& trajectory, const JointVector& q,
                   const ReferenceSample& reference_at_start, StartJoint* out) noexcept {
  const int n = model.joint_count();
  JointMatrix mass(n, n);
  JointVector gravity_here(n);
  JointVector gravity_there(n);
  if (!model.mass_matrix(q, mass) || !model.gravity_torques(q, gravity_here) ||
      !model.gravity_torques(reference_at_start.position, gravity_there)) {
    return false;
  }
  const double rho = law.velocity_demand_limit > 0.0 ? law.velocity_demand_limit : 1.0;
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double c2 = law.performance.joints[k].velocity_bound_rad_s;
    const double gravity = std::max(std::abs(gravity_here[i]), std::abs(gravity_there[i]));
    const double cruise = std::isfinite(c2) ? rho * c2 : 0.0;
    const JointFriction& f = robot.friction[k];
    const double sustained = kStartGravityMargin * gravity + f.viscous_nm_s_per_rad * cruise + f.coulomb_nm;
    out[i].error_rad = q[i] - reference_at_start.position[i];
    out[i].velocity_room_rad_s = rho * c2 - peak_velocity(trajectory[k]);
    // e = x_d - x_1 grows while the reference moves away from an arm that is still at rest.
    const double away = out[i].error_rad < 0.0 ? reference_at_start.velocity[i] : -reference_at_start.velocity[i];
    out[i].drift_rad_s = std::max(0.0, away);
    out[i].acceleration_room_rad_s2 =
        kStartAccelerationShare * (robot.limits[k].torque_continuous_nm - sustained) / mass(i, i);
    // The law's demand moves no faster than its slew rate, whatever the torque would allow.
    if (law.velocity_demand_rate_rad_s2 > 0.0 && out[i].acceleration_room_rad_s2 > 0.0) {
      out[i].acceleration_room_rad_s2 = std::min(out[i].acceleration_room_rad_s2, law.velocity_demand_rate_rad_s2);
    }
  }
  return true;
}

double coverable_distance(double velocity, double acceleration, double t_s) noexcept {
  if (t_s <= 0.0) return 0.0;
  if (std::isinf(velocity)) return 0.5 * acceleration * t_s * t_s;
  const double ramp = velocity / acceleration;  // time to reach full speed
  if (t_s <= ramp) return 0.5 * acceleration * t_s * t_s;
  return velocity * (t_s - 0.5 * ramp);
}

bool start_is_carried(const StartJoint& start, const JointPerformance& performance, double preset_time_s) noexcept {
  const double e0 = std::abs(start.error_rad);
  const double v = start.velocity_room_rad_s;
  const double a = start.acceleration_room_rad_s2;
  const double w = start.drift_rad_s;
  if (e0 == 0.0) return true;
  if (!(v > 0.0) || !(a > 0.0)) return false;
  // The closing speed starts at -w and grows at a up to v: what it covers by t is what a speed
  // growing from 0 to v + w covers, less w t.
  const auto closed = [&](double t) { return coverable_distance(v + w, a, t) - w * t; };
  for (int k = 1; k <= kSamples; ++k) {
    const double t = preset_time_s * k / kSamples;
    const double left = e0 - closed(t);
    const double barrier = position_shape_parameter(performance.h_u, t, preset_time_s).value *
                           performance_envelope(performance.envelope, t).value;
    if (left > kTrackingBarrierFraction * barrier) return false;
  }
  return closed(preset_time_s) >= e0;
}

StartPlan plan_envelope_start(const PerformanceSpec& configured, const StartJoint* joints, int joint_count,
                              PerformanceSpec& run) noexcept {
  run.preset_time_s = configured.preset_time_s;
  run.start_rule = configured.start_rule;
  run.h_u_max = configured.h_u_max;
  run.preset_time_max_s = configured.preset_time_max_s;
  for (int i = 0; i < joint_count; ++i) {
    run.joints[static_cast<std::size_t>(i)] = configured.joints[static_cast<std::size_t>(i)];
  }
  if (configured.start_rule == EnvelopeStartRule::Fixed) {
    for (int i = 0; i < joint_count; ++i) {
      const double e0 = std::abs(joints[i].error_rad);
      const double bound = configured.error_bound(i, 0.0);
      if (!(e0 < bound)) return {StartVerdict::OutsideEnvelope, i, e0, bound};
    }
    return {};
  }

  // h_u: the start sits at kStartBarrierFraction of h_u lambda0, or the configured h_u if wider.
  for (int i = 0; i < joint_count; ++i) {
    JointPerformance& p = run.joints[static_cast<std::size_t>(i)];
    const double e0 = std::abs(joints[i].error_rad);
    const double needed = e0 / (kStartBarrierFraction * p.envelope.lambda0);
    if (!(needed <= configured.h_u_max)) return {StartVerdict::NeedsWiderEnvelope, i, e0, needed};
    p.h_u = std::max(p.h_u, needed);
  }

  // T_p: the longest that any joint needs, each found by bisection (a longer T_p only widens
  // the barrier at every t, so being carried is monotone in T_p).
  StartPlan longest;
  for (int i = 0; i < joint_count; ++i) {
    const StartJoint& s = joints[i];
    const double e0 = std::abs(s.error_rad);
    const JointPerformance& p = run.joints[static_cast<std::size_t>(i)];
    if (!(s.velocity_room_rad_s > 0.0)) return {StartVerdict::NoVelocityRoom, i, e0, s.velocity_room_rad_s};
    if (e0 == 0.0) continue;
    if (!(s.acceleration_room_rad_s2 > 0.0)) {
      return {StartVerdict::NoAccelerationRoom, i, e0, s.acceleration_room_rad_s2};
    }
    if (start_is_carried(s, p, run.preset_time_s)) continue;
    const double cap = configured.preset_time_max_s;
    if (start_is_carried(s, p, cap)) {
      const double needed = shortest_carrying(s, p, run.preset_time_s, cap);
      if (longest.verdict == StartVerdict::Accepted && needed > longest.needed)
        longest = {StartVerdict::Accepted, i, e0, needed};
      continue;
    }
    // Refused; say what it would need, looking up to 1024 times further.
    double needed = INFINITY;
    for (int doubling = 1; doubling <= 10; ++doubling) {
      const double far = std::ldexp(cap, doubling);
      if (start_is_carried(s, p, far)) {
        needed = shortest_carrying(s, p, 0.5 * far, far);
        break;
      }
    }
    if (longest.verdict != StartVerdict::NeedsLongerPresetTime || needed > longest.needed) {
      longest = {StartVerdict::NeedsLongerPresetTime, i, e0, needed};
    }
  }
  if (longest.verdict == StartVerdict::NeedsLongerPresetTime) return longest;
  if (longest.joint >= 0) run.preset_time_s = std::max(run.preset_time_s, longest.needed);
  // Until T_p the law's demand may use the whole room the plan took its share of: the torque
  // then stays within the continuous rating over the plan's sustained torque.
  for (int i = 0; i < joint_count; ++i) {
    if (joints[i].error_rad != 0.0) {
      run.joints[static_cast<std::size_t>(i)].start_acceleration_rad_s2 =
          joints[i].acceleration_room_rad_s2 / kStartAccelerationShare;
    }
  }
  return {};
}

}  // namespace qarm::controller
