#pragma once
// hil_set_card_specific_options for the qarm_usb board: "key=value;" pairs. jN_mode (N = 0..3)
// sets a joint's mode: 0 position, 1 PWM, the fake's current code; gripper_mode and
// jN_profile_config, jN_profile_velocity, jN_profile_acceleration are accepted and ignored.

#include <array>
#include <optional>
#include <string>
#include <string_view>

#include "fake_hil_control.hpp"
#include "qarm/hal/hil_api.hpp"
#include "servo_arm.hpp"

namespace qarm::fake_hil {

struct CardOptions {
  std::array<std::optional<Drive>, kJoints> modes{};  ///< the joints the options set a mode of
};

/// Parses the whole of `text` into `out`: 0, or the negative error of the first bad pair with
/// `reason` saying why (QERR_CARD_SPECIFIC_OPTION_NOT_RECOGNIZED an unknown key,
/// QERR_CARD_SPECIFIC_OPTION_VALUE_NOT_RECOGNIZED a bad value). `pwm_allowed[j]`: whether joint
/// j has a motor model. Not real-time safe.
hal::hil::t_error parse_card_options(std::string_view text, int current_mode,
                                     const std::array<bool, kJoints>& pwm_allowed, CardOptions& out,
                                     std::string& reason);

}  // namespace qarm::fake_hil
