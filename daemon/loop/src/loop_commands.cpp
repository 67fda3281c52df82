// The commands the loop takes at a cycle boundary: start, stop, hold, park and clear-fault,
// reload. Each is answered once; every object a command carried is either put to use or
// handed back to be freed off the loop.

#include <cmath>

#include "findings.hpp"
#include "qarm/daemon/loop/control_loop.hpp"

namespace qarm::daemon::loop {

void ControlLoop::handle_commands(long index, double t_s) noexcept {
  // Every command waiting is taken in this cycle, in order: a stop or hold handed over just
  // behind another command acts in the same cycle as it. The command thread hands over one
  // command at a time besides stops and holds, so at most one start is planned in a cycle.
  for (std::size_t k = 0; k < CommandChannel::kCommandCapacity; ++k) {
    if (!have_command_) have_command_ = commands_ != nullptr && commands_->pop(command_);
    if (!have_command_) return;
    const long origin = run_origin_;
    handle_command(index, t_s);
    if (run_origin_ != origin) t_s = 0.0;  // a run started: what follows acts at its time 0
  }
}

void ControlLoop::end_recovery() noexcept {
  recovering_ = false;
  supervisor_.end_recovery();
}

void ControlLoop::handle_command(long index, double t_s) noexcept {
  const SupervisorState s = state();
  // A collision latched takes only a clear-fault, a stop (torque off) or a reload.
  const bool latched = s == SupervisorState::Reflex;
  if (latched && (command_.kind == LoopCommand::Kind::Start || command_.kind == LoopCommand::Kind::Hold ||
                  command_.kind == LoopCommand::Kind::Move || command_.kind == LoopCommand::Kind::Recover)) {
    return acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::CollisionLatched));
  }
  if (latched && command_.kind == LoopCommand::Kind::Stop) {
    torque_off(index, t_s, SupervisorState::Ready, telemetry::Reason::StopCommand);
    return acknowledge(index, t_s, state() == SupervisorState::Ready,
                       telemetry::Finding::of(telemetry::Reason::StopComplete));
  }
  switch (command_.kind) {
    case LoopCommand::Kind::Start:
      if (const telemetry::Finding hot = too_hot_to_start(); s == SupervisorState::Holding && !hot.ok()) {
        acknowledge(index, t_s, false, hot);  // held until the motor has cooled
      } else if (s == SupervisorState::Holding && !std::isnan(command_.payload_kg) &&
                 command_.payload_kg != nominal_->added_payload_kg()) {
        // A payload changes with a new run only: the held run's law and plan assumed its own.
        acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::HoldingStopFirst));
      } else if (s == SupervisorState::Holding && command_.stream) {
        start_stream(index, t_s);
      } else if (s == SupervisorState::Holding && !command_.trajectory && source_.streaming()) {
        acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::StreamEnded));
      } else if (s == SupervisorState::Holding && !command_.trajectory) {
        source_.timing().change_rate(t_s, 1.0, settings_.safety.stop.decelerate_s);
        transition(index, t_s, SupervisorState::Running, telemetry::Finding::of(telemetry::Reason::Resume));
        acknowledge(index, t_s, true, telemetry::Finding::of(telemetry::Reason::Resumed));
      } else if (s == SupervisorState::Ready) {
        start_run(index, t_s);
      } else {
        const telemetry::Reason why = s == SupervisorState::Fault     ? telemetry::Reason::FaultLatched
                                      : s == SupervisorState::Holding ? telemetry::Reason::HoldingStopFirst
                                                                      : telemetry::Reason::AlreadyRunning;
        acknowledge(index, t_s, false, telemetry::Finding::of(why));
      }
      break;
    case LoopCommand::Kind::Stop:
      if (s == SupervisorState::Running || s == SupervisorState::Holding) {
        begin_stop(index, t_s, telemetry::Reason::StopCommand);
        acknowledge(index, t_s, true, telemetry::Finding::of(telemetry::Reason::Stopping));
      } else if (s == SupervisorState::Fault) {
        acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::FaultLatched));
      } else {
        const telemetry::Reason result =
            s == SupervisorState::Stopping ? telemetry::Reason::Stopping : telemetry::Reason::TorqueAlreadyOff;
        acknowledge(index, t_s, true, telemetry::Finding::of(result));
      }
      break;
    case LoopCommand::Kind::Hold:
      if (s == SupervisorState::Running) {
        source_.slow_to_rest(t_s, settings_.safety.stop.decelerate_s);
        transition(index, t_s, SupervisorState::Holding, telemetry::Finding::of(telemetry::Reason::HoldCommand));
        acknowledge(index, t_s, true, telemetry::Finding::of(telemetry::Reason::Holding));
      } else {
        const bool holding = s == SupervisorState::Holding;
        acknowledge(index, t_s, holding,
                    telemetry::Finding::of(holding ? telemetry::Reason::Holding : telemetry::Reason::NotRunning));
      }
      break;
    case LoopCommand::Kind::ParkHardware: {
      const bool fault = s == SupervisorState::Fault;
      if (fault) hardware_parked_ = true;
      acknowledge(index, t_s, fault,
                  telemetry::Finding::of(fault ? telemetry::Reason::Parked : telemetry::Reason::NoFault));
      break;
    }
    case LoopCommand::Kind::ClearFault: clear_fault(index, t_s); break;
    case LoopCommand::Kind::Reload: reload(index, t_s); break;
    case LoopCommand::Kind::Move: move(index, t_s); break;
    case LoopCommand::Kind::Recover: recover(index, t_s); break;
  }
}

void ControlLoop::acknowledge(long index, double t_s, bool accepted, const telemetry::Finding& result) noexcept {
  // Whatever the command carried and was not put to use goes back to be freed.
  retire_through(commands_, std::move(command_.trajectory));
  retire_through(commands_, std::move(command_.law));
  commands_->push(CommandAck{command_.id, command_.kind, accepted, result, index, t_s, counters_.runs});
  have_command_ = false;
  status_.publish_next();  // the status the answer leads to goes out this cycle
}

void ControlLoop::start_run(long index, double t_s, telemetry::Reason cause, telemetry::Reason result) noexcept {
  const telemetry::Finding checked = supervise(supervisor_.check_start(cycle_.state), index, t_s);
  if (!checked.ok()) return acknowledge(index, t_s, false, checked);
  if (const telemetry::Finding hot = too_hot_to_start(); !hot.ok()) return acknowledge(index, t_s, false, hot);
  // A start declares the run's payload (none: 0): the law's model and the plan carry it.
  const double previous_payload = nominal_->added_payload_kg();
  if (command_.kind == LoopCommand::Kind::Start) {
    nominal_->set_added_payload(std::isnan(command_.payload_kg) ? 0.0 : command_.payload_kg);
  }
  // The envelope's start is planned from the state just read; a start it cannot carry is
  // refused before any torque (docs/control.md, "Any start").
  // Without a trajectory a start runs the last one started from a file, or the configured one,
  // never a move or a stream's hold from an earlier run.
  if (!plan_start(command_.trajectory ? *command_.trajectory : source_.base(), index, t_s)) {
    nominal_->set_added_payload(previous_payload);
    return acknowledge(index, t_s, false, start_refused_);
  }
  const hal::HalStatus enabled = hardware_.enable();
  if (enabled != hal::HalStatus::Ok) {
    nominal_->set_added_payload(previous_payload);
    acknowledge(index, t_s, false, finding_of(enabled));
    enter_fault(index, t_s, finding_of(enabled));
    return;
  }
  const bool transient = command_.kind == LoopCommand::Kind::Move || command_.kind == LoopCommand::Kind::Recover ||
                         command_.kind == LoopCommand::Kind::ClearFault || command_.stream;
  if (command_.trajectory) {
    source_.follow(std::move(command_.trajectory), transient);
  } else {
    source_.follow_base();
  }
  // A stream starts from the trajectory's start (where the arm stands), at rest; what a client
  // sent before is not part of it.
  if (command_.stream) {
    take_setpoints(0.0);
    source_.begin_stream(cycle_.reference, 0.0);
  }
  estimator_.reset(cycle_.state.position);
  estimator_.update(cycle_.state);
  law_->reset(cycle_.state);
  statistics_.reset();
  source_.timing().reset();
  run_origin_ = index + 1;  // the next cycle is the run's t = 0
  ++counters_.runs;
  transition(index, 0.0, SupervisorState::Running, telemetry::Finding::of(cause));
  acknowledge(index, 0.0, true, telemetry::Finding::of(result));
}

void ControlLoop::move(long index, double t_s) noexcept {
  const SupervisorState s = state();
  if (!command_.trajectory) return acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::NoLaw));
  if (s == SupervisorState::Ready) return start_run(index, t_s);
  if (s != SupervisorState::Holding) {
    const telemetry::Reason why = s == SupervisorState::Fault     ? telemetry::Reason::FaultLatched
                                  : s == SupervisorState::Running ? telemetry::Reason::MoveWhileRunning
                                                                  : telemetry::Reason::AlreadyRunning;
    return acknowledge(index, t_s, false, telemetry::Finding::of(why));
  }
  if (const telemetry::Finding hot = too_hot_to_start(); !hot.ok()) return acknowledge(index, t_s, false, hot);
  // The move was planned from the held reference the command thread last saw: it takes over
  // only if the reference is still there, at rest, so the reference never jumps.
  controller::evaluate_trajectory(*command_.trajectory, 0.0, cycle_.reference_scratch);
  telemetry::Finding refusal;
  if (!reference_at_rest(&cycle_.reference_scratch, refusal)) return acknowledge(index, t_s, false, refusal);
  source_.follow(std::move(command_.trajectory), true);
  source_.timing().restart(t_s);
  recovering_ = false;  // a move from a recovery's hold ends at its goal, holding, as every move
  transition(index, t_s, SupervisorState::Running, telemetry::Finding::of(telemetry::Reason::MoveCommand));
  acknowledge(index, t_s, true, telemetry::Finding::of(telemetry::Reason::Moving));
}

bool ControlLoop::reference_at_rest(const controller::ReferenceSample* start,
                                    telemetry::Finding& refusal) const noexcept {
  for (Eigen::Index i = 0; i < cycle_.reference.position.size(); ++i) {
    const double off = start != nullptr ? std::abs(start->position[i] - cycle_.reference.position[i]) : 0.0;
    if (!(off <= kMoveStartToleranceRad) || cycle_.reference.velocity[i] != 0.0) {
      refusal =
          telemetry::Finding::of(telemetry::Reason::MoveNotFromHold, static_cast<int>(i), off, kMoveStartToleranceRad);
      return false;
    }
  }
  return true;
}

void ControlLoop::start_stream(long index, double t_s) noexcept {
  telemetry::Finding refusal;
  if (!reference_at_rest(nullptr, refusal)) return acknowledge(index, t_s, false, refusal);
  retire_through(commands_, std::move(command_.trajectory));  // planned for a start from ready; holding needs none
  take_setpoints(t_s);                                        // what a client sent before is not part of this stream
  source_.begin_stream(cycle_.reference, t_s);
  transition(index, t_s, SupervisorState::Running, telemetry::Finding::of(telemetry::Reason::StreamStart));
  acknowledge(index, t_s, true, telemetry::Finding::of(telemetry::Reason::Streaming));
}

bool ControlLoop::plan_start(const Trajectory& trajectory, long index, double t_s) noexcept {
  start_refused_ = planner_.plan(trajectory, cycle_.state.position, cycle_.reference, run_performance_);
  if (!start_refused_.ok()) {
    telemetry_.push(LoopEvent{LoopEvent::Kind::StartRefused, index, t_s, state(), state(), start_refused_});
    return false;
  }
  law_->use_envelope_start(run_performance_);
  supervisor_.use_envelope_start(run_performance_);
  statistics_.use_envelope_start(run_performance_);
  return true;
}

void ControlLoop::clear_fault(long index, double t_s) noexcept {
  if (state() == SupervisorState::Reflex) {
    // After a collision the law takes the arm back where it stands, at rest, as a new run.
    if (!command_.trajectory) {
      return acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::CollisionLatched));
    }
    start_run(index, t_s, telemetry::Reason::CollisionCleared, telemetry::Reason::Cleared);
    return;
  }
  const bool fault = state() == SupervisorState::Fault;
  hardware_parked_ = false;  // the command thread is done with it, whatever the outcome
  if (!fault) return acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::NoFault));
  if (!command_.recovered)
    return acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::RecoveryFailed));
  const hal::HalStatus status = hardware_.read(cycle_.state);
  if (status != hal::HalStatus::Ok) return acknowledge(index, t_s, false, finding_of(status));
  latch_ready(index, t_s);
}

void ControlLoop::latch_ready(long index, double t_s) noexcept {
  const telemetry::Finding checked = supervise(supervisor_.check_start(cycle_.state), index, t_s);
  if (!checked.ok()) return acknowledge(index, t_s, false, checked);
  consecutive_hal_errors_ = 0;
  ++counters_.faults_cleared;
  transition(index, t_s, SupervisorState::Ready, telemetry::Finding::of(telemetry::Reason::FaultCleared));
  acknowledge(index, t_s, true, telemetry::Finding::of(telemetry::Reason::Cleared));
}

void ControlLoop::recover(long index, double t_s) noexcept {
  const bool fault = state() == SupervisorState::Fault;
  hardware_parked_ = false;
  if (!fault) return acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::NoFault));
  if (!command_.recovered || !command_.trajectory) {
    return acknowledge(index, t_s, false, telemetry::Finding::of(telemetry::Reason::RecoveryFailed));
  }
  const hal::HalStatus status = hardware_.read(cycle_.state);
  if (status != hal::HalStatus::Ok) return acknowledge(index, t_s, false, finding_of(status));
  const telemetry::Finding outside = supervisor_.begin_recovery(cycle_.state, settings_.safety.recover_max_rad);
  if (!outside.ok()) return acknowledge(index, t_s, false, outside);
  // Back inside already (it may have been moved by hand): as a clear-fault.
  if (!supervisor_.recovering()) return latch_ready(index, t_s);
  // From the fault straight into the recovery's run: every check armed, the joints outside
  // allowed no further out than they are, then the controlled stop once they are back.
  const long runs = counters_.runs;
  start_run(index, t_s, telemetry::Reason::RecoverCommand, telemetry::Reason::Recovering);
  if (counters_.runs == runs) {
    supervisor_.end_recovery();
    return;
  }
  consecutive_hal_errors_ = 0;
  ++counters_.faults_cleared;
  recovering_ = true;
}

void ControlLoop::reload(long index, double t_s) noexcept {
  if (!command_.law || blend_.active()) {
    return acknowledge(
        index, t_s, false,
        telemetry::Finding::of(command_.law ? telemetry::Reason::BlendInProgress : telemetry::Reason::NoLaw));
  }
  // d_hat and the law's memory of the last step carry over; the envelope's time runs on, from
  // the start this run planned.
  command_.law->continue_from(*law_);
  command_.law->use_envelope_start(run_performance_);
  // The reflex runs no law to blend from: there the new law simply takes the old one's place.
  const bool blend = torque_on() && state() != SupervisorState::Reflex && command_.blend_s > 0.0;
  if (blend) {
    blend_.begin(std::move(law_), t_s, command_.blend_s);
  } else {
    retire_through(commands_, std::move(law_));
  }
  law_ = std::move(command_.law);
  ++counters_.reloads;
  acknowledge(index, t_s, true,
              telemetry::Finding::of(blend ? telemetry::Reason::Blending : telemetry::Reason::Swapped));
}

}  // namespace qarm::daemon::loop
