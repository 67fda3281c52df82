#pragma once
// The reference a setpoint stream makes (docs/streaming.md). Each setpoint is checked before it
// is taken: finite, after the last one (sequence and time), not faster than half a control
// period, inside the position limits, its velocity (given, and implied by the positions) and
// acceleration within the stream's limits, and able to stop inside the limits after coasting
// one timeout; a stream's first setpoint is measured from where the reference stood, at rest,
// one control period before. Between setpoints the reference moves on with the last velocity.
// Until its first setpoint a stream holds where it began; after that, no setpoint for the
// timeout, or a hold or stop, slows each joint to rest at the acceleration limit, and it stays
// there. Everything here is real-time safe.

#include <array>
#include <cstdint>

#include "qarm/controller/types.hpp"
#include "qarm/daemon/loop/stream_channel.hpp"

namespace qarm::daemon::loop {

class StreamReference {
 public:
  struct Limits {
    stream::Joints position_min{}, position_max{};  ///< the goal range (config::goal_range) [rad]
    stream::Joints speed{};                         ///< [rad/s]
    double acceleration = 1.0;                      ///< [rad/s^2]
    double period_s = 0.002;
    double timeout_s = 0.1;
  };

  explicit StreamReference(const Limits& limits) noexcept : limits_(limits) {}

  /// A new stream, following from `from` (its positions, at rest) at run time `t_s`.
  void begin(const controller::ReferenceSample& from, double t_s) noexcept;
  /// Following: slow to rest from where the reference is at `t_s`.
  void slow_to_rest(double t_s) noexcept;
  /// Offers a setpoint at run time `t_s`; taken only when Accepted.
  StreamVerdict offer(const stream::Setpoint& s, double t_s) noexcept;
  /// The reference at `t_s` into `out` (sized for stream::kJoints). True when the stream went
  /// silent for the timeout at this call and began slowing to rest.
  bool evaluate(double t_s, controller::ReferenceSample& out) noexcept;

  [[nodiscard]] stream::StreamMode mode() const noexcept { return mode_; }
  [[nodiscard]] std::uint64_t sequence() const noexcept { return last_sequence_; }
  [[nodiscard]] std::uint32_t rejected() const noexcept { return rejected_; }

 private:
  struct Joint {
    double q = 0.0, v = 0.0, a = 0.0;  ///< at t0: position, velocity, the acceleration reported
  };
  void at(double t_s, std::size_t i, double& q, double& v, double& a) const noexcept;
  /// Joint `i` of setpoint `s`, taken at run time `t_s` over `dt` since the last one: its
  /// limits, jump, velocity (into `v`), acceleration and stopping distance.
  StreamVerdict check_joint(const stream::Setpoint& s, std::size_t i, double t_s, double dt, double& v) const noexcept;

  Limits limits_;
  stream::StreamMode mode_ = stream::StreamMode::Off;
  std::array<Joint, stream::kJoints> anchor_{};
  double t0_ = 0.0;            ///< run time of the anchor (the last setpoint taken, or the slowing's start)
  double last_taken_s_ = 0.0;  ///< run time the last setpoint was taken
  double last_dt_ = 0.0;       ///< the interval its velocity was taken over [s]
  bool have_setpoint_ = false;
  std::uint64_t last_sequence_ = 0;
  double last_t_s_ = 0.0;        ///< the last setpoint's own time
  double clock_credit_s_ = 0.0;  ///< how far the client's clock may still run ahead of the loop's [s]
  stream::Joints last_q_{}, last_v_{};
  std::uint32_t rejected_ = 0;
};

}  // namespace qarm::daemon::loop
