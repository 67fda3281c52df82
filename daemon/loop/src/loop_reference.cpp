#include "qarm/daemon/loop/loop_reference.hpp"

#include <cmath>

namespace qarm::daemon::loop {

LoopReference::LoopReference(const Trajectory& configured, const StreamReference::Limits& stream,
                             CommandChannel* retire_to) noexcept
    : configured_(configured),
      retire_to_(retire_to),
      trajectory_(&configured),
      end_s_(controller::trajectory_end(configured)),
      stream_(stream) {}

void LoopReference::follow(std::unique_ptr<Trajectory> trajectory, bool transient) noexcept {
  streaming_ = false;
  retire_through(retire_to_, std::move(transient_));
  if (transient) {
    transient_ = std::move(trajectory);
    trajectory_ = transient_.get();
  } else {
    retire_through(retire_to_, std::move(started_));
    started_ = std::move(trajectory);
    trajectory_ = started_.get();
  }
  end_s_ = controller::trajectory_end(*trajectory_);
}

void LoopReference::follow_base() noexcept {
  streaming_ = false;
  retire_through(retire_to_, std::move(transient_));
  trajectory_ = &base();
  end_s_ = controller::trajectory_end(*trajectory_);
}

void LoopReference::begin_stream(const controller::ReferenceSample& from, double t_s) noexcept {
  streaming_ = true;
  stream_.begin(from, t_s);
}

bool LoopReference::evaluate(double t_s, controller::ReferenceSample& out) noexcept {
  if (!streaming_) {
    timing_.evaluate(*trajectory_, t_s, out);
    return false;
  }
  return stream_.evaluate(t_s, out);
}

void LoopReference::slow_to_rest(double t_s, double decelerate_s) noexcept {
  timing_.change_rate(t_s, 0.0, decelerate_s);
  if (streaming_) stream_.slow_to_rest(t_s);
}

bool LoopReference::trajectory_ended(double t_s) const noexcept {
  return !streaming_ && std::isfinite(end_s_) && reference_time(t_s) >= end_s_;
}

double LoopReference::reference_time(double t_s) const noexcept {
  double rate = 1.0;
  double rate_dot = 0.0;
  return timing_.time(t_s, rate, rate_dot);
}

}  // namespace qarm::daemon::loop
