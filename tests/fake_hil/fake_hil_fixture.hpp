#pragma once
// libqarm_fake_hil.so as the hil backend sees it: dlopen by path, every function resolved with
// dlsym as the type qarm/hal/hil_api.hpp or fake_hil_control.hpp declares, and a fixture that
// gives each test a fresh fake (fake_hil_reset) with the shipped robot file.

#include <dlfcn.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <numbers>
#include <sstream>
#include <string>

#include "fake_hil_control.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/hal/hil_api.hpp"
#include "test_paths.hpp"

namespace qarm::fake_hil {

using hal::hil::t_card;
using hal::hil::t_error;
using hal::hil::t_uint32;

struct FakeHilApi {
  hal::hil::OpenFn open = nullptr;
  hal::hil::CloseFn close = nullptr;
  hal::hil::SetCardSpecificOptionsFn set_options = nullptr;
  hal::hil::ReadFn read = nullptr;
  hal::hil::WriteOtherFn write_other = nullptr;
  hal::hil::GetErrorMessageFn message = nullptr;
  InjectFn inject = nullptr;
  TimeFn time_s = nullptr;
  JointValueFn true_position = nullptr;
  JointValueFn true_velocity = nullptr;
  JointValueFn current_a = nullptr;
  ModeFn mode = nullptr;
  CountFn reads = nullptr;
  CountFn writes = nullptr;
  ResetFn reset = nullptr;
};

/// The library's handle, opened once for the process (null if it cannot be loaded).
inline void* fake_hil_library() {
  static void* handle = dlopen(QARM_FAKE_HIL_LIBRARY, RTLD_NOW | RTLD_LOCAL);
  return handle;
}

template <class Fn>
void resolve(const char* name, Fn& out) {
  out = reinterpret_cast<Fn>(dlsym(fake_hil_library(), name));  // NOLINT: dlsym's contract
}

/// Every function of the library; a null member is one dlsym did not find.
inline const FakeHilApi& fake_hil() {
  static const FakeHilApi api = [] {
    FakeHilApi a;
    if (fake_hil_library() == nullptr) return a;
    resolve(hal::hil::kOpenName, a.open);
    resolve(hal::hil::kCloseName, a.close);
    resolve(hal::hil::kSetCardSpecificOptionsName, a.set_options);
    resolve(hal::hil::kReadName, a.read);
    resolve(hal::hil::kWriteOtherName, a.write_other);
    resolve(hal::hil::kGetErrorMessageName, a.message);
    resolve(kInjectName, a.inject);
    resolve(kTimeName, a.time_s);
    resolve(kTruePositionName, a.true_position);
    resolve(kTrueVelocityName, a.true_velocity);
    resolve(kCurrentName, a.current_a);
    resolve(kModeName, a.mode);
    resolve(kReadsName, a.reads);
    resolve(kWritesName, a.writes);
    resolve(kResetName, a.reset);
    return a;
  }();
  return api;
}

inline constexpr double kRadPerCount = 2.0 * std::numbers::pi / 4096.0;
inline constexpr double kSpeedStep = 0.229 * 2.0 * std::numbers::pi / 60.0;  ///< rad/s
inline constexpr double kCurrentLoopTau = 1e-3;                              ///< s

/// The shipped robot file, as the tests read it to know what the fake must do.
inline const controller::RobotModel& robot() {
  static const controller::RobotModel model = config::load_robot_model(test::source_path("config/robots/qarm.yaml"));
  return model;
}

inline double kt(int joint) { return robot().actuators[static_cast<std::size_t>(joint)].torque_per_current_nm_per_a; }

/// `q` [rad] as 4096 counts a turn report it.
inline double quantised_position(double q) { return std::round(q / kRadPerCount) * kRadPerCount; }

/// Everything the board reports of the four joints, as one hil_read gives it.
struct BoardReading {
  std::array<double, kJoints> position{};
  std::array<double, kJoints> speed{};
  std::array<double, kJoints> current{};
  std::array<double, kJoints> temperature{};
  std::array<double, kJoints> pwm{};
};

/// `t` [s] written exactly, for a fault specification.
inline std::string seconds(double t) {
  std::ostringstream s;
  s << std::setprecision(17) << t;
  return s.str();
}

class FakeHil : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_NE(fake_hil_library(), nullptr) << QARM_FAKE_HIL_LIBRARY << ": " << dlerror();
    ASSERT_NE(fake_hil().reset, nullptr);
    api().reset();
    for (const char* name : {kInitialPositionVariable, kPeriodVariable, kCurrentModeVariable, kCurrentChannelsVariable,
                             kFaultsVariable, kBoardIdVariable}) {
      unsetenv(name);
    }
    setenv(kRobotVariable, robot_path().c_str(), 1);
  }

  void TearDown() override {
    if (card_ != nullptr) api().close(card_);
    api().reset();
  }

  static const FakeHilApi& api() { return fake_hil(); }
  static std::string robot_path() { return test::source_path("config/robots/qarm.yaml"); }

  /// hil_open of the default board into card_.
  void open() { ASSERT_EQ(api().open(kBoardType, kDefaultBoardId, &card_), 0) << message(-108); }

  t_error options(const std::string& text) { return api().set_options(card_, text.c_str(), text.size()); }

  t_error write(t_uint32 channel, double value) { return api().write_other(card_, &channel, 1, &value); }

  /// One hil_read of every joint channel.
  t_error read(BoardReading& out) {
    static constexpr std::array<t_uint32, kJoints> analog{5, 6, 7, 8};
    static constexpr std::array<t_uint32, 4 * kJoints> other{1000,  1001,  1002,  1003,  3000,  3001,  3002,  3003,
                                                             10000, 10001, 10002, 10003, 11000, 11001, 11002, 11003};
    std::array<double, kJoints> currents{};
    std::array<double, 4 * kJoints> values{};
    const t_error result =
        api().read(card_, analog.data(), kJoints, nullptr, 0, nullptr, 0, other.data(),
                   static_cast<t_uint32>(other.size()), currents.data(), nullptr, nullptr, values.data());
    if (result != 0) return result;
    for (std::size_t j = 0; j < kJoints; ++j) {
      out.current[j] = currents[j];
      out.position[j] = values[j];
      out.speed[j] = values[kJoints + j];
      out.temperature[j] = values[2 * kJoints + j];
      out.pwm[j] = values[3 * kJoints + j];
    }
    return 0;
  }

  /// One hil_read that must succeed.
  BoardReading read_ok() {
    BoardReading r;
    const t_error result = read(r);
    EXPECT_EQ(result, 0) << message(result);
    return r;
  }

  /// `count` reads that must succeed; the last one's reading.
  BoardReading run(int count) {
    BoardReading r;
    for (int k = 0; k < count; ++k) {
      const t_error result = read(r);
      if (result != 0) {
        ADD_FAILURE() << "read " << k << ": " << message(result);
        break;
      }
    }
    return r;
  }

  /// msg_get_error_message's text of `error`.
  static std::string message(t_error error) {
    std::array<char, 1024> text{};
    api().message(nullptr, error, text.data(), text.size());
    text.back() = '\0';
    return text.data();
  }

  t_card card_ = nullptr;
};

}  // namespace qarm::fake_hil
