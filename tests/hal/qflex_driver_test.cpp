// The USB driver against the device emulator through the in-process transport: handshake,
// units, limits, and every fault the device or the link can produce.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "qarm/config/robot_loader.hpp"
#include "qarm/hal/qflex_driver.hpp"
#include "qarm/sim_backend/in_process_transport.hpp"
#include "qarm/sim_backend/qflex_device_emulator.hpp"
#include "test_paths.hpp"

namespace qarm::hal {
namespace {

using qflex::DecodeError;

class QflexDriverTest : public ::testing::Test {
 protected:
  QflexDriverTest()
      : robot_(config::load_robot_model(test::source_path("config/robots/qarm.yaml"))),
        plant_(robot_, plant_options(), initial_state()),
        device_(plant_, robot_),
        transport_(device_, [this] { return now_us_; }),
        driver_(transport_, robot_) {
    state_.set_zero(4);
    torque_.setZero(4);
  }

  static sim::PlantOptions plant_options() {
    sim::PlantOptions o;
    o.friction = true;
    return o;
  }
  static controller::JointState initial_state() {
    controller::JointState s;
    s.set_zero(4);
    s.position << 0.0, 0.3, 0.3, 0.0;
    return s;
  }
  // One 2 ms cycle: time moves on, the loop reads, then writes.
  HalStatus cycle() {
    now_us_ += 2000;
    const HalStatus r = driver_.read(state_);
    const HalStatus w = driver_.write(torque_);
    return r != HalStatus::Ok ? r : w;
  }

  controller::RobotModel robot_;
  sim::SimulatedPlant plant_;
  sim::QflexDeviceEmulator device_;
  std::int64_t now_us_ = 0;
  sim::InProcessTransport transport_;
  QflexDriver driver_;
  controller::JointState state_;
  controller::JointVector torque_;
};

TEST_F(QflexDriverTest, ShakesHandsAndStartsWithTheTorqueOff) {
  driver_.connect();
  EXPECT_TRUE(driver_.connected());
  EXPECT_FALSE(driver_.enabled());
  EXPECT_FALSE(device_.torque_enabled());
  EXPECT_EQ(std::string(driver_.device().serial.data()), "QARM-EMU-0001");
  EXPECT_EQ(driver_.device().joint_count, 4);
  EXPECT_EQ(driver_.counters().handshakes, 1);
  // Torque is only applied after an explicit enable.
  torque_ << 0.0, 2.0, 0.0, 0.0;
  EXPECT_EQ(cycle(), HalStatus::Ok);
  EXPECT_FALSE(device_.torque_enabled());
  EXPECT_EQ(device_.applied_torque().cwiseAbs().maxCoeff(), 0.0);
}

TEST_F(QflexDriverTest, ConvertsCountsToRadiansAndTorqueToCurrent) {
  driver_.connect();
  ASSERT_EQ(driver_.read(state_), HalStatus::Ok);
  const double count = 2.0 * std::numbers::pi / 4096.0;
  EXPECT_NEAR(state_.position[1], 0.3, count / 2 + 1e-12);
  EXPECT_NEAR(state_.position[2], 0.3, count / 2 + 1e-12);
  EXPECT_NEAR(std::remainder(state_.position[1], count), 0.0, 1e-12);  // whole counts
  ASSERT_EQ(driver_.enable(), HalStatus::Ok);
  torque_ << 0.5, 2.0, -1.0, 0.2;
  ASSERT_EQ(driver_.write(torque_), HalStatus::Ok);
  ASSERT_TRUE(device_.torque_enabled());
  for (int i = 0; i < 4; ++i) {
    const double kt = robot_.actuators[static_cast<std::size_t>(i)].torque_per_current_nm_per_a;
    EXPECT_NEAR(device_.applied_torque()[i], torque_[i], 0.5e-3 * kt + 1e-12) << i;  // 1 mA steps
  }
}

TEST_F(QflexDriverTest, ClampsCurrentsAtTheInstantaneousRating) {
  driver_.connect();
  driver_.enable();
  torque_ << 100.0, -100.0, 100.0, -100.0;
  ASSERT_EQ(driver_.write(torque_), HalStatus::Ok);
  for (int i = 0; i < 4; ++i) {
    const double limit = robot_.limits[static_cast<std::size_t>(i)].torque_instantaneous_nm;
    EXPECT_NEAR(std::abs(device_.applied_torque()[i]), limit, 0.01) << i;
  }
}

TEST_F(QflexDriverTest, DisableTakesTheTorqueOffAtOnce) {
  driver_.connect();
  driver_.enable();
  torque_ << 0.0, 3.0, 0.0, 0.0;
  ASSERT_EQ(cycle(), HalStatus::Ok);
  ASSERT_TRUE(device_.torque_enabled());
  EXPECT_EQ(driver_.disable(), HalStatus::Ok);
  EXPECT_FALSE(device_.torque_enabled());
  EXPECT_EQ(device_.applied_torque().cwiseAbs().maxCoeff(), 0.0);
}

TEST_F(QflexDriverTest, TheDeviceWatchdogTakesTheTorqueOffWhenCommandsStop) {
  driver_.connect();
  driver_.enable();
  torque_ << 0.0, 3.0, 0.0, 0.0;
  for (int k = 0; k < 10; ++k) ASSERT_EQ(cycle(), HalStatus::Ok);
  now_us_ += 60'000;  // 60 ms of silence against the 50 ms watchdog
  EXPECT_EQ(driver_.read(state_), HalStatus::DeviceFault);
  EXPECT_TRUE(device_.watchdog_tripped());
  EXPECT_FALSE(device_.torque_enabled());
  EXPECT_TRUE(driver_.last_state().device_status & qflex::device_status::kWatchdogTripped);
  EXPECT_EQ(driver_.counters().device_faults, 1);
}

TEST_F(QflexDriverTest, EStopAndJointFaultsAreDeviceFaults) {
  driver_.connect();
  driver_.enable();
  ASSERT_EQ(cycle(), HalStatus::Ok);
  device_.set_estop(true);
  EXPECT_EQ(cycle(), HalStatus::DeviceFault);
  EXPECT_FALSE(device_.torque_enabled());
  device_.set_estop(false);
  device_.set_joint_status(2, qflex::joint_status::kOverTemperature);
  EXPECT_EQ(cycle(), HalStatus::DeviceFault);
  EXPECT_EQ(driver_.last_state().joints[2].status, qflex::joint_status::kOverTemperature);
}

TEST_F(QflexDriverTest, LinkFaultsAreCountedByKindAndNeverTrusted) {
  driver_.connect();
  ASSERT_EQ(driver_.read(state_), HalStatus::Ok);
  const controller::JointState good = state_;

  device_.drop_next(1);
  EXPECT_EQ(driver_.read(state_), HalStatus::Timeout);
  device_.corrupt_next(1);
  EXPECT_EQ(driver_.read(state_), HalStatus::BadFrame);
  ASSERT_EQ(driver_.read(state_), HalStatus::Ok);
  device_.repeat_next(1);  // the frame just accepted, again
  EXPECT_EQ(driver_.read(state_), HalStatus::BadFrame);
  device_.set_delay_us(5000);  // beyond the 1 ms transfer timeout
  EXPECT_EQ(driver_.read(state_), HalStatus::Timeout);
  device_.set_delay_us(0);
  device_.set_stalled(true);
  EXPECT_EQ(driver_.read(state_), HalStatus::DeviceFault);
  device_.set_stalled(false);
  EXPECT_EQ(state_.position, good.position);  // nothing refused reached the state (the arm is at rest)

  const auto& c = driver_.counters();
  EXPECT_EQ(c.timeouts, 2);
  EXPECT_EQ(c.decode_error(DecodeError::BadCrc), 1);
  EXPECT_EQ(c.decode_error(DecodeError::RepeatedSequence), 1);
  EXPECT_EQ(c.stalls, 1);
  EXPECT_EQ(driver_.read(state_), HalStatus::Ok);  // and the link recovers
}

TEST_F(QflexDriverTest, AfterAnUnplugItReconnectsWithTheTorqueOff) {
  driver_.connect();
  driver_.enable();
  torque_ << 0.0, 3.0, 0.0, 0.0;
  ASSERT_EQ(cycle(), HalStatus::Ok);
  device_.set_connected(false);
  EXPECT_EQ(driver_.read(state_), HalStatus::Disconnected);
  EXPECT_FALSE(driver_.connected());
  EXPECT_FALSE(driver_.enabled());
  EXPECT_FALSE(driver_.reconnect());
  EXPECT_NE(driver_.last_error().find("not found"), std::string::npos);

  device_.set_connected(true);
  ASSERT_TRUE(driver_.reconnect()) << driver_.last_error();
  EXPECT_EQ(driver_.counters().handshakes, 2);
  EXPECT_FALSE(driver_.enabled());
  // The state is read again, and the next write holds the torque off: no jump.
  ASSERT_EQ(driver_.read(state_), HalStatus::Ok);
  EXPECT_NEAR(state_.position[1], plant_.true_state().position[1], 1e-3);
  ASSERT_EQ(driver_.write(torque_), HalStatus::Ok);
  EXPECT_FALSE(device_.torque_enabled());
  EXPECT_EQ(driver_.enable(), HalStatus::Ok);
  ASSERT_EQ(driver_.write(torque_), HalStatus::Ok);
  EXPECT_TRUE(device_.torque_enabled());
}

TEST_F(QflexDriverTest, RefusesADeviceThatDoesNotMatchTheRobotFile) {
  controller::RobotModel other = robot_;
  for (auto& a : other.actuators) a.encoder_counts_per_rev = 8192;
  QflexDriver mismatched(transport_, other);
  try {
    mismatched.connect();
    FAIL() << "connected to a device with another encoder resolution";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("4096 encoder counts"), std::string::npos) << e.what();
  }
  QflexDriverOptions options;
  options.expected_serial = "QARM-0042";
  QflexDriver wrong_serial(transport_, robot_, options);
  EXPECT_THROW(wrong_serial.connect(), std::runtime_error);
}

}  // namespace
}  // namespace qarm::hal
