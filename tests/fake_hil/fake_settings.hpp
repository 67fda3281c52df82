#pragma once
// What the fake's environment says (fake_hil_control.hpp lists the variables), validated.

#include <array>
#include <cstdint>
#include <string>

#include "fake_hil_control.hpp"

namespace qarm::fake_hil {

struct FakeSettings {
  std::string robot_path;                              ///< QARM_FAKE_HIL_ROBOT
  std::array<double, kJoints> initial_position_rad{};  ///< QARM_FAKE_HIL_INITIAL_Q, zeros
  double period_s = kDefaultPeriodS;                   ///< QARM_FAKE_HIL_PERIOD_S: plant time per read
  int current_mode = kDefaultCurrentMode;              ///< QARM_FAKE_HIL_CURRENT_MODE
  std::array<std::uint32_t, kJoints> current_channels = kDefaultCurrentCommandChannels;
  std::string board_id = kDefaultBoardId;  ///< QARM_FAKE_HIL_BOARD_ID
  std::string faults;                      ///< QARM_FAKE_HIL_FAULTS, parsed by FaultSchedule
};

/// Reads and checks the QARM_FAKE_HIL_* variables; throws std::runtime_error naming the
/// variable, the rule and the value.
FakeSettings settings_from_environment();

/// Whether `channel` is one of the board's own other-output channels (position commands, PWM),
/// which the current commands must not take.
bool is_board_output_channel(std::uint32_t channel) noexcept;

}  // namespace qarm::fake_hil
