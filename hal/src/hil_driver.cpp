#include "qarm/hal/hil_driver.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace qarm::hal {

HalStatus hil_error_status(hil::t_error result) noexcept {
  switch (-result) {
    case hil::kErrorTimedOut: return HalStatus::Timeout;
    case hil::kErrorConnectionShutdown:
    case hil::kErrorBoardNotFound:
    case hil::kErrorInvalidBoardHandle:
    case hil::kErrorConnectionReset:
    case hil::kErrorStreamNotConnected:
    case hil::kErrorConnectionAborted:
    case hil::kErrorNoSuchDevice: return HalStatus::Disconnected;
    default: return HalStatus::DeviceFault;
  }
}

HilDriver::HilDriver(const HilLibrary& library, const controller::RobotModel& robot, HilDriverOptions options)
    : library_(library), api_(library.api()), robot_(robot), options_(std::move(options)) {
  if (robot.joint_count() != kHilJoints) {
    throw std::invalid_argument("the hil backend drives the QArm's 4 joints, the robot file has " +
                                std::to_string(robot.joint_count()) + " (" + robot.source_file + ")");
  }
  if (options_.drive == HilDrive::Pwm) {
    for (int i = 0; i < kHilJoints; ++i) {
      const auto& a = robot.actuators[static_cast<std::size_t>(i)];
      if (a.armature_resistance_ohm <= 0.0 || a.back_emf_v_s_per_rad <= 0.0) {
        throw std::invalid_argument("PWM drive needs the motor model of joint " + std::to_string(i + 1) +
                                    ": actuator.armature_resistance_ohm and back_emf_v_s_per_rad in " +
                                    robot.source_file);
      }
    }
  }
  for (int i = 0; i < kHilJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    other_read_channels_[k] = options_.position_channels[k];
    other_read_channels_[kHilJoints + k] = options_.speed_channels[k];
    other_read_channels_[2 * kHilJoints + k] = options_.temperature_channels[k];
  }
  actuators_.current_a.setZero(kHilJoints);
  actuators_.temperature_c.setZero(kHilJoints);
}

HilDriver::~HilDriver() {
  if (card_ != nullptr) {
    if (enabled_) disable();
    api_.close(card_);
  }
}

void HilDriver::connect() {
  enabled_ = false;
  have_reading_ = false;
  if (card_ != nullptr) {
    api_.close(card_);
    card_ = nullptr;
  }
  const hil::t_error opened = api_.open(options_.board_type.c_str(), options_.board_identifier.c_str(), &card_);
  if (opened < 0) {
    card_ = nullptr;
    last_error_.store(opened, std::memory_order_relaxed);
    throw std::runtime_error("HIL board " + options_.board_type + " \"" + options_.board_identifier +
                             "\" cannot be opened: " + library_.error_message(opened));
  }
  ++counters_.opens;
  controller::JointState first;
  first.set_zero(kHilJoints);
  if (const HalStatus s = read(first); s != HalStatus::Ok) {
    throw std::runtime_error("HIL board " + options_.board_type + " \"" + options_.board_identifier +
                             "\": the first read failed (" + std::string(to_string(s)) + "): " + describe_last_error());
  }
}

HalStatus HilDriver::failed(hil::t_error result) noexcept {
  last_error_.store(result, std::memory_order_relaxed);
  const HalStatus status = hil_error_status(result);
  switch (status) {
    case HalStatus::Timeout: ++counters_.timeouts; break;
    case HalStatus::Disconnected: ++counters_.disconnects; break;
    default: ++counters_.device_faults; break;
  }
  return status;
}

HalStatus HilDriver::read(controller::JointState& state) noexcept {
  if (card_ == nullptr) return HalStatus::Disconnected;
  const hil::t_error r = api_.read(card_, options_.current_channels.data(), kHilJoints, nullptr, 0, nullptr, 0,
                                   other_read_channels_.data(), static_cast<hil::t_uint32>(other_read_channels_.size()),
                                   analog_values_.data(), nullptr, nullptr, other_values_.data());
  if (r < 0) return failed(r);
  ++counters_.reads;
  // Never trusted: a non-finite value is a bad reading, counted, and the state is left as it was.
  if (!std::all_of(other_values_.begin(), other_values_.end(), [](double v) { return std::isfinite(v); }) ||
      !std::all_of(analog_values_.begin(), analog_values_.end(), [](double v) { return std::isfinite(v); })) {
    ++counters_.bad_readings;
    return HalStatus::BadFrame;
  }
  for (int i = 0; i < kHilJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    last_position_[k] = other_values_[k];
    last_speed_[k] = other_values_[kHilJoints + k];
    state.position[i] = last_position_[k];
    state.velocity[i] = last_speed_[k];
    actuators_.current_a[i] = analog_values_[k];
    actuators_.temperature_c[i] = other_values_[2 * kHilJoints + k];
  }
  have_reading_ = true;
  return HalStatus::Ok;
}

double HilDriver::drive_value(int joint, double torque, double speed) const noexcept {
  const auto& a = robot_.actuators[static_cast<std::size_t>(joint)];
  const double limit = robot_.limits[static_cast<std::size_t>(joint)].torque_instantaneous_nm;
  const double current = std::clamp(torque, -limit, limit) / a.torque_per_current_nm_per_a;
  if (options_.drive == HilDrive::Current) return current;
  const double volts = a.armature_resistance_ohm * current + a.back_emf_v_s_per_rad * speed;
  return std::clamp(volts / options_.supply_voltage_v, -1.0, 1.0);
}

HalStatus HilDriver::write(const controller::JointVector& torque) noexcept {
  if (card_ == nullptr) return HalStatus::Disconnected;
  if (!enabled_) return HalStatus::Ok;  // the servos hold in the safe mode; nothing to send
  for (int i = 0; i < kHilJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double tau = std::isfinite(torque[i]) ? torque[i] : 0.0;
    drive_[k] = drive_value(i, tau, last_speed_[k]);
  }
  const hil::t_error r = api_.write_other(card_, options_.drive_channels.data(), kHilJoints, drive_.data());
  if (r < 0) return failed(r);
  ++counters_.writes;
  return HalStatus::Ok;
}

HalStatus HilDriver::write_zero_drive() noexcept {
  drive_.fill(0.0);
  const hil::t_error r = api_.write_other(card_, options_.drive_channels.data(), kHilJoints, drive_.data());
  return r < 0 ? failed(r) : HalStatus::Ok;
}

HalStatus HilDriver::enable() noexcept {
  if (card_ == nullptr) return HalStatus::Disconnected;
  if (enabled_) return HalStatus::Ok;
  if (const HalStatus s = write_zero_drive(); s != HalStatus::Ok) return s;
  const hil::t_error r =
      api_.set_card_specific_options(card_, options_.drive_options.c_str(), options_.drive_options.size());
  if (r < 0) return failed(r);
  enabled_ = true;
  return HalStatus::Ok;
}

HalStatus HilDriver::disable() noexcept {
  if (card_ == nullptr) {
    enabled_ = false;
    return HalStatus::Disconnected;
  }
  // Every step is tried even when one fails: the zero drive first, so that the torque goes at
  // once; the position commands before the mode changes, so the servos hold where the arm was
  // last read rather than at a stale command.
  HalStatus result = write_zero_drive();
  enabled_ = false;
  if (have_reading_) {
    const hil::t_error held =
        api_.write_other(card_, options_.position_command_channels.data(), kHilJoints, last_position_.data());
    if (held < 0 && result == HalStatus::Ok) result = failed(held);
  }
  const hil::t_error r =
      api_.set_card_specific_options(card_, options_.safe_options.c_str(), options_.safe_options.size());
  if (r < 0 && result == HalStatus::Ok) result = failed(r);
  return result;
}

bool HilDriver::read_actuators(ActuatorReadings& out) const noexcept {
  if (!have_reading_) return false;
  out.current_a = actuators_.current_a;
  out.temperature_c = actuators_.temperature_c;
  return true;
}

std::string HilDriver::recover() {
  try {
    connect();
    return {};
  } catch (const std::exception& e) {
    return e.what();
  }
}

std::string HilDriver::describe_last_error() const {
  const hil::t_error e = last_error_.load(std::memory_order_relaxed);
  return e < 0 ? library_.error_message(e) : std::string();
}

std::string HilDriver::identity() const {
  return "HIL board " + options_.board_type + " \"" + options_.board_identifier + "\" through " + library_.path() +
         (options_.drive == HilDrive::Pwm ? ", PWM drive" : ", current drive");
}

}  // namespace qarm::hal
