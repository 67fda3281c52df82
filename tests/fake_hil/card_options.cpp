#include "card_options.hpp"

#include <utility>

#include "error_messages.hpp"
#include "text.hpp"

namespace qarm::fake_hil {
namespace {

using hal::hil::t_error;

/// "jN_<setting>" with N a joint: the joint and the setting.
bool joint_key(std::string_view key, int& joint, std::string_view& setting) {
  if (key.size() < 4 || key[0] != 'j' || key[1] < '0' || key[1] >= '0' + kJoints || key[2] != '_') return false;
  joint = key[1] - '0';
  setting = key.substr(3);
  return true;
}

t_error refuse(t_error number, std::string& reason, std::string text) {
  reason = std::move(text);
  return -number;
}

}  // namespace

t_error parse_card_options(std::string_view text, int current_mode, const std::array<bool, kJoints>& pwm_allowed,
                           CardOptions& out, std::string& reason) {
  out = {};
  for (const std::string_view pair : split(text, ';')) {
    if (pair.empty()) continue;
    const auto equals = pair.find('=');
    const std::string_view key = trim(pair.substr(0, equals));
    const std::string_view value =
        equals == std::string_view::npos ? std::string_view{} : trim(pair.substr(equals + 1));
    int joint = 0;
    std::string_view setting;
    const bool per_joint = joint_key(key, joint, setting);
    const bool mode = per_joint && setting == "mode";
    const bool ignored =
        key == "gripper_mode" || (per_joint && (setting == "profile_config" || setting == "profile_velocity" ||
                                                setting == "profile_acceleration"));
    if (!mode && !ignored) {
      return refuse(errors::kOptionNotRecognized, reason,
                    "option '" + std::string(key) +
                        "' is not a qarm_usb option (j0_mode..j3_mode, gripper_mode, jN_profile_config, "
                        "jN_profile_velocity, jN_profile_acceleration)");
    }
    const std::string shown = "option '" + std::string(pair) + "'";
    long code = 0;
    double number = 0.0;
    if (mode || key == "gripper_mode") {
      if (!parse_integer(value, code))
        return refuse(errors::kOptionValueNotRecognized, reason, shown + ": not an integer");
    } else if (!parse_number(value, number)) {
      return refuse(errors::kOptionValueNotRecognized, reason, shown + ": not a number");
    }
    if (!mode) continue;
    const auto j = static_cast<std::size_t>(joint);
    if (code == kPositionMode) {
      out.modes[j] = Drive::Position;
    } else if (code == kPwmMode) {
      if (!pwm_allowed[j]) {
        return refuse(errors::kOptionValueNotRecognized, reason,
                      shown + ": the robot file gives the joint no motor model for PWM drive");
      }
      out.modes[j] = Drive::Pwm;
    } else if (code == current_mode) {
      out.modes[j] = Drive::Current;
    } else {
      return refuse(errors::kOptionValueNotRecognized, reason,
                    shown + ": the modes are 0 (position), 1 (PWM) and " + std::to_string(current_mode) +
                        " (current, QARM_FAKE_HIL_CURRENT_MODE)");
    }
  }
  return 0;
}

}  // namespace qarm::fake_hil
