#pragma once
// The fake HIL board (tests/fake_hil, libqarm_fake_hil.so) as qarmd's hil backend meets it: the
// library loaded through HilLibrary (dlopen, as the real SDK is), a HilDriver on it, and the
// fake's control functions for the test. The fake's state is the process's: each FakeHilBoard
// resets it and sets the environment it reads at hil_open first.

#include <dlfcn.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <cstdio>
#include <memory>
#include <string>

#include "daemon_test_support.hpp"
#include "fake_hil_control.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/backends/backend.hpp"
#include "qarm/hal/hil_driver.hpp"
#include "qarm/hal/hil_library.hpp"
#include "test_paths.hpp"

namespace qarm::test {

inline constexpr const char* kFakeHilLibrary = QARM_FAKE_HIL_LIBRARY;
/// The current-mode set-up the fake accepts (its own code and channels: Quanser's are not public).
inline constexpr const char* kFakeCurrentOptions = "j0_mode=2;j1_mode=2;j2_mode=2;j3_mode=2;gripper_mode=0;";

/// The fake's control functions, resolved on a handle of the test's own.
struct FakeHilControl {
  FakeHilControl() : handle(dlopen(kFakeHilLibrary, RTLD_NOW | RTLD_LOCAL)) {
    if (handle == nullptr) return;
    inject = reinterpret_cast<fake_hil::InjectFn>(dlsym(handle, fake_hil::kInjectName));                   // NOLINT
    time_s = reinterpret_cast<fake_hil::TimeFn>(dlsym(handle, fake_hil::kTimeName));                       // NOLINT
    true_position = reinterpret_cast<fake_hil::JointValueFn>(dlsym(handle, fake_hil::kTruePositionName));  // NOLINT
    current_a = reinterpret_cast<fake_hil::JointValueFn>(dlsym(handle, fake_hil::kCurrentName));           // NOLINT
    mode = reinterpret_cast<fake_hil::ModeFn>(dlsym(handle, fake_hil::kModeName));                         // NOLINT
    reads = reinterpret_cast<fake_hil::CountFn>(dlsym(handle, fake_hil::kReadsName));                      // NOLINT
    writes = reinterpret_cast<fake_hil::CountFn>(dlsym(handle, fake_hil::kWritesName));                    // NOLINT
    reset = reinterpret_cast<fake_hil::ResetFn>(dlsym(handle, fake_hil::kResetName));                      // NOLINT
  }
  ~FakeHilControl() {
    if (handle != nullptr) dlclose(handle);
  }
  FakeHilControl(const FakeHilControl&) = delete;
  FakeHilControl& operator=(const FakeHilControl&) = delete;

  void* handle;
  fake_hil::InjectFn inject = nullptr;
  fake_hil::TimeFn time_s = nullptr;
  fake_hil::JointValueFn true_position = nullptr;
  fake_hil::JointValueFn current_a = nullptr;
  fake_hil::ModeFn mode = nullptr;
  fake_hil::CountFn reads = nullptr;
  fake_hil::CountFn writes = nullptr;
  fake_hil::ResetFn reset = nullptr;
};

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
  c.loop.duration_s = duration_s;
  c.run.duration_s = duration_s;
  c.telemetry.directory = (scratch_directory() / "telemetry").string();
  c.commands.socket_path.clear();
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
    driver = std::make_unique<hal::HilDriver>(library, c.run.robot, daemon::hil_driver_options(c.hil));
    driver->connect();
  }
  FakeHilControl control;
  hal::HilLibrary library;
  std::unique_ptr<hal::HilDriver> driver;
};

}  // namespace qarm::test
