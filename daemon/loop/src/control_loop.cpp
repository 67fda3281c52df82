#include "qarm/daemon/loop/control_loop.hpp"

#include <algorithm>
#include <cmath>

#include "findings.hpp"

namespace qarm::daemon::loop {
namespace {

/// Device fault bits and a gone device are never tolerated; timeouts and bad frames are, up to
/// safety.hal_error_cycles reads in a row.
bool never_tolerated(hal::HalStatus status) noexcept {
  return status == hal::HalStatus::DeviceFault || status == hal::HalStatus::Disconnected;
}

}  // namespace

ControlLoop::ControlLoop(LoopSettings settings, std::unique_ptr<controller::RigidBodyDynamics> nominal,
                         std::unique_ptr<controller::JointController> law, hal::JointHardware& hardware,
                         LoopClock& clock, TelemetrySink& telemetry, GroundTruth* truth, CommandChannel* commands,
                         LoopOptions options)
    : settings_(std::move(settings)),
      options_(options),
      hardware_(hardware),
      clock_(clock),
      telemetry_(telemetry),
      truth_(truth),
      commands_(commands),
      nominal_(std::move(nominal)),
      law_(std::move(law)),
      source_(settings_.trajectory, settings_.stream, commands),
      blend_(settings_.robot.joint_count(), commands),
      planner_(settings_, *nominal_),
      estimator_(settings_.velocity_estimator, settings_.robot.joint_count()),
      supervisor_(settings_.safety, settings_.robot, settings_.law.performance, settings_.period_s()),
      heat_(settings_.safety.heat, settings_.robot, settings_.period_s()),
      observer_(settings_.robot, settings_.safety.collision.observer_gain_per_s),
      statistics_(settings_.law.performance, telemetry::instantaneous_torque_limits(settings_.robot)),
      timer_(clock, settings_.period_ns, settings_.overruns, timing_),
      run_performance_(settings_.law.performance),
      snapshot_cycles_(std::max(1L, std::lround(kSnapshotPeriodS / settings_.period_s()))),
      duration_cycles_(settings_.duration_s > 0.0 ? std::lround(settings_.duration_s / settings_.period_s()) : 0),
      status_(commands, options.stream, settings_.period_s(), settings_.law.performance,
              StatusSources{cycle_.state, record_.sample, cycle_.torque, cycle_.reference, run_performance_, fault_,
                            counters_, timing_, stream_latency_, heat_, observer_, *nominal_}) {
  const int n = settings_.robot.joint_count();
  cycle_.state.set_zero(n);
  cycle_.actuators.current_a.setZero(n);
  cycle_.actuators.temperature_c.setZero(n);
  cycle_.reference.set_zero(n);
  cycle_.reference_scratch.set_zero(n);
  for (controller::JointVector* v : {&cycle_.torque, &cycle_.zero_torque, &cycle_.checked_torque, &reflex_.anchor,
                                     &reflex_.offset, &reflex_.gravity}) {
    v->setZero(n);
  }
  record_.sample.prepare(settings_.law.performance);
}

// The laws and trajectories still held are freed here, on the thread that owns the loop.
ControlLoop::~ControlLoop() = default;

void ControlLoop::run() noexcept {
  if (start_up()) {
    timer_.start();
    for (;;) {
      const CycleTimer::Wake wake = timer_.wait();
      const CycleResult result = cycle(wake);
      if (options_.snapshots != nullptr && wake.index % snapshot_cycles_ == 0) {
        snapshot(options_.snapshots->back());
        options_.snapshots->publish();
      }
      if (ends_after(result)) break;
      if (!judge_lateness(wake)) break;
    }
  }
  telemetry_.close();
  shared_.finished.store(true, std::memory_order_release);
}

void ControlLoop::snapshot(RunSnapshot& out) const noexcept {
  out.cycles = cycles_run_;
  out.state = state();
  out.runs = counters_.runs;
  out.faults_cleared = counters_.faults_cleared;
  out.reloads = counters_.reloads;
  out.joint_count = statistics_.joints_into(out.joints.data(), static_cast<int>(out.joints.size()));
  out.fault = fault_;
  out.timing = timing_;
  out.transition_count = transition_count_;
  out.transitions = transitions_;
  out.preset_time_s = run_performance_.preset_time_s;
  for (std::size_t i = 0; i < out.h_u.size(); ++i) {
    out.h_u[i] = i < run_performance_.joints.size() ? run_performance_.joints[i].h_u : 0.0;
  }
  out.start_refused = start_refused_;
}

bool ControlLoop::ends_after(CycleResult result) const noexcept {
  return result == CycleResult::Stop || (result == CycleResult::Fault && ends_in(SupervisorState::Fault));
}

bool ControlLoop::judge_lateness(const CycleTimer::Wake& wake) noexcept {
  const std::int64_t end = clock_.now_ns();
  // With the torque off a late cycle endangers nothing: it is counted, not acted on.
  const CycleTimer::Lateness late = timer_.account(wake, end, torque_on());
  if (late.overran) {
    const double t = run_time(wake.index);
    telemetry_.push(
        LoopEvent{LoopEvent::Kind::Overrun, wake.index, t, state(), state(),
                  telemetry::Finding::of(telemetry::Reason::Overrun, -1, late.late_s, settings_.period_s())});
    if (!late.policy.ok()) {
      enter_fault(wake.index, t, late.policy);
      if (ends_in(SupervisorState::Fault)) return false;
    }
  }
  timer_.advance(end);
  return true;
}

bool ControlLoop::torque_on() const noexcept {
  const SupervisorState s = state();
  return s == SupervisorState::Running || s == SupervisorState::Holding || s == SupervisorState::Stopping ||
         s == SupervisorState::Reflex;
}

bool ControlLoop::ends_in(SupervisorState to) const noexcept {
  if (!settings_.service) return true;
  // A service ends only when asked to, once its torque is off.
  return shared_.stop_requested.load(std::memory_order_acquire) &&
         (to == SupervisorState::Ready || to == SupervisorState::Fault);
}

telemetry::Finding ControlLoop::supervise(const telemetry::Finding& finding, long index, double t_s) noexcept {
  if (finding.ok() || options_.supervisor == SupervisorMode::Enforce) return finding;
  if (observed_.count == 0) {
    observed_.first = finding;
    observed_.first_t_s = t_s;
    telemetry_.push(LoopEvent{LoopEvent::Kind::Observed, index, t_s, state(), state(), finding});
  }
  // Cycles, not findings: a cycle may fail more than one check.
  if (observed_.count == 0 || index != last_observed_cycle_) ++observed_.count;
  last_observed_cycle_ = index;
  return telemetry::Finding::pass();
}

telemetry::Finding ControlLoop::heat_cycle(long index, double t_s, bool measured) noexcept {
  const MotorHeat::Crossing c = measured ? heat_.step(cycle_.actuators.current_a) : heat_.step_torque(cycle_.torque);
  const auto finding = [&](telemetry::Reason why) {
    return telemetry::Finding::of(why, c.joint, 100.0 * c.load, 100.0 * c.limit);
  };
  switch (c.level) {
    case MotorHeat::Level::None: break;
    case MotorHeat::Level::Warning:
      telemetry_.push(
          LoopEvent{LoopEvent::Kind::Notice, index, t_s, state(), state(), finding(telemetry::Reason::ThermalWarning)});
      break;
    case MotorHeat::Level::Limit:
      // Not a fault: the arm is brought to rest where it is and held, as by qarmctl hold.
      if (state() != SupervisorState::Running) break;
      if (options_.supervisor == SupervisorMode::Enforce) {
        source_.slow_to_rest(t_s, settings_.safety.stop.decelerate_s);
        transition(index, t_s, SupervisorState::Holding, finding(telemetry::Reason::ThermalLimit));
      } else {
        supervise(finding(telemetry::Reason::ThermalLimit), index, t_s);
      }
      break;
    case MotorHeat::Level::Fault: return supervise(finding(telemetry::Reason::ThermalOverload), index, t_s);
  }
  return telemetry::Finding::pass();
}

void ControlLoop::watch_for_contact(long index, double t_s) noexcept {
  const CollisionSettings& c = settings_.safety.collision;
  if (!c.enabled) return;
  // The torque written last cycle was held over the period this reading ends. After a gap the
  // torque was off until now (remove_torque zeroed the last written), or the loop lost track:
  // the observer starts over from this reading, with the last torque as the history.
  const int size = static_cast<int>(written_.size());
  if (observer_cycle_ != index - 1) {
    observer_.reset();
    observer_missed_ = 0;
    for (controller::JointVector& w : written_) w = cycle_.torque;
  }
  remember_written(index);
  const int delay = std::clamp(c.read_delay_cycles, 0, size - 1);
  const controller::JointVector& answered = written_[static_cast<std::size_t>((written_head_ - delay + size) % size)];
  // Periods without a reading (tolerated failed reads) are spanned by this one update.
  const double span_s = settings_.period_s() * static_cast<double>(1 + observer_missed_);
  observer_missed_ = 0;
  if (!observer_.update(*nominal_, cycle_.state, answered, span_s)) {
    observer_.reset();
    return;
  }
  if (state() == SupervisorState::Reflex) return;  // latched already
  const controller::JointVector& r = observer_.external_torque();
  const double scale = t_s < run_performance_.preset_time_s - 1e-9 ? c.preset_time_scale : 1.0;
  const auto threshold = [&](int i) { return scale * c.threshold_nm[static_cast<std::size_t>(i)]; };
  int joint = -1;
  double worst = 0.0;
  for (int i = 0; i < r.size(); ++i) {
    const double over = std::abs(r[i]) / threshold(i);
    if (over > 1.0 && over > worst) {
      worst = over;
      joint = i;
    }
  }
  if (joint < 0) return;
  const telemetry::Finding found =
      telemetry::Finding::of(telemetry::Reason::Collision, joint, r[joint], threshold(joint));
  if (options_.supervisor != SupervisorMode::Enforce) {
    supervise(found, index, t_s);
    return;
  }
  // The run is abandoned: no reference, no law (its adaptive estimate stays as it was), no blend.
  blend_.end();
  end_recovery();
  reflex_.anchor = cycle_.state.position;
  reflex_.start_s = t_s;
  reflex_.offset.setZero();
  if (c.reaction == CollisionReaction::BackOff && c.back_off_rad > 0.0) {
    // Along the world's push on the joints that felt it past their threshold: back the way they came.
    for (int i = 0; i < r.size(); ++i) reflex_.offset[i] = std::abs(r[i]) > threshold(i) ? r[i] : 0.0;
    plan_back_off(c.back_off_rad);
  }
  fault_ = telemetry::FaultRecord{t_s, found};  // what status and the summary report, until the next
  ++counters_.collisions;
  transition(index, t_s, SupervisorState::Reflex, found);
}

void ControlLoop::plan_back_off(double length_rad) noexcept {
  if (const double push = reflex_.offset.norm(); push > 0.0) reflex_.offset *= length_rad / push;
  for (int i = 0; i < reflex_.offset.size(); ++i) {
    // The spring's end stays inside the limits the supervisor holds the arm to.
    const auto& l = settings_.robot.limits[static_cast<std::size_t>(i)];
    const double inside = settings_.safety.position_margin_rad + settings_.safety.overshoot_margin_rad;
    const double low = l.position_min_rad + inside;
    const double high = l.position_max_rad - inside;
    const double from = reflex_.anchor[i];
    reflex_.offset[i] = from >= low && from <= high ? std::clamp(from + reflex_.offset[i], low, high) - from : 0.0;
  }
}

void ControlLoop::remember_written(long index) noexcept {
  observer_cycle_ = index;
  written_head_ = (written_head_ + 1) % static_cast<int>(written_.size());
  written_[static_cast<std::size_t>(written_head_)] = cycle_.torque;  // written last cycle
}

void ControlLoop::torque_held(long index) noexcept {
  // The device held the last torque through this period without a reading: the observer's
  // history takes it and its next update spans the period too.
  if (!settings_.safety.collision.enabled || observer_cycle_ != index - 1) return;
  remember_written(index);
  ++observer_missed_;
}

telemetry::Finding ControlLoop::reflex_torque(double t_s) noexcept {
  const CollisionSettings& c = settings_.safety.collision;
  if (!nominal_->gravity_torques(cycle_.state.position, reflex_.gravity)) {
    return telemetry::Finding::of(telemetry::Reason::DynamicsFailure);
  }
  // Minimum jerk from the anchor to the backed-off point; a hold has no offset.
  const double u = std::clamp((t_s - reflex_.start_s) / c.back_off_s, 0.0, 1.0);
  const double s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
  for (int i = 0; i < cycle_.torque.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double target = reflex_.anchor[i] + s * reflex_.offset[i];
    cycle_.torque[i] = reflex_.gravity[i] + c.stiffness_nm_per_rad[k] * (target - cycle_.state.position[i]) -
                       c.damping_nm_s_per_rad[k] * cycle_.state.velocity[i];
  }
  return telemetry::Finding::pass();
}

telemetry::Finding ControlLoop::too_hot_to_start() const noexcept {
  const int i = heat_.hottest();
  if (i < 0 || heat_.load(i) < 1.0) return telemetry::Finding::pass();
  return telemetry::Finding::of(telemetry::Reason::ThermalLimit, i, 100.0 * heat_.load(i), 100.0);
}

bool ControlLoop::start_up() noexcept {
  // Nothing is enabled before the state has been read and checked.
  const hal::HalStatus status = hardware_.read(cycle_.state);
  if (status != hal::HalStatus::Ok) {
    enter_fault(0, 0.0, finding_of(status));
    return settings_.service;  // a service stays up, latched, for clear-fault
  }
  telemetry::Finding checked = supervise(supervisor_.check_start(cycle_.state), 0, 0.0);
  if (checked.ok() && hardware_.read_actuators(cycle_.actuators)) {
    heat_.start(&cycle_.actuators);  // no warmer than the motors say they are
    checked = supervise(supervisor_.check_actuators(cycle_.actuators), 0, 0.0);
  }
  if (!checked.ok()) {
    enter_fault(0, 0.0, checked);
    return settings_.service;
  }
  estimator_.reset(cycle_.state.position);
  estimator_.update(cycle_.state);
  law_->reset(cycle_.state);
  transition(0, 0.0, SupervisorState::Ready, telemetry::Finding::of(telemetry::Reason::StateReadAndChecked));
  if (settings_.service) return true;  // torque on with the first start command
  if (!plan_start(source_.trajectory(), 0, 0.0)) return false;
  if (const telemetry::Finding hot = too_hot_to_start(); !hot.ok()) {
    start_refused_ = hot;
    telemetry_.push(LoopEvent{LoopEvent::Kind::StartRefused, 0, 0.0, state(), state(), hot});
    return false;
  }
  const hal::HalStatus enabled = hardware_.enable();
  if (enabled != hal::HalStatus::Ok) {
    enter_fault(0, 0.0, finding_of(enabled));
    return false;
  }
  counters_.runs = 1;
  transition(0, 0.0, SupervisorState::Running, telemetry::Finding::of(telemetry::Reason::Start));
  return true;
}

ControlLoop::CycleResult ControlLoop::cycle(const CycleTimer::Wake& wake) noexcept {
  const long index = wake.index;
  shared_.progress.store(index + 1, std::memory_order_relaxed);
  const double t = run_time(index);
  if (!handle_requests(index, t)) return CycleResult::Stop;
  ++cycles_run_;
  CycleResult result = CycleResult::Ok;
  if (torque_on()) {
    result = active_cycle(index, t, wake.wake_ns - wake.deadline_ns);
  } else {
    take_setpoints(t);
    result = idle_cycle(index, t);
  }
  // What the other threads are told, once the cycle is done; a start in this cycle moved the
  // run's origin to the next one.
  const CycleStatus status = cycle_status(index, std::max(0.0, run_time(index)));
  status_.publish(status);
  status_.publish_stream(status, source_.stream());
  return result;
}

void ControlLoop::take_setpoints(double t_s) noexcept {
  StreamChannel* channel = options_.stream;
  if (channel == nullptr) return;
  // One setpoint a cycle, the newest: a client that sends faster, or in bursts, cannot move the
  // reference further in a cycle than one setpoint may. At most the queue's capacity is taken.
  // A pop that finds the queue empty leaves `newest` as it was: the last one popped.
  stream::Setpoint newest;
  bool have = false;
  for (std::size_t k = 0; k < StreamChannel::kSetpointCapacity && channel->pop(newest); ++k) {
    if (have) channel->count(StreamVerdict::Superseded);
    have = true;
  }
  if (!have) return;
  const StreamVerdict verdict = source_.streaming() && torque_on() && state() != SupervisorState::Reflex
                                    ? source_.stream().offer(newest, t_s)
                                    : StreamVerdict::NotStreaming;
  channel->count(verdict);
  if (verdict != StreamVerdict::Accepted || newest.sent_ns == 0) return;
  const auto now = static_cast<std::uint64_t>(monotonic_now_ns());
  if (newest.sent_ns <= now && now - newest.sent_ns < 10'000'000'000ULL) {
    stream_latency_.add(static_cast<std::int64_t>(now - newest.sent_ns));
  }
}

void ControlLoop::evaluate_reference(long index, double t_s) noexcept {
  // Setpoints are taken (or, with no stream, counted as not streaming, so none waits for a
  // later stream) before the reference is evaluated.
  take_setpoints(t_s);
  if (!source_.evaluate(t_s, cycle_.reference)) return;
  if (options_.stream != nullptr) options_.stream->counters.timeouts.fetch_add(1, std::memory_order_relaxed);
  if (state() == SupervisorState::Running) {
    transition(index, t_s, SupervisorState::Holding, telemetry::Finding::of(telemetry::Reason::StreamTimeout));
  }
}

CycleStatus ControlLoop::cycle_status(long index, double t_s) const noexcept {
  CycleStatus c;
  c.index = index;
  c.t_s = t_s;
  c.reference_s = source_.reference_time(t_s);
  c.state = state();
  c.torque_on = torque_on();
  c.dhat = &law_->lumped_uncertainty_estimate();
  c.blending = blend_.active();
  c.hardware_parked = hardware_parked_;
  c.stream = source_.stream_mode();
  return c;
}

// Read, check the reading, run the law, check the command, write, record.
ControlLoop::CycleResult ControlLoop::active_cycle(long index, double t, std::int64_t latency) noexcept {
  const std::int64_t work_start = monotonic_now_ns();
  hal::HalStatus status = hardware_.read(cycle_.state);
  std::int64_t io_ns = hardware_.last_read_ns();
  if (status != hal::HalStatus::Ok) {
    ++counters_.hal_errors;
    telemetry_.push(LoopEvent{LoopEvent::Kind::HalError, index, t, state(), state(), finding_of(status)});
    if (never_tolerated(status) || ++consecutive_hal_errors_ >= settings_.safety.hal_error_cycles) {
      enter_fault(index, t,
                  telemetry::Finding::of(reason_of(status), -1, static_cast<double>(consecutive_hal_errors_),
                                         static_cast<double>(settings_.safety.hal_error_cycles)));
      record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, true);
      return CycleResult::Fault;
    }
    // Within the tolerance the device holds the last torque; a stale reading runs no law.
    torque_held(index);
    record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, false);
    return CycleResult::Ok;
  }
  consecutive_hal_errors_ = 0;
  // Commands take effect here, between the reading and the law: at a cycle boundary.
  const long origin = run_origin_;
  handle_commands(index, t);
  // A stop that took the torque off ends the cycle here. A run started in this cycle (a
  // clear-fault after a collision) begins with the next one, at its t = 0: until then the device
  // holds the torque last written.
  if (!torque_on() || run_origin_ != origin) {
    if (torque_on()) torque_held(index);
    record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, false);
    return CycleResult::Ok;
  }

  const bool reflex = state() == SupervisorState::Reflex;
  if (reflex) {
    take_setpoints(t);  // counted, not followed
  } else {
    evaluate_reference(index, t);
  }
  telemetry::Finding finding =
      supervise(supervisor_.check_reading(t, cycle_.state, cycle_.reference, !reflex), index, t);
  const bool measured = finding.ok() && hardware_.read_actuators(cycle_.actuators);
  if (measured) finding = supervise(supervisor_.check_actuators(cycle_.actuators), index, t);
  if (finding.ok()) {
    estimator_.update(cycle_.state);
    // An estimated velocity (no velocity channel) is held to the hard limit too.
    if (settings_.velocity_estimator.kind != controller::VelocityEstimatorKind::Channel) {
      finding = supervise(supervisor_.check_velocity(cycle_.state), index, t);
    }
  }
  if (finding.ok()) watch_for_contact(index, t);
  if (finding.ok()) {
    record_.sample.dhat = law_->lumped_uncertainty_estimate();  // the d_hat this torque uses
    finding = state() == SupervisorState::Reflex ? reflex_torque(t) : finding_of(step_law(t));
    if (finding.ok()) {
      if (options_.supervisor == SupervisorMode::Enforce) {
        finding = supervisor_.check_command(cycle_.torque);  // clamps to the ratings
      } else {
        cycle_.checked_torque = cycle_.torque;  // observed on a copy: the law's own torque is written
        finding = supervise(supervisor_.check_command(cycle_.checked_torque), index, t);
      }
    }
  }
  if (finding.ok()) {
    status = hardware_.write(cycle_.torque);
    io_ns += hardware_.last_write_ns();
    finding = finding_of(status);
  }
  if (finding.ok()) finding = heat_cycle(index, t, measured);
  if (!finding.ok()) enter_fault(index, t, finding);
  record_sample(index, t, latency, monotonic_now_ns() - work_start, io_ns, !finding.ok());
  return finding.ok() ? CycleResult::Ok : CycleResult::Fault;
}

controller::StepResult ControlLoop::step_law(double t_s) noexcept {
  return blend_.step(*law_, t_s, settings_.period_s(), cycle_.state, cycle_.reference, cycle_.torque);
}

ControlLoop::CycleResult ControlLoop::idle_cycle(long index, double t_s) noexcept {
  // Torque off: keep reading, so status shows the arm, and keep the device fed with
  // torque-off commands. While the command thread recovers the hardware, leave it alone. A
  // fault latched here changes nothing this cycle: the next one's requests end the loop, if
  // it is to end.
  if (!hardware_parked_) {
    const hal::HalStatus status = hardware_.read(cycle_.state);
    if (status != hal::HalStatus::Ok) {
      ++counters_.hal_errors;
      if (state() == SupervisorState::Ready &&
          (never_tolerated(status) || ++consecutive_hal_errors_ >= settings_.safety.hal_error_cycles)) {
        enter_fault(index, t_s, finding_of(status));
      }
    } else {
      consecutive_hal_errors_ = 0;
    }
    hardware_.write(cycle_.zero_torque);
  }
  heat_.step_torque(cycle_.zero_torque);  // torque off: the motors cool
  handle_commands(index, t_s);
  return CycleResult::Ok;
}

bool ControlLoop::handle_requests(long index, double t_s) noexcept {
  if (shared_.torque_off_requested.load(std::memory_order_acquire)) {
    if (torque_on()) {
      torque_off(index, t_s, SupervisorState::Ready, telemetry::Reason::TorqueOffRequested);
    } else if (!hardware_parked_) {  // parked: off already, and the command thread is recovering it
      remove_torque();
    }
    return false;
  }
  const bool stop = shared_.stop_requested.load(std::memory_order_acquire);
  if (state() == SupervisorState::Reflex &&
      (stop || (duration_cycles_ > 0 && index - run_origin_ >= duration_cycles_))) {
    // The reflex follows no reference to slow along: the torque goes off where the arm is held.
    torque_off(index, t_s, SupervisorState::Ready,
               stop ? telemetry::Reason::StopRequested : telemetry::Reason::DurationReached);
  } else if (stop && (state() == SupervisorState::Running || state() == SupervisorState::Holding)) {
    begin_stop(index, t_s, telemetry::Reason::StopRequested);
  } else if ((state() == SupervisorState::Running || state() == SupervisorState::Holding) && duration_cycles_ > 0 &&
             index - run_origin_ >= duration_cycles_) {
    begin_stop(index, t_s, telemetry::Reason::DurationReached);
  } else if (state() == SupervisorState::Running && source_.trajectory_ended(t_s)) {
    // A trajectory that ends (waypoints, a move) holds where it came to rest.
    source_.timing().change_rate(t_s, 0.0, 0.0);
    // A recovery ends inside the limits with the controlled stop; any other motion holds.
    if (recovering_) {
      begin_stop(index, t_s, telemetry::Reason::RecoveryComplete);
    } else {
      transition(index, t_s, SupervisorState::Holding, telemetry::Finding::of(telemetry::Reason::MotionComplete));
    }
  }
  const auto& stop_config = settings_.safety.stop;
  // A stream slows at the acceleration limit, which may take longer: the torque stays on until
  // it is at rest.
  if (state() == SupervisorState::Stopping &&
      t_s >= stop_start_s_ + stop_config.decelerate_s + stop_config.hold_s - 1e-9 &&
      (!source_.streaming() || source_.stream_mode() == stream::StreamMode::Held)) {
    torque_off(index, t_s, SupervisorState::Ready, telemetry::Reason::StopComplete);
  }
  if (state() == SupervisorState::Ready || state() == SupervisorState::Fault) return !ends_in(state());
  return true;
}

void ControlLoop::begin_stop(long index, double t_s, telemetry::Reason cause) noexcept {
  const auto& stop = settings_.safety.stop;
  // A stream still moving slows to rest first, however short the configured stop.
  if (stop.decelerate_s <= 0.0 && stop.hold_s <= 0.0 &&
      (!source_.streaming() || source_.stream_mode() == stream::StreamMode::Held)) {
    torque_off(index, t_s, SupervisorState::Ready, cause);
    return;
  }
  stop_start_s_ = t_s;
  source_.slow_to_rest(t_s, stop.decelerate_s);
  transition(index, t_s, SupervisorState::Stopping, telemetry::Finding::of(cause));
}

void ControlLoop::record_sample(long index, double t_s, std::int64_t wake_latency_ns, std::int64_t work_ns,
                                std::int64_t io_ns, bool final) noexcept {
  telemetry::TelemetrySample& s = record_.sample;
  s.record(t_s, cycle_.reference, cycle_.state, cycle_.torque, run_performance_);
  s.heat = heat_.loads();
  s.external = observer_.external_torque();
  if (truth_ != nullptr) {
    truth_->fill(s);
  } else {
    s.has_true_state = false;
    s.d.setZero();
    s.contact.setZero();
  }
  statistics_.add(s);
  record_.cycle = index;
  record_.run = counters_.runs;
  record_.state = state();
  record_.wake_latency_ns = wake_latency_ns;
  record_.hal_io_ns = io_ns;
  record_.compute_ns = std::max<std::int64_t>(work_ns - io_ns, 0);
  timing_.wake_latency.add(record_.wake_latency_ns);
  timing_.hal_io.add(record_.hal_io_ns);
  timing_.compute.add(record_.compute_ns);
  if (final || (index - run_origin_) % settings_.telemetry_decimation == 0) telemetry_.push(record_);
}

bool ControlLoop::remove_torque() noexcept {
  cycle_.torque.setZero();
  const hal::HalStatus written = hardware_.write(cycle_.zero_torque);
  const hal::HalStatus disabled = hardware_.disable();
  return written == hal::HalStatus::Ok || disabled == hal::HalStatus::Ok;
}

void ControlLoop::torque_off(long index, double t_s, SupervisorState to, telemetry::Reason cause) noexcept {
  end_recovery();
  if (!remove_torque()) {
    // The device did not take the torque-off command: that is a fault, not a clean stop.
    enter_fault(index, t_s, telemetry::Finding::of(telemetry::Reason::TorqueOffUnconfirmed));
    return;
  }
  transition(index, t_s, to, telemetry::Finding::of(cause));
}

void ControlLoop::enter_fault(long index, double t_s, const telemetry::Finding& finding) noexcept {
  end_recovery();
  if (!remove_torque()) {
    telemetry_.push(LoopEvent{LoopEvent::Kind::HalError, index, t_s, state(), state(),
                              telemetry::Finding::of(telemetry::Reason::TorqueOffUnconfirmed)});
  }
  if (state() != SupervisorState::Fault) {
    // The latest fault is the one latched; a second finding in the same cycle adds nothing.
    fault_ = telemetry::FaultRecord{t_s, finding};
    ++counters_.faults;
  }
  blend_.end();
  transition(index, t_s, SupervisorState::Fault, finding);
}

void ControlLoop::transition(long index, double t_s, SupervisorState to, const telemetry::Finding& cause) noexcept {
  const SupervisorState from = state();
  if (transition_count_ < kRecordedTransitions) {
    transitions_[static_cast<std::size_t>(transition_count_)] = Transition{index, t_s, from, to, cause.reason};
  }
  ++transition_count_;
  shared_.state.store(to, std::memory_order_release);
  telemetry_.push(LoopEvent{LoopEvent::Kind::Transition, index, t_s, from, to, cause});
}

}  // namespace qarm::daemon::loop
