#include "qarm/daemon/loop/command_channel.hpp"

namespace qarm::daemon::loop {

std::string_view to_string(LoopCommand::Kind kind) noexcept {
  switch (kind) {
    case LoopCommand::Kind::Start: return "start";
    case LoopCommand::Kind::Stop: return "stop";
    case LoopCommand::Kind::Hold: return "hold";
    case LoopCommand::Kind::ParkHardware: return "park_hardware";
    case LoopCommand::Kind::ClearFault: return "clear-fault";
    case LoopCommand::Kind::Reload: return "reload";
    case LoopCommand::Kind::Move: return "move";
    case LoopCommand::Kind::Recover: return "recover";
  }
  return "unknown";
}

CommandChannel::CommandChannel() = default;

CommandChannel::~CommandChannel() { discard_pending(); }

bool CommandChannel::push(LoopCommand& command) noexcept {
  const long carried = (command.trajectory ? 1 : 0) + (command.law ? 1 : 0);
  if (objects_out_ + carried > static_cast<long>(kObjectCapacity)) return false;
  const Queued queued{command.kind,    command.id,        command.trajectory.get(), command.law.get(),
                      command.blend_s, command.recovered, command.stream,           command.payload_kg};
  if (!commands_.push(queued)) return false;
  // The queue has them now: the boundary, the one place ownership is released.
  static_cast<void>(command.trajectory.release());
  static_cast<void>(command.law.release());
  objects_out_ += carried;
  return true;
}

bool CommandChannel::pop(LoopCommand& command) noexcept {
  Queued queued;
  if (!commands_.pop(queued)) return false;
  command.kind = queued.kind;
  command.id = queued.id;
  command.trajectory.reset(queued.trajectory);  // empty before: the loop hands back what it held
  command.law.reset(queued.law);
  command.blend_s = queued.blend_s;
  command.recovered = queued.recovered;
  command.stream = queued.stream;
  command.payload_kg = queued.payload_kg;
  return true;
}

bool CommandChannel::push(const CommandAck& ack) noexcept {
  if (acks_.push(ack)) return true;
  dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

bool CommandChannel::push(const LoopStatus& status) noexcept {
  if (status_.push(status)) return true;
  dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

void CommandChannel::hand_back(const Retired& retired) noexcept {
  // Cannot fail: the queue holds kObjectCapacity, and push() keeps every object the loop has,
  // and so every object it can hand back, within that.
  static_cast<void>(retired_.push(retired));
}

void CommandChannel::retire(std::unique_ptr<controller::JointController> law) noexcept {
  if (law) hand_back(Retired{law.release(), nullptr});
}

void CommandChannel::retire(std::unique_ptr<Trajectory> trajectory) noexcept {
  if (trajectory) hand_back(Retired{nullptr, trajectory.release()});
}

int CommandChannel::free_retired() noexcept {
  int freed = 0;
  Retired retired;
  while (retired_.pop(retired)) {
    const std::unique_ptr<controller::JointController> law(retired.law);
    const std::unique_ptr<Trajectory> trajectory(retired.trajectory);
    freed += (law ? 1 : 0) + (trajectory ? 1 : 0);
  }
  objects_out_ -= freed;
  return freed;
}

void CommandChannel::discard_pending() noexcept {
  LoopCommand command;
  while (pop(command)) {
    objects_out_ -= (command.trajectory ? 1 : 0) + (command.law ? 1 : 0);
    command.trajectory.reset();
    command.law.reset();
  }
  free_retired();
  CommandAck ack;
  while (acks_.pop(ack)) {
  }
  LoopStatus status;
  while (status_.pop(status)) {
  }
}

}  // namespace qarm::daemon::loop
