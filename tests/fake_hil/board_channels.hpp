#pragma once
// The qarm_usb board's channels of the four joints (fake_hil_control.hpp's numbers), decoded.
// The gripper's and the base LED's channels are not the fake's: it refuses them.

#include <array>
#include <cstdint>
#include <utility>

#include "fake_hil_control.hpp"
#include "servo_arm.hpp"

namespace qarm::fake_hil {

enum class Reading { Position, Speed, Temperature, Pwm };

struct JointChannel {
  int joint = 0;
  Reading reading = Reading::Position;  ///< of an other input
  Drive drive = Drive::Position;        ///< of an other output
};

/// Whether `channel` is in [first, first + kJoints); `joint` its offset. Real-time safe.
constexpr bool in_block(std::uint32_t channel, std::uint32_t first, int& joint) noexcept {
  if (channel < first || channel >= first + kJoints) return false;
  joint = static_cast<int>(channel - first);
  return true;
}

/// An analog input: a joint's current. Real-time safe.
constexpr bool decode_analog_input(std::uint32_t channel, int& joint) noexcept {
  return in_block(channel, kCurrentInputChannel, joint);
}

/// An other input: position, speed, temperature or applied PWM of a joint. Real-time safe.
constexpr bool decode_other_input(std::uint32_t channel, JointChannel& out) noexcept {
  constexpr std::array<std::pair<std::uint32_t, Reading>, 4> blocks{{{kPositionChannel, Reading::Position},
                                                                     {kSpeedChannel, Reading::Speed},
                                                                     {kTemperatureChannel, Reading::Temperature},
                                                                     {kPwmChannel, Reading::Pwm}}};
  for (const auto& [first, reading] : blocks) {
    if (in_block(channel, first, out.joint)) {
      out.reading = reading;
      return true;
    }
  }
  return false;
}

/// An other output: the position command, the PWM duty, or the current command (on
/// `current_channels`) of a joint. Real-time safe.
constexpr bool decode_other_output(std::uint32_t channel, const std::array<std::uint32_t, kJoints>& current_channels,
                                   JointChannel& out) noexcept {
  if (in_block(channel, kPositionChannel, out.joint)) {
    out.drive = Drive::Position;
    return true;
  }
  if (in_block(channel, kPwmChannel, out.joint)) {
    out.drive = Drive::Pwm;
    return true;
  }
  for (int j = 0; j < kJoints; ++j) {
    if (current_channels[static_cast<std::size_t>(j)] == channel) {
      out.joint = j;
      out.drive = Drive::Current;
      return true;
    }
  }
  return false;
}

}  // namespace qarm::fake_hil
