#include "fake_settings.hpp"

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string_view>

#include "text.hpp"

namespace qarm::fake_hil {
namespace {

[[noreturn]] void refuse(const char* variable, std::string_view value, const std::string& rule) {
  throw std::runtime_error(std::string(variable) + "='" + std::string(value) + "': " + rule);
}

/// The variable's value, or null if it is not set.
const char* variable(const char* name) { return std::getenv(name); }

template <std::size_t N>
std::array<double, N> numbers(const char* name, std::string_view text) {
  const auto pieces = split(text, ',');
  std::array<double, N> values{};
  if (pieces.size() != N) refuse(name, text, "needs " + std::to_string(N) + " comma-separated numbers");
  for (std::size_t k = 0; k < N; ++k) {
    if (!parse_number(pieces[k], values[k])) refuse(name, text, quoted(pieces[k]) + " is not a number");
  }
  return values;
}

std::array<std::uint32_t, kJoints> channels(const char* name, std::string_view text) {
  const auto pieces = split(text, ',');
  std::array<std::uint32_t, kJoints> values{};
  if (pieces.size() != kJoints) refuse(name, text, "needs 4 comma-separated channel numbers");
  for (std::size_t k = 0; k < kJoints; ++k) {
    long channel = 0;
    if (!parse_integer(pieces[k], channel) || channel < 0 || channel > std::numeric_limits<std::uint32_t>::max()) {
      refuse(name, text, quoted(pieces[k]) + " is not a channel number (0 to 4294967295)");
    }
    values[k] = static_cast<std::uint32_t>(channel);
    if (is_board_output_channel(values[k])) {
      refuse(name, text, "channel " + std::to_string(channel) + " is a position-command or PWM channel");
    }
    if (std::find(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(k), values[k]) !=
        values.begin() + static_cast<std::ptrdiff_t>(k)) {
      refuse(name, text, "channel " + std::to_string(channel) + " is given twice");
    }
  }
  return values;
}

}  // namespace

bool is_board_output_channel(std::uint32_t channel) noexcept {
  return (channel >= kPositionChannel && channel < kPositionChannel + kJoints) ||
         (channel >= kPwmChannel && channel < kPwmChannel + kJoints);
}

FakeSettings settings_from_environment() {
  FakeSettings s;
  const char* robot = variable(kRobotVariable);
  if (robot == nullptr || trim(robot).empty()) {
    throw std::runtime_error(std::string(kRobotVariable) + " is not set: it must name the robot YAML file");
  }
  s.robot_path = std::string(trim(robot));
  if (const char* q = variable(kInitialPositionVariable)) {
    const auto values = numbers<kJoints>(kInitialPositionVariable, q);
    std::copy(values.begin(), values.end(), s.initial_position_rad.begin());
  }
  if (const char* period = variable(kPeriodVariable)) {
    if (!parse_number(trim(period), s.period_s) || s.period_s <= 0.0 || s.period_s > 1.0) {
      refuse(kPeriodVariable, period, "must be a number of seconds in (0, 1]");
    }
  }
  if (const char* mode = variable(kCurrentModeVariable)) {
    long code = 0;
    if (!parse_integer(trim(mode), code) || code < 0 || code > 255 || code == kPositionMode || code == kPwmMode) {
      refuse(kCurrentModeVariable, mode, "must be an integer in [2, 255] (0 is position mode, 1 PWM)");
    }
    s.current_mode = static_cast<int>(code);
  }
  if (const char* list = variable(kCurrentChannelsVariable))
    s.current_channels = channels(kCurrentChannelsVariable, list);
  if (const char* id = variable(kBoardIdVariable)) s.board_id = std::string(trim(id));
  if (const char* faults = variable(kFaultsVariable)) s.faults = faults;
  return s;
}

}  // namespace qarm::fake_hil
