// The hil backend's driver against the fake HIL board (tests/fake_hil), loaded through
// HilLibrary by dlopen as Quanser's SDK would be: loading and its errors, the channels, the drive
// through the motor model, torque on and off, every error mapped to its HalStatus, recovery.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "fake_hil_board.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/hal/hil_driver.hpp"
#include "qarm/hal/hil_library.hpp"

namespace qarm::test {
namespace {

using hal::HalStatus;

class HilDriverTest : public ::testing::Test {
 protected:
  config::DaemonConfig config_ = hil_daemon_config(1.0);
};

controller::JointState zero_state() {
  controller::JointState s;
  s.set_zero(4);
  return s;
}

TEST(HilLibrary, AMissingLibraryNamesItsPath) {
  try {
    const hal::HilLibrary library("/nonexistent/libhil.so");
    FAIL() << "loaded a library that is not there";
  } catch (const hal::HilLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/libhil.so"), std::string::npos) << e.what();
  }
}

TEST(HilLibrary, ALibraryWithoutTheSdksFunctionsNamesTheFirstMissing) {
  // libm loads, and has none of them.
  try {
    const hal::HilLibrary library("libm.so.6");
    FAIL() << "resolved the SDK's functions in libm";
  } catch (const hal::HilLoadError& e) {
    EXPECT_NE(std::string(e.what()).find("hil_open"), std::string::npos) << e.what();
  }
}

TEST(HilLibrary, ResolvesEveryFunctionOfTheFake) {
  const hal::HilLibrary library(kFakeHilLibrary);
  const auto& api = library.api();
  EXPECT_NE(api.open, nullptr);
  EXPECT_NE(api.close, nullptr);
  EXPECT_NE(api.set_card_specific_options, nullptr);
  EXPECT_NE(api.read, nullptr);
  EXPECT_NE(api.write_other, nullptr);
  EXPECT_NE(api.get_error_message, nullptr);
  EXPECT_NE(library.error_message(-hal::hil::kErrorTimedOut).find("QERR_TIMED_OUT"), std::string::npos);
}

TEST(HilErrors, EachErrorMapsToItsStatus) {
  EXPECT_EQ(hal::hil_error_status(-14), HalStatus::Timeout);
  for (int code : {44, 108, 113, 176, 557, 615, 670}) EXPECT_EQ(hal::hil_error_status(-code), HalStatus::Disconnected);
  for (int code : {1, 4, 121, 130, 573, 999}) EXPECT_EQ(hal::hil_error_status(-code), HalStatus::DeviceFault);
}

TEST_F(HilDriverTest, ReadsEveryChannelAtTheStartPose) {
  FakeHilBoard board(config_, "0.2,0.1,-0.3,0.5");
  controller::JointState s = zero_state();
  ASSERT_EQ(board.driver->read(s), HalStatus::Ok);
  const double count = 2.0 * std::numbers::pi / 4096.0;
  const double start[] = {0.2, 0.1, -0.3, 0.5};
  hal::ActuatorReadings a;
  ASSERT_TRUE(board.driver->read_actuators(a));
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(s.position[i], start[i], count);
    // On whole counts: the servo's 12-bit encoder.
    EXPECT_NEAR(std::remainder(s.position[i], count), 0.0, 1e-9);
    EXPECT_NEAR(a.temperature_c[i], 25.0, 0.5);
  }
  EXPECT_FALSE(board.driver->enabled());
  EXPECT_EQ(board.control.mode(1), fake_hil::kPositionMode) << "connect leaves the joints' mode alone";
}

TEST_F(HilDriverTest, ThePwmDriveFollowsTheMotorModel) {
  const FakeHilBoard board(config_);
  const auto& a = config_.scenario.robot.actuators[0];
  // 1 A at rest: R i / 12 V; moving at 1 rad/s adds k_e / 12 V.
  const double torque = a.torque_per_current_nm_per_a;
  EXPECT_NEAR(board.driver->drive_value(0, torque, 0.0), a.armature_resistance_ohm / 12.0, 1e-12);
  EXPECT_NEAR(board.driver->drive_value(0, torque, 1.0), (a.armature_resistance_ohm + a.back_emf_v_s_per_rad) / 12.0,
              1e-12);
  // Clamped at the instantaneous rating, then at full duty.
  const double rated = config_.scenario.robot.limits[0].torque_instantaneous_nm;
  EXPECT_NEAR(board.driver->drive_value(0, 100.0, 0.0), board.driver->drive_value(0, rated, 0.0), 1e-12);
  EXPECT_EQ(board.driver->drive_value(0, rated, 5.0), 1.0);
  EXPECT_EQ(board.driver->drive_value(0, -rated, -5.0), -1.0);
}

TEST_F(HilDriverTest, TheCurrentDriveIsTorqueOverTheTorqueConstant) {
  config_ = hil_daemon_config(1.0, config::HilDrive::Current);
  const FakeHilBoard board(config_);
  const double kt = config_.scenario.robot.actuators[3].torque_per_current_nm_per_a;
  EXPECT_NEAR(board.driver->drive_value(3, 0.5, 2.0), 0.5 / kt, 1e-12);
}

TEST_F(HilDriverTest, TorqueOnDrivesTheJointsAndTorqueOffHoldsThemInPositionMode) {
  FakeHilBoard board(config_);
  controller::JointState s = zero_state();
  ASSERT_EQ(board.driver->read(s), HalStatus::Ok);
  ASSERT_EQ(board.driver->enable(), HalStatus::Ok);
  for (int j = 0; j < 4; ++j) EXPECT_EQ(board.control.mode(j), fake_hil::kPwmMode);
  // A torque on the base only: its current follows, and it moves.
  controller::JointVector tau = controller::JointVector::Zero(4);
  tau[0] = 1.5;
  const long writes = board.control.writes();
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(board.driver->read(s), HalStatus::Ok);
    ASSERT_EQ(board.driver->write(tau), HalStatus::Ok);
  }
  EXPECT_EQ(board.control.writes() - writes, 100);
  EXPECT_GT(board.control.current_a(0), 0.1);
  EXPECT_GT(board.control.true_position(0), 0.01);
  ASSERT_EQ(board.driver->disable(), HalStatus::Ok);
  for (int j = 0; j < 4; ++j) EXPECT_EQ(board.control.mode(j), fake_hil::kPositionMode);
  // Held where it was last read: no fall under gravity, no jump to a stale command.
  const controller::JointState at_off = s;
  for (int k = 0; k < 250; ++k) ASSERT_EQ(board.driver->read(s), HalStatus::Ok);
  for (int j = 0; j < 4; ++j) EXPECT_NEAR(board.control.true_position(j), at_off.position[j], 0.01) << "joint " << j;
  // Torque off: writes carry nothing.
  const long before = board.control.writes();
  EXPECT_EQ(board.driver->write(tau), HalStatus::Ok);
  EXPECT_EQ(board.control.writes(), before);
}

TEST_F(HilDriverTest, EveryFailureIsItsStatusWithTheSdksMessage) {
  FakeHilBoard board(config_);
  controller::JointState s = zero_state();
  ASSERT_EQ(board.driver->read(s), HalStatus::Ok);
  const controller::JointState before = s;
  ASSERT_EQ(board.control.inject("timeout@now"), 0);
  EXPECT_EQ(board.driver->read(s), HalStatus::Timeout);
  EXPECT_NE(board.driver->describe_last_error().find("QERR_TIMED_OUT"), std::string::npos)
      << board.driver->describe_last_error();
  EXPECT_EQ(s.position, before.position) << "a failed read leaves the state as it was";
  EXPECT_EQ(board.driver->read(s), HalStatus::Ok);
  ASSERT_EQ(board.control.inject("error:63@now"), 0);  // QERR_INVALID_STATE
  EXPECT_EQ(board.driver->read(s), HalStatus::DeviceFault);
  ASSERT_EQ(board.control.inject("unplug@now"), 0);
  EXPECT_EQ(board.driver->read(s), HalStatus::Disconnected);
  EXPECT_EQ(board.driver->enable(), HalStatus::Disconnected);
  const std::string failed = board.driver->recover();
  EXPECT_NE(failed.find("cannot be opened"), std::string::npos) << failed;
  ASSERT_EQ(board.control.inject("replug@now"), 0);
  EXPECT_EQ(board.driver->recover(), "");
  EXPECT_FALSE(board.driver->enabled());
  EXPECT_EQ(board.driver->read(s), HalStatus::Ok);
  const auto& c = board.driver->counters();
  EXPECT_EQ(c.timeouts, 1);
  EXPECT_EQ(c.device_faults, 1);
  EXPECT_GE(c.disconnects, 1);
  EXPECT_EQ(c.opens, 2);
}

TEST_F(HilDriverTest, ANonFiniteReadingIsCountedAndRefused) {
  FakeHilBoard board(config_);
  controller::JointState s = zero_state();
  ASSERT_EQ(board.driver->read(s), HalStatus::Ok);
  const controller::JointState before = s;
  ASSERT_EQ(board.control.inject("nan:1@now+0.003"), 0);
  EXPECT_EQ(board.driver->read(s), HalStatus::BadFrame);
  EXPECT_EQ(s.position, before.position) << "never trusted: the state is left as it was";
  EXPECT_EQ(board.driver->counters().bad_readings, 1);
  for (int k = 0; k < 3; ++k) board.driver->read(s);
  EXPECT_EQ(board.driver->read(s), HalStatus::Ok);
  EXPECT_TRUE(std::isfinite(s.position[1]));
}

TEST_F(HilDriverTest, AnOverheatedMotorIsReported) {
  FakeHilBoard board(config_, "0,0.1,0.1,0", "overtemp:2@0");
  controller::JointState s = zero_state();
  ASSERT_EQ(board.driver->read(s), HalStatus::Ok);
  hal::ActuatorReadings a;
  ASSERT_TRUE(board.driver->read_actuators(a));
  EXPECT_NEAR(a.temperature_c[2], 55.0, 1e-9);
}

TEST_F(HilDriverTest, ABoardThatIsNotThereCannotConnect) {
  config_.hil.board_identifier = "7";
  fake_hil::fake_hil().reset();
  set_fake_hil_environment("0,0,0,0");
  const hal::HilLibrary library(kFakeHilLibrary);
  hal::HilDriverOptions o = daemon::backends::hil_driver_options(config_.hil);
  hal::HilDriver driver(library, config_.scenario.robot, o);
  try {
    driver.connect();
    FAIL() << "connected to board 7";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("\"7\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("fake HIL"), std::string::npos) << "the SDK's own words: " << e.what();
  }
}

TEST(HilDriverModel, PwmDriveNeedsAMotorModelOnEveryJoint) {
  config::DaemonConfig c = hil_daemon_config(1.0);
  c.scenario.robot.actuators[2].back_emf_v_s_per_rad = 0.0;
  const hal::HilLibrary library(kFakeHilLibrary);
  EXPECT_THROW(hal::HilDriver(library, c.scenario.robot, daemon::backends::hil_driver_options(c.hil)),
               std::invalid_argument);
}

}  // namespace
}  // namespace qarm::test
