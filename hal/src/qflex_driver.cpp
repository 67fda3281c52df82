#include "qarm/hal/qflex_driver.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>

namespace qarm::hal {

namespace q = qflex;

QflexDriver::QflexDriver(UsbTransport& transport, const controller::RobotModel& robot, QflexDriverOptions options)
    : transport_(transport), robot_(robot), options_(std::move(options)) {
  if (robot.joint_count() < 1 || robot.joint_count() > q::kMaxJoints) {
    throw std::invalid_argument("the USB protocol carries 1 to 8 joints, the robot file has " +
                                std::to_string(robot.joint_count()));
  }
  for (int i = 0; i < robot.joint_count(); ++i) {
    rad_per_count_[static_cast<std::size_t>(i)] =
        2.0 * std::numbers::pi / robot.actuators[static_cast<std::size_t>(i)].encoder_counts_per_rev;
  }
  command_.joint_count = robot.joint_count();
}

void QflexDriver::connect() {
  connected_ = false;
  enabled_ = false;
  have_state_ = false;
  if (!transport_.open()) throw std::runtime_error("USB device not found (or it cannot be opened and claimed)");
  const std::size_t n = q::encode(sequence_++, q::Hello{}, buffer_);
  if (const TransferStatus s = transport_.send({buffer_.data(), n}, options_.handshake_timeout_ms);
      s != TransferStatus::Ok) {
    throw std::runtime_error(std::string("USB handshake: sending HELLO failed: ") + std::string(to_string(s)));
  }
  std::size_t received = 0;
  if (const TransferStatus s = transport_.receive(buffer_, received, options_.handshake_timeout_ms);
      s != TransferStatus::Ok) {
    throw std::runtime_error(std::string("USB handshake: no HELLO_REPLY: ") + std::string(to_string(s)));
  }
  q::Header header;
  if (const q::DecodeError e = q::decode({buffer_.data(), received}, header, device_); e != q::DecodeError::None) {
    ++counters_.decode_errors[static_cast<std::size_t>(e)];
    throw std::runtime_error("USB handshake: the HELLO_REPLY is malformed: " + std::string(to_string(e)));
  }
  last_state_sequence_ = header.sequence;
  if (device_.device_version != q::kVersion) {
    throw std::runtime_error("USB device speaks protocol version " + std::to_string(device_.device_version) +
                             ", this driver version " + std::to_string(q::kVersion));
  }
  if (device_.joint_count != robot_.joint_count()) {
    throw std::runtime_error("USB device has " + std::to_string(device_.joint_count) + " joints, the robot file " +
                             std::to_string(robot_.joint_count()) + " (" + robot_.source_file + ")");
  }
  for (const auto& a : robot_.actuators) {
    if (static_cast<std::uint32_t>(a.encoder_counts_per_rev) != device_.encoder_counts_per_rev) {
      throw std::runtime_error("USB device reports " + std::to_string(device_.encoder_counts_per_rev) +
                               " encoder counts a revolution, the robot file " +
                               std::to_string(a.encoder_counts_per_rev) + " (" + robot_.source_file + ")");
    }
  }
  const std::string serial(device_.serial.data(), strnlen(device_.serial.data(), device_.serial.size()));
  if (!options_.expected_serial.empty() && serial != options_.expected_serial) {
    throw std::runtime_error("USB device serial is '" + serial + "', the configuration asks for '" +
                             options_.expected_serial + "'");
  }
  // Torque off, stale watchdog or fault latches cleared, then the first state.
  if (send_command(q::Mode::Disabled, q::command_flag::kClearFault, nullptr) != HalStatus::Ok) {
    throw std::runtime_error("USB handshake: the first torque-off command failed");
  }
  const HalStatus first = receive_state(options_.handshake_timeout_ms);
  if (first != HalStatus::Ok) {
    throw std::runtime_error("USB handshake: no valid first state (" + std::string(to_string(first)) + ")");
  }
  ++counters_.handshakes;
  connected_ = true;
}

bool QflexDriver::reconnect() noexcept {
  try {
    transport_.close();
    connect();
    last_error_.clear();
    return true;
  } catch (const std::exception& e) {
    last_error_ = e.what();
    return false;
  }
}

HalStatus QflexDriver::transfer_failed(TransferStatus status) noexcept {
  switch (status) {
    case TransferStatus::Ok: return HalStatus::Ok;
    case TransferStatus::Timeout: ++counters_.timeouts; return HalStatus::Timeout;
    case TransferStatus::Disconnected:
      ++counters_.disconnects;
      connected_ = false;
      enabled_ = false;  // after it returns, torque waits for an explicit enable
      return HalStatus::Disconnected;
    case TransferStatus::Stall: ++counters_.stalls; return HalStatus::DeviceFault;
    case TransferStatus::Error: ++counters_.transfer_errors; return HalStatus::DeviceFault;
  }
  return HalStatus::DeviceFault;
}

HalStatus QflexDriver::receive_state(int timeout_ms) noexcept {
  std::size_t received = 0;
  const TransferStatus status = transport_.receive(buffer_, received, timeout_ms);
  if (status != TransferStatus::Ok) return transfer_failed(status);
  q::Header header;
  q::State incoming;
  q::DecodeError e = q::decode({buffer_.data(), received}, robot_.joint_count(), header, incoming);
  if (e == q::DecodeError::None) e = q::check_sequence(last_state_sequence_, header.sequence);
  if (e != q::DecodeError::None) {
    ++counters_.decode_errors[static_cast<std::size_t>(e)];
    return HalStatus::BadFrame;
  }
  last_state_sequence_ = header.sequence;
  state_ = incoming;
  have_state_ = true;
  ++counters_.frames;
  constexpr std::uint16_t kDeviceFaults =
      q::device_status::kEStop | q::device_status::kWatchdogTripped | q::device_status::kFaultLatched;
  bool fault = (state_.device_status & kDeviceFaults) != 0;
  for (int i = 0; i < state_.joint_count; ++i) fault = fault || state_.joints[static_cast<std::size_t>(i)].status != 0;
  if (fault) {
    ++counters_.device_faults;
    return HalStatus::DeviceFault;
  }
  return HalStatus::Ok;
}

HalStatus QflexDriver::read(controller::JointState& state) noexcept {
  const HalStatus status = receive_state(options_.transfer_timeout_ms);
  if (status == HalStatus::Ok || status == HalStatus::DeviceFault) {
    for (int i = 0; i < state_.joint_count; ++i) {
      const auto k = static_cast<std::size_t>(i);
      state.position[i] = state_.joints[k].encoder_counts * rad_per_count_[k];
      state.velocity[i] = state_.joints[k].velocity_mrad_s * 1e-3;
    }
  }
  return status;
}

HalStatus QflexDriver::send_command(q::Mode mode, std::uint8_t flags, const controller::JointVector* torque) noexcept {
  command_.mode = mode;
  command_.flags = flags;
  for (int i = 0; i < robot_.joint_count(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    double current_a = 0.0;
    if (torque != nullptr && std::isfinite((*torque)[i])) {
      const double kt = robot_.actuators[k].torque_per_current_nm_per_a;
      const double limit_a = robot_.current_instantaneous_a(i);
      current_a = std::clamp((*torque)[i] / kt, -limit_a, limit_a);
    }
    command_.current_ma[k] = static_cast<std::int16_t>(std::clamp(std::lround(current_a * 1000.0), -32767L, 32767L));
  }
  const std::size_t n = q::encode(sequence_++, command_, buffer_);
  return transfer_failed(transport_.send({buffer_.data(), n}, options_.transfer_timeout_ms));
}

HalStatus QflexDriver::write(const controller::JointVector& torque) noexcept {
  if (!enabled_) return send_command(q::Mode::Disabled, 0, nullptr);
  return send_command(q::Mode::Current, q::command_flag::kEnable, &torque);
}

HalStatus QflexDriver::enable() noexcept {
  if (!connected_) return HalStatus::Disconnected;
  enabled_ = true;
  return HalStatus::Ok;
}

HalStatus QflexDriver::disable() noexcept {
  enabled_ = false;
  const HalStatus first = send_command(q::Mode::Disabled, 0, nullptr);
  if (first == HalStatus::Ok || first == HalStatus::Disconnected) return first;
  // Torque off matters more than the cycle's timing: one more try, with the longer timeout.
  const int cycle_timeout = options_.transfer_timeout_ms;
  options_.transfer_timeout_ms = options_.handshake_timeout_ms;
  const HalStatus second = send_command(q::Mode::Disabled, 0, nullptr);
  options_.transfer_timeout_ms = cycle_timeout;
  return second;
}

bool QflexDriver::read_actuators(ActuatorReadings& out) const noexcept {
  if (!have_state_) return false;
  const int n = robot_.joint_count();
  out.current_a.resize(n);
  out.temperature_c.resize(n);
  for (int i = 0; i < n; ++i) {
    const auto& j = state_.joints[static_cast<std::size_t>(i)];
    out.current_a[i] = j.current_ma * 1e-3;
    out.temperature_c[i] = j.temperature_dc * 0.1;
  }
  return true;
}

std::string QflexDriver::identity() const {
  const std::string serial(device_.serial.data(), strnlen(device_.serial.data(), device_.serial.size()));
  return "USB device serial " + serial + ", protocol version " + std::to_string(device_.device_version) + ", " +
         std::to_string(device_.joint_count) + " joints, " + std::to_string(device_.encoder_counts_per_rev) +
         " counts a revolution";
}

}  // namespace qarm::hal
