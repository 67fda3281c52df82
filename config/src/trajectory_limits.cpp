// What every reference qarmd follows must keep (docs/configuration.md, "Goals and the goal
// margin"): each joint's position inside its limits less the goal margin, its speed below c_2
// (and on a real device the QArm's rated speed), its acceleration within
// motion.acceleration_max_rad_s2. Checked at load for the configured trajectory, and for every
// trajectory and move a client hands over before it reaches the loop.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>

#include "qarm/config/daemon_config.hpp"
#include "qarm/config/qarm_ratings.hpp"
#include "qarm/controller/dynamics.hpp"

namespace qarm::config {
namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// `v` to four significant digits, as the refusals print it.
std::string four_digits(double v) {
  std::array<char, 32> text{};
  std::snprintf(text.data(), text.size(), "%.4g", v);
  return text.data();
}

void throw_if_cancelled(const std::stop_token& stop) {
  if (stop.stop_requested()) throw LoadCancelled();
}

/// Narrows [good, bad] by bisection to 1 ms: the first time `bad` holds, to that resolution.
template <class Bad>
double narrow(double good, double bad_time, const Bad& bad) {
  while (bad_time - good > 1e-3) {
    const double mid = 0.5 * (good + bad_time);
    (bad(mid) ? bad_time : good) = mid;
  }
  return bad_time;
}

/// The first t in [from, to] (sampled every `step`, then narrowed by bisection to 1 ms between
/// the last good sample and the first bad one) at which `bad` holds, or infinity.
template <class Bad>
double first_time(double from, double to, double step, const Bad& bad) {
  double good = from;
  const auto samples = static_cast<long>(std::ceil((to - from) / step));
  for (long k = 0; k <= samples; ++k) {
    const double b = std::min(from + static_cast<double>(k) * step, to);
    if (!bad(b)) {
      good = b;
      continue;
    }
    return b == from ? b : narrow(good, b, bad);
  }
  return kInfinity;
}

/// What one joint must keep.
struct JointBounds {
  double lo = -kInfinity, hi = kInfinity;  ///< position [rad]
  double speed = kInfinity;                ///< |velocity| below this [rad/s]
  double accel = kInfinity;                ///< |acceleration| at most this [rad/s^2]
  bool positions = true;                   ///< false: a move, whose two ends were checked already
};

/// When a joint first breaks each of its bounds (infinity where it does not), and, for
/// waypoints, in which segment.
struct FirstBreach {
  double position = kInfinity, speed = kInfinity, accel = kInfinity;
  int segment = -1;
  [[nodiscard]] double first() const { return std::min({position, speed, accel}); }
};

// Each segment on its own, sampled 200 times and then narrowed by bisection: the first segment
// that breaks a bound is the one named. One pass evaluates every sample once for all three
// bounds, straight from its segment: a file of 20,000 waypoints is checked in tens of
// milliseconds.
FirstBreach waypoints_breach(const controller::JointTrajectory& j, const JointBounds& b, const std::stop_token& stop) {
  FirstBreach out;
  for (std::size_t k = 0; k < j.segments.size(); ++k) {
    if (k % 256 == 0) throw_if_cancelled(stop);
    const auto at = [&](double t) { return controller::evaluate_waypoint_segment(j, k, t); };
    const auto outside = [&](double t) {
      const double q = at(t).position;
      return b.positions && (!std::isfinite(q) || q < b.lo || q > b.hi);
    };
    const auto too_fast = [&](double t) { return !(std::abs(at(t).velocity) < b.speed); };
    const auto too_sharp = [&](double t) { return !(std::abs(at(t).acceleration) <= b.accel); };
    const double from = j.segments[k].t0_s;
    const double to = from + j.segments[k].duration_s;
    const double step = j.segments[k].duration_s / 200.0;
    double good = from;
    for (long s = 0; s <= 200; ++s) {
      const double t = std::min(from + static_cast<double>(s) * step, to);
      const controller::JointSample x = at(t);
      const bool position = b.positions && (!std::isfinite(x.position) || x.position < b.lo || x.position > b.hi);
      const bool speed = !(std::abs(x.velocity) < b.speed);
      const bool accel = !(std::abs(x.acceleration) <= b.accel);
      if (!position && !speed && !accel) {
        good = t;
        continue;
      }
      // Every bound broken here was kept at the last sample: each one's first time lies between.
      const auto when = [&](bool broken, const auto& bad) {
        return !broken ? kInfinity : (t == from ? t : narrow(good, t, bad));
      };
      out.position = when(position, outside);
      out.speed = when(speed, too_fast);
      out.accel = when(accel, too_sharp);
      out.segment = static_cast<int>(k);
      return out;
    }
  }
  return out;
}

// Velocity and acceleration repeat with the period, a ramp or not: one period shows them.
FirstBreach periodic_breach(const controller::JointTrajectory& j, const JointBounds& b, double end) {
  FirstBreach out;
  const std::vector<controller::JointTrajectory> one{j};
  controller::ReferenceSample r;
  const auto at = [&](double t) {
    controller::evaluate_trajectory(one, t, r);
    return r;
  };
  const auto outside = [&](double t) {
    const double q = at(t).position[0];
    return b.positions && (!std::isfinite(q) || q < b.lo || q > b.hi);
  };
  constexpr double kSamplesPerPeriod = 2000.0;
  constexpr double kMaxRampSamples = 1e6;  // bounds the check's cost, whatever the file says
  const double period = j.period_s;
  const double step = period / kSamplesPerPeriod;
  const double cycle_end = std::min(period, end);
  out.speed = first_time(0.0, cycle_end, step, [&](double t) { return !(std::abs(at(t).velocity[0]) < b.speed); });
  out.accel = first_time(0.0, cycle_end, step, [&](double t) { return !(std::abs(at(t).acceleration[0]) <= b.accel); });
  out.position = first_time(0.0, cycle_end, step, outside);
  if (b.positions && j.slope_rad_s != 0.0 && !std::isfinite(out.position)) {
    // A ramp leaves its limits between the times its sinusoid's envelope first touches one
    // and wholly passes it: only that window is searched.
    const double a = std::abs(j.amplitude_rad);
    const double bound = j.slope_rad_s > 0.0 ? b.hi : b.lo;
    const double touch = (bound - j.offset_rad - (j.slope_rad_s > 0.0 ? a : -a)) / j.slope_rad_s;
    const double pass = (bound - j.offset_rad + (j.slope_rad_s > 0.0 ? a : -a)) / j.slope_rad_s;
    const double from = std::max(0.0, touch - period);
    const double to = std::min(end, pass + period);
    if (from <= to) out.position = first_time(from, to, std::max(step, (to - from) / kMaxRampSamples), outside);
  }
  return out;
}

}  // namespace

LoadCancelled::LoadCancelled() : std::runtime_error("the load was cancelled") {}

double goal_margin_rad(const DaemonConfig& config, std::size_t joint) {
  const auto& joints = config.scenario.controller.ppc.performance.joints;
  const double lambda_inf = joint < joints.size() ? joints[joint].envelope.lambda_inf : 0.0;
  return lambda_inf + config.safety.overshoot_margin_rad;
}

PositionRange goal_range(const DaemonConfig& config, std::size_t joint) {
  const controller::JointLimits& l = config.scenario.robot.limits.at(joint);
  const double margin = config.safety.position_margin_rad + goal_margin_rad(config, joint);
  return {l.position_min_rad + margin, l.position_max_rad - margin};
}

std::string goal_range_text(const DaemonConfig& config, std::size_t joint) {
  const PositionRange r = goal_range(config, joint);
  std::string text = "[";
  text += four_digits(r.min_rad);
  text += ", ";
  text += four_digits(r.max_rad);
  text += "] rad: its limits less the goal margin of ";
  text += four_digits(goal_margin_rad(config, joint));
  text += " rad (lambda_inf_rad + safety.overshoot_margin_rad)";
  if (config.safety.position_margin_rad > 0.0) text += " and safety.position_margin_rad";
  return text;
}

std::optional<TrajectoryViolation> trajectory_violation(const DaemonConfig& config,
                                                        const std::vector<controller::JointTrajectory>& trajectory,
                                                        TrajectoryCheck check, const std::stop_token& stop) {
  const Scenario& s = config.scenario;
  const bool real = config.backend != BackendKind::Simulated;
  const double end = config.scenario.duration_s > 0.0 ? config.scenario.duration_s : kInfinity;
  double first_t = kInfinity;
  std::optional<TrajectoryViolation> first;
  for (std::size_t i = 0; i < trajectory.size() && i < s.robot.limits.size(); ++i) {
    throw_if_cancelled(stop);
    const controller::JointTrajectory& j = trajectory[i];
    const JointRating& rating = kQarmRatings[std::min(i, kQarmRatings.size() - 1)];
    const double c2 = i < s.controller.ppc.performance.joints.size()
                          ? s.controller.ppc.performance.joints[i].velocity_bound_rad_s
                          : kInfinity;
    const PositionRange range = goal_range(config, i);
    JointBounds bounds;
    bounds.lo = range.min_rad;
    bounds.hi = range.max_rad;
    bounds.speed = real ? std::min(c2, rating.velocity_max_rad_s) : c2;
    bounds.accel = real ? std::min(rating.acceleration_max_rad_s2, config.motion.acceleration_max_rad_s2)
                        : config.motion.acceleration_max_rad_s2;
    bounds.positions = check == TrajectoryCheck::Whole;
    FirstBreach breach;
    if (j.kind == controller::TrajectoryKind::Constant) {
      const bool outside = bounds.positions && !(j.offset_rad >= bounds.lo && j.offset_rad <= bounds.hi);
      breach.position = outside ? 0.0 : kInfinity;
    } else if (j.kind == controller::TrajectoryKind::Waypoints) {
      breach = waypoints_breach(j, bounds, stop);
    } else {
      breach = periodic_breach(j, bounds, end);
    }
    const double t = breach.first();
    if (!(t < first_t)) continue;
    first_t = t;
    controller::ReferenceSample x;
    evaluate_trajectory(std::vector<controller::JointTrajectory>{j}, t, x);
    TrajectoryViolation v;
    v.joint = static_cast<int>(i) + 1;
    v.t_s = t;
    v.segment = breach.segment >= 0 ? breach.segment + 1 : -1;
    std::string what;
    if (t == breach.position) {
      v.quantity = TrajectoryViolation::Quantity::Position;
      v.value = x.position[0];
      v.limit = x.position[0] > bounds.hi ? bounds.hi : bounds.lo;
      what = "its position " + four_digits(x.position[0]) + " rad leaves " + goal_range_text(config, i);
    } else if (t == breach.speed) {
      v.quantity = TrajectoryViolation::Quantity::Speed;
      v.value = std::abs(x.velocity[0]);
      v.limit = bounds.speed;
      what = "its velocity " + four_digits(std::abs(x.velocity[0])) + " rad/s reaches " +
             (bounds.speed < c2 ? "the QArm's rated speed " : "c_2, ") + four_digits(bounds.speed) + " rad/s";
    } else {
      v.quantity = TrajectoryViolation::Quantity::Acceleration;
      v.value = std::abs(x.acceleration[0]);
      v.limit = bounds.accel;
      what = "its acceleration " + four_digits(std::abs(x.acceleration[0])) + " rad/s^2 exceeds " +
             four_digits(bounds.accel) + " rad/s^2 (motion.acceleration_max_rad_s2" +
             (real ? ", at most the QArm's rated pi/3)" : ")");
    }
    std::array<char, 128> where{};
    if (breach.segment >= 0) {
      const auto& seg = j.segments[static_cast<std::size_t>(breach.segment)];
      std::snprintf(where.data(), where.size(), " in segment %d (waypoints %d to %d, t = %.3f to %.3f s)",
                    breach.segment + 1, breach.segment + 1, breach.segment + 2, seg.t0_s, seg.t0_s + seg.duration_s);
    }
    std::array<char, 32> when{};
    std::snprintf(when.data(), when.size(), "%.3f", t);
    v.text = "joint " + std::to_string(i + 1) + where.data() + " at t = " + when.data() + " s: " + what;
    first = std::move(v);
  }
  return first;
}

controller::MoveLimits move_limits(const DaemonConfig& config) {
  controller::MoveLimits limits;
  const auto& joints = config.scenario.controller.ppc.performance.joints;
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const double rated = kQarmRatings[std::min(i, kQarmRatings.size() - 1)].velocity_max_rad_s;
    limits.speed_rad_s.push_back(config.motion.speed_fraction * std::min(joints[i].velocity_bound_rad_s, rated));
    limits.acceleration_rad_s2.push_back(config.motion.acceleration_max_rad_s2);
  }
  return limits;
}

std::optional<StaticTorqueExcess> static_torque_excess(const DaemonConfig& config,
                                                       const std::vector<controller::JointTrajectory>& trajectory,
                                                       double payload_kg, const std::stop_token& stop) {
  const Scenario& s = config.scenario;
  controller::RigidBodyDynamics model(s.robot, s.controller_model);
  model.set_added_payload(payload_kg);
  // How long the trajectory takes to show every pose it reaches: its waypoints, one period of
  // each sinusoid, or the run (bounded: a ramp may go on for ever).
  constexpr double kStep = 0.01;
  constexpr double kLongest = 600.0;
  double horizon = 0.0;
  for (const controller::JointTrajectory& j : trajectory) {
    if (j.kind == controller::TrajectoryKind::Waypoints) {
      for (const auto& seg : j.segments) horizon = std::max(horizon, seg.t0_s + seg.duration_s);
    } else if (j.kind != controller::TrajectoryKind::Constant) {
      horizon = std::max(horizon, j.slope_rad_s != 0.0 ? kLongest : j.period_s);
    }
  }
  if (s.duration_s > 0.0) horizon = std::min(horizon, s.duration_s);
  horizon = std::min(horizon, kLongest);
  controller::ReferenceSample r;
  controller::JointVector gravity(s.robot.joint_count());
  const auto samples = static_cast<long>(std::ceil(horizon / kStep));
  for (long k = 0; k <= samples; ++k) {
    if (k % 1024 == 0) throw_if_cancelled(stop);
    const double t = std::min(horizon, static_cast<double>(k) * kStep);
    controller::evaluate_trajectory(trajectory, t, r);
    if (!model.gravity_torques(r.position, gravity)) continue;
    for (int i = 0; i < s.robot.joint_count(); ++i) {
      const double limit = s.robot.limits[static_cast<std::size_t>(i)].torque_continuous_nm;
      if (std::abs(gravity[i]) > limit) {
        StaticTorqueExcess out{i + 1, t, std::abs(gravity[i]), limit, {}};
        char text[256];
        std::snprintf(text, sizeof text,
                      "joint %d at t = %.3f s needs %.3f N m to hold against gravity with the %.3g kg payload, more "
                      "than its continuous rating %.3g N m",
                      out.joint, t, out.torque_nm, payload_kg, limit);
        out.text = text;
        return out;
      }
    }
  }
  return std::nullopt;
}

}  // namespace qarm::config
