#include "qarm/daemon/loop/command_channel.hpp"

namespace qarm::daemon {

std::string_view to_string(LoopCommand::Kind kind) noexcept {
  switch (kind) {
    case LoopCommand::Kind::Start: return "start";
    case LoopCommand::Kind::Stop: return "stop";
    case LoopCommand::Kind::Hold: return "hold";
    case LoopCommand::Kind::ParkHardware: return "park_hardware";
    case LoopCommand::Kind::ClearFault: return "clear-fault";
    case LoopCommand::Kind::Reload: return "reload";
  }
  return "unknown";
}

CommandChannel::CommandChannel() = default;

CommandChannel::~CommandChannel() { discard_pending(); }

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

bool CommandChannel::push(const Retired& retired) noexcept {
  if (retired_.push(retired)) return true;
  dropped_.fetch_add(1, std::memory_order_relaxed);
  return false;
}

void CommandChannel::discard_pending() noexcept {
  LoopCommand command;
  while (commands_.pop(command)) {
    delete command.law;
    delete command.trajectory;
  }
  Retired retired;
  while (retired_.pop(retired)) {
    delete retired.law;
    delete retired.trajectory;
  }
  CommandAck ack;
  while (acks_.pop(ack)) {
  }
  LoopStatus status;
  while (status_.pop(status)) {
  }
}

}  // namespace qarm::daemon
