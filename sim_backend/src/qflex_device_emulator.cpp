#include "qarm/sim_backend/qflex_device_emulator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace qarm::sim {

namespace q = hal::qflex;

QflexDeviceEmulator::QflexDeviceEmulator(SimulatedPlant& plant, const controller::RobotModel& robot,
                                         EmulatorOptions options)
    : plant_(plant), robot_(robot), options_(std::move(options)), n_(robot.joint_count()) {
  command_.joint_count = n_;
  state_.joint_count = n_;
  applied_.setZero(n_);
  hold_position_.setZero(n_);
}

void QflexDeviceEmulator::set_connected(bool connected) noexcept {
  if (connected && !connected_) {
    // Plugged back in: the board comes up as after power-on, torque off, latches cleared.
    torque_enabled_ = false;
    fault_latched_ = false;
    watchdog_tripped_ = false;
    command_ = q::Command{};
    command_.joint_count = n_;
    update_torque();
  }
  connected_ = connected;
}

void QflexDeviceEmulator::set_joint_status(int joint, std::uint16_t bits) noexcept {
  joint_status_[static_cast<std::size_t>(joint)] = bits;
}

bool QflexDeviceEmulator::faulted() const noexcept {
  if (fault_latched_ || watchdog_tripped_ || estop_) return true;
  return std::any_of(joint_status_.begin(), joint_status_.end(), [](std::uint16_t s) { return s != 0; });
}

void QflexDeviceEmulator::update_torque() noexcept {
  applied_.setZero();
  if (!torque_enabled_) return;
  const JointState& s = plant_.true_state();
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double limit = robot_.limits[k].torque_instantaneous_nm;
    double tau = 0.0;
    if (command_.mode == q::Mode::Current) {
      tau = command_.current_ma[k] * 1e-3 * robot_.actuators[k].torque_per_current_nm_per_a;
    } else if (command_.mode == q::Mode::Hold) {
      tau = options_.hold_stiffness_nm_per_rad * (hold_position_[i] - s.position[i]) -
            options_.hold_damping_nm_s_per_rad * s.velocity[i];
    }
    applied_[i] = std::clamp(tau, -limit, limit);
  }
}

void QflexDeviceEmulator::advance_to(std::int64_t now_us) noexcept {
  if (now_us_ < 0) {
    now_us_ = now_us;
    last_command_us_ = now_us;
    return;
  }
  while (now_us_ < now_us) {
    const std::int64_t step = std::min<std::int64_t>(2000, now_us - now_us_);
    // With the torque off the simulated arm rests where it is (SimulatedPlant::rest).
    if (torque_enabled_) {
      plant_.advance(applied_, static_cast<double>(step) * 1e-6);
    } else {
      plant_.rest(static_cast<double>(step) * 1e-6);
    }
    now_us_ += step;
    if (torque_enabled_ && now_us_ - last_command_us_ > std::int64_t{options_.watchdog_ms} * 1000) {
      watchdog_tripped_ = true;
      ++counters_.watchdog_trips;
    }
    if (torque_enabled_ && faulted()) {
      if (!watchdog_tripped_) fault_latched_ = true;
      torque_enabled_ = false;
    }
    update_torque();
  }
}

hal::TransferStatus QflexDeviceEmulator::host_sends(std::span<const std::uint8_t> frame, std::int64_t now_us) noexcept {
  if (!connected_) return hal::TransferStatus::Disconnected;
  if (stalled_) return hal::TransferStatus::Stall;
  advance_to(now_us);
  q::Header header;
  if (q::decode_header(frame, header) != q::DecodeError::None) {
    ++counters_.bad_frames;  // accepted by the endpoint, discarded by the device
    return hal::TransferStatus::Ok;
  }
  if (header.type == q::FrameType::Hello) {
    q::Hello hello;
    if (q::decode(frame, header, hello) != q::DecodeError::None) {
      ++counters_.bad_frames;
      return hal::TransferStatus::Ok;
    }
    hello_pending_ = true;
    return hal::TransferStatus::Ok;
  }
  q::Command c;
  if (q::decode(frame, n_, header, c) != q::DecodeError::None) {
    ++counters_.bad_frames;
    return hal::TransferStatus::Ok;
  }
  ++counters_.commands;
  last_command_sequence_ = header.sequence;
  last_command_us_ = now_us;
  const bool causes_gone =
      !estop_ && std::all_of(joint_status_.begin(), joint_status_.end(), [](std::uint16_t s) { return s == 0; });
  if ((c.flags & q::command_flag::kClearFault) != 0 && causes_gone) {
    fault_latched_ = false;
    watchdog_tripped_ = false;
  }
  const bool was_hold = torque_enabled_ && command_.mode == q::Mode::Hold;
  command_ = c;
  torque_enabled_ = (c.flags & q::command_flag::kEnable) != 0 && c.mode != q::Mode::Disabled && !faulted();
  if (c.mode == q::Mode::Hold && !was_hold) hold_position_ = plant_.true_state().position;
  update_torque();
  return hal::TransferStatus::Ok;
}

void QflexDeviceEmulator::build_state(std::int64_t now_us) noexcept {
  const JointState& s = plant_.true_state();
  state_.command_sequence = last_command_sequence_;
  state_.device_status = static_cast<std::uint16_t>((estop_ ? q::device_status::kEStop : 0) |
                                                    (watchdog_tripped_ ? q::device_status::kWatchdogTripped : 0) |
                                                    (torque_enabled_ ? q::device_status::kTorqueEnabled : 0) |
                                                    (fault_latched_ ? q::device_status::kFaultLatched : 0));
  state_.timestamp_us = static_cast<std::uint32_t>(now_us);
  state_.mode = torque_enabled_ ? command_.mode : q::Mode::Disabled;
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double counts_per_rad = robot_.actuators[k].encoder_counts_per_rev / (2.0 * std::numbers::pi);
    q::JointReading& j = state_.joints[k];
    j.encoder_counts = static_cast<std::int32_t>(std::lround(s.position[i] * counts_per_rad));
    j.velocity_mrad_s = static_cast<std::int32_t>(std::lround(s.velocity[i] * 1000.0));
    j.current_ma =
        static_cast<std::int16_t>(std::lround(applied_[i] / robot_.actuators[k].torque_per_current_nm_per_a * 1000.0));
    j.temperature_dc = 300;
    j.status = joint_status_[k];
  }
}

hal::TransferStatus QflexDeviceEmulator::host_receives(std::span<std::uint8_t> buffer, std::size_t& received,
                                                       std::int64_t now_us) noexcept {
  received = 0;
  if (!connected_) return hal::TransferStatus::Disconnected;
  if (stalled_) return hal::TransferStatus::Stall;
  advance_to(now_us);
  if (drop_ > 0) {
    --drop_;
    return hal::TransferStatus::Timeout;
  }
  if (hello_pending_) {
    hello_pending_ = false;
    q::HelloReply reply;
    reply.joint_count = static_cast<std::uint8_t>(n_);
    reply.watchdog_ms = options_.watchdog_ms;
    reply.device_id = options_.device_id;
    std::copy_n(options_.serial.begin(), std::min(options_.serial.size(), reply.serial.size()), reply.serial.begin());
    reply.encoder_counts_per_rev = static_cast<std::uint32_t>(robot_.actuators[0].encoder_counts_per_rev);
    reply.firmware_version = options_.firmware_version;
    received = q::encode(state_sequence_++, reply, buffer);
    return received > 0 ? hal::TransferStatus::Ok : hal::TransferStatus::Error;
  }
  if (repeat_ > 0 && last_frame_size_ > 0) {
    --repeat_;
    received = std::min(last_frame_size_, buffer.size());
    std::copy_n(last_frame_.begin(), received, buffer.begin());
    return hal::TransferStatus::Ok;
  }
  build_state(now_us);
  last_frame_size_ = q::encode(state_sequence_++, state_, last_frame_);
  received = std::min(last_frame_size_, buffer.size());
  std::copy_n(last_frame_.begin(), received, buffer.begin());
  ++counters_.states_sent;
  if (corrupt_ > 0 && received > q::kHeaderSize + 12) {
    --corrupt_;
    buffer[q::kHeaderSize + 12] ^= 0x01;  // joint 0's encoder counts
  }
  return hal::TransferStatus::Ok;
}

}  // namespace qarm::sim
