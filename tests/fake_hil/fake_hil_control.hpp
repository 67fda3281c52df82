#pragma once
// libqarm_fake_hil.so: a fake of Quanser's HIL SDK for tests, a stock QArm behind a `qarm_usb`
// board on the simulated plant. Besides the SDK functions of qarm/hal/hil_api.hpp it exports the
// fake_hil_* control functions below; a test resolves both with dlsym on the handle it opened the
// library with. Here too: the environment the library reads at hil_open, its defaults, channels.

#include <array>
#include <cstdint>

namespace qarm::fake_hil {

inline constexpr int kJoints = 4;

extern "C" {
/// fake_hil_inject(spec): adds faults in QARM_FAKE_HIL_FAULTS's syntax, times in plant seconds
/// (`now`: the present plant time). 0, or a negative error (nothing added) whose reason
/// msg_get_error_message gives.
using InjectFn = int (*)(const char* spec);
/// fake_hil_time_s(): plant time [s], one period per hil_read; 0 before the arm is created.
using TimeFn = double (*)();
/// fake_hil_true_position(joint) [rad], fake_hil_true_velocity(joint) [rad/s],
/// fake_hil_current_a(joint) [A]: the simulated arm's true state; NaN without arm or joint.
using JointValueFn = double (*)(int joint);
/// fake_hil_mode(joint): the joint's mode code (0 position, 1 PWM, the current code); -1 without.
using ModeFn = int (*)(int joint);
/// fake_hil_reads(), fake_hil_writes(): hil_read / hil_write_other calls, refused ones included.
using CountFn = long (*)();
/// fake_hil_reset(): back to the state after load: no arm, no card open, no fault, counts zero.
using ResetFn = void (*)();
}

inline constexpr const char* kInjectName = "fake_hil_inject";
inline constexpr const char* kTimeName = "fake_hil_time_s";
inline constexpr const char* kTruePositionName = "fake_hil_true_position";
inline constexpr const char* kTrueVelocityName = "fake_hil_true_velocity";
inline constexpr const char* kCurrentName = "fake_hil_current_a";
inline constexpr const char* kModeName = "fake_hil_mode";
inline constexpr const char* kReadsName = "fake_hil_reads";
inline constexpr const char* kWritesName = "fake_hil_writes";
inline constexpr const char* kResetName = "fake_hil_reset";

// The environment, read by the hil_open that creates the arm (the first after load or reset).
inline constexpr const char* kRobotVariable = "QARM_FAKE_HIL_ROBOT";                       ///< robot YAML, required
inline constexpr const char* kInitialPositionVariable = "QARM_FAKE_HIL_INITIAL_Q";         ///< "q1,q2,q3,q4" rad
inline constexpr const char* kPeriodVariable = "QARM_FAKE_HIL_PERIOD_S";                   ///< plant time per read
inline constexpr const char* kCurrentModeVariable = "QARM_FAKE_HIL_CURRENT_MODE";          ///< jN_mode code of current
inline constexpr const char* kCurrentChannelsVariable = "QARM_FAKE_HIL_CURRENT_CHANNELS";  ///< "a,b,c,d"
inline constexpr const char* kFaultsVariable = "QARM_FAKE_HIL_FAULTS";                     ///< fault schedule
inline constexpr const char* kBoardIdVariable = "QARM_FAKE_HIL_BOARD_ID";                  ///< accepted identifier

inline constexpr const char* kBoardType = "qarm_usb";
inline constexpr const char* kDefaultBoardId = "0";
inline constexpr double kDefaultPeriodS = 0.002;
// Mode codes of jN_mode: position and PWM are Quanser's public ones; current's is the fake's.
inline constexpr int kPositionMode = 0;
inline constexpr int kPwmMode = 1;
inline constexpr int kDefaultCurrentMode = 2;

// Channels of joint j = 0..3 (base, shoulder, elbow, wrist): add j.
inline constexpr std::uint32_t kCurrentInputChannel = 5;     ///< analog, read, A
inline constexpr std::uint32_t kPositionChannel = 1000;      ///< other, read rad; write command rad
inline constexpr std::uint32_t kSpeedChannel = 3000;         ///< other, read, rad/s
inline constexpr std::uint32_t kTemperatureChannel = 10000;  ///< other, read, C
inline constexpr std::uint32_t kPwmChannel = 11000;          ///< other, read applied / write duty
inline constexpr std::array<std::uint32_t, kJoints> kDefaultCurrentCommandChannels{12000, 12001, 12002, 12003};

}  // namespace qarm::fake_hil
