#pragma once
// The fake HIL board (tests/fake_hil, libqarm_fake_hil.so) as qarmd's hil backend meets it: the
// library loaded through HilLibrary (dlopen, as the real SDK is), a HilDriver on it, and the
// fake's control functions for the test. The fake's state is the process's: each FakeHilBoard
// resets it and sets the environment it reads at hil_open first.

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdio>
#include <memory>
#include <string>

#include "daemon_test_support.hpp"
#include "fake_hil_control.hpp"
#include "fake_hil_fixture.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/backends/backend.hpp"
#include "qarm/hal/hil_driver.hpp"
#include "qarm/hal/hil_library.hpp"
#include "test_paths.hpp"

namespace qarm::test {

inline constexpr const char* kFakeHilLibrary = QARM_FAKE_HIL_LIBRARY;
/// The current-mode set-up the fake accepts (its own code and channels: Quanser's are not public).
inline constexpr const char* kFakeCurrentOptions = "j0_mode=2;j1_mode=2;j2_mode=2;j3_mode=2;gripper_mode=0;";

/// The fake's environment for a start at `q` ("q1,q2,q3,q4") with `faults` scheduled.
inline void set_fake_hil_environment(const std::string& q, const std::string& faults = "") {
  setenv(fake_hil::kRobotVariable, source_path("config/robots/qarm.yaml").c_str(), 1);
  setenv(fake_hil::kInitialPositionVariable, q.c_str(), 1);
  setenv(fake_hil::kFaultsVariable, faults.c_str(), 1);
  unsetenv(fake_hil::kPeriodVariable);
}

/// config/qarmd_hil.yaml as an in-process test runs it: the fake's library, `drive`, loop.mode
/// run for `duration_s` on the virtual clock (the fake's plant moves one period a read), no
/// socket, telemetry in the scratch directory.
inline config::DaemonConfig hil_daemon_config(double duration_s, config::HilDrive drive = config::HilDrive::Pwm) {
  config::DaemonConfig c = config::load_daemon_config(source_path("config/qarmd_hil.yaml"));
  c.hil.library = kFakeHilLibrary;
  c.hil.drive = drive;
  if (drive == config::HilDrive::Current) {
    c.hil.current_options = kFakeCurrentOptions;
    c.hil.current_command_channels = fake_hil::kDefaultCurrentCommandChannels;
  }
  c.loop.mode = config::DaemonMode::Run;
  c.loop.clock = config::ClockKind::Virtual;
  c.loop.realtime = config::RealtimePolicy::BestEffort;
  c.loop.cpu = -1;
  c.scenario.duration_s = duration_s;
  c.telemetry.directory = (scratch_directory() / "telemetry").string();
  c.commands.socket_path.clear();
  c.commands.stream_socket_path.clear();
  c.commands.socket_group.clear();
  return c;
}

/// A fresh fake board with the driver connected to it.
struct FakeHilBoard {
  explicit FakeHilBoard(const config::DaemonConfig& c, const std::string& q = "0,0.1,0.1,0",
                        const std::string& faults = "")
      : library(kFakeHilLibrary) {
    if (control.reset != nullptr) control.reset();
    set_fake_hil_environment(q, faults);
    driver = std::make_unique<hal::HilDriver>(library, c.scenario.robot, daemon::backends::hil_driver_options(c.hil));
    driver->connect();
  }
  const fake_hil::FakeHilApi& control = fake_hil::fake_hil();  ///< the fake's own functions
  hal::HilLibrary library;
  std::unique_ptr<hal::HilDriver> driver;
};

}  // namespace qarm::test
