// qarmd's configuration file: the shipped one, the defaults, and each rule, with the error at
// the offending key's line.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <tuple>

#include "config_test_support.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/config/gains_loader.hpp"

namespace qarm::test {
namespace {

using config::load_daemon_config;

// config/qarmd.yaml with its files made absolute, so it can be written anywhere.
std::string shipped_daemon_text() {
  std::string text = read_text(source_path("config/qarmd.yaml"));
  text = replaced(text, "robot: robots/qarm.yaml", "robot: " + source_path("config/robots/qarm.yaml"));
  return replaced(text, "gains: gains/qarm_sim_500hz.yaml",
                  "gains: " + source_path("config/gains/qarm_sim_500hz.yaml"));
}

void expect_daemon_error(const std::string& from, const std::string& to, const std::string& key,
                         const std::string& rule, std::source_location where = std::source_location::current()) {
  const std::string text = replaced(shipped_daemon_text(), from, to);
  const std::string path = write_file("qarmd.yaml", text);
  expect_config_error([&] { (void)load_daemon_config(path); }, {path, key, rule, line_of(text, to)}, where);
}

TEST(DaemonConfig, LoadsTheShippedConfiguration) {
  const config::DaemonConfig c = load_daemon_config(source_path("config/qarmd.yaml"));
  EXPECT_EQ(c.backend, config::BackendKind::Simulated);
  EXPECT_DOUBLE_EQ(c.scenario.rate_hz(), 500.0);
  EXPECT_EQ(c.scenario.period_ns, 2'000'000);
  EXPECT_DOUBLE_EQ(c.scenario.period_s(), 0.002);
  EXPECT_DOUBLE_EQ(c.scenario.controller.ppc.control_period_s, 0.002);
  EXPECT_EQ(c.loop.clock, config::ClockKind::Real);
  EXPECT_EQ(c.loop.priority, 80);
  EXPECT_EQ(c.loop.cpu, 1);
  EXPECT_EQ(c.loop.realtime, config::RealtimePolicy::BestEffort);
  EXPECT_EQ(c.loop.overruns.max_consecutive, 3);
  EXPECT_EQ(c.loop.overruns.max_in_window, 10);
  EXPECT_EQ(c.loop.overruns.window_cycles, 500);
  EXPECT_EQ(c.telemetry.directory, "out/qarmd");
  EXPECT_EQ(c.scenario.telemetry_decimation, 1);
  EXPECT_DOUBLE_EQ(c.safety.velocity_limit_factor, 1.2);
  EXPECT_DOUBLE_EQ(c.safety.torque_overload_s, 0.1);
  EXPECT_DOUBLE_EQ(c.safety.stop.decelerate_s, 0.5);
  EXPECT_DOUBLE_EQ(c.safety.stop.hold_s, 0.5);
  ASSERT_EQ(c.scenario.trajectory.size(), 4u);
  EXPECT_DOUBLE_EQ(c.scenario.initial.position[1], 0.3);
  EXPECT_TRUE(c.scenario.plant.friction);
  EXPECT_DOUBLE_EQ(c.scenario.plant.delta_gravity, 0.3);
  EXPECT_EQ(c.scenario.controller.law, "adaptive_ppc");
}

TEST(DaemonConfig, LoadsTheRobotPcConfiguration) {
  const config::DaemonConfig c = load_daemon_config(source_path("config/qarmd_hw.yaml"));
  EXPECT_EQ(c.backend, config::BackendKind::Usb);
  EXPECT_EQ(c.loop.realtime, config::RealtimePolicy::Required);
  EXPECT_EQ(c.loop.clock, config::ClockKind::Real);
  EXPECT_EQ(c.usb.vendor_id, 0x1209);
  EXPECT_TRUE(c.scenario.controller_model.include_rotor_inertia);
  EXPECT_DOUBLE_EQ(c.scenario.controller.ppc.performance.joints[1].velocity_bound_rad_s, 1.0);
  EXPECT_EQ(c.safety.hal_error_cycles, 3);
}

// A real device's configuration bounds every joint below its servo's rated speed (pi/2 rad/s),
// on usb and hil alike; the error is at the gain file's offending entry.
TEST(DaemonConfig, RefusesARealDeviceWithAnUnboundedOrTooFastJoint) {
  for (const char* daemon_file : {"config/qarmd_hw.yaml", "config/qarmd_hil.yaml"}) {
    SCOPED_TRACE(daemon_file);
    for (const char* bounds : {"[.inf, 1.0, 1.0, 1.0]", "[1.0, 1.0, 1.0, 1.6]"}) {
      SCOPED_TRACE(bounds);
      const std::string gains_text =
          replaced(read_text(source_path("config/gains/qarm_hw.yaml")), "velocity_bound_rad_s: [1.0, 1.0, 1.0, 1.0]",
                   std::string("velocity_bound_rad_s: ") + bounds);
      const std::string gains_path = write_file("gains.yaml", gains_text);
      std::string text = read_text(source_path(daemon_file));
      text = replaced(text, "robot: robots/qarm.yaml", "robot: " + source_path("config/robots/qarm.yaml"));
      text = replaced(text, "gains: gains/qarm_hw.yaml", "gains: " + gains_path);
      const std::string path = write_file("qarmd.yaml", text);
      const std::string key =
          bounds[1] == '.' ? "performance.velocity_bound_rad_s[0]" : "performance.velocity_bound_rad_s[3]";
      expect_config_error([&] { (void)load_daemon_config(path); },
                          {gains_path, key, "must be finite and at most joint", line_of(gains_text, bounds)});
    }
  }
  // Every shipped configuration for a real device passes.
  for (const char* daemon_file : {"config/qarmd_hw.yaml", "config/qarmd_hil.yaml"}) {
    const config::DaemonConfig c = load_daemon_config(source_path(daemon_file));
    for (const auto& j : c.scenario.controller.ppc.performance.joints) EXPECT_LE(j.velocity_bound_rad_s, 1.5708);
  }
}

TEST(DaemonConfig, RefusesARealDeviceWhoseEnvelopeStartIsNotPlanned) {
  const std::string gains_text = replaced(read_text(source_path("config/gains/qarm_hw.yaml")), "  h_u: 10.0",
                                          "  envelope_start: fixed\n  h_u: 10.0");
  const std::string gains_path = write_file("gains.yaml", gains_text);
  std::string text = read_text(source_path("config/qarmd_hw.yaml"));
  text = replaced(text, "robot: robots/qarm.yaml", "robot: " + source_path("config/robots/qarm.yaml"));
  text = replaced(text, "gains: gains/qarm_hw.yaml", "gains: " + gains_path);
  const std::string path = write_file("qarmd.yaml", text);
  expect_config_error([&] { (void)load_daemon_config(path); },
                      {gains_path, "performance.envelope_start", "must be planned on a real device",
                       line_of(gains_text, "envelope_start: fixed")});
  // The shipped ones plan it, within the default bounds.
  const config::DaemonConfig c = load_daemon_config(source_path("config/qarmd_hw.yaml"));
  EXPECT_EQ(c.scenario.controller.ppc.performance.start_rule, controller::EnvelopeStartRule::Planned);
  EXPECT_DOUBLE_EQ(c.scenario.controller.ppc.performance.h_u_max, 100.0);
  EXPECT_DOUBLE_EQ(c.scenario.controller.ppc.performance.preset_time_max_s, 30.0);
}

// A real device's file without a `loop:` section (found by the config fuzzer): the loop takes its
// defaults, the overrun rules look for loop.overruns without yaml-cpp throwing on the missing key.
TEST(DaemonConfig, ARealDeviceFileWithoutALoopSectionTakesTheDefaults) {
  std::string text = read_text(source_path("config/qarmd_hw.yaml"));
  text = replaced(text, "robot: robots/qarm.yaml", "robot: " + source_path("config/robots/qarm.yaml"));
  text = replaced(text, "gains: gains/qarm_hw.yaml", "gains: " + source_path("config/gains/qarm_hw.yaml"));
  const std::size_t from = text.find("\nloop:\n");
  const std::size_t to = text.find("\ntelemetry:\n");
  ASSERT_NE(from, std::string::npos);
  ASSERT_NE(to, std::string::npos);
  text = text.substr(0, from) + text.substr(to);
  const config::DaemonConfig c = load_daemon_config(write_file("qarmd.yaml", text));
  EXPECT_EQ(c.loop.overruns.action, config::OverrunAction::Fault);
  EXPECT_EQ(c.loop.mode, config::DaemonMode::Run);
}

// Probe 6 of docs/security.md: on a real device no file raises the QArm's ratings or switches
// a safety check off; each is refused at its file, line and key with the rule.
TEST(DaemonConfig, ARealDeviceCannotExceedTheArmsRatingsOrDropASafetyCheck) {
  const std::string robot_text = read_text(source_path("config/robots/qarm.yaml"));
  const std::string hw_text = read_text(source_path("config/qarmd_hw.yaml"));
  const auto hw_with = [&](const std::string& robot, const std::string& from, const std::string& to) {
    const std::string robot_path = write_file("robot.yaml", robot);
    std::string text = replaced(hw_text, "robot: robots/qarm.yaml", "robot: " + robot_path);
    text = replaced(text, "gains: gains/qarm_hw.yaml", "gains: " + source_path("config/gains/qarm_hw.yaml"));
    if (!from.empty()) text = replaced(text, from, to);
    return std::pair{write_file("qarmd.yaml", text), text};
  };
  for (const auto& [from, to, key, rule] :
       {std::tuple{"torque_instantaneous_nm: 21.2", "torque_instantaneous_nm: 1e308",
                   "joints[1].limits.torque_instantaneous_nm", "rated instantaneous torque of 21.2 N m"},
        std::tuple{"torque_continuous_nm: 5.3", "torque_continuous_nm: 6", "joints[1].limits.torque_continuous_nm",
                   "rated continuous torque"},
        std::tuple{"velocity_max_rad_s: 1.5707963267948966  # pi/2, servo profile limit", "velocity_max_rad_s: 3",
                   "joints[0].limits.velocity_max_rad_s", "rated speed"},
        std::tuple{"position_max_rad: 1.3089969389957472    # +75 deg", "position_max_rad: 2.0",
                   "joints[2].limits.position_max_rad", "at most the QArm's"},
        std::tuple{"torque_per_current_nm_per_a: 1.783", "torque_per_current_nm_per_a: 0.001",
                   "joints[3].actuator.torque_per_current_nm_per_a", "rated 2.3 A"}}) {
    SCOPED_TRACE(to);
    const std::string robot = replaced(robot_text, from, to);
    const auto [path, text] = hw_with(robot, "", "");
    expect_config_error([&] { (void)load_daemon_config(path); },
                        {test::scratch_directory().string() + "/robot.yaml", key, rule, line_of(robot, to)});
  }
  for (const auto& [from, to, key, rule] :
       {std::tuple{"velocity_limit_factor: 1.2", "velocity_limit_factor: 1e308", "safety.velocity_limit_factor",
                   "at most the QArm's rated"},
        std::tuple{"envelope_fault: true", "envelope_fault: false", "safety.envelope_fault", "must be true"},
        std::tuple{"encoder_jump_rad: 0.05", "encoder_jump_rad: 1e308", "safety.encoder_jump_rad", "at most 0.1"},
        std::tuple{"frozen_sensor_motion_rad: 0.003", "frozen_sensor_motion_rad: 1e308",
                   "safety.frozen_sensor_motion_rad", "at most 0.02"},
        std::tuple{"hal_error_cycles: 3 ", "hal_error_cycles: 1000 ", "safety.hal_error_cycles", "at most 5"},
        std::tuple{"max_consecutive: 3,", "max_consecutive: 100000,", "loop.overruns.max_consecutive", "at most 10"},
        std::tuple{"window_cycles: 500}", "window_cycles: 500, action: count}", "loop.overruns.action",
                   "must be fault on a real device"}}) {
    SCOPED_TRACE(to);
    const auto [path, text] = hw_with(robot_text, from, to);
    expect_config_error([&] { (void)load_daemon_config(path); }, {path, key, rule, line_of(text, to)});
  }
  // The simulated arm may be driven past them, as the paper's simulation is.
  const std::string fast_robot = replaced(robot_text, "torque_instantaneous_nm: 21.2", "torque_instantaneous_nm: 40");
  std::string sim = read_text(source_path("config/qarmd.yaml"));
  sim = replaced(sim, "robot: robots/qarm.yaml", "robot: " + write_file("robot.yaml", fast_robot));
  sim = replaced(sim, "gains: gains/qarm_sim_500hz.yaml", "gains: " + source_path("config/gains/qarm_sim_500hz.yaml"));
  EXPECT_NO_THROW((void)load_daemon_config(write_file("qarmd.yaml", sim)));
}

// Probe 6f of docs/security.md: a hardware configuration's robot file must describe a QArm. Link
// masses, viscous friction and DH lengths at 1e308, gravity flipped or ten times, the motor's
// resistance and back-EMF (which set the PWM duty) at 1e6 were all accepted by --check-config.
// Each value is held to a stated tolerance of the published one; the simulated arm is not.
TEST(DaemonConfig, ARealDevicesRobotFileMustDescribeAQarm) {
  const std::string robot_text = read_text(source_path("config/robots/qarm.yaml"));
  const std::string hw_text = read_text(source_path("config/qarmd_hw.yaml"));
  const std::string sim_text = read_text(source_path("config/qarmd.yaml"));
  const auto with_robot = [&](const std::string& daemon_text, const std::string& robot, const std::string& gains) {
    const std::string robot_path = write_file("robot.yaml", robot);
    std::string text = replaced(daemon_text, "robot: robots/qarm.yaml", "robot: " + robot_path);
    text = replaced(text, "gains: gains/" + gains, "gains: " + source_path("config/gains/" + gains));
    return write_file("qarmd.yaml", text);
  };
  const std::string robot_file = test::scratch_directory().string() + "/robot.yaml";
  for (const auto& [from, to, key, rule] : {
           std::tuple{"mass_kg: 0.4591", "mass_kg: 1e308", "joints[1].link.mass_kg",
                      "within 25 % of the QArm's published 0.4591 kg for joint 2"},
           std::tuple{"com_m: [-0.1071, -0.0154, -0.0001]", "com_m: [-0.1071, -0.0154, 0.5]", "joints[1].link.com_m[2]",
                      "within 0.02 m"},
           std::tuple{"inertia_kg_m2: [2.069e-3, 1.976e-3, 2.679e-4]", "inertia_kg_m2: [2.069e-3, 1.976e-3, 1.0e-3]",
                      "joints[2].link.inertia_kg_m2[2]", "within a factor of 2"},
           std::tuple{"viscous_nm_s_per_rad: 0.0457", "viscous_nm_s_per_rad: 1e308",
                      "joints[1].friction.viscous_nm_s_per_rad", "at most 3 x"},
           std::tuple{"coulomb_nm: 0.6156", "coulomb_nm: 50", "joints[2].friction.coulomb_nm", "at most 3 x"},
           std::tuple{"a_m: 0.35355339059327373", "a_m: 1e308", "joints[1].dh.a_m", "within 0.002 m"},
           std::tuple{"d_m: 0.40", "d_m: 0.45", "joints[3].dh.d_m", "within 0.002 m"},
           std::tuple{"gravity_m_s2: [0.0, 0.0, -9.80665]", "gravity_m_s2: [0.0, 0.0, 9.80665]", "gravity_m_s2",
                      "must point down the base frame's -z"},
           std::tuple{"gravity_m_s2: [0.0, 0.0, -9.80665]", "gravity_m_s2: [0.0, 0.0, -98.0665]", "gravity_m_s2",
                      "9.76 to 9.84 m/s^2"},
           std::tuple{"armature_resistance_ohm: 1.364", "armature_resistance_ohm: 1e6",
                      "joints[1].actuator.armature_resistance_ohm", "within 30 %"},
           std::tuple{"back_emf_v_s_per_rad: 2.491", "back_emf_v_s_per_rad: 1e6",
                      "joints[3].actuator.back_emf_v_s_per_rad", "within 30 %"},
           std::tuple{"reflected_rotor_inertia_kg_m2: 0.56", "reflected_rotor_inertia_kg_m2: 5.6",
                      "joints[1].actuator.reflected_rotor_inertia_kg_m2", "at most 2 x"},
           std::tuple{"torque_per_current_nm_per_a: 1.783", "torque_per_current_nm_per_a: 17.83",
                      "joints[3].actuator.torque_per_current_nm_per_a", "at most 1.6 x"},
           std::tuple{"payload_max_kg: 0.35", "payload_max_kg: 3.5", "payload_max_kg", "rated 0.35 kg"},
       }) {
    SCOPED_TRACE(to);
    const std::string robot = replaced(robot_text, from, to);
    expect_config_error([&] { (void)load_daemon_config(with_robot(hw_text, robot, "qarm_hw.yaml")); },
                        {robot_file, key, rule, line_of(robot, to)});
    EXPECT_NO_THROW((void)load_daemon_config(with_robot(sim_text, robot, "qarm_sim_500hz.yaml")))
        << "the simulated arm may be any arm";
  }
  // A lab's own identification within the tolerances is taken: 20 % heavier links, twice the
  // friction, Quanser's Simulink torque constant for the shoulder.
  std::string identified = replaced(robot_text, "mass_kg: 0.4591", "mass_kg: 0.55");
  identified = replaced(identified, "coulomb_nm: 0.6701", "coulomb_nm: 1.34");
  identified = replaced(identified, "torque_per_current_nm_per_a: 2.409       # 21.2 N m / 8.8 A",
                        "torque_per_current_nm_per_a: 3.61        # 21.2 N m / 8.8 A");
  EXPECT_NO_THROW((void)load_daemon_config(with_robot(hw_text, identified, "qarm_hw.yaml")));
}

// An envelope narrower than the encoders can resolve cannot be held: lambda_inf_rad at least
// 2 counts (3.07 mrad) on usb and hil (it was accepted at 2.5e-7 rad on the hil gains).
TEST(DaemonConfig, ARealDevicesFinalEnvelopeIsAtLeastTwoEncoderCounts) {
  const std::string gains_text = read_text(source_path("config/gains/qarm_hw.yaml"));
  const std::string narrow = replaced(gains_text, "lambda_inf_rad: 0.05", "lambda_inf_rad: 2.5e-7");
  const std::string gains_path = write_file("gains.yaml", narrow);
  std::string text = read_text(source_path("config/qarmd_hw.yaml"));
  text = replaced(text, "robot: robots/qarm.yaml", "robot: " + source_path("config/robots/qarm.yaml"));
  text = replaced(text, "gains: gains/qarm_hw.yaml", "gains: " + gains_path);
  expect_config_error([&] { (void)load_daemon_config(write_file("qarmd.yaml", text)); },
                      {gains_path, "performance.lambda_inf_rad[0]", "at least 2 encoder counts (0.003067961576 rad)",
                       line_of(narrow, "lambda_inf_rad: 2.5e-7")});
  std::string margin = read_text(source_path("config/qarmd_hw.yaml"));
  margin = replaced(margin, "robot: robots/qarm.yaml", "robot: " + source_path("config/robots/qarm.yaml"));
  margin = replaced(margin, "gains: gains/qarm_hw.yaml", "gains: " + source_path("config/gains/qarm_hw.yaml"));
  margin = replaced(margin, "position_margin_rad: 0.05", "position_margin_rad: 0.05\n  overshoot_margin_rad: 0.001");
  expect_config_error([&] { (void)load_daemon_config(write_file("qarmd.yaml", margin)); },
                      {test::scratch_directory().string() + "/qarmd.yaml", "safety.overshoot_margin_rad",
                       "at least 2 encoder counts", line_of(margin, "overshoot_margin_rad: 0.001")});
}

// Probe 6: the configured trajectory is checked at load as `start FILE` checks a client's.
TEST(DaemonConfig, ATrajectoryBeyondTheLimitsIsRefusedWithTheFirstTimeAndJoint) {
  const config::DaemonConfig hw = load_daemon_config(source_path("config/qarmd_hw.yaml"));
  using Quantity = config::TrajectoryViolation::Quantity;
  EXPECT_FALSE(config::trajectory_violation(hw, hw.scenario.trajectory));
  std::vector<controller::JointTrajectory> t = hw.scenario.trajectory;
  t[0].kind = controller::TrajectoryKind::Sinusoid;
  t[0].amplitude_rad = 4.0;  // the issue's 4 rad sinusoid on Q1, at 0.42 rad/s
  t[0].period_s = 60.0;      // past Q1's goal range (2.863 rad: the limit less both margins) at 7.618 s
  auto v = config::trajectory_violation(hw, t);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->joint, 1);
  EXPECT_EQ(v->quantity, Quantity::Position);
  EXPECT_NEAR(v->t_s, 7.618, 1e-3) << v->text;
  EXPECT_DOUBLE_EQ(v->limit, config::goal_range(hw, 0).max_rad);
  EXPECT_EQ(v->segment, -1);
  EXPECT_NE(v->text.find("joint 1 at t = 7.618"), std::string::npos) << v->text;
  t[0] = hw.scenario.trajectory[0];
  t[3].kind = controller::TrajectoryKind::Sinusoid;
  t[3].amplitude_rad = 0.5;
  t[3].period_s = 2.0;  // 1.57 rad/s: c_2 = 1 on the arm
  v = config::trajectory_violation(hw, t);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->joint, 4);
  EXPECT_EQ(v->quantity, Quantity::Speed);
  EXPECT_NEAR(v->value, 0.5 * std::numbers::pi, 1e-9);
  EXPECT_DOUBLE_EQ(v->limit, 1.0);
  EXPECT_NE(v->text.find("joint 4 at t = 0.000 s: its velocity 1.571 rad/s reaches c_2"), std::string::npos) << v->text;
  t[3].amplitude_rad = 0.02;
  t[3].period_s = 0.5;  // 0.25 rad/s, and 3.2 rad/s^2 at its peak: past pi/3 from t = 0.027 s
  v = config::trajectory_violation(hw, t);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->joint, 4);
  EXPECT_EQ(v->quantity, Quantity::Acceleration);
  EXPECT_GE(v->t_s, 0.02);
  EXPECT_LT(v->t_s, 0.03);
  EXPECT_GT(v->value, v->limit);
  EXPECT_NEAR(v->limit, std::numbers::pi / 3, 1e-9);
  EXPECT_NE(v->text.find("acceleration"), std::string::npos) << v->text;
  // A ramp of 1 urad/s under a 0.1 rad sinusoid leaves Q1's goal range (2.863 rad: the limit
  // less safety.position_margin_rad and the goal margin) between 2.763e6 s and 2.963e6 s: found
  // there, not missed between far-apart samples.
  t[3] = hw.scenario.trajectory[3];
  t[0].kind = controller::TrajectoryKind::PaperExperiment;
  t[0].amplitude_rad = 0.1;
  t[0].period_s = 10.0;
  t[0].offset_rad = 0.0;
  t[0].slope_rad_s = 1e-6;
  const auto ramp = config::trajectory_violation(hw, t);
  ASSERT_TRUE(ramp);
  EXPECT_EQ(ramp->joint, 1);
  EXPECT_EQ(ramp->text.rfind("joint 1 at t = ", 0), 0u) << ramp->text;
  EXPECT_GE(ramp->t_s, 2.763e6) << ramp->text;
  EXPECT_LE(ramp->t_s, 2.964e6) << ramp->text;
  const std::string text = replaced(shipped_daemon_text(), "{type: sinusoid, amplitude_rad: 0.5, period_s: 7.5}",
                                    "{type: sinusoid, amplitude_rad: 3.0, period_s: 60.0}");
  try {
    (void)load_daemon_config(write_file("qarmd.yaml", text));
    ADD_FAILURE() << "a trajectory past Q2's limits was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "trajectory");
    EXPECT_NE(e.rule().find("joint 2 at t = "), std::string::npos) << e.what();
  }
}

TEST(DaemonConfig, PlannedEnvelopeBoundsHaveTheirRules) {
  for (const auto& [line, key, rule] :
       {std::tuple{"  h_u_max: 5.0", "performance.h_u_max", "must be at least every joint's h_u"},
        std::tuple{"  h_u_max: 1e308", "performance.h_u_max", "at most 1000"},
        std::tuple{"  preset_time_max_s: 0.5", "performance.preset_time_max_s", "must be at least preset_time_s"},
        std::tuple{"  preset_time_max_s: .inf", "performance.preset_time_max_s", "at most 600 s"},
        std::tuple{"  envelope_start: sometimes", "performance.envelope_start", "fixed"}}) {
    SCOPED_TRACE(line);
    const std::string gains_text = replaced(read_text(source_path("config/gains/qarm_hw.yaml")), "  h_u: 10.0",
                                            std::string(line) + "\n  h_u: 10.0");
    const std::string gains_path = write_file("gains.yaml", gains_text);
    expect_config_error([&] { (void)config::load_gains(gains_path, 4); },
                        {gains_path, key, rule, line_of(gains_text, line + 2)});
  }
}

TEST(DaemonConfig, DescribesTheSameRunAsTheScenarioItMirrors) {
  const config::DaemonConfig c = load_daemon_config(source_path("config/qarmd.yaml"));
  const config::Scenario s = config::load_scenario(source_path("config/scenarios/qarm_sim_500hz.yaml"));
  EXPECT_EQ(c.scenario.initial.position, s.initial.position);
  EXPECT_EQ(c.scenario.plant.substeps, s.plant.substeps);
  EXPECT_EQ(c.scenario.plant.encoder_quantisation, s.plant.encoder_quantisation);
  EXPECT_EQ(c.scenario.plant.torque_saturation, s.plant.torque_saturation);
  EXPECT_EQ(c.scenario.controller.source_file, s.controller.source_file);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(c.scenario.trajectory[i].kind, s.trajectory[i].kind);
    EXPECT_EQ(c.scenario.trajectory[i].amplitude_rad, s.trajectory[i].amplitude_rad);
    EXPECT_EQ(c.scenario.trajectory[i].period_s, s.trajectory[i].period_s);
  }
}

TEST(DaemonConfig, AppliesDefaultsToOptionalSections) {
  const std::string text = "robot: " + source_path("config/robots/qarm.yaml") + "\n" +
                           "gains: " + source_path("config/gains/qarm_sim_500hz.yaml") + "\n" +
                           "trajectory: [{type: constant, value_rad: 0}, {type: constant, value_rad: 0},\n"
                           "             {type: constant, value_rad: 0}, {type: constant, value_rad: 0}]\n"
                           "backend: {kind: simulated, simulated: {initial_state: {q_rad: [0, 0, 0, 0]}}}\n"
                           "telemetry: {directory: out}\n";
  const config::DaemonConfig c = load_daemon_config(write_file("qarmd.yaml", text));
  EXPECT_DOUBLE_EQ(c.scenario.rate_hz(), 500.0);
  EXPECT_EQ(c.loop.clock, config::ClockKind::Real);
  EXPECT_DOUBLE_EQ(c.scenario.duration_s, 0.0);
  EXPECT_EQ(c.loop.cpu, -1);
  EXPECT_EQ(c.loop.realtime, config::RealtimePolicy::BestEffort);
  EXPECT_EQ(c.telemetry.queue_capacity, 8192);
  EXPECT_TRUE(c.safety.envelope_fault);
  EXPECT_EQ(c.safety.hal_error_cycles, 1);
  EXPECT_FALSE(c.scenario.plant.friction);
}

TEST(DaemonConfig, RejectsLoopValuesOutOfRange) {
  expect_daemon_error("priority: 80", "priority: 120", "loop.priority", "must be an integer in [1, 99]");
  expect_daemon_error("priority: 80", "priority: 0", "loop.priority", "must be an integer in [1, 99]");
  expect_daemon_error("rate_hz: 500", "rate_hz: 5", "loop.rate_hz", "must be a finite number in [10, 10000]");
  expect_daemon_error("cpu: 1 ", "cpu: -2 ", "loop.cpu", "must be an integer in [-1, 1023]");
  expect_daemon_error("duration_s: 0 ", "duration_s: -1 ", "loop.duration_s", "must be a finite number >= 0");
}

TEST(DaemonConfig, RejectsUnknownChoices) {
  expect_daemon_error("clock: real ", "clock: wall ", "loop.clock", "must be one of");
  expect_daemon_error("realtime: best_effort", "realtime: maybe", "loop.realtime", "must be one of");
  expect_daemon_error("kind: simulated", "kind: serial", "backend.kind", "must be one of");
}

TEST(DaemonConfig, RejectsAnOverrunWindowSmallerThanItsCount) {
  expect_daemon_error("max_in_window: 10, window_cycles: 500", "max_in_window: 10, window_cycles: 5",
                      "loop.overruns.max_in_window", "must not exceed window_cycles");
}

TEST(DaemonConfig, RejectsSafetyValuesThatWouldWeakenTheLimits) {
  expect_daemon_error("velocity_limit_factor: 1.2", "velocity_limit_factor: 1.0", "safety.velocity_limit_factor",
                      "hard limit sits above c2");
  expect_daemon_error("torque_overload_s: 0.1", "torque_overload_s: 0.5", "safety.torque_overload_s",
                      "must be a finite number in [0, 0.1]");
  expect_daemon_error("hal_error_cycles: 1", "hal_error_cycles: 0", "safety.hal_error_cycles",
                      "must be an integer in [1, 1000]");
  expect_daemon_error("encoder_jump_rad: 0.05", "encoder_jump_rad: 0", "safety.encoder_jump_rad",
                      "must be a finite number > 0");
  expect_daemon_error("hold_s: 0.5", "hold_s: -1", "safety.stop.hold_s", "must be a finite number in [0, 60]");
}

TEST(DaemonConfig, RejectsUnknownKeysAndMissingSections) {
  const std::string text = shipped_daemon_text();
  const std::string extra = replaced(text, "  decimation: 1 ", "  format: csv\n  decimation: 1 ");
  const std::string extra_path = write_file("extra.yaml", extra);
  expect_config_error([&] { (void)load_daemon_config(extra_path); },
                      {extra_path, "telemetry.format", "is not a known key here", line_of(extra, "format: csv")});
  const std::string no_telemetry =
      text.substr(0, unique_position(text, "telemetry:")) + text.substr(unique_position(text, "safety:"));
  const std::string path = write_file("qarmd.yaml", no_telemetry);
  // Reported at the top-level map, which starts at its first key.
  expect_config_error([&] { (void)load_daemon_config(path); },
                      {path, "telemetry", "is required", line_of(no_telemetry, "name: qarmd_sim")});
}

// A real device needs every joint velocity-bounded: the hardware gains.
std::string usb_text(const std::string& usb_section) {
  const std::string text = replaced(shipped_daemon_text(), source_path("config/gains/qarm_sim_500hz.yaml"),
                                    source_path("config/gains/qarm_hw.yaml"));
  const std::size_t from = unique_position(text, "backend:");
  const std::size_t to = unique_position(text, "loop:");
  // A real device faults on overruns: the simulated arm's `action: count` is refused there.
  return replaced(text.substr(0, from) + "backend:\n  kind: usb\n" + usb_section + "\n" + text.substr(to),
                  "action: count", "action: fault");
}

TEST(DaemonConfig, ReadsTheUsbBackend) {
  const config::DaemonConfig c = load_daemon_config(
      write_file("qarmd.yaml",
                 usb_text("  usb: {vendor_id: 0x1209, product_id: 0x0002, serial: QARM-7, transfer_timeout_ms: 2}")));
  EXPECT_EQ(c.backend, config::BackendKind::Usb);
  EXPECT_EQ(c.usb.vendor_id, 0x1209);
  EXPECT_EQ(c.usb.product_id, 2);
  EXPECT_EQ(c.usb.serial, "QARM-7");
  EXPECT_EQ(c.usb.transfer_timeout_ms, 2);
  EXPECT_EQ(c.usb.handshake_timeout_ms, 100);
  const config::DaemonConfig d = load_daemon_config(write_file("defaults.yaml", usb_text("")));
  EXPECT_EQ(d.usb.vendor_id, 0x1209);
  EXPECT_EQ(d.usb.product_id, 0x0001);
}

TEST(DaemonConfig, RefusesTheVirtualClockForARealDevice) {
  const std::string text = replaced(usb_text(""), "clock: real ", "clock: virtual ");
  const std::string path = write_file("qarmd.yaml", text);
  expect_config_error([&] { (void)load_daemon_config(path); },
                      {path, "loop", "clock: virtual is for the simulated backend only",
                       line_of(text, "mode: run")});  // the map, at its first key
}

TEST(DaemonConfig, RejectsUsbValuesOutOfRangeAndSectionsOfTheOtherBackend) {
  std::string text = usb_text("  usb: {vendor_id: 70000}");
  std::string path = write_file("qarmd.yaml", text);
  expect_config_error([&] { (void)load_daemon_config(path); },
                      {path, "backend.usb.vendor_id", "must be an integer in [0, 65535]", line_of(text, "usb: {")});
  text = usb_text("  simulated: {initial_state: {q_rad: [0, 0, 0, 0]}}");
  path = write_file("qarmd.yaml", text);
  expect_config_error([&] { (void)load_daemon_config(path); },
                      {path, "backend.simulated", "applies only to kind: simulated", line_of(text, "simulated: {")});
}

TEST(DaemonConfig, ChecksTheFilesItNames) {
  expect_daemon_error("robot: " + source_path("config/robots/qarm.yaml"), "robot: /nonexistent/robot.yaml", "robot",
                      "names a file that does not exist");
}

}  // namespace
}  // namespace qarm::test

namespace qarm::test {
namespace {

TEST(DaemonConfig, ReadsTheModeAndTheCommandSection) {
  const config::DaemonConfig shipped = load_daemon_config(source_path("config/qarmd.yaml"));
  EXPECT_EQ(shipped.loop.mode, config::DaemonMode::Run);
  EXPECT_EQ(shipped.commands.socket_path, "out/qarmd/qarmd.sock");
  EXPECT_EQ(shipped.commands.socket_group, "");
  EXPECT_DOUBLE_EQ(shipped.commands.reload_blend_s, 0.1);
  EXPECT_DOUBLE_EQ(shipped.commands.client_idle_timeout_s, 5.0);
  EXPECT_EQ(shipped.commands.max_clients, 8);
  const config::DaemonConfig hw = load_daemon_config(source_path("config/qarmd_hw.yaml"));
  EXPECT_EQ(hw.loop.mode, config::DaemonMode::Service);
  EXPECT_EQ(hw.commands.socket_path, "/run/qarmd/qarmd.sock");
  EXPECT_EQ(hw.commands.socket_group, "qarm");
  // Without a commands section: no socket, the defaults.
  const std::string text = shipped_daemon_text();
  const config::DaemonConfig none =
      load_daemon_config(write_file("qarmd.yaml", text.substr(0, text.find("commands:"))));
  EXPECT_TRUE(none.commands.socket_path.empty());
  EXPECT_DOUBLE_EQ(none.commands.reload_blend_s, 0.1);
}

TEST(DaemonConfig, RefusesBadCommandValues) {
  expect_daemon_error("mode: run ", "mode: daemon ", "loop.mode", "one of");
  expect_daemon_error("socket: out/qarmd/qarmd.sock", "socket: out/" + std::string(120, 's') + ".sock",
                      "commands.socket", "shorter than 108 bytes");
  expect_daemon_error("reload_blend_s: 0.1 ", "reload_blend_s: -1 ", "commands.reload_blend_s", "[0, 10]");
  expect_daemon_error("max_clients: 8", "max_clients: 1", "commands.max_clients", "[2, 256]");
  expect_daemon_error("client_idle_timeout_s: 5", "client_idle_timeout_s: 0", "commands.client_idle_timeout_s",
                      "[0.01, 3600]");
  const std::string text = replaced(shipped_daemon_text(), "max_clients: 8", "max_clients: 8\n  sockets: 2");
  const std::string path = write_file("qarmd.yaml", text);
  expect_config_error([&] { (void)load_daemon_config(path); },
                      {path, "commands.sockets", "is not a known key here", line_of(text, "sockets: 2")});
}

TEST(DaemonConfig, LoadsATrajectoryFileAndRefusesABadOne) {
  const auto home = config::load_trajectory_file(source_path("config/trajectories/home.yaml"), 4);
  ASSERT_EQ(home.size(), 4u);
  for (const auto& j : home) EXPECT_DOUBLE_EQ(j.offset_rad, 0.0);
  for (const char* shipped : {"paper_sim.yaml", "shoulder_wave.yaml", "pick_and_place.yaml", "circle.yaml"}) {
    EXPECT_EQ(config::load_trajectory_file(source_path(std::string("config/trajectories/") + shipped), 4).size(), 4u);
  }
  const std::string three =
      "trajectory:\n  - {type: constant, value_rad: 0.0}\n  - {type: constant, value_rad: 0.0}\n"
      "  - {type: constant, value_rad: 0.0}\n";
  const std::string path = write_file("three.yaml", three);
  expect_config_error([&] { (void)config::load_trajectory_file(path, 4); }, {path, "trajectory", "4", 2});
  const std::string typo = write_file("typo.yaml", "name: x\ntrajectroy: []\n");
  expect_config_error([&] { (void)config::load_trajectory_file(typo, 4); }, {typo, "trajectory", "a misspelling", 2});
}

// Waypoints, in the file or in a CSV beside it: read, joined, checked with the segment and joint
// named; every bad line named by file, line, column and key.
TEST(DaemonConfig, ReadsWaypointsFromTheFileOrACsvAndNamesTheBadLine) {
  const config::DaemonConfig sim = load_daemon_config(source_path("config/qarmd.yaml"));
  const config::DaemonConfig hw = load_daemon_config(source_path("config/qarmd_hw.yaml"));
  for (const char* shipped : {"pick_and_place.yaml", "circle.yaml"}) {
    const auto t = config::load_trajectory_file(source_path(std::string("config/trajectories/") + shipped), 4);
    ASSERT_EQ(t.size(), 4u);
    EXPECT_EQ(t[1].kind, controller::TrajectoryKind::Waypoints);
    EXPECT_FALSE(config::trajectory_violation(sim, t)) << shipped;
    EXPECT_FALSE(config::trajectory_violation(hw, t)) << shipped;
  }
  const auto circle = config::load_trajectory_file(source_path("config/trajectories/circle.yaml"), 4);
  EXPECT_DOUBLE_EQ(controller::trajectory_end(circle), 9.5);
  EXPECT_EQ(circle[2].segments.size(), 32u);

  const std::string points =
      "trajectory:\n  type: waypoints\n  points:\n    - {t_s: 0.0, q_rad: [0, 0, 0, 0]}\n"
      "    - {t_s: 1.0, q_rad: [0, 0.1, 0, 0]}\n    - {t_s: 1.0, q_rad: [0, 0.2, 0, 0]}\n";
  const std::string same_time = write_file("same_time.yaml", points);
  expect_config_error([&] { (void)config::load_trajectory_file(same_time, 4); },
                      {same_time, "trajectory.points[2].t_s", "at least 1 ms after", 6});
  const std::string late_start = write_file(
      "late_start.yaml",
      replaced(replaced(points, "{t_s: 0.0", "{t_s: 0.5"), "{t_s: 1.0, q_rad: [0, 0.2", "{t_s: 2.0, q_rad: [0, 0.2"));
  expect_config_error([&] { (void)config::load_trajectory_file(late_start, 4); },
                      {late_start, "trajectory.points[0].t_s", "t_s = 0", 4});
  const std::string both = write_file("both.yaml", points + "  csv: x.csv\n");
  expect_config_error([&] { (void)config::load_trajectory_file(both, 4); },
                      {both, "trajectory.points", "exactly one of points: or csv:", 4});
  const std::string per_joint = write_file("per_joint.yaml",
                                           "trajectory:\n  - {type: waypoints}\n  - {type: constant, value_rad: 0}\n"
                                           "  - {type: constant, value_rad: 0}\n  - {type: constant, value_rad: 0}\n");
  expect_config_error([&] { (void)config::load_trajectory_file(per_joint, 4); },
                      {per_joint, "trajectory[0].type", "the whole trajectory's", 2});

  const std::string yaml = "trajectory:\n  type: waypoints\n  csv: wp.csv\n";
  const std::string wp_csv = (test::scratch_directory() / "wp.csv").string();
  const std::string with_csv = write_file("wp.yaml", yaml);
  write_file("wp.csv", "# a comment\nt_s,a,b,c,d\n0,0,0,0,0\n\n0.5,0,0.1,0,0\n1.0,0,0.1,x,0\n");
  expect_config_error([&] { (void)config::load_trajectory_file(with_csv, 4); },
                      {wp_csv, "q3_rad", "a finite number", 6});
  write_file("wp.csv", "0,0,0,0,0\n0.5,0,0.1,0\n");
  expect_config_error([&] { (void)config::load_trajectory_file(with_csv, 4); },
                      {wp_csv, "t_s", "5 comma-separated numbers", 2});
  write_file("wp.csv", "0,0,0,0,0\n0.5,0,0.1,0,0\n0.4,0,0.1,0,0\n");
  expect_config_error([&] { (void)config::load_trajectory_file(with_csv, 4); },
                      {wp_csv, "t_s", "at least 1 ms after", 3});
  write_file("wp.csv", "0,0,0,0,0\n0.5,0,nan,0,0\n");
  expect_config_error([&] { (void)config::load_trajectory_file(with_csv, 4); },
                      {wp_csv, "q2_rad", "a finite number", 2});
  write_file("wp.csv", "0,0,0,0,0\n");
  expect_config_error([&] { (void)config::load_trajectory_file(with_csv, 4); },
                      {wp_csv, "t_s", "at least 2 waypoints", 0});

  // Q2 over 0.8 rad in 0.5 s: past c_2 and the acceleration limit in the second segment.
  write_file("wp.csv", "0,0,0,0,0\n2,0,0.1,0,0\n2.5,0,0.9,0,0\n5,0,0.9,0,0\n");
  const auto fast = config::load_trajectory_file(with_csv, 4);
  const auto beyond = config::trajectory_violation(sim, fast);
  ASSERT_TRUE(beyond);
  EXPECT_EQ(beyond->joint, 2);
  EXPECT_EQ(beyond->segment, 2);
  EXPECT_EQ(beyond->text.rfind("joint 2 in segment 2 (waypoints 2 to 3, t = 2.000 to 2.500 s) at t = 2.", 0), 0u)
      << beyond->text;
}

// motion: the QArm's rated acceleration on the arm, and a home inside the limits.
TEST(DaemonConfig, MotionKeepsTheRatedAccelerationOnTheArmAndHomeInsideTheLimits) {
  const config::DaemonConfig sim = load_daemon_config(source_path("config/qarmd.yaml"));
  EXPECT_EQ(sim.motion.home_rad, std::vector<double>(4, 0.0));
  const controller::MoveLimits limits = config::move_limits(sim);
  EXPECT_DOUBLE_EQ(
      limits.speed_rad_s[1],
      0.5 * std::min(sim.scenario.controller.ppc.performance.joints[1].velocity_bound_rad_s, std::numbers::pi / 2));
  std::string hw_text = read_text(source_path("config/qarmd_hw.yaml"));
  hw_text = replaced(hw_text, "robot: robots/qarm.yaml", "robot: " + source_path("config/robots/qarm.yaml"));
  hw_text = replaced(hw_text, "gains: gains/qarm_hw.yaml", "gains: " + source_path("config/gains/qarm_hw.yaml"));
  const std::string fast = replaced(hw_text, "\ncommands:", "\nmotion: {acceleration_max_rad_s2: 2.0}\n\ncommands:");
  const std::string path = write_file("qarmd_hw_fast.yaml", fast);
  expect_config_error([&] { (void)load_daemon_config(path); },
                      {path, "motion.acceleration_max_rad_s2", "rated pi/3", line_of(fast, "motion:")});
  const std::string sim_text = shipped_daemon_text();
  const std::string far = replaced(sim_text, "\ncommands:", "\nmotion: {home_rad: [0, 1.6, 0, 0]}\n\ncommands:");
  const std::string far_path = write_file("qarmd_far.yaml", far);
  expect_config_error(
      [&] { (void)load_daemon_config(far_path); },
      {far_path, "motion.home_rad", "joint 2 must lie in [-1.475, 1.475] rad: its limits less the goal margin",
       line_of(far, "motion:")});
}

TEST(DaemonConfig, AReloadKeepsTheLawAndThePerformance) {
  const config::DaemonConfig c = load_daemon_config(source_path("config/qarmd.yaml"));
  const std::string shipped = read_text(source_path("config/gains/qarm_sim_500hz.yaml"));
  const config::ControllerConfig same = config::load_reload_gains(c, source_path("config/gains/qarm_sim_500hz.yaml"));
  EXPECT_EQ(same.law, "adaptive_ppc");
  EXPECT_DOUBLE_EQ(same.ppc.control_period_s, 0.002);
  EXPECT_EQ(same.ppc.torque_limits_nm.size(), 4u) << "the robot's data is attached";
  const std::string stiffer =
      write_file("stiffer.yaml", replaced(shipped, "K2: [50, 150, 150, 50]", "K2: [50, 200, 200, 50]"));
  EXPECT_DOUBLE_EQ(config::load_reload_gains(c, stiffer).ppc.gains[1].k2, 200.0);

  const std::string text = replaced(shipped, "lambda_inf_rad: 0.005", "lambda_inf_rad: 0.01");
  const std::string envelope = write_file("envelope.yaml", text);
  expect_config_error(
      [&] { (void)config::load_reload_gains(c, envelope); },
      {envelope, "performance.lambda_inf_rad", "must equal the running value in a reload (joint 1 differs)",
       line_of(text, "lambda_inf_rad: 0.01")});
  const std::string bounds =
      replaced(shipped, "velocity_bound_rad_s: [1.5, 2.5, 2.5, 1.5]", "velocity_bound_rad_s: [1.5, 2.5, 2.0, 1.5]");
  const std::string bounds_path = write_file("bounds.yaml", bounds);
  expect_config_error(
      [&] { (void)config::load_reload_gains(c, bounds_path); },
      {bounds_path, "performance.velocity_bound_rad_s", "(joint 3 differs)", line_of(bounds, "velocity_bound_rad_s:")});
  const std::string law = source_path("config/gains/baseline_pd_gravity.yaml");
  expect_config_error(
      [&] { (void)config::load_reload_gains(c, law); },
      {law, "controller", "must stay adaptive_ppc in a reload", line_of(read_text(law), "controller:")});
}

}  // namespace
}  // namespace qarm::test

namespace qarm::config {
namespace {

TEST(TrajectoryFile, ReadsItsPayloadAndRefusesAHostileOne) {
  const std::string path = test::write_file("carry.yaml", R"(payload_kg: 0.2
trajectory:
  - {type: constant, value_rad: 0.0}
  - {type: constant, value_rad: 0.3}
  - {type: constant, value_rad: 0.3}
  - {type: constant, value_rad: 0.0}
)");
  double payload = 0.0;
  const auto t = load_trajectory_file(path, 4, &payload);
  EXPECT_EQ(t.size(), 4u);
  EXPECT_DOUBLE_EQ(payload, 0.2);
  const std::string none = test::write_file("none.yaml",
                                            "trajectory:\n  - {type: constant, value_rad: 0.0}\n"
                                            "  - {type: constant, value_rad: 0.0}\n"
                                            "  - {type: constant, value_rad: 0.0}\n"
                                            "  - {type: constant, value_rad: 0.0}\n");
  load_trajectory_file(none, 4, &payload);
  EXPECT_TRUE(std::isnan(payload));
  for (const char* bad : {"-0.1", "1e308", ".nan", "heavy"}) {
    const std::string file = test::write_file(
        "bad.yaml", std::string("payload_kg: ") + bad + "\n" + "trajectory:\n  - {type: constant, value_rad: 0.0}\n");
    try {
      load_trajectory_file(file, 1, &payload);
      ADD_FAILURE() << bad;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), "payload_kg") << bad;
      EXPECT_EQ(e.line(), 1) << bad;
    }
  }
}

TEST(StaticTorque, APayloadTheArmCannotHoldIsFoundWithItsJointTimeAndTorque) {
  const DaemonConfig c = load_daemon_config(test::source_path("config/qarmd_hw.yaml"));
  // Q2 swinging out to 1.3 rad over a 20 s period: horizontal enough at t = 5 s.
  std::vector<controller::JointTrajectory> t(4);
  t[1].kind = controller::TrajectoryKind::Sinusoid;
  t[1].amplitude_rad = 1.3;
  t[1].period_s = 20.0;
  t[2].offset_rad = -0.3;
  EXPECT_FALSE(static_torque_excess(c, t, 0.0).has_value()) << "the arm alone holds it";
  const auto excess = static_torque_excess(c, t, 0.35);
  ASSERT_TRUE(excess.has_value());
  EXPECT_EQ(excess->joint, 2);
  EXPECT_GT(excess->t_s, 0.0);
  EXPECT_LT(excess->t_s, 5.0 + 1e-9);
  EXPECT_GT(excess->torque_nm, excess->limit_nm);
  EXPECT_DOUBLE_EQ(excess->limit_nm, 5.3);
  EXPECT_NE(excess->text.find("joint 2 at t = "), std::string::npos) << excess->text;
}

}  // namespace
}  // namespace qarm::config
