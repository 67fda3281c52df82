#include "qarm/daemon/control_loop.hpp"

#include <algorithm>
#include <cmath>

#include "qarm/config/gains_loader.hpp"
#include "qarm/controller/trajectory.hpp"

namespace qarm::daemon {
namespace {

std::string_view hal_fault_reason(hal::HalStatus status) noexcept {
  switch (status) {
    case hal::HalStatus::Ok: return "hal_ok";
    case hal::HalStatus::Timeout: return "hal_timeout";
    case hal::HalStatus::Disconnected: return "hal_disconnected";
    case hal::HalStatus::DeviceFault: return "hal_device_fault";
    case hal::HalStatus::BadFrame: return "hal_bad_frame";
  }
  return "hal_unknown";
}

}  // namespace

ControlLoop::ControlLoop(const config::DaemonConfig& config, hal::JointHardware& hardware,
                         LoopClock& clock, TelemetryChannel& channel, GroundTruth* truth)
    : config_(config),
      hardware_(hardware),
      clock_(clock),
      channel_(channel),
      truth_(truth),
      nominal_(config.run.robot, config.run.controller_model),
      estimator_(config.run.velocity_estimator, config.run.robot.joint_count()),
      supervisor_(config.safety, config.run.robot, config.run.controller.ppc.performance,
                  config.run.control_period_s),
      statistics_(config.run.controller.ppc.performance, instantaneous_torque_limits(config.run.robot)),
      period_ns_(config.loop.period_ns()),
      period_s_(config.run.control_period_s),
      duration_cycles_(config.loop.duration_s > 0.0
                           ? std::lround(config.loop.duration_s / config.run.control_period_s)
                           : 0) {
  controller_ = config::make_controller(config.run.controller, nominal_);
  const int n = config.run.robot.joint_count();
  state_.set_zero(n);
  reference_.set_zero(n);
  torque_.setZero(n);
  zero_torque_.setZero(n);
  record_.sample.prepare(config.run.controller.ppc.performance);
}

ControlLoop::~ControlLoop() = default;

void ControlLoop::run() noexcept {
  if (start_up()) {
    const std::int64_t origin = clock_.now_ns();
    std::int64_t deadline = origin;
    for (;;) {
      clock_.sleep_until(deadline);
      const std::int64_t wake = clock_.now_ns();
      const long index = static_cast<long>((deadline - origin) / period_ns_);
      if (cycle(index, deadline, wake) == CycleEnd::Finished) break;
      const std::int64_t end = clock_.now_ns();
      if (!account_overrun(index, static_cast<double>(index) * period_s_, deadline, end)) break;
      deadline += period_ns_;
      if (end > deadline) {
        // Late past the next deadline: resume on the grid at the first deadline still ahead.
        const std::int64_t skipped = (end - deadline) / period_ns_ + 1;
        deadline += skipped * period_ns_;
        timing_.missed_periods += static_cast<long>(skipped);
      }
    }
  }
  channel_.close();
  finished_.store(true, std::memory_order_release);
}

bool ControlLoop::start_up() noexcept {
  // Nothing is enabled before the state has been read and checked.
  const hal::HalStatus status = hardware_.read(state_);
  if (status != hal::HalStatus::Ok) {
    enter_fault(0, 0.0, Verdict::fail(hal_fault_reason(status), -1, 0.0, 0.0));
    return false;
  }
  const Verdict verdict = supervisor_.check_start(state_);
  if (!verdict.ok) {
    enter_fault(0, 0.0, verdict);
    return false;
  }
  estimator_.reset(state_.position);
  estimator_.update(state_);
  controller_->reset(state_);
  transition(0, 0.0, SupervisorState::Ready, "state_read_and_checked");
  const hal::HalStatus enabled = hardware_.enable();
  if (enabled != hal::HalStatus::Ok) {
    enter_fault(0, 0.0, Verdict::fail(hal_fault_reason(enabled), -1, 0.0, 0.0));
    return false;
  }
  transition(0, 0.0, SupervisorState::Running, "start");
  return true;
}

bool ControlLoop::handle_requests(long index, double t_s) noexcept {
  if (torque_off_requested_.load(std::memory_order_acquire)) {
    torque_off(index, t_s, SupervisorState::Ready, "torque_off_requested");
    return false;
  }
  if (state() == SupervisorState::Running) {
    if (stop_requested_.load(std::memory_order_acquire)) {
      begin_stop(index, t_s, "stop_requested");
    } else if (duration_cycles_ > 0 && index >= duration_cycles_) {
      begin_stop(index, t_s, "duration_reached");
    }
  }
  if (state() == SupervisorState::Ready) return false;
  const auto& stop = config_.safety.stop;
  if (state() == SupervisorState::Stopping &&
      t_s >= stop_start_s_ + stop.decelerate_s + stop.hold_s - 1e-9) {
    torque_off(index, t_s, SupervisorState::Ready, "stop_complete");
    return false;
  }
  return true;
}

void ControlLoop::begin_stop(long index, double t_s, std::string_view cause) noexcept {
  const auto& stop = config_.safety.stop;
  if (stop.decelerate_s <= 0.0 && stop.hold_s <= 0.0) {
    torque_off(index, t_s, SupervisorState::Ready, cause);
    return;
  }
  stop_start_s_ = t_s;
  transition(index, t_s, SupervisorState::Stopping, cause);
}

void ControlLoop::stopping_reference(double t_s) noexcept {
  // The reference's own time s slows from rate 1 to 0 over decelerate_s (s'' = -1/D), so the
  // reference stays on its path and its velocity falls linearly to zero, then holds.
  const double decel = config_.safety.stop.decelerate_s;
  const double tau = std::min(t_s - stop_start_s_, decel);
  const double rate = decel > 0.0 ? 1.0 - tau / decel : 0.0;
  const double rate_dot = decel > 0.0 && tau < decel ? -1.0 / decel : 0.0;
  const double s = stop_start_s_ + (decel > 0.0 ? tau - tau * tau / (2.0 * decel) : 0.0);
  controller::evaluate_trajectory(config_.run.trajectory, s, reference_);
  reference_.acceleration = reference_.acceleration * (rate * rate) + reference_.velocity * rate_dot;
  reference_.velocity *= rate;
}

ControlLoop::CycleEnd ControlLoop::cycle(long index, std::int64_t deadline_ns, std::int64_t wake_ns) noexcept {
  const double t = static_cast<double>(index) * period_s_;
  if (!handle_requests(index, t)) return CycleEnd::Finished;
  const std::int64_t work_start = monotonic_now_ns();
  const std::int64_t latency = wake_ns - deadline_ns;

  hal::HalStatus status = hardware_.read(state_);
  std::int64_t io_ns = hardware_.last_read_ns();
  if (status != hal::HalStatus::Ok) {
    channel_.push(LoopEvent{LoopEvent::Kind::HalError, index, t, state(), state(),
                            hal_fault_reason(status), -1, 0.0, 0.0});
    // Device fault bits and a gone device are never tolerated; timeouts and bad frames are,
    // up to hal_error_cycles in a row.
    const bool fatal = status == hal::HalStatus::DeviceFault || status == hal::HalStatus::Disconnected;
    if (fatal || ++consecutive_hal_errors_ >= config_.safety.hal_error_cycles) {
      enter_fault(index, t, Verdict::fail(hal_fault_reason(status), -1,
                                          static_cast<double>(consecutive_hal_errors_),
                                          static_cast<double>(config_.safety.hal_error_cycles)));
      record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, true);
      return CycleEnd::Finished;
    }
    // Within the tolerance the device holds the last torque; a stale reading runs no law.
    record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, false);
    return CycleEnd::Continue;
  }
  consecutive_hal_errors_ = 0;

  if (state() == SupervisorState::Stopping) {
    stopping_reference(t);
  } else {
    controller::evaluate_trajectory(config_.run.trajectory, t, reference_);
  }
  Verdict verdict = supervisor_.check_reading(t, state_, reference_);
  if (verdict.ok) {
    estimator_.update(state_);
    // An estimated velocity (no velocity channel) is held to the hard limit too.
    if (config_.run.velocity_estimator.kind != controller::VelocityEstimatorKind::Channel) {
      verdict = supervisor_.check_velocity(state_);
    }
  }
  if (verdict.ok) {
    record_.sample.dhat = controller_->lumped_uncertainty_estimate();  // the d_hat this torque uses
    const controller::StepResult result = controller_->step(t, state_, reference_, torque_);
    if (!result.is_ok()) {
      verdict = Verdict::fail(controller::to_string(result.reason), result.joint, 0.0, 0.0);
    } else {
      verdict = supervisor_.check_command(torque_);
    }
  }
  if (verdict.ok) {
    status = hardware_.write(torque_);
    io_ns += hardware_.last_write_ns();
    if (status != hal::HalStatus::Ok) verdict = Verdict::fail(hal_fault_reason(status), -1, 0.0, 0.0);
  }
  if (!verdict.ok) enter_fault(index, t, verdict);
  record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, !verdict.ok);
  return verdict.ok ? CycleEnd::Continue : CycleEnd::Finished;
}

void ControlLoop::record_sample(long index, double t_s, std::int64_t wake_latency_ns,
                                std::int64_t work_ns, std::int64_t io_ns, bool final) noexcept {
  TelemetrySample& s = record_.sample;
  s.record(t_s, reference_, state_, torque_, config_.run.controller.ppc.performance);
  if (truth_ != nullptr) {
    truth_->fill(s);
  } else {
    s.has_true_state = false;
    s.d.setZero();
  }
  statistics_.add(s);
  ++cycles_run_;
  progress_.store(cycles_run_, std::memory_order_relaxed);
  record_.cycle = index;
  record_.state = state();
  record_.wake_latency_ns = wake_latency_ns;
  record_.hal_io_ns = io_ns;
  record_.compute_ns = std::max<std::int64_t>(work_ns - io_ns, 0);
  timing_.wake_latency.add(record_.wake_latency_ns);
  timing_.hal_io.add(record_.hal_io_ns);
  timing_.compute.add(record_.compute_ns);
  if (final || index % config_.telemetry.decimation == 0) channel_.push(record_, !clock_.is_real());
}

bool ControlLoop::account_overrun(long index, double t_s, std::int64_t deadline_ns, std::int64_t end_ns) noexcept {
  if (end_ns <= deadline_ns + period_ns_) {
    consecutive_overruns_ = 0;
    return true;
  }
  if (timing_.overruns < LoopTiming::kRecordedOverruns) {
    timing_.overrun_cycles[static_cast<std::size_t>(timing_.overruns)] = index;
  }
  ++timing_.overruns;
  // A stall of several periods counts as that many overruns in a row: it must not pass for one.
  consecutive_overruns_ += static_cast<int>(std::min<std::int64_t>((end_ns - deadline_ns) / period_ns_, 1'000'000));
  timing_.max_consecutive_overruns = std::max(timing_.max_consecutive_overruns, consecutive_overruns_);
  const double late_s = static_cast<double>(end_ns - deadline_ns) * 1e-9;
  channel_.push(LoopEvent{LoopEvent::Kind::Overrun, index, t_s, state(), state(), "overrun", -1,
                          late_s, period_s_});

  const auto& policy = config_.loop.overruns;
  overrun_window_[static_cast<std::size_t>(overrun_window_head_)] = index;
  overrun_window_head_ = (overrun_window_head_ + 1) % policy.max_in_window;
  overrun_window_size_ = std::min(overrun_window_size_ + 1, policy.max_in_window);
  if (consecutive_overruns_ >= policy.max_consecutive) {
    enter_fault(index, t_s, Verdict::fail("overrun_consecutive", -1, consecutive_overruns_,
                                          policy.max_consecutive));
    return false;
  }
  if (overrun_window_size_ == policy.max_in_window) {
    // After the write above, the oldest of the last max_in_window overruns sits at head.
    const long oldest = overrun_window_[static_cast<std::size_t>(overrun_window_head_ % policy.max_in_window)];
    if (index - oldest < policy.window_cycles) {
      enter_fault(index, t_s, Verdict::fail("overrun_window", -1, policy.max_in_window,
                                            policy.window_cycles));
      return false;
    }
  }
  return true;
}

bool ControlLoop::remove_torque() noexcept {
  torque_.setZero();
  const hal::HalStatus written = hardware_.write(zero_torque_);
  const hal::HalStatus disabled = hardware_.disable();
  return written == hal::HalStatus::Ok || disabled == hal::HalStatus::Ok;
}

void ControlLoop::torque_off(long index, double t_s, SupervisorState to, std::string_view cause) noexcept {
  if (!remove_torque()) {
    // The device did not take the torque-off command: that is a fault, not a clean stop.
    enter_fault(index, t_s, Verdict::fail("torque_off_unconfirmed", -1, 0.0, 0.0));
    return;
  }
  transition(index, t_s, to, cause);
}

void ControlLoop::enter_fault(long index, double t_s, const Verdict& verdict) noexcept {
  if (!remove_torque()) {
    channel_.push(LoopEvent{LoopEvent::Kind::HalError, index, t_s, state(), state(), "torque_off_unconfirmed", -1,
                            0.0, 0.0});
  }
  if (!fault_) fault_ = FaultRecord{t_s, verdict.joint, verdict.reason};
  transition(index, t_s, SupervisorState::Fault, verdict.reason, verdict.joint, verdict.value, verdict.limit);
}

void ControlLoop::transition(long index, double t_s, SupervisorState to, std::string_view cause,
                             int joint, double value, double limit) noexcept {
  const SupervisorState from = state();
  if (transition_count_ < kRecordedTransitions) {
    transitions_[static_cast<std::size_t>(transition_count_)] = Transition{index, t_s, from, to, cause};
  }
  ++transition_count_;
  supervisor_state_.store(to, std::memory_order_release);
  channel_.push(LoopEvent{LoopEvent::Kind::Transition, index, t_s, from, to, cause, joint, value, limit});
}

}  // namespace qarm::daemon
