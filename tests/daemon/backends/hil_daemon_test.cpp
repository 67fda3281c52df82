// qarmd through the hil backend on the fake HIL board (tests/fake_hil): the loop's 10 s of S2
// in PWM and in current mode, the motor checks, `--check-hardware` and `--check-config`, and a
// missing SDK.

#include <gtest/gtest.h>

#include <string>

#include "cli_support.hpp"
#include "fake_hil_board.hpp"
#include "qarm/daemon/backends/hardware_check.hpp"
#include "qarm/daemon/service/daemon.hpp"

namespace qarm::test {
namespace {

daemon::service::DaemonResult run_on_fake_board(const config::DaemonConfig& c, FakeHilBoard& board) {
  daemon::loop::VirtualClock clock;
  daemon::service::Daemon d(c, *board.driver, clock, nullptr, quiet_options(c));
  d.start();
  return d.join();
}

void expect_tracked_without_fault(const config::DaemonConfig& c, FakeHilBoard& board) {
  const daemon::service::DaemonResult r = run_on_fake_board(c, board);
  EXPECT_FALSE(r.fault) << r.summary["fault"].dump();
  EXPECT_EQ(r.cycles, 5750) << "10 s, then the controlled stop's 0.5 s and 1 s";
  for (const auto& j : r.summary["joints"]) EXPECT_EQ(j["envelope_violations_after_tp"], 0) << j.dump();
  EXPECT_EQ(board.driver->counters().reads, board.control.reads());
  EXPECT_GE(board.driver->counters().writes, 4999);
  // The servos hold the arm after the run: position mode.
  for (int j = 0; j < 4; ++j) EXPECT_EQ(board.control.mode(j), fake_hil::kPositionMode);
}

TEST(HilDaemon, TenSecondsOfS2InPwmMode) {
  const config::DaemonConfig c = hil_daemon_config(10.0);
  FakeHilBoard board(c);
  expect_tracked_without_fault(c, board);
}

TEST(HilDaemon, TenSecondsOfS2InCurrentMode) {
  const config::DaemonConfig c = hil_daemon_config(10.0, config::HilDrive::Current);
  FakeHilBoard board(c);
  expect_tracked_without_fault(c, board);
}

TEST(HilDaemon, AnOverheatedMotorIsAFaultWithTheTorqueOff) {
  const config::DaemonConfig c = hil_daemon_config(4.0);
  FakeHilBoard board(c, "0,0.1,0.1,0", "overtemp:1@2");
  const daemon::service::DaemonResult r = run_on_fake_board(c, board);
  ASSERT_TRUE(r.fault);
  EXPECT_EQ(r.fault->finding.reason, daemon::telemetry::Reason::MotorOverTemperature);
  EXPECT_EQ(r.fault->finding.joint, 1);
  EXPECT_NEAR(r.fault->t_s, 2.0, 0.01);
  EXPECT_EQ(board.control.mode(1), fake_hil::kPositionMode);
}

TEST(HilDaemon, CheckHardwareReadsEveryJointWithTheTorqueOff) {
  const config::DaemonConfig c = hil_daemon_config(1.0);
  FakeHilBoard board(c, "0.3,0.2,-0.4,1.0");
  const daemon::backends::HardwareCheck check =
      daemon::backends::check_hardware(*board.driver, "the fake board", c, 5, 0.0);
  EXPECT_TRUE(check.device_ok) << check.report;
  EXPECT_TRUE(check.readings_ok) << check.report;
  EXPECT_NE(check.report.find("Q3"), std::string::npos) << check.report;
  EXPECT_NE(check.report.find("-0.4"), std::string::npos) << check.report;
  EXPECT_NE(check.report.find("25.0"), std::string::npos) << "the temperatures: " << check.report;
  EXPECT_EQ(board.control.writes(), 0) << "nothing written: the torque never on";
  EXPECT_EQ(board.control.reads(), 6) << "connect's read and five";
}

TEST(HilDaemon, CheckHardwareSaysWhichReadingIsOutsideTheLimits) {
  const config::DaemonConfig c = hil_daemon_config(1.0);
  FakeHilBoard board(c, "0,1.55,0,0");  // Q2 beyond +85 deg
  const daemon::backends::HardwareCheck check =
      daemon::backends::check_hardware(*board.driver, "the fake board", c, 2, 0.0);
  EXPECT_TRUE(check.device_ok);
  EXPECT_FALSE(check.readings_ok) << check.report;
  EXPECT_NE(check.report.find("outside [-1.4835, 1.4835] rad"), std::string::npos) << check.report;
}

TEST(HilDaemon, CheckHardwareNamesAFailedRead) {
  const config::DaemonConfig c = hil_daemon_config(1.0);
  FakeHilBoard board(c, "0,0.1,0.1,0", "timeout@0.004+1");
  const daemon::backends::HardwareCheck check =
      daemon::backends::check_hardware(*board.driver, "the fake board", c, 3, 0.0);
  EXPECT_FALSE(check.device_ok);
  EXPECT_NE(check.report.find("timeout"), std::string::npos) << check.report;
  EXPECT_NE(check.report.find("QERR_TIMED_OUT"), std::string::npos) << check.report;
}

/// config/qarmd_hil.yaml copied beside its robot and gain files, with `library` and the
/// scratch directory's paths.
std::string hil_config_file(const std::string& library) {
  std::string text = read_whole_file(source_path("config/qarmd_hil.yaml"));
  text = replace_first(text, "library: libhil.so", "library: " + library);
  text = replace_first(text, "robot: robots/qarm.yaml", "robot: " + source_path("config/robots/qarm.yaml"));
  text = replace_first(text, "gains: gains/qarm_hw.yaml", "gains: " + source_path("config/gains/qarm_hw.yaml"));
  text = replace_first(text, "/var/lib/qarmd/telemetry", (scratch_directory() / "telemetry").string());
  text = replace_first(text, "/run/qarmd/stream.sock", (scratch_directory() / "stream.sock").string());
  return write_file("qarmd_hil.yaml", text);
}

std::string fake_environment() {
  return std::string(fake_hil::kRobotVariable) + "=" + source_path("config/robots/qarm.yaml") + " " +
         fake_hil::kInitialPositionVariable + "=0,0.1,0.1,0 " + fake_hil::kFaultsVariable + "= ";
}

TEST(HilCli, CheckConfigPassesOnTheShippedHilConfigurationWithoutTheSdk) {
  const Outcome o = run_command(binary_path("daemon/qarmd") + " --config " + source_path("config/qarmd_hil.yaml") +
                                " --check-config");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("\"kind\": \"hil\""), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("are valid"), std::string::npos) << o.output;
}

TEST(HilCli, CheckHardwareThroughTheFakeBoardExitsZero) {
  const std::string config = hil_config_file(kFakeHilLibrary);
  const Outcome o =
      run_command(fake_environment() + binary_path("daemon/qarmd") + " --config " + config + " --check-hardware");
  EXPECT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("HIL board qarm_usb \"0\" through"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("every reading is inside the robot file's limits"), std::string::npos) << o.output;
}

TEST(HilCli, AMissingSdkExitsFiveNamingTheLibrary) {
  const std::string config = hil_config_file("/opt/nowhere/libhil.so");
  const Outcome o = run_command(binary_path("daemon/qarmd") + " --config " + config + " --check-hardware");
  EXPECT_EQ(o.status, 5) << o.output;
  EXPECT_NE(o.output.find("/opt/nowhere/libhil.so"), std::string::npos) << o.output;
  const Outcome run = run_command(binary_path("daemon/qarmd") + " --config " + config + " --mode run --duration 1");
  EXPECT_EQ(run.status, 5) << run.output;
  EXPECT_NE(run.output.find("/opt/nowhere/libhil.so"), std::string::npos) << run.output;
}

TEST(HilCli, ABoardThatDoesNotAnswerExitsFiveWithTheSdksMessage) {
  const std::string config = hil_config_file(kFakeHilLibrary);
  const Outcome o = run_command(fake_environment() + fake_hil::kFaultsVariable + "=unplug@0 " +
                                binary_path("daemon/qarmd") + " --config " + config + " --check-hardware");
  EXPECT_EQ(o.status, 5) << o.output;
  EXPECT_NE(o.output.find("fake HIL"), std::string::npos) << o.output;
}

}  // namespace
}  // namespace qarm::test
