// qarmd in-process on the virtual clock: the same run as qarm-sim, and the supervisor's answer
// to every injected fault and overrun.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

#include "cli_support.hpp"
#include "daemon_test_support.hpp"
#include "fault_injecting_hardware.hpp"
#include "qarm/config/scenario.hpp"
#include "qarm/daemon/offline/simulation.hpp"
#include "qarm/daemon/telemetry/run_summary.hpp"
#include "qarm/hal/qflex_driver.hpp"
#include "qarm/sim_backend/in_process_transport.hpp"

namespace qarm::daemon::service {
namespace {

using test::FaultInjectingHardware;
using test::InjectedFault;

// qarmd as a whole (config/qarmd.yaml, the telemetry channel and writer thread, the summary)
// against qarm-sim on the scenario file that describes the same run: both run the one loop, so
// this catches the two files drifting apart and anything the daemon around the loop changes.
TEST(Qarmd, SixtySecondsOfS1GiveTheSameSummaryAsQarmSim) {
  const config::DaemonConfig c = test::daemon_config(60.0);
  loop::VirtualClock clock;
  const DaemonResult r = test::run_daemon(c, clock);
  EXPECT_EQ(r.exit_code, kExitOk) << r.error;
  EXPECT_FALSE(r.fault);
  EXPECT_EQ(r.cycles, 30000);
  EXPECT_EQ(r.samples_written, 30000);
  EXPECT_EQ(r.samples_dropped, 0);
  EXPECT_EQ(test::telemetry_rows(c).size(), 30000u);

  // qarm-sim on the scenario file that describes the same run.
  const config::Scenario s = config::load_scenario(test::source_path("config/scenarios/qarm_sim_500hz.yaml"));
  const offline::SimulationResult sim = offline::run_simulation(s);
  const nlohmann::json expected =
      telemetry::summary_json(sim.joints, sim.fault, sim.cycles, sim.samples, sim.sim_seconds, 0.0);
  for (const char* key : {"joints", "fault", "cycles", "samples", "sim_seconds"}) {
    EXPECT_EQ(r.summary[key], expected[key]) << key;
  }
  EXPECT_EQ(r.summary["telemetry"]["samples_dropped"], 0);
  EXPECT_EQ(r.summary["state"], "ready");
}

// Every number of `now` within `relative` of `before` (counts, flags and strings exactly), at
// the same keys.
void expect_same_figures(const nlohmann::json& now, const nlohmann::json& before, double relative,
                         const std::string& where) {
  if (before.is_number_float() || (before.is_number() && now.is_number_float())) {
    const double b = before.get<double>();
    ASSERT_TRUE(now.is_number()) << where << ": " << now.dump();
    EXPECT_NEAR(now.get<double>(), b, relative * std::max(1e-300, std::abs(b))) << where;
  } else if (before.is_object()) {
    ASSERT_TRUE(now.is_object()) << where;
    EXPECT_EQ(now.size(), before.size()) << where;
    for (const auto& [key, value] : before.items()) {
      ASSERT_TRUE(now.contains(key)) << where << "." << key;
      expect_same_figures(now[key], value, relative, where + "." + key);
    }
  } else if (before.is_array()) {
    ASSERT_TRUE(now.is_array()) << where;
    ASSERT_EQ(now.size(), before.size()) << where;
    for (std::size_t i = 0; i < before.size(); ++i) {
      expect_same_figures(now[i], before[i], relative, where + "[" + std::to_string(i) + "]");
    }
  } else {
    EXPECT_EQ(now, before) << where;
  }
}

// The figures of that run as the closed-loop runner qarm-sim had before it ran qarmd's loop
// computed them (tests/daemon/golden, from that runner): the one cycle changed nothing the
// law, the plant or the statistics do. To 1e-9 relative, not to the bit: the plant's dynamics
// have since been computed by recursive Newton-Euler passes (controller::ChainDynamics), equal
// to KDL's to rounding, which moves the last digits of some figures (1e-13 relative seen).
// Counts and flags stay exact. A deliberate change to the law, the plant or the statistics
// regenerates the file (`qarm-sim config/scenarios/qarm_sim_500hz.yaml --out DIR`, its
// summary.json without wall_seconds and supervisor).
TEST(Qarmd, QarmSimGivesTheFiguresOfTheRunnerItReplaced) {
  config::Scenario s = config::load_scenario(test::source_path("config/scenarios/qarm_sim_500hz.yaml"));
  s.plant.substeps = 10;  // the runner it replaced integrated 10 RK4 steps a period
  // ... with the gains of its day: Q1 and Q4 unbounded at the paper's K = 1, the envelope fixed.
  std::string gains = test::read_whole_file(test::source_path("config/gains/qarm_sim_500hz.yaml"));
  gains = test::replace_first(gains, "[1.5, 2.5, 2.5, 1.5]", "[.inf, 2.5, 2.5, .inf]");
  gains = test::replace_first(gains, "K1: [5, 11, 10, 5]", "K1: [1, 11, 10, 1]");
  gains = test::replace_first(gains, "K2: [50, 150, 150, 50]", "K2: [1, 150, 150, 1]");
  gains = test::replace_first(gains, "h_u: 5.0", "envelope_start: fixed\n  h_u: 5.0");
  config::use_gains(s, test::write_file("qarm_sim_500hz_then.yaml", gains));
  const offline::SimulationResult sim = offline::run_simulation(s);
  const nlohmann::json then =
      telemetry::summary_json(sim.joints, sim.fault, sim.cycles, sim.samples, sim.sim_seconds, 0.0);
  // The collision reflex came later: the old runner had no observer to report.
  nlohmann::json now = then;
  for (auto& joint : now["joints"]) {
    joint.erase("peak_abs_external_torque");
    joint.erase("peak_abs_external_torque_after_tp");
  }
  std::ifstream in(test::source_path("tests/daemon/golden/qarm_sim_500hz_summary.json"));
  const nlohmann::json before = nlohmann::json::parse(in, nullptr, false);
  ASSERT_TRUE(before.is_object());
  for (const char* key : {"joints", "fault", "cycles", "samples", "sim_seconds"}) {
    expect_same_figures(now[key], before[key], 1e-9, key);
  }
}

// A start anywhere inside the joint limits, on all four joints, on the hardware scenario: the
// envelope's start is planned from it and the run holds (no fault, no envelope or velocity-bound
// violation, measured or true), or it is refused before any cycle with torque. The starts are
// the ones that broke the fixed envelope, corners near every joint's limits, and the one the
// rule refuses though the arm could have been carried (the rule is conservative there).
TEST(Qarmd, AnyStartInsideTheLimitsHoldsOrIsRefusedBeforeTorque) {
  struct Start {
    std::array<double, 4> q;
    bool accepted;
  };
  const Start starts[] = {
      {{0.0, -1.2, 0.05, 0.0}, true}, {{0.0, 0.05, -1.6, 0.0}, true},  {{2.5, 0.2, 0.2, -2.5}, true},
      {{0.0, 0.0, -0.6, 0.0}, true},  {{-2.9, -1.4, 1.25, 2.7}, true}, {{2.9, 0.5, -1.6, -2.7}, true},
      {{0.0, 1.4, 0.0, 0.0}, true},   {{0.0, 0.95, -0.9, 0.0}, false},  // Q2: 1.3 |G| + friction > 5.3 N m
  };
  for (const Start& start : starts) {
    config::Scenario s = config::load_scenario(test::source_path("config/scenarios/qarm_hw.yaml"));
    s.duration_s = 20.0;
    for (int i = 0; i < 4; ++i) s.initial.position[i] = start.q[static_cast<std::size_t>(i)];
    SCOPED_TRACE(testing::Message() << "q0 = " << s.initial.position.transpose());
    const offline::SimulationResult r = offline::run_simulation(s);
    ASSERT_EQ(r.start_refused.ok(), start.accepted) << telemetry::describe(r.start_refused);
    if (!start.accepted) {
      EXPECT_EQ(r.start_refused.reason, telemetry::Reason::StartNoAccelerationRoom);
      EXPECT_EQ(r.start_refused.joint, 1);
      EXPECT_EQ(r.cycles, 0) << "a refused start runs no cycle";
      continue;
    }
    EXPECT_FALSE(r.fault) << telemetry::describe(r.fault->finding) << " at t = " << r.fault->t_s;
    EXPECT_EQ(r.cycles, 10000);
    EXPECT_LT(r.envelope_start["preset_time_s"].get<double>(), 15.0)
        << "T_p must leave time after it to judge the envelope";
    for (std::size_t i = 0; i < r.joints.size(); ++i) {
      const telemetry::JointStatistics& j = r.joints[i];
      EXPECT_GT(j.samples_after_tp, 0) << "joint " << i + 1;
      EXPECT_EQ(j.envelope_violations_after_tp + j.true_envelope_violations_after_tp, 0) << "joint " << i + 1;
      EXPECT_EQ(j.velocity_bound_violations + j.true_velocity_bound_violations, 0) << "joint " << i + 1;
    }
  }
}

// The paper's experiment gains on the hardware scenario from the paper's S1: as printed, the law's
// virtual control asks for 2.6 and 7.5 rad/s, past its own barrier, and faults at once; with the
// velocity demand capped and nothing else changed, the run holds (docs/control.md).
TEST(Qarmd, ThePaperExperimentGainsHoldOnTheHardwareScenarioOnlyWithTheDemandCapped) {
  for (const char* gains : {"paper_experiment", "paper_experiment_capped"}) {
    SCOPED_TRACE(gains);
    config::Scenario s = config::load_scenario(test::source_path("config/scenarios/qarm_hw.yaml"));
    config::use_gains(s, test::source_path(std::string("config/gains/") + gains + ".yaml"));
    s.duration_s = 8.0;
    const offline::SimulationResult r = offline::run_simulation(s);
    ASSERT_TRUE(r.start_refused.ok()) << telemetry::describe(r.start_refused);
    if (std::string(gains) == "paper_experiment") {
      ASSERT_TRUE(r.fault.has_value());
      EXPECT_LT(r.fault->t_s, 0.05);
      EXPECT_EQ(r.fault->finding.joint, 2);
      continue;
    }
    EXPECT_FALSE(r.fault) << telemetry::describe(r.fault->finding) << " at t = " << r.fault->t_s;
    for (std::size_t i = 1; i < 3; ++i) {
      EXPECT_EQ(r.joints[i].envelope_violations_after_tp, 0);
      EXPECT_LT(r.joints[i].max_error_ratio_after_tp, 0.1);
      EXPECT_LT(r.joints[i].peak_abs_velocity, 0.75);
    }
  }
}

// The wrist from 2.6 rad with the servos' 2 cycles of read delay and 1.5x the model's friction.
// Its reference stands still, so friction at the reference velocity compensates nothing while
// it closes the error: the velocity lags, the error climbs towards its barrier, the law's gain
// in x_2 (through G_2 Omega_1 z_1) grows past what the delay allows and Q4 oscillates out past
// 1.2 c_2 in about 1.4 s. The friction at the demanded velocity carries it (docs/robustness.md).
TEST(Qarmd, TheWristClosesALargeStartUnderDelayAndExtraFrictionWithTheFrictionAtTheDemand) {
  for (const auto at : {controller::FrictionVelocity::Reference, controller::FrictionVelocity::Demand}) {
    SCOPED_TRACE(std::string(controller::to_string(at)));
    config::Scenario s = config::load_scenario(test::source_path("config/scenarios/qarm_hw.yaml"));
    config::set_plant_option(s, "read_delay_cycles", 2, "test");
    config::set_plant_option(s, "friction_scale", 1.5, "test");
    s.controller.ppc.friction_velocity = at;
    s.initial.position = Eigen::Vector4d(2.8, 0.3, 1.2, 2.6);
    s.duration_s = 12.0;
    const offline::SimulationResult r = offline::run_simulation(s);
    ASSERT_TRUE(r.start_refused.ok()) << telemetry::describe(r.start_refused);
    if (at == controller::FrictionVelocity::Reference) {
      ASSERT_TRUE(r.fault.has_value());
      EXPECT_EQ(r.fault->finding.joint, 3);
      EXPECT_LT(r.fault->t_s, 3.0);
      continue;
    }
    EXPECT_FALSE(r.fault) << telemetry::describe(r.fault->finding) << " at t = " << r.fault->t_s;
    for (const auto& j : r.joints) {
      EXPECT_EQ(j.velocity_bound_violations, 0);
      EXPECT_EQ(j.true_velocity_bound_violations, 0);
      EXPECT_EQ(j.envelope_violations_after_tp, 0);
    }
    EXPECT_LT(r.joints[3].peak_abs_velocity, 0.8);  // c_2 = 1 rad/s
  }
}

// The wrist, 0.3 rad out, behind 2 cycles of read delay and a 2 ms current loop, with half the
// model's friction and 1.15x its torque constant. A demand that steps to its cap at once has the
// 0.0007 kg m^2 link accelerate at some 140 rad/s^2 for the 7 ms before the law sees it, past c_2;
// a demand slewed at 10 rad/s^2 does not (docs/robustness.md).
TEST(Qarmd, ASlewedVelocityDemandKeepsTheWristInsideItsBoundBehindTheServosLag) {
  for (const double rate : {0.0, 10.0}) {
    SCOPED_TRACE(rate);
    config::Scenario s = config::load_scenario(test::source_path("config/scenarios/qarm_hw.yaml"));
    for (const auto& [key, value] : {std::pair<const char*, double>{"read_delay_cycles", 2},
                                     {"current_lag_s", 0.002},
                                     {"friction_scale", 0.5},
                                     {"torque_constant_scale", 1.15}}) {
      config::set_plant_option(s, key, value, "test");
    }
    s.controller.ppc.velocity_demand_rate_rad_s2 = rate;
    s.initial.position = Eigen::Vector4d(0.3, 0.4, 0.4, 0.3);
    s.duration_s = 6.0;
    const offline::SimulationResult r = offline::run_simulation(s);
    ASSERT_TRUE(r.start_refused.ok()) << telemetry::describe(r.start_refused);
    if (rate == 0.0) {
      EXPECT_GT(r.joints[3].peak_abs_velocity, r.joints[3].velocity_bound) << "the step of demand overshoots";
      continue;
    }
    EXPECT_FALSE(r.fault) << telemetry::describe(r.fault->finding) << " at t = " << r.fault->t_s;
    for (const auto& j : r.joints) {
      EXPECT_EQ(j.velocity_bound_violations, 0);
      EXPECT_EQ(j.true_velocity_bound_violations, 0);
    }
  }
}

// A start the envelope cannot carry ends qarmd (loop.mode run) with exit status 6 and the reason,
// before the torque was ever on; summary.json is still written.
TEST(Qarmd, ARefusedStartExitsSixBeforeAnyTorque) {
  config::DaemonConfig c = test::daemon_config(5.0);
  c.scenario.initial.position[0] = 2.9;  // Q1 2.9 rad from its reference: the 500 Hz envelope needs T_p of minutes
  loop::VirtualClock clock;
  const DaemonResult r = test::run_daemon(c, clock);
  EXPECT_EQ(r.exit_code, kExitStartRefused);
  EXPECT_NE(r.error.find("joint 1: the initial error 2.9"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("needs T_p ="), std::string::npos) << r.error;
  EXPECT_FALSE(r.fault);
  EXPECT_EQ(r.state, loop::SupervisorState::Ready) << "the torque never went on";
  EXPECT_EQ(r.samples_written, 0);
}

// The supervisor's checks must not fault a run the law holds: the corners of the grid of
// initial positions, through the transient and well past T_p.
TEST(Qarmd, TheSupervisorLetsEveryGridCornerRun) {
  for (const double q2 : {-0.5, 0.5}) {
    for (const double q3 : {-0.5, 0.5}) {
      SCOPED_TRACE(testing::Message() << "q2 = " << q2 << ", q3 = " << q3);
      config::DaemonConfig c = test::daemon_config(20.0);
      c.scenario.initial.position[1] = q2;
      c.scenario.initial.position[2] = q3;
      loop::VirtualClock clock;
      const DaemonResult r = test::run_daemon(c, clock);
      EXPECT_FALSE(r.fault) << r.summary["fault"].dump();
      EXPECT_EQ(r.cycles, 10000);
    }
  }
}

struct FaultCase {
  const char* name;
  InjectedFault fault;
  long from_cycle;
  int joint;  // 0-based
  double size;
  const char* reason;
  long max_detection_cycles;  // detected within this many cycles of the injection
};

class InjectedFaults : public ::testing::TestWithParam<FaultCase> {};

TEST_P(InjectedFaults, EndLatchedWithTorqueOffAndCompleteTelemetry) {
  const FaultCase& f = GetParam();
  const config::DaemonConfig c = test::daemon_config(20.0);
  loop::VirtualClock clock;
  test::InjectedRun run = test::run_with_fault(c, clock, f.fault, f.from_cycle, f.joint, f.size);
  const DaemonResult& r = run.result;
  FaultInjectingHardware* injector = run.hardware.get();
  ASSERT_TRUE(r.fault) << f.name;
  EXPECT_EQ(r.exit_code, kExitFault);
  EXPECT_EQ(r.state, loop::SupervisorState::Fault);
  EXPECT_EQ(to_string(r.fault->finding.reason), f.reason);
  const long detected = std::lround(r.fault->t_s / c.scenario.period_s());
  EXPECT_GE(detected, f.from_cycle);
  EXPECT_LE(detected, f.from_cycle + f.max_detection_cycles);
  if (f.joint >= 0) {
    EXPECT_EQ(r.fault->finding.joint, f.joint);
  }

  // Safe torque: nothing non-zero written from the detecting cycle on, the hardware disabled.
  EXPECT_LT(injector->last_nonzero_write_cycle(), detected);
  EXPECT_EQ(injector->last_written().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_FALSE(injector->enabled());

  // Complete telemetry: one row a cycle up to and including the detecting one, tau = 0 there.
  const auto rows = test::telemetry_rows(c);
  EXPECT_EQ(static_cast<long>(rows.size()), detected + 1);
  EXPECT_EQ(r.samples_written, detected + 1);
  EXPECT_EQ(r.samples_dropped, 0);
  ASSERT_FALSE(rows.empty());
  EXPECT_DOUBLE_EQ(std::stod(rows.back().substr(0, rows.back().find(','))), r.fault->t_s);
  EXPECT_EQ(r.summary["fault"]["reason"], f.reason);
}

// Q2 moves fastest (0.42 rad/s) around t = 7.5 s, where a frozen reading shows soonest.
INSTANTIATE_TEST_SUITE_P(
    Supervisor, InjectedFaults,
    ::testing::Values(FaultCase{"NanReading", InjectedFault::NanReading, 1000, 1, 0.0, "non_finite_state", 0},
                      FaultCase{"EncoderJump", InjectedFault::EncoderJump, 1000, 2, 0.2, "encoder_jump", 0},
                      FaultCase{"FrozenSensor", InjectedFault::FrozenSensor, 3750, 1, 0.0, "frozen_sensor", 6},
                      FaultCase{"EnvelopeExit", InjectedFault::PositionOffset, 2500, 2, 0.02, "envelope_exit", 0},
                      FaultCase{"VelocityLimit", InjectedFault::VelocityOffset, 1000, 1, 5.0, "velocity_limit", 0},
                      FaultCase{"ReadTimeout", InjectedFault::ReadTimeout, 1000, -1, 0.0, "hal_timeout", 0}),
    [](const ::testing::TestParamInfo<FaultCase>& param) { return std::string(param.param.name); });

TEST(Qarmd, NeverToleratesADeviceFault) {
  config::DaemonConfig c = test::daemon_config(20.0);
  c.safety.hal_error_cycles = 3;  // for timeouts and bad frames, not for a device fault
  loop::VirtualClock clock;
  test::InjectedRun run = test::run_with_fault(c, clock, InjectedFault::DeviceFault, 1000, -1, 0.0);
  ASSERT_TRUE(run.result.fault);
  EXPECT_EQ(run.result.fault->finding.reason, telemetry::Reason::HalDeviceFault);
  EXPECT_NEAR(run.result.fault->t_s, 1000 * c.scenario.period_s(), 1e-9);
  EXPECT_FALSE(run.hardware->enabled());
}

TEST(Qarmd, ToleratesFailedReadsUpToTheConfiguredCountThenFaults) {
  config::DaemonConfig c = test::daemon_config(20.0);
  c.safety.hal_error_cycles = 3;
  loop::VirtualClock clock;
  test::InjectedRun run = test::run_with_fault(c, clock, InjectedFault::ReadTimeout, 1000, -1, 0.0);
  const DaemonResult& r = run.result;
  FaultInjectingHardware* injector = run.hardware.get();
  ASSERT_TRUE(r.fault);
  EXPECT_EQ(r.fault->finding.reason, telemetry::Reason::HalTimeout);
  EXPECT_NEAR(r.fault->t_s, 1002 * c.scenario.period_s(), 1e-9);
  EXPECT_LT(injector->last_nonzero_write_cycle(), 1000);  // a stale reading runs no law
  EXPECT_EQ(test::telemetry_rows(c).size(), 1003u);
}

struct StartUpCase {
  const char* name;
  InjectedFault fault;
  double size;
  const char* reason;
};

class StartUp : public ::testing::TestWithParam<StartUpCase> {};

TEST_P(StartUp, ABadFirstReadingNeverEnablesTorque) {
  const StartUpCase& f = GetParam();
  const config::DaemonConfig c = test::daemon_config(5.0);
  loop::VirtualClock clock;
  test::InjectedRun run = test::run_with_fault(c, clock, f.fault, -1, 1, f.size);
  const DaemonResult& r = run.result;
  FaultInjectingHardware* injector = run.hardware.get();
  ASSERT_TRUE(r.fault);
  EXPECT_EQ(to_string(r.fault->finding.reason), f.reason);
  EXPECT_EQ(r.state, loop::SupervisorState::Fault);
  EXPECT_EQ(r.cycles, 0);
  EXPECT_EQ(injector->enable_calls(), 0);
  EXPECT_EQ(injector->last_nonzero_write_cycle(), -1);
  EXPECT_EQ(r.exit_code, kExitFault);
  EXPECT_TRUE(test::telemetry_rows(c).empty());
}

INSTANTIATE_TEST_SUITE_P(
    Supervisor, StartUp,
    ::testing::Values(StartUpCase{"ReadFails", InjectedFault::ReadTimeout, 0.0, "hal_timeout"},
                      StartUpCase{"NaN", InjectedFault::NanReading, 0.0, "non_finite_state"},
                      StartUpCase{"OutsideLimits", InjectedFault::PositionOffset, 3.0, "position_limit"},
                      StartUpCase{"MovingTooFast", InjectedFault::VelocityOffset, 3.0, "start_velocity"}),
    [](const ::testing::TestParamInfo<StartUpCase>& param) { return std::string(param.param.name); });

using test::LateClock;

TEST(Overruns, AnIsolatedOverrunIsCountedAndTheRunGoesOn) {
  const config::DaemonConfig c = test::daemon_config(5.0);
  LateClock clock({1000}, 3'000'000);
  const DaemonResult r = test::run_daemon(c, clock);
  EXPECT_FALSE(r.fault);
  EXPECT_EQ(r.exit_code, kExitOk);
  EXPECT_EQ(r.summary["overruns"]["count"], 1);
  EXPECT_EQ(r.summary["overruns"]["missed_periods"], 1);
  // The wake-up due at cycle 1000 came 3 ms late: that period is skipped and the cycle run is 1001.
  EXPECT_EQ(r.summary["overruns"]["first_cycles"], nlohmann::json::array({1001}));
  EXPECT_GE(r.summary["timing_us"]["wake_latency"]["max"].get<double>(), 3000.0);
  // The skipped period has no sample: every cycle run has one.
  EXPECT_EQ(r.cycles, 2499);
  EXPECT_EQ(r.samples_written, 2499);
}

TEST(Overruns, ConsecutiveOverrunsStopTheArm) {
  const config::DaemonConfig c = test::daemon_config(5.0);  // max_consecutive: 3
  LateClock clock({1000, 1001, 1002}, 3'000'000);
  const DaemonResult r = test::run_daemon(c, clock);
  ASSERT_TRUE(r.fault);
  EXPECT_EQ(r.fault->finding.reason, telemetry::Reason::OverrunConsecutive);
  EXPECT_EQ(r.summary["overruns"]["count"], 3);
  EXPECT_EQ(r.summary["overruns"]["max_consecutive"], 3);
  EXPECT_EQ(r.state, loop::SupervisorState::Fault);
}

TEST(Overruns, OneLongStallCountsAsTheOverrunsItSpans) {
  const config::DaemonConfig c = test::daemon_config(5.0);  // max_consecutive: 3
  LateClock clock({1000}, 20'000'000);                      // 20 ms: ten periods
  const DaemonResult r = test::run_daemon(c, clock);
  ASSERT_TRUE(r.fault);
  EXPECT_EQ(r.fault->finding.reason, telemetry::Reason::OverrunConsecutive);
  EXPECT_EQ(r.summary["overruns"]["count"], 1);
}

// A stall is judged at the time it ends. The loop wakes 17 ms late while Q2 passes zero at
// 0.42 rad/s (t = 15 s), and the plant has moved on by eight periods: the cycle must take the
// deadline just passed, not the one it slept for, or the reading is judged against a reference
// 16 ms old (0.007 rad against lambda_inf = 0.005). With the loosest overrun policy the run goes
// on; with the shipped one it ends on the overruns, not on a false envelope exit.
TEST(Overruns, ALongStallIsJudgedAtTheTimeItEnds) {
  config::DaemonConfig c = test::daemon_config(17.0);
  c.loop.overruns = test::kCountOverrunsOnly;
  LateClock loose_clock({7500}, 17'000'000);
  const DaemonResult loose = test::run_daemon(c, loose_clock);
  EXPECT_FALSE(loose.fault) << to_string(loose.fault->finding.reason) << " at t = " << loose.fault->t_s;
  EXPECT_EQ(loose.summary["overruns"]["count"], 1);
  EXPECT_EQ(loose.summary["overruns"]["missed_periods"], 8);
  EXPECT_EQ(loose.cycles, 8500 - 8);
  EXPECT_EQ(loose.samples_written, loose.cycles);
  // The row after the stall is the cycle whose deadline the wake-up had just passed.
  const auto rows = test::telemetry_rows(c);
  ASSERT_GT(rows.size(), 7501u);
  EXPECT_NEAR(std::stod(rows[7499]), 14.998, 1e-9);
  EXPECT_NEAR(std::stod(rows[7500]), 15.016, 1e-9);

  config::DaemonConfig shipped = test::daemon_config(17.0);
  LateClock clock({7500}, 17'000'000);
  const DaemonResult r = test::run_daemon(shipped, clock);
  ASSERT_TRUE(r.fault);
  EXPECT_EQ(r.fault->finding.reason, telemetry::Reason::OverrunConsecutive);
}

TEST(Overruns, TooManyWithinTheWindowStopTheArm) {
  const config::DaemonConfig c = test::daemon_config(20.0);  // 10 within 500 cycles
  std::set<long> late;
  for (long k = 0; k < 10; ++k) late.insert(1000 + 20 * k);
  LateClock clock(late, 3'000'000);
  const DaemonResult r = test::run_daemon(c, clock);
  ASSERT_TRUE(r.fault);
  EXPECT_EQ(r.fault->finding.reason, telemetry::Reason::OverrunWindow);
  EXPECT_EQ(r.summary["overruns"]["count"], 10);
  EXPECT_EQ(r.summary["overruns"]["max_consecutive"], 1);
}

TEST(Overruns, SpreadBeyondTheWindowAreTolerated) {
  const config::DaemonConfig c = test::daemon_config(20.0);
  std::set<long> late;
  for (long k = 0; k < 12; ++k) late.insert(500 + 60 * k);  // 10 of them span 540 cycles
  LateClock clock(late, 3'000'000);
  const DaemonResult r = test::run_daemon(c, clock);
  EXPECT_FALSE(r.fault);
  EXPECT_EQ(r.summary["overruns"]["count"], 12);
}

TEST(Stop, DeceleratesAlongThePathHoldsThenTurnsTorqueOff) {
  const config::DaemonConfig c = test::daemon_config(3.0, false);  // stop: 0.5 s + 0.5 s
  loop::VirtualClock clock;
  test::InjectedRun run = test::run_with_fault(c, clock, InjectedFault::None, 0, 0, 0.0);
  const DaemonResult& r = run.result;
  FaultInjectingHardware* probe = run.hardware.get();
  EXPECT_FALSE(r.fault);
  EXPECT_EQ(r.exit_code, kExitOk);
  const auto& t = r.summary["transitions"];
  ASSERT_EQ(t.size(), 4u);
  EXPECT_EQ(t[2]["to"], "stopping");
  EXPECT_EQ(t[2]["cause"], "duration_reached");
  EXPECT_DOUBLE_EQ(t[2]["time"].get<double>(), 3.0);
  EXPECT_EQ(t[3]["to"], "ready");
  EXPECT_EQ(t[3]["cause"], "stop_complete");
  EXPECT_DOUBLE_EQ(t[3]["time"].get<double>(), 4.0);
  EXPECT_FALSE(probe->enabled());
  EXPECT_EQ(probe->last_written().cwiseAbs().maxCoeff(), 0.0);

  // xd_2 (column 1 + 9 = 10): smooth through the stop, constant over the hold.
  const auto rows = test::telemetry_rows(c);
  ASSERT_EQ(rows.size(), 2000u);
  const auto xd2 = [&](std::size_t row) {
    std::stringstream in(rows[row]);
    std::string field;
    for (int k = 0; k <= 10; ++k) std::getline(in, field, ',');
    return std::stod(field);
  };
  double largest_step = 0.0;
  for (std::size_t k = 1400; k < 1750; ++k) largest_step = std::max(largest_step, std::abs(xd2(k + 1) - xd2(k)));
  EXPECT_LT(largest_step, 0.42 * 0.002 * 1.01);  // never faster than the reference's own peak rate
  EXPECT_EQ(xd2(1760), xd2(1999));
  EXPECT_NE(xd2(1500), xd2(1740));  // it moved while slowing down
}

TEST(Stop, ARequestMidRunStopsUnderControl) {
  config::DaemonConfig c = test::daemon_config(0.0, false);  // until stopped
  test::RunningDaemon running(c);
  Daemon& d = running.daemon;
  ASSERT_TRUE(test::wait_until([&] { return d.loop().progress() > 500; })) << "the loop never ran 1 s";
  d.request_stop();
  const DaemonResult r = d.join();
  EXPECT_EQ(r.exit_code, kExitOk);
  EXPECT_FALSE(r.fault);
  const auto& t = r.summary["transitions"];
  ASSERT_EQ(t.size(), 4u);
  EXPECT_EQ(t[2]["cause"], "stop_requested");
  EXPECT_EQ(t[3]["cause"], "stop_complete");
  EXPECT_NEAR(t[3]["time"].get<double>() - t[2]["time"].get<double>(), 1.0, 1e-9);
  EXPECT_EQ(static_cast<long>(test::telemetry_rows(c).size()), r.cycles);
}

TEST(Stop, TorqueOffRequestEndsAStopAtOnce) {
  config::DaemonConfig c = test::daemon_config(1.0, false);
  c.safety.stop.hold_s = 60.0;
  test::RunningDaemon running(c);
  Daemon& d = running.daemon;
  ASSERT_TRUE(test::wait_until([&] { return d.state() == loop::SupervisorState::Stopping || d.finished(); }));
  d.request_torque_off();
  const DaemonResult r = d.join();
  EXPECT_EQ(r.exit_code, kExitOk);
  const auto& t = r.summary["transitions"];
  ASSERT_EQ(t.size(), 4u);
  EXPECT_EQ(t[3]["from"], "stopping");
  EXPECT_EQ(t[3]["cause"], "torque_off_requested");
  EXPECT_LT(t[3]["time"].get<double>(), 61.0);
  EXPECT_FALSE(running.backend.enabled());
}

}  // namespace
}  // namespace qarm::daemon::service

namespace qarm::daemon::service {
namespace {

// The loop driving the USB driver, which talks the protocol to the device emulator.
TEST(QarmdUsb, TenSecondsOfS2ThroughTheDriverAndTheDeviceEmulator) {
  config::DaemonConfig c = test::daemon_config(10.0);
  c.scenario.initial.position[1] = 0.1;  // S2
  c.scenario.initial.position[2] = 0.1;
  loop::VirtualClock clock;
  sim::SimulatedPlant plant(c.scenario.robot, c.scenario.plant, c.scenario.initial);
  sim::QflexDeviceEmulator device(plant, c.scenario.robot);
  sim::InProcessTransport transport(device, [&clock] { return clock.now_ns() / 1000; });
  hal::QflexDriver driver(transport, c.scenario.robot);
  driver.connect();
  Daemon d(c, driver, clock, nullptr, test::quiet_options(c));
  d.start();
  const DaemonResult r = d.join();
  EXPECT_FALSE(r.fault) << r.summary["fault"].dump();
  EXPECT_EQ(r.exit_code, kExitOk);
  EXPECT_EQ(r.cycles, 5000);
  for (const auto& j : r.summary["joints"]) {
    EXPECT_EQ(j["envelope_violations_after_tp"], 0) << j.dump();
    EXPECT_EQ(j["velocity_bound_violations"], 0) << j.dump();
  }
  EXPECT_EQ(driver.counters().frames, 5000 + 2);  // and the states read at connect and at start-up
  EXPECT_EQ(driver.counters().timeouts, 0);
  EXPECT_EQ(device.counters().watchdog_trips, 0);
  EXPECT_FALSE(device.torque_enabled());  // off at the end
}

}  // namespace
}  // namespace qarm::daemon::service

namespace qarm::daemon::service {
namespace {

// A motor that reaches its modelled limit is brought to rest and held, not faulted, even when
// the hold heats it on (the arm has no brakes: taking the torque off would drop the payload).
// Here the motors start at 85 % of the limit with a 3 s heating constant, and the arm, starting
// on its reference, carries an unmodelled 0.35 kg, which the hold needs more than Q3's
// continuous rating for.
config::DaemonConfig warm_arm_with_a_payload() {
  config::DaemonConfig c = test::daemon_config(6.0);
  c.scenario.initial.position.setZero();
  c.safety.thermal_start_pct = 85.0;
  for (auto& a : c.scenario.robot.actuators) a.thermal_time_constant_s = 3.0;
  c.scenario.plant.true_model.payload_kg = 0.35;
  // An unmodelled payload pushes on the arm as a contact would, and the collision reflex takes it
  // for one (docs/safety.md); the heat is tested here on its own.
  c.safety.collision.enabled = false;
  return c;
}

double last_heat(const config::DaemonConfig& c) {
  const auto rows = test::telemetry_rows(c);
  if (rows.empty()) return 0.0;
  std::stringstream last(rows.back());
  std::vector<double> fields;
  for (std::string f; std::getline(last, f, ',');) fields.push_back(std::stod(f));
  if (fields.size() != 1u + 4u * 9u + 3u * 4u) return 0.0;
  return *std::max_element(fields.end() - 12, fields.end() - 8);  // heat_1..4, before ext_ and contact_
}

TEST(MotorHeatInTheLoop, AtTheLimitTheArmSlowsToRestAndHoldsWithoutAFault) {
  const config::DaemonConfig c = warm_arm_with_a_payload();
  loop::VirtualClock clock;
  const DaemonResult r = test::run_daemon(c, clock);
  EXPECT_FALSE(r.fault) << r.summary["transitions"].dump();
  EXPECT_EQ(r.exit_code, kExitOk);
  const auto& t = r.summary["transitions"];
  ASSERT_GE(t.size(), 3u) << t.dump();
  EXPECT_EQ(t[2]["to"], "holding") << t.dump();
  EXPECT_EQ(t[2]["cause"], "thermal_limit");
  EXPECT_GT(t[2]["time"].get<double>(), 1.0) << "from 85 %, not at once";
  EXPECT_GT(last_heat(c), 1.0) << "the heat, in telemetry after the joints' columns, went on rising while held";
}

TEST(MotorHeatInTheLoop, AFaultLevelEndsAHoldThatStillHeats) {
  config::DaemonConfig c = warm_arm_with_a_payload();
  c.safety.thermal_fault_pct = 120.0;
  loop::VirtualClock clock;
  const DaemonResult r = test::run_daemon(c, clock);
  const auto& t = r.summary["transitions"];
  ASSERT_EQ(t.size(), 4u) << t.dump();
  EXPECT_EQ(t[2]["cause"], "thermal_limit");
  EXPECT_EQ(t[3]["cause"], "thermal_overload");
  EXPECT_GT(t[3]["time"].get<double>(), t[2]["time"].get<double>() + 0.3) << "held first";
  EXPECT_GE(last_heat(c), 1.2);
}

// Without the payload the same warm arm runs its 6 s and is never slowed.
TEST(MotorHeatInTheLoop, TheSameWarmArmWithoutThePayloadIsNeverSlowed) {
  config::DaemonConfig c = warm_arm_with_a_payload();
  c.scenario.plant.true_model.payload_kg = 0.0;
  loop::VirtualClock clock;
  const DaemonResult r = test::run_daemon(c, clock);
  EXPECT_FALSE(r.fault) << r.summary["transitions"].dump();
  for (const auto& x : r.summary["transitions"]) EXPECT_NE(x["cause"], "thermal_limit");
}

// A cold arm under the same run is never slowed: the shipped run's load is within the ratings.
TEST(MotorHeatInTheLoop, TheShippedRunNeverReachesTheWarning) {
  const config::DaemonConfig c = test::daemon_config(20.0);
  loop::VirtualClock clock;
  const DaemonResult r = test::run_daemon(c, clock);
  EXPECT_FALSE(r.fault);
  for (const auto& x : r.summary["transitions"]) EXPECT_NE(x["cause"], "thermal_limit");
  for (const std::string& row : test::telemetry_rows(c)) {
    std::stringstream in(row);
    std::vector<double> fields;
    for (std::string f; std::getline(in, f, ',');) fields.push_back(std::stod(f));
    ASSERT_LT(*std::max_element(fields.end() - 12, fields.end() - 8), 0.9) << row;  // heat_1..4
  }
}

}  // namespace
}  // namespace qarm::daemon::service
