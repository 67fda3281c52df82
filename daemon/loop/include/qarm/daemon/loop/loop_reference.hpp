#pragma once
// Where the loop's reference comes from: a trajectory on its own time (the configured one, the
// last a file started, or a move's) or the setpoint stream. It keeps the trajectories the loop
// holds (handing back the ones it no longer follows through the command channel, to be freed
// off the loop), the reference's time against the run's (ReferenceTiming: slowed for a stop or
// a hold, sped up again for a resume) and the stream's reference. Everything is real-time safe.

#include <memory>

#include "qarm/controller/types.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/loop_settings.hpp"
#include "qarm/daemon/loop/reference_timing.hpp"
#include "qarm/daemon/loop/stream_reference.hpp"

namespace qarm::daemon::loop {

class LoopReference {
 public:
  /// `configured` (the run's trajectory when no file or move names another) must outlive it;
  /// `retire_to` (may be null) takes back the trajectories it no longer holds.
  LoopReference(const Trajectory& configured, const StreamReference::Limits& stream,
                CommandChannel* retire_to) noexcept;

  /// `trajectory` followed from now on; `transient` for a move's or a stream's hold, which a
  /// later plain start does not repeat. The one it replaces goes back.
  void follow(std::unique_ptr<Trajectory> trajectory, bool transient) noexcept;
  /// The last trajectory a file started, or the configured one.
  void follow_base() noexcept;
  /// What a plain start runs: the last trajectory a file started, or the configured one.
  [[nodiscard]] const Trajectory& base() const noexcept { return started_ ? *started_ : configured_; }
  [[nodiscard]] const Trajectory& trajectory() const noexcept { return *trajectory_; }

  /// The stream from now on, from `from` (at rest) at run time `t_s`.
  void begin_stream(const controller::ReferenceSample& from, double t_s) noexcept;
  [[nodiscard]] bool streaming() const noexcept { return streaming_; }
  /// The stream's mode; Off while a trajectory is followed.
  [[nodiscard]] stream::StreamMode stream_mode() const noexcept {
    return streaming_ ? stream_.mode() : stream::StreamMode::Off;
  }
  [[nodiscard]] StreamReference& stream() noexcept { return stream_; }
  [[nodiscard]] const StreamReference& stream() const noexcept { return stream_; }
  /// The reference's own time against the run's.
  [[nodiscard]] ReferenceTiming& timing() noexcept { return timing_; }

  /// The reference at run time `t_s` into `out`. True when a stream went silent for its
  /// timeout at this call and began slowing to rest.
  bool evaluate(double t_s, controller::ReferenceSample& out) noexcept;
  /// From run time `t_s`: a trajectory slows to rest along its path over `decelerate_s` (its
  /// time's rate to 0), a stream at its acceleration limit.
  void slow_to_rest(double t_s, double decelerate_s) noexcept;
  /// A trajectory that ends (waypoints, a move) has come to rest for good by run time `t_s`;
  /// never for a stream or a trajectory without end.
  [[nodiscard]] bool trajectory_ended(double t_s) const noexcept;
  /// The reference's own time at run time `t_s` [s].
  [[nodiscard]] double reference_time(double t_s) const noexcept;

 private:
  const Trajectory& configured_;
  CommandChannel* retire_to_;
  std::unique_ptr<Trajectory> started_;    ///< the trajectory a start FILE handed over, if any
  std::unique_ptr<Trajectory> transient_;  ///< a move's, or a stream's hold, while followed
  const Trajectory* trajectory_;           ///< configured_, or one of the two above
  double end_s_;                           ///< reference time at which trajectory_ is at rest for good, or infinity
  ReferenceTiming timing_;
  StreamReference stream_;
  bool streaming_ = false;  ///< the reference is the stream's (from a start --stream until another start or move)
};

}  // namespace qarm::daemon::loop
