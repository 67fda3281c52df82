#include "qarm/daemon/loop/stream_reference.hpp"

#include <algorithm>
#include <cmath>

namespace qarm::daemon::loop {
namespace {

double sign(double v) noexcept { return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0); }

/// Every number `s` carries is finite (its velocities and accelerations where it has them).
bool finite(const stream::Setpoint& s) noexcept {
  const bool has_v = (s.flags & stream::kHasVelocity) != 0;
  const bool has_a = (s.flags & stream::kHasAcceleration) != 0;
  bool ok = std::isfinite(s.t_s);
  for (std::size_t i = 0; i < s.q.size(); ++i) {
    ok = ok && std::isfinite(s.q[i]) && (!has_v || std::isfinite(s.dq[i])) && (!has_a || std::isfinite(s.ddq[i]));
  }
  return ok;
}

// What the client's clock may gain on the loop's comes back at this fraction of the loop's time
// (and whenever the client's clock falls behind again), up to one timeout.
constexpr double kClockCreditRate = 0.05;

}  // namespace

void StreamReference::begin(const controller::ReferenceSample& from, double t_s) noexcept {
  mode_ = stream::StreamMode::Following;
  for (std::size_t i = 0; i < anchor_.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    anchor_[i] = Joint{k < from.position.size() ? from.position[k] : 0.0, 0.0, 0.0};
    last_q_[i] = anchor_[i].q;
    last_v_[i] = 0.0;
  }
  t0_ = t_s;
  last_taken_s_ = t_s;
  last_dt_ = limits_.period_s;
  have_setpoint_ = false;
  last_sequence_ = 0;
  last_t_s_ = 0.0;
  clock_credit_s_ = limits_.timeout_s;
  rejected_ = 0;
}

void StreamReference::at(double t_s, std::size_t i, double& q, double& v, double& a) const noexcept {
  const Joint& j = anchor_[i];
  const double dt = std::max(0.0, t_s - t0_);
  if (mode_ == stream::StreamMode::Following) {
    q = j.q + j.v * dt;
    v = j.v;
    a = j.a;
    return;
  }
  if (mode_ == stream::StreamMode::Off) {
    q = j.q;
    v = a = 0.0;
    return;
  }
  // Slowing at the acceleration limit, then at rest.
  const double decel = limits_.acceleration;
  const double stop = std::abs(j.v) / decel;
  const double tau = std::min(dt, stop);
  q = j.q + j.v * tau - sign(j.v) * decel * tau * tau / 2.0;
  v = dt < stop ? j.v - sign(j.v) * decel * tau : 0.0;
  a = dt < stop ? -sign(j.v) * decel : 0.0;
}

void StreamReference::slow_to_rest(double t_s) noexcept {
  if (mode_ != stream::StreamMode::Following) return;
  for (std::size_t i = 0; i < anchor_.size(); ++i) {
    double q = 0.0, v = 0.0, a = 0.0;
    at(t_s, i, q, v, a);
    anchor_[i] = Joint{q, v, 0.0};
  }
  t0_ = t_s;
  mode_ = stream::StreamMode::Slowing;
}

StreamVerdict StreamReference::check_joint(const stream::Setpoint& s, std::size_t i, double t_s, double dt,
                                           double& v) const noexcept {
  const bool has_v = (s.flags & stream::kHasVelocity) != 0;
  const bool has_a = (s.flags & stream::kHasAcceleration) != 0;
  if (s.q[i] < limits_.position_min[i] || s.q[i] > limits_.position_max[i]) {
    return StreamVerdict::OutsideLimits;
  }
  // Wherever the client's numbers say it goes, the reference never steps more than two
  // periods' motion at the speed limit from where it is now.
  double q_now = 0.0, v_now = 0.0, a_now = 0.0;
  at(t_s, i, q_now, v_now, a_now);
  if (std::abs(s.q[i] - q_now) > 2.0 * limits_.speed[i] * limits_.period_s) return StreamVerdict::Jump;
  // The positions' own velocity is held to the limit whatever velocity is given, and so is a
  // given one.
  const double moved = (s.q[i] - last_q_[i]) / dt;
  v = has_v ? s.dq[i] : moved;
  if (std::abs(v) > limits_.speed[i] || std::abs(moved) > limits_.speed[i]) {
    return StreamVerdict::Velocity;
  }
  // The velocity's change is held to the limit whatever acceleration is given, and so is a
  // given one. The two velocities are averages over their own intervals, whose middles lie
  // half of both apart: a loop that takes one setpoint after a long gap and the next after a
  // short one (a client sending in bursts) does not see an acceleration that is not there.
  const double implied = (v - last_v_[i]) / (0.5 * (last_dt_ + dt));
  const double a_max = limits_.acceleration * (1.0 + 1e-9);
  if (std::abs(implied) > a_max || (has_a && !(std::abs(s.ddq[i]) <= a_max))) {
    return StreamVerdict::Acceleration;
  }
  // Coasting one timeout (and the cycle in which the silence is seen) and then braking at
  // the limit must stay inside the limits. They are the goal range, the joint's limits less
  // the goal margin: the arm, which follows the reference inside its envelope, stops inside
  // its limits too.
  const double coast = limits_.timeout_s + limits_.period_s;
  const double rest = s.q[i] + v * coast + v * std::abs(v) / (2.0 * limits_.acceleration);
  if (rest < limits_.position_min[i] || rest > limits_.position_max[i]) return StreamVerdict::CannotStop;
  return StreamVerdict::Accepted;
}

StreamVerdict StreamReference::offer(const stream::Setpoint& s, double t_s) noexcept {
  if (mode_ != stream::StreamMode::Following) return StreamVerdict::NotStreaming;
  const auto refuse = [&](StreamVerdict v) {
    ++rejected_;
    return v;
  };
  if (!finite(s)) return refuse(StreamVerdict::NonFinite);
  // The first setpoint is measured from the reference at rest one period before.
  double dt = limits_.period_s;
  double credit = clock_credit_s_;
  if (have_setpoint_) {
    if (s.sequence <= last_sequence_ || !(s.t_s > last_t_s_)) return refuse(StreamVerdict::Stale);
    dt = s.t_s - last_t_s_;
    if (dt < 0.5 * limits_.period_s) return refuse(StreamVerdict::TooFast);
    // The client's clock may say anything. Velocities and accelerations are taken over its time,
    // but over no more than the loop's own time since the last setpoint plus what the client's
    // clock may still gain on the loop's: up to one timeout (a late send, a stall), given back
    // when it falls behind again and at 5 % of the loop's time. Over any stretch of the stream the
    // time they are taken over exceeds the loop's by at most 5 % plus one timeout, so a clock
    // that runs fast cannot make a motion look slower than it is for long.
    const double loop_dt = t_s - last_taken_s_;
    credit = std::min(limits_.timeout_s, credit + kClockCreditRate * loop_dt + std::max(0.0, loop_dt - dt));
    dt = std::min(dt, loop_dt + credit);
    credit -= std::max(0.0, dt - loop_dt);
  }
  stream::Joints v{};
  for (std::size_t i = 0; i < s.q.size(); ++i) {
    const StreamVerdict verdict = check_joint(s, i, t_s, dt, v[i]);
    if (verdict != StreamVerdict::Accepted) return refuse(verdict);
  }
  for (std::size_t i = 0; i < s.q.size(); ++i) {
    // Between setpoints the reference moves on at constant velocity: its acceleration is 0.
    anchor_[i] = Joint{s.q[i], v[i], 0.0};
    last_q_[i] = s.q[i];
    last_v_[i] = v[i];
  }
  t0_ = t_s;
  last_taken_s_ = t_s;
  last_dt_ = dt;
  have_setpoint_ = true;
  last_sequence_ = s.sequence;
  last_t_s_ = s.t_s;
  clock_credit_s_ = credit;
  return StreamVerdict::Accepted;
}

bool StreamReference::evaluate(double t_s, controller::ReferenceSample& out) noexcept {
  bool timed_out = false;
  // Before its first setpoint a stream holds where it began, at rest, for as long as it takes.
  if (mode_ == stream::StreamMode::Following && have_setpoint_ && t_s - last_taken_s_ > limits_.timeout_s) {
    slow_to_rest(t_s);
    timed_out = true;
  }
  bool moving = false;
  for (std::size_t i = 0; i < anchor_.size(); ++i) {
    double q = 0.0, v = 0.0, a = 0.0;
    at(t_s, i, q, v, a);
    moving = moving || v != 0.0;
    const auto k = static_cast<Eigen::Index>(i);
    if (k < out.position.size()) {
      out.position[k] = q;
      out.velocity[k] = v;
      out.acceleration[k] = a;
    }
  }
  if (mode_ == stream::StreamMode::Slowing && !moving) mode_ = stream::StreamMode::Held;
  return timed_out;
}

}  // namespace qarm::daemon::loop
