#include "qarm/daemon/loop/control_loop.hpp"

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

/// Device fault bits and a gone device are never tolerated; timeouts and bad frames are, up to
/// safety.hal_error_cycles reads in a row.
bool never_tolerated(hal::HalStatus status) noexcept {
  return status == hal::HalStatus::DeviceFault || status == hal::HalStatus::Disconnected;
}

}  // namespace

ControlLoop::ControlLoop(const config::DaemonConfig& config, hal::JointHardware& hardware, LoopClock& clock,
                         TelemetryChannel& channel, GroundTruth* truth, CommandChannel* commands)
    : config_(config),
      hardware_(hardware),
      clock_(clock),
      channel_(channel),
      truth_(truth),
      commands_(commands),
      service_(config.loop.mode == config::DaemonMode::Service),
      nominal_(config.run.robot, config.run.controller_model),
      trajectory_(&config.run.trajectory),
      estimator_(config.run.velocity_estimator, config.run.robot.joint_count()),
      supervisor_(config.safety, config.run.robot, config.run.controller.ppc.performance, config.run.control_period_s),
      statistics_(config.run.controller.ppc.performance, instantaneous_torque_limits(config.run.robot)),
      period_ns_(config.loop.period_ns()),
      period_s_(config.run.control_period_s),
      duration_cycles_(config.loop.duration_s > 0.0 ? std::lround(config.loop.duration_s / config.run.control_period_s)
                                                    : 0) {
  controller_ = config::make_controller(config.run.controller, nominal_).release();
  const int n = config.run.robot.joint_count();
  state_.set_zero(n);
  reference_.set_zero(n);
  torque_.setZero(n);
  zero_torque_.setZero(n);
  blend_torque_.setZero(n);
  record_.sample.prepare(config.run.controller.ppc.performance);
  status_.joint_count = n;
  for (int i = 0; i < n && i < LoopStatus::kMaxJoints; ++i) {
    status_.dq_bound[static_cast<std::size_t>(i)] =
        config.run.controller.ppc.performance.joints[static_cast<std::size_t>(i)].velocity_bound_rad_s;
  }
}

ControlLoop::~ControlLoop() {
  delete controller_;
  delete blend_from_;
  if (trajectory_ != &config_.run.trajectory) delete trajectory_;
  if (have_command_) {
    delete command_.law;
    delete command_.trajectory;
  }
}

void ControlLoop::run() noexcept {
  if (start_up()) {
    const std::int64_t origin = clock_.now_ns();
    std::int64_t deadline = origin;
    for (;;) {
      clock_.sleep_until(deadline);
      const std::int64_t wake = clock_.now_ns();
      const std::int64_t slept_for = deadline;
      // Woken a whole period or more late (a stall): the periods missed are skipped before the
      // cycle, which then runs at the last deadline passed, so its reading, taken now, is judged
      // against the reference of its own time and not one from before the stall.
      if (wake - deadline >= period_ns_) {
        const std::int64_t skipped = (wake - deadline) / period_ns_;
        deadline += skipped * period_ns_;
        timing_.missed_periods += static_cast<long>(skipped);
      }
      const long index = static_cast<long>((deadline - origin) / period_ns_);
      if (cycle(index, slept_for, wake) == CycleEnd::Finished) break;
      const std::int64_t end = clock_.now_ns();
      // Lateness counts from the deadline slept for: a stall of k periods is k overruns in a row.
      if (!account_overrun(index, static_cast<double>(index - run_origin_) * period_s_, slept_for, end)) break;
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

std::unique_ptr<controller::JointController> ControlLoop::make_law(const config::ControllerConfig& law) {
  return config::make_controller(law, nominal_);
}

bool ControlLoop::torque_on() const noexcept {
  const SupervisorState s = state();
  return s == SupervisorState::Running || s == SupervisorState::Holding || s == SupervisorState::Stopping;
}

bool ControlLoop::ends_in(SupervisorState to) const noexcept {
  if (!service_) return true;
  // A service ends only when asked to, once its torque is off.
  return stop_requested_.load(std::memory_order_acquire) &&
         (to == SupervisorState::Ready || to == SupervisorState::Fault);
}

bool ControlLoop::start_up() noexcept {
  // Nothing is enabled before the state has been read and checked.
  const hal::HalStatus status = hardware_.read(state_);
  if (status != hal::HalStatus::Ok) {
    enter_fault(0, 0.0, Verdict::fail(hal_fault_reason(status), -1, 0.0, 0.0));
    return service_;  // a service stays up, latched, for clear-fault
  }
  const Verdict verdict = supervisor_.check_start(state_);
  if (!verdict.ok) {
    enter_fault(0, 0.0, verdict);
    return service_;
  }
  estimator_.reset(state_.position);
  estimator_.update(state_);
  controller_->reset(state_);
  transition(0, 0.0, SupervisorState::Ready, "state_read_and_checked");
  if (service_) return true;  // torque on with the first start command
  const hal::HalStatus enabled = hardware_.enable();
  if (enabled != hal::HalStatus::Ok) {
    enter_fault(0, 0.0, Verdict::fail(hal_fault_reason(enabled), -1, 0.0, 0.0));
    return false;
  }
  runs_ = 1;
  transition(0, 0.0, SupervisorState::Running, "start");
  return true;
}

bool ControlLoop::handle_requests(long index, double t_s) noexcept {
  if (torque_off_requested_.load(std::memory_order_acquire)) {
    if (torque_on()) {
      torque_off(index, t_s, SupervisorState::Ready, "torque_off_requested");
    } else if (!hardware_parked_) {  // parked: off already, and the command thread is recovering it
      remove_torque();
    }
    return false;
  }
  const bool stop = stop_requested_.load(std::memory_order_acquire);
  if (stop && (state() == SupervisorState::Running || state() == SupervisorState::Holding)) {
    begin_stop(index, t_s, "stop_requested");
  } else if (state() == SupervisorState::Running && duration_cycles_ > 0 && index - run_origin_ >= duration_cycles_) {
    begin_stop(index, t_s, "duration_reached");
  }
  const auto& stop_config = config_.safety.stop;
  if (state() == SupervisorState::Stopping &&
      t_s >= stop_start_s_ + stop_config.decelerate_s + stop_config.hold_s - 1e-9) {
    torque_off(index, t_s, SupervisorState::Ready, "stop_complete");
  }
  if (state() == SupervisorState::Ready || state() == SupervisorState::Fault) return !ends_in(state());
  return true;
}

void ControlLoop::begin_stop(long index, double t_s, std::string_view cause) noexcept {
  const auto& stop = config_.safety.stop;
  if (stop.decelerate_s <= 0.0 && stop.hold_s <= 0.0) {
    torque_off(index, t_s, SupervisorState::Ready, cause);
    return;
  }
  stop_start_s_ = t_s;
  change_rate(t_s, 0.0, stop.decelerate_s);
  transition(index, t_s, SupervisorState::Stopping, cause);
}

double ControlLoop::reference_time(double t_s, double& rate, double& rate_dot) const noexcept {
  if (!scaling_.active) {
    rate = 1.0;
    rate_dot = 0.0;
    return t_s;
  }
  const TimeScaling& c = scaling_;
  const double d = c.duration_s;
  const double tau = t_s - c.t0;
  const double ramp = d > 0.0 ? std::min(tau, d) : 0.0;
  const bool ramping = d > 0.0 && tau < d;
  rate = ramping ? c.r0 + (c.r1 - c.r0) * ramp / d : c.r1;
  rate_dot = ramping ? (c.r1 - c.r0) / d : 0.0;
  const double during = d > 0.0 ? c.r0 * ramp + (c.r1 - c.r0) * ramp * ramp / (2.0 * d) : 0.0;
  return c.s0 + during + c.r1 * (tau - ramp);
}

void ControlLoop::change_rate(double t_s, double to_rate, double over_s) noexcept {
  // The reference's own time s changes its rate linearly (s'' constant), so the reference
  // stays on its path and its velocity changes linearly: to rest for a stop or hold, back to
  // full speed for a resume.
  double rate = 1.0;
  double rate_dot = 0.0;
  const double s = reference_time(t_s, rate, rate_dot);
  scaling_ = TimeScaling{true, t_s, s, rate, to_rate, over_s};
}

void ControlLoop::evaluate_reference(double t_s) noexcept {
  double rate = 1.0;
  double rate_dot = 0.0;
  const double s = reference_time(t_s, rate, rate_dot);
  controller::evaluate_trajectory(*trajectory_, s, reference_);
  if (!scaling_.active) return;
  reference_.acceleration = reference_.acceleration * (rate * rate) + reference_.velocity * rate_dot;
  reference_.velocity *= rate;
}

ControlLoop::CycleEnd ControlLoop::cycle(long index, std::int64_t deadline_ns, std::int64_t wake_ns) noexcept {
  progress_.store(index + 1, std::memory_order_relaxed);
  if (!have_command_ && commands_ != nullptr) have_command_ = commands_->pop(command_);
  const double t = static_cast<double>(index - run_origin_) * period_s_;
  if (!handle_requests(index, t)) return CycleEnd::Finished;
  ++cycles_run_;
  if (!torque_on()) return idle_cycle(index, t);
  const std::int64_t work_start = monotonic_now_ns();
  const std::int64_t latency = wake_ns - deadline_ns;

  hal::HalStatus status = hardware_.read(state_);
  std::int64_t io_ns = hardware_.last_read_ns();
  if (status != hal::HalStatus::Ok) {
    ++hal_errors_;
    channel_.push(
        LoopEvent{LoopEvent::Kind::HalError, index, t, state(), state(), hal_fault_reason(status), -1, 0.0, 0.0});
    const bool fatal = never_tolerated(status);
    if (fatal || ++consecutive_hal_errors_ >= config_.safety.hal_error_cycles) {
      enter_fault(index, t,
                  Verdict::fail(hal_fault_reason(status), -1, static_cast<double>(consecutive_hal_errors_),
                                static_cast<double>(config_.safety.hal_error_cycles)));
      record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, true);
      publish_status(index, t);
      return ends_in(SupervisorState::Fault) ? CycleEnd::Finished : CycleEnd::Continue;
    }
    // Within the tolerance the device holds the last torque; a stale reading runs no law.
    record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, false);
    publish_status(index, t);
    return CycleEnd::Continue;
  }
  consecutive_hal_errors_ = 0;
  // Commands take effect here, between the reading and the law: at a cycle boundary.
  if (have_command_) handle_command(index, t);

  evaluate_reference(t);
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
    const controller::StepResult result = step_law(t);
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
  publish_status(index, t);
  if (!verdict.ok && ends_in(SupervisorState::Fault)) return CycleEnd::Finished;
  return CycleEnd::Continue;
}

controller::StepResult ControlLoop::step_law(double t_s) noexcept {
  const controller::StepResult result = controller_->step(t_s, state_, reference_, torque_);
  if (blend_from_ == nullptr) return result;
  // A reload's blend: the torque moves linearly from the old law's to the new one's.
  const controller::StepResult old_result = blend_from_->step(t_s, state_, reference_, blend_torque_);
  const double w = std::clamp((t_s - blend_start_s_ + period_s_) / blend_duration_s_, 0.0, 1.0);
  if (result.is_ok() && old_result.is_ok() && w < 1.0) {
    torque_ = w * torque_ + (1.0 - w) * blend_torque_;
    controller_->torque_applied(torque_);
    blend_from_->torque_applied(torque_);
  }
  if (!result.is_ok() || !old_result.is_ok() || w >= 1.0) {
    retire(blend_from_, nullptr);
    blend_from_ = nullptr;
  }
  return result;
}

ControlLoop::CycleEnd ControlLoop::idle_cycle(long index, double t_s) noexcept {
  // Torque off: keep reading, so status shows the arm, and keep the device fed with
  // torque-off commands. While the command thread recovers the hardware, leave it alone.
  if (!hardware_parked_) {
    const hal::HalStatus status = hardware_.read(state_);
    if (status != hal::HalStatus::Ok) {
      ++hal_errors_;
      const bool fatal = never_tolerated(status);
      if (state() == SupervisorState::Ready &&
          (fatal || ++consecutive_hal_errors_ >= config_.safety.hal_error_cycles)) {
        enter_fault(index, t_s, Verdict::fail(hal_fault_reason(status), -1, 0.0, 0.0));
      }
    } else {
      consecutive_hal_errors_ = 0;
    }
    hardware_.write(zero_torque_);
  }
  if (have_command_) handle_command(index, t_s);
  // A start in this cycle moved the run's origin to the next one.
  publish_status(index, std::max(0.0, static_cast<double>(index - run_origin_) * period_s_));
  return CycleEnd::Continue;
}

void ControlLoop::acknowledge(const LoopCommand& command, long index, double t_s, bool accepted,
                              std::string_view reason, int joint, double value, double limit) noexcept {
  commands_->push(CommandAck{command.id, command.kind, accepted, reason, joint, value, limit, index, t_s, runs_});
  have_command_ = false;
  published_state_ = SupervisorState::Initialising;  // publish a status this cycle
}

void ControlLoop::handle_command(long index, double t_s) noexcept {
  const LoopCommand& c = command_;
  const SupervisorState s = state();
  switch (c.kind) {
    case LoopCommand::Kind::Start:
      if (s == SupervisorState::Holding && c.trajectory == nullptr) {
        change_rate(t_s, 1.0, config_.safety.stop.decelerate_s);
        transition(index, t_s, SupervisorState::Running, "resume");
        acknowledge(c, index, t_s, true, "resumed");
      } else if (s == SupervisorState::Ready) {
        start_run(c, index, t_s);
        return;
      } else {
        const std::string_view why = s == SupervisorState::Fault     ? "fault_latched"
                                     : s == SupervisorState::Holding ? "holding_stop_first"
                                                                     : "already_running";
        retire(nullptr, c.trajectory);
        acknowledge(c, index, t_s, false, why);
      }
      break;
    case LoopCommand::Kind::Stop:
      if (s == SupervisorState::Running || s == SupervisorState::Holding) {
        begin_stop(index, t_s, "stop_command");
        acknowledge(c, index, t_s, true, "stopping");
      } else if (s == SupervisorState::Fault) {
        acknowledge(c, index, t_s, false, "fault_latched");
      } else {
        acknowledge(c, index, t_s, true, s == SupervisorState::Stopping ? "stopping" : "torque_already_off");
      }
      break;
    case LoopCommand::Kind::Hold:
      if (s == SupervisorState::Running) {
        change_rate(t_s, 0.0, config_.safety.stop.decelerate_s);
        transition(index, t_s, SupervisorState::Holding, "hold_command");
        acknowledge(c, index, t_s, true, "holding");
      } else {
        acknowledge(c, index, t_s, s == SupervisorState::Holding,
                    s == SupervisorState::Holding ? "holding" : "not_running");
      }
      break;
    case LoopCommand::Kind::ParkHardware:
      if (s == SupervisorState::Fault) hardware_parked_ = true;
      acknowledge(c, index, t_s, s == SupervisorState::Fault, s == SupervisorState::Fault ? "parked" : "no_fault");
      break;
    case LoopCommand::Kind::ClearFault: clear_fault(c, index, t_s); break;
    case LoopCommand::Kind::Reload: reload(c, index, t_s); break;
  }
}

void ControlLoop::start_run(const LoopCommand& c, long index, double t_s) noexcept {
  Trajectory* offered = c.trajectory;
  const auto refuse = [&](std::string_view why, int joint, double value, double limit) {
    acknowledge(c, index, t_s, false, why, joint, value, limit);
    retire(nullptr, offered);
  };
  const Verdict verdict = supervisor_.check_start(state_);
  if (!verdict.ok) return refuse(verdict.reason, verdict.joint, verdict.value, verdict.limit);
  // The initial error must lie inside the envelope's start, h_u lambda0 (Theorem 1).
  controller::evaluate_trajectory(offered != nullptr ? *offered : *trajectory_, 0.0, reference_);
  const auto& performance = config_.run.controller.ppc.performance;
  for (int i = 0; i < static_cast<int>(state_.position.size()); ++i) {
    const double e = std::abs(reference_.position[i] - state_.position[i]);
    const double bound = performance.error_bound(i, 0.0);
    if (!(e < bound)) return refuse("start_outside_envelope", i, e, bound);
  }
  const hal::HalStatus enabled = hardware_.enable();
  if (enabled != hal::HalStatus::Ok) {
    refuse(hal_fault_reason(enabled), -1, 0.0, 0.0);
    enter_fault(index, t_s, Verdict::fail(hal_fault_reason(enabled), -1, 0.0, 0.0));
    return;
  }
  if (offered != nullptr) {
    if (trajectory_ != &config_.run.trajectory) retire(nullptr, const_cast<Trajectory*>(trajectory_));
    trajectory_ = offered;
  }
  estimator_.reset(state_.position);
  estimator_.update(state_);
  controller_->reset(state_);
  statistics_.reset();
  scaling_ = TimeScaling{};
  run_origin_ = index + 1;  // the next cycle is the run's t = 0
  ++runs_;
  transition(index, 0.0, SupervisorState::Running, "start_command");
  acknowledge(c, index, 0.0, true, "started");
}

void ControlLoop::clear_fault(const LoopCommand& c, long index, double t_s) noexcept {
  if (state() != SupervisorState::Fault) {
    hardware_parked_ = false;
    acknowledge(c, index, t_s, false, "no_fault");
    return;
  }
  hardware_parked_ = false;
  if (!c.recovered) {
    acknowledge(c, index, t_s, false, "recovery_failed");
    return;
  }
  const hal::HalStatus status = hardware_.read(state_);
  if (status != hal::HalStatus::Ok) {
    acknowledge(c, index, t_s, false, hal_fault_reason(status));
    return;
  }
  const Verdict verdict = supervisor_.check_start(state_);
  if (!verdict.ok) {
    acknowledge(c, index, t_s, false, verdict.reason, verdict.joint, verdict.value, verdict.limit);
    return;
  }
  consecutive_hal_errors_ = 0;
  ++faults_cleared_;
  transition(index, t_s, SupervisorState::Ready, "fault_cleared");
  acknowledge(c, index, t_s, true, "cleared");
}

void ControlLoop::reload(const LoopCommand& c, long index, double t_s) noexcept {
  controller::JointController* next = c.law;
  if (next == nullptr || blend_from_ != nullptr) {
    acknowledge(c, index, t_s, false, next == nullptr ? "no_law" : "blend_in_progress");
    retire(next, nullptr);
    return;
  }
  // d_hat and the law's memory of the last step carry over; the envelope's time runs on.
  next->continue_from(*controller_);
  if (torque_on() && c.blend_s > 0.0) {
    blend_from_ = controller_;
    blend_start_s_ = t_s;
    blend_duration_s_ = c.blend_s;
  } else {
    retire(controller_, nullptr);
  }
  controller_ = next;
  ++reloads_;
  acknowledge(c, index, t_s, true, torque_on() && c.blend_s > 0.0 ? "blending" : "swapped");
}

void ControlLoop::retire(controller::JointController* law, Trajectory* trajectory) noexcept {
  if (law == nullptr && trajectory == nullptr) return;
  if (commands_ != nullptr) commands_->push(Retired{law, trajectory});
}

void ControlLoop::publish_status(long index, double t_s) noexcept {
  if (commands_ == nullptr) return;
  const SupervisorState s = state();
  if (index % kStatusDecimation != 0 && s == published_state_) return;
  published_state_ = s;
  LoopStatus& st = status_;
  st.cycle = index;
  st.uptime_s = static_cast<double>(index) * period_s_;
  st.t_s = torque_on() ? t_s : st.t_s;
  double rate = 1.0;
  double rate_dot = 0.0;
  st.reference_s = torque_on() ? reference_time(t_s, rate, rate_dot) : st.reference_s;
  st.state = s;
  st.runs = runs_;
  const TelemetrySample& sample = record_.sample;
  const bool active = torque_on();
  for (int i = 0; i < st.joint_count && i < LoopStatus::kMaxJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    st.q[k] = state_.position[i];
    st.dq[k] = state_.velocity[i];
    st.q_ref[k] = active ? sample.xd[i] : 0.0;
    st.e[k] = active ? sample.e[i] : 0.0;
    st.bound[k] = active ? sample.bound[i] : 0.0;
    st.envelope[k] = active ? config_.run.controller.ppc.performance.envelope(i, t_s) : 0.0;
    st.tau[k] = active ? torque_[i] : 0.0;
    st.dhat[k] = controller_->lumped_uncertainty_estimate()[i];
  }
  st.has_fault = fault_.has_value();
  if (fault_) {
    st.fault_t_s = fault_->t_s;
    st.fault_joint = fault_->joint;
    st.fault_reason = fault_->reason;
  }
  st.faults = faults_;
  st.faults_cleared = faults_cleared_;
  st.overruns = timing_.overruns;
  st.missed_periods = timing_.missed_periods;
  st.hal_errors = hal_errors_;
  st.reloads = reloads_;
  st.blending = blend_from_ != nullptr;
  st.hardware_parked = hardware_parked_;
  if (index % kTimingRefreshCycles == 0) {
    const auto summarise = [](const LatencyHistogram& h, TimingSummary& out) {
      out = TimingSummary{h.quantile(0.5), h.quantile(0.99), h.quantile(0.999), h.max(), h.count()};
    };
    summarise(timing_.wake_latency, st.wake_latency);
    summarise(timing_.compute, st.compute);
    summarise(timing_.hal_io, st.hal_io);
  }
  commands_->push(st);
}

void ControlLoop::record_sample(long index, double t_s, std::int64_t wake_latency_ns, std::int64_t work_ns,
                                std::int64_t io_ns, bool final) noexcept {
  TelemetrySample& s = record_.sample;
  s.record(t_s, reference_, state_, torque_, config_.run.controller.ppc.performance);
  if (truth_ != nullptr) {
    truth_->fill(s);
  } else {
    s.has_true_state = false;
    s.d.setZero();
  }
  statistics_.add(s);
  record_.cycle = index;
  record_.run = runs_;
  record_.state = state();
  record_.wake_latency_ns = wake_latency_ns;
  record_.hal_io_ns = io_ns;
  record_.compute_ns = std::max<std::int64_t>(work_ns - io_ns, 0);
  timing_.wake_latency.add(record_.wake_latency_ns);
  timing_.hal_io.add(record_.hal_io_ns);
  timing_.compute.add(record_.compute_ns);
  if (final || (index - run_origin_) % config_.telemetry.decimation == 0) channel_.push(record_, !clock_.is_real());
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
  channel_.push(LoopEvent{LoopEvent::Kind::Overrun, index, t_s, state(), state(), "overrun", -1, late_s, period_s_});

  // With the torque off a late cycle endangers nothing: it is counted, not acted on.
  if (!torque_on()) return true;
  const auto& policy = config_.loop.overruns;
  overrun_window_[static_cast<std::size_t>(overrun_window_head_)] = index;
  overrun_window_head_ = (overrun_window_head_ + 1) % policy.max_in_window;
  overrun_window_size_ = std::min(overrun_window_size_ + 1, policy.max_in_window);
  if (consecutive_overruns_ >= policy.max_consecutive) {
    enter_fault(index, t_s, Verdict::fail("overrun_consecutive", -1, consecutive_overruns_, policy.max_consecutive));
    return !ends_in(SupervisorState::Fault);
  }
  if (overrun_window_size_ == policy.max_in_window) {
    // After the write above, the oldest of the last max_in_window overruns sits at head.
    const long oldest = overrun_window_[static_cast<std::size_t>(overrun_window_head_ % policy.max_in_window)];
    if (index - oldest < policy.window_cycles) {
      enter_fault(index, t_s, Verdict::fail("overrun_window", -1, policy.max_in_window, policy.window_cycles));
      return !ends_in(SupervisorState::Fault);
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
    channel_.push(
        LoopEvent{LoopEvent::Kind::HalError, index, t_s, state(), state(), "torque_off_unconfirmed", -1, 0.0, 0.0});
  }
  if (state() != SupervisorState::Fault) {
    // The latest fault is the one latched; a second verdict in the same cycle adds nothing.
    fault_ = FaultRecord{t_s, verdict.joint, verdict.reason};
    ++faults_;
  }
  if (blend_from_ != nullptr) {
    retire(blend_from_, nullptr);
    blend_from_ = nullptr;
  }
  transition(index, t_s, SupervisorState::Fault, verdict.reason, verdict.joint, verdict.value, verdict.limit);
}

void ControlLoop::transition(long index, double t_s, SupervisorState to, std::string_view cause, int joint,
                             double value, double limit) noexcept {
  const SupervisorState from = state();
  if (transition_count_ < kRecordedTransitions) {
    transitions_[static_cast<std::size_t>(transition_count_)] = Transition{index, t_s, from, to, cause};
  }
  ++transition_count_;
  supervisor_state_.store(to, std::memory_order_release);
  channel_.push(LoopEvent{LoopEvent::Kind::Transition, index, t_s, from, to, cause, joint, value, limit});
}

}  // namespace qarm::daemon
