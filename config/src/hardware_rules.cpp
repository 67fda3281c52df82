#include "hardware_rules.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "key_table.hpp"
#include "qarm/config/qarm_ratings.hpp"

namespace qarm::config {
namespace {

/// Fails at `key` of the robot file's joint `i` with `rule`.
[[noreturn]] void fail_robot_limit(const ParsedFile& file, std::size_t i, const std::string& section,
                                   const std::string& key, const std::string& rule) {
  const YAML::Node node = node_at(file.root, {"joints", "#" + std::to_string(i), section, key});
  fail_at(file.path, node, "joints[" + std::to_string(i) + "]." + section + "." + key, rule, describe_value(node));
}

std::string rating_rule(const char* what, double rating, const char* unit, std::size_t joint) {
  return "must not exceed the QArm's rated " + std::string(what) + " of " + keys::number_text(rating) + " " + unit +
         " for joint " + std::to_string(joint + 1) + " on a real device (usb, hil): the ratings are built in";
}

/// One encoder count of joint `i` [rad].
double encoder_count_rad(const controller::RobotModel& robot, std::size_t i) {
  return 2.0 * std::numbers::pi / robot.actuators[i].encoder_counts_per_rev;
}

/// Fails at `node` of the robot file, item `index` of it where it is a list, with `rule`.
[[noreturn]] void fail_robot_value(const ParsedFile& file, const YAML::Node& node, int index, const std::string& key,
                                   const std::string& rule) {
  const YAML::Node at = index >= 0 ? node_at(node, {"#" + std::to_string(index)}) : node;
  const YAML::Node& where = at.IsDefined() ? at : node;
  fail_at(file.path, where, key, rule, describe_value(where));
}

/// `parts` one after the other, in one string.
template <class... Parts>
std::string cat(const Parts&... parts) {
  std::string out;
  ((out += parts), ...);
  return out;
}

/// "the QArm's published V unit", for a rule.
std::string published(double value, const std::string& unit) {
  return cat("the QArm's published ", keys::number_text(value), unit.empty() ? "" : " ", unit);
}

}  // namespace

// On the arm every joint's velocity is bounded (Theorem 1's c_2 is the only bound the law itself
// keeps), and below what its servo is rated for; the simulation may leave a joint unbounded.
void check_hardware_velocity_bounds(const Scenario& s, const ParsedFile& gains) {
  const auto& joints = s.controller.ppc.performance.joints;
  for (std::size_t i = 0; i < joints.size() && i < s.robot.limits.size(); ++i) {
    const double c2 = joints[i].velocity_bound_rad_s;
    const double rated = s.robot.limits[i].velocity_max_rad_s;
    if (std::isfinite(c2) && c2 <= rated) continue;
    const YAML::Node bounds = node_at(gains.root, {"performance", "velocity_bound_rad_s"});
    const YAML::Node item = node_at(bounds, {"#" + std::to_string(i)});
    const YAML::Node& node = item.IsDefined() ? item : bounds;
    fail_at(gains.path, node, "performance.velocity_bound_rad_s[" + std::to_string(i) + "]",
            "must be finite and at most joint " + std::to_string(i + 1) + "'s rated speed of " +
                keys::number_text(rated) + " rad/s (" + s.robot.source_file +
                ") on a real device (usb, hil): every joint of the arm is velocity-bounded",
            describe_value(node));
  }
}

/// A real arm starts wherever it was left: its envelope start is planned from the measured state.
void check_hardware_envelope_start(const Scenario& s, const ParsedFile& gains) {
  if (s.controller.ppc.performance.start_rule == controller::EnvelopeStartRule::Planned) return;
  const YAML::Node node = node_at(gains.root, {"performance", "envelope_start"});
  fail_at(gains.path, node, "performance.envelope_start",
          "must be planned on a real device (usb, hil): the arm may start anywhere inside its limits, and a start "
          "the envelope cannot carry is refused before any torque (docs/control.md)",
          describe_value(node));
}

// The robot file of a real arm stays inside the QArm's published ratings (qarm_ratings.hpp):
// whatever it says, no torque, speed or current above them is commanded or allowed.
void check_robot_ratings(const controller::RobotModel& robot, const ParsedFile& file) {
  if (robot.joint_count() != static_cast<int>(kQarmRatings.size())) {
    const YAML::Node joints = node_at(file.root, {"joints"});
    fail_at(file.path, joints, "joints", "must list the QArm's 4 joints on a real device (usb, hil)",
            describe_value(joints));
  }
  constexpr double kSlack = 1e-9;  // the ratings as the shipped file writes them, in radians
  for (std::size_t i = 0; i < kQarmRatings.size(); ++i) {
    const JointRating& r = kQarmRatings[i];
    const controller::JointLimits& l = robot.limits[i];
    if (l.position_min_rad < r.position_min_rad - kSlack) {
      fail_robot_limit(file, i, "limits", "position_min_rad",
                       "must be at least the QArm's " + keys::number_text(r.position_min_rad) + " rad for joint " +
                           std::to_string(i + 1) + " on a real device (usb, hil)");
    }
    if (l.position_max_rad > r.position_max_rad + kSlack) {
      fail_robot_limit(file, i, "limits", "position_max_rad",
                       "must be at most the QArm's " + keys::number_text(r.position_max_rad) + " rad for joint " +
                           std::to_string(i + 1) + " on a real device (usb, hil)");
    }
    if (l.velocity_max_rad_s > r.velocity_max_rad_s + kSlack) {
      fail_robot_limit(file, i, "limits", "velocity_max_rad_s", rating_rule("speed", r.velocity_max_rad_s, "rad/s", i));
    }
    if (l.torque_instantaneous_nm > r.torque_instantaneous_nm) {
      fail_robot_limit(file, i, "limits", "torque_instantaneous_nm",
                       rating_rule("instantaneous torque", r.torque_instantaneous_nm, "N m", i));
    }
    if (l.torque_continuous_nm > r.torque_continuous_nm) {
      fail_robot_limit(file, i, "limits", "torque_continuous_nm",
                       rating_rule("continuous torque", r.torque_continuous_nm, "N m", i));
    }
    // The current the supervisor allows is torque_instantaneous_nm / k_t: a small k_t would raise it.
    const double kt = robot.actuators[i].torque_per_current_nm_per_a;
    if (l.torque_instantaneous_nm / kt > r.current_instantaneous_a * 1.01) {
      fail_robot_limit(file, i, "actuator", "torque_per_current_nm_per_a",
                       "must be at least " + keys::number_text(l.torque_instantaneous_nm / r.current_instantaneous_a) +
                           " N m/A for joint " + std::to_string(i + 1) +
                           ": torque_instantaneous_nm / torque_per_current_nm_per_a is the current allowed, and must "
                           "not exceed the QArm's rated " +
                           keys::number_text(r.current_instantaneous_a) + " A on a real device (usb, hil)");
    }
  }
}

namespace {

/// One row a value: where it is, whether it keeps its tolerance, and the rule that says which.
struct ModelCheck {
  const char* section;
  const char* key;
  int index;  ///< in a list of three; -1: a number
  bool kept;
  const char* allowed;
  double published_value;
  const char* unit;
  const char* beyond = "";  ///< after the published value in the rule
};

bool near(double v, double published_value, double tolerance) { return std::abs(v - published_value) <= tolerance; }
bool within_factor(double v, double published_value, double low, double high) {
  return v >= low * published_value && v <= high * published_value;
}

/// A joint's model values (its link, friction and actuator) against the published ones `p`.
std::vector<ModelCheck> model_checks(const JointModelValues& p, const controller::LinkModel& l,
                                     const controller::JointFriction& f, const controller::JointActuator& a) {
  std::vector<ModelCheck> checks{
      // The kinematics are the arm's build: its lengths to 2 mm, its twists exact, the
      // encoder zero to 0.01 rad.
      {"dh", "a_m", -1, near(l.dh_a_m, p.dh_a_m, 0.002), "within 0.002 m of", p.dh_a_m, "m"},
      {"dh", "d_m", -1, near(l.dh_d_m, p.dh_d_m, 0.002), "within 0.002 m of", p.dh_d_m, "m"},
      {"dh", "alpha_rad", -1, near(l.dh_alpha_rad, p.dh_alpha_rad, 1e-6), "within 1e-06 rad of", p.dh_alpha_rad, "rad"},
      {"dh", "theta_offset_rad", -1, near(l.theta_offset_rad, p.theta_offset_rad, 0.01), "within 0.01 rad of",
       p.theta_offset_rad, "rad"},
      // The links: mass within 25 %, centre of mass within 20 mm, each principal inertia
      // within a factor of 2: a lab's identification, not another arm.
      {"link", "mass_kg", -1, within_factor(l.mass_kg, p.mass_kg, 0.75, 1.25), "within 25 % of", p.mass_kg, "kg"},
      // Friction varies with the arm and its temperature: from none to 3 times Quanser's
      // identification, plus a little for joints Quanser found almost frictionless.
      {"friction", "viscous_nm_s_per_rad", -1, f.viscous_nm_s_per_rad <= 3.0 * p.viscous_nm_s_per_rad + 0.05,
       "at most 3 x", p.viscous_nm_s_per_rad, "N m s/rad", " + 0.05"},
      {"friction", "coulomb_nm", -1, f.coulomb_nm <= 3.0 * p.coulomb_nm + 0.2, "at most 3 x", p.coulomb_nm, "N m",
       " + 0.2"},
      // The actuator: the torque constant up to 1.6 x (Quanser's Simulink model gives the
      // shoulder 1.5 x the manual's; its floor is check_robot_ratings' current rule), the
      // rotor inertia up to twice the published one, the encoder exact, the PWM drive's motor
      // model within 30 % (or 0: not given, which refuses the PWM drive).
      {"actuator", "torque_per_current_nm_per_a", -1,
       a.torque_per_current_nm_per_a <= 1.6 * p.torque_per_current_nm_per_a, "at most 1.6 x",
       p.torque_per_current_nm_per_a, "N m/A"},
      {"actuator", "reflected_rotor_inertia_kg_m2", -1,
       a.reflected_rotor_inertia_kg_m2 <= 2.0 * p.reflected_rotor_inertia_kg_m2 + 0.02, "at most 2 x",
       p.reflected_rotor_inertia_kg_m2, "kg m^2", " + 0.02"},
      {"actuator", "encoder_counts_per_rev", -1, a.encoder_counts_per_rev == kQarmEncoderCountsPerRev, "exactly",
       kQarmEncoderCountsPerRev, ""},
      {"actuator", "armature_resistance_ohm", -1,
       a.armature_resistance_ohm == 0.0 ||
           within_factor(a.armature_resistance_ohm, p.armature_resistance_ohm, 0.7, 1.3),
       "0 (not given) or within 30 % of", p.armature_resistance_ohm, "ohm"},
      {"actuator", "back_emf_v_s_per_rad", -1,
       a.back_emf_v_s_per_rad == 0.0 || within_factor(a.back_emf_v_s_per_rad, p.back_emf_v_s_per_rad, 0.7, 1.3),
       "0 (not given) or within 30 % of", p.back_emf_v_s_per_rad, "V s/rad"},
  };
  for (int c = 0; c < 3; ++c) {
    const auto k = static_cast<std::size_t>(c);
    checks.push_back({"link", "com_m", c, near(l.com_m[k], p.com_m[k], 0.02), "within 0.02 m of", p.com_m[k], "m"});
    checks.push_back({"link", "inertia_kg_m2", c, within_factor(l.inertia_diag_kg_m2[k], p.inertia_kg_m2[k], 0.5, 2.0),
                      "within a factor of 2 of", p.inertia_kg_m2[k], "kg m^2"});
  }
  return checks;
}

}  // namespace

// A real arm's robot file describes a QArm: every value the law, the supervisor or the PWM drive
// uses lies near what Quanser publishes for it (docs/hardware.md, "The robot file on a real
// arm"). The tolerances leave room for a lab's own identification (masses, friction) and refuse
// what no QArm is: a link of 1e308 kg, gravity flipped, a motor resistance that sets the PWM duty
// a thousand times too high.
void check_robot_describes_a_qarm(const controller::RobotModel& robot, const ParsedFile& file) {
  const std::string suffix = " on a real device (usb, hil): the robot file must describe a QArm";
  const auto& gravity = robot.gravity_m_s2;
  const double g = std::sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2]);
  // Gravity on the Earth's surface lies between 9.76 and 9.84 m/s^2; the arm stands on a level
  // base (within 5 degrees), z0 up.
  if (!(g >= 9.76 && g <= 9.84) || !(-gravity[2] >= g * std::cos(5.0 * kDegree))) {
    fail_robot_value(file, node_at(file.root, {"gravity_m_s2"}), -1, "gravity_m_s2",
                     cat("must point down the base frame's -z (within 5 degrees) with a magnitude of 9.76 to 9.84 "
                         "m/s^2 (Quanser uses 9.80665)",
                         suffix));
  }
  if (!(robot.payload_max_kg <= kQarmPayloadMaxKg)) {
    fail_robot_value(file, node_at(file.root, {"payload_max_kg"}), -1, "payload_max_kg",
                     cat("must be at most the QArm's rated 0.35 kg", suffix));
  }
  for (std::size_t i = 0; i < kQarmPublishedModel.size(); ++i) {
    const std::vector<ModelCheck> checks =
        model_checks(kQarmPublishedModel[i], robot.links[i], robot.friction[i], robot.actuators[i]);
    for (const ModelCheck& check : checks) {
      if (check.kept) continue;
      const std::string index = check.index >= 0 ? cat("[", std::to_string(check.index), "]") : std::string();
      fail_robot_value(file, node_at(file.root, {"joints", "#" + std::to_string(i), check.section, check.key}),
                       check.index, cat("joints[", std::to_string(i), "].", check.section, ".", check.key, index),
                       cat("must be ", check.allowed, " ", published(check.published_value, check.unit), check.beyond,
                           " for joint ", std::to_string(i + 1), suffix));
    }
  }
}

void check_hardware_envelope_floor(const Scenario& s, const ParsedFile& gains) {
  const auto& joints = s.controller.ppc.performance.joints;
  for (std::size_t i = 0; i < joints.size() && i < s.robot.actuators.size(); ++i) {
    const double floor = kHardwareEnvelopeMinCounts * encoder_count_rad(s.robot, i);
    if (joints[i].envelope.lambda_inf >= floor) continue;
    const YAML::Node values = node_at(gains.root, {"performance", "lambda_inf_rad"});
    const YAML::Node item = node_at(values, {"#" + std::to_string(i)});
    const YAML::Node& node = item.IsDefined() ? item : values;
    fail_at(gains.path, node, "performance.lambda_inf_rad[" + std::to_string(i) + "]",
            "must be at least " + std::to_string(kHardwareEnvelopeMinCounts) + " encoder counts (" +
                keys::number_text(floor) + " rad) for joint " + std::to_string(i + 1) +
                " on a real device (usb, hil): the error is measured to half a count, and an envelope narrower than "
                "the sensor can resolve cannot be held",
            describe_value(node));
  }
}

// On a real arm no safety check may be switched off or set past what still makes it a check.
void check_hardware_safety(const MapReader& top, const DaemonConfig& c) {
  const YAML::Node safety = top.node()["safety"];
  const auto fail = [&](const std::string& key, const std::string& rule) {
    const YAML::Node node = safety[key];
    fail_at(top.file(), node.IsDefined() ? node : top.node(), "safety." + key, rule, describe_value(node));
  };
  const SafetyConfig& s = c.safety;
  if (!s.envelope_fault) fail("envelope_fault", "must be true on a real device (usb, hil)");
  const auto& joints = c.scenario.controller.ppc.performance.joints;
  for (std::size_t i = 0; i < joints.size() && i < kQarmRatings.size(); ++i) {
    if (s.velocity_limit_factor * joints[i].velocity_bound_rad_s > kQarmRatings[i].velocity_max_rad_s + 1e-9) {
      fail("velocity_limit_factor", "must keep the hard limit, factor x c_2, at most the QArm's rated " +
                                        keys::number_text(kQarmRatings[i].velocity_max_rad_s) +
                                        " rad/s on a real device (usb, hil); joint " + std::to_string(i + 1) +
                                        " has c_2 " + keys::number_text(joints[i].velocity_bound_rad_s) + " rad/s");
    }
  }
  const double count = 2.0 * std::numbers::pi / kQarmEncoderCountsPerRev;
  if (s.overshoot_margin_rad < kHardwareEnvelopeMinCounts * count) {
    fail("overshoot_margin_rad", "must be at least " + std::to_string(kHardwareEnvelopeMinCounts) +
                                     " encoder counts (" + keys::number_text(kHardwareEnvelopeMinCounts * count) +
                                     " rad) on a real device (usb, hil)");
  }
  if (s.encoder_jump_rad > kHardwareEncoderJumpMaxRad) {
    fail("encoder_jump_rad",
         "must be at most " + keys::number_text(kHardwareEncoderJumpMaxRad) + " rad on a real device (usb, hil)");
  }
  if (s.frozen_sensor_motion_rad > kHardwareFrozenSensorMotionMaxRad) {
    fail("frozen_sensor_motion_rad", "must be at most " + keys::number_text(kHardwareFrozenSensorMotionMaxRad) +
                                         " rad on a real device (usb, hil)");
  }
  if (s.hal_error_cycles > kHardwareHalErrorCyclesMax) {
    fail("hal_error_cycles",
         "must be at most " + std::to_string(kHardwareHalErrorCyclesMax) + " on a real device (usb, hil)");
  }
  if (s.motor_temperature_max_c > kQarmMotorTemperatureMaxC) {
    fail("motor_temperature_max_c", "must be at most the QArm's 50 C");
  }
  // Without inserting into the tree, and undefined where the file has no loop.overruns (a chained
  // operator[] through a missing key would throw yaml-cpp's InvalidNode).
  const YAML::Node overruns = node_at(top.node(), {"loop", "overruns"});
  const auto fail_overruns = [&](const std::string& key, int most) {
    const YAML::Node node = node_at(overruns, {key});
    fail_at(top.file(), node.IsDefined() ? node : top.node(), "loop.overruns." + key,
            "must be at most " + std::to_string(most) + " on a real device (usb, hil)", describe_value(node));
  };
  if (c.loop.overruns.action != OverrunAction::Fault) {
    const YAML::Node node = node_at(overruns, {"action"});
    fail_at(top.file(), node.IsDefined() ? node : top.node(), "loop.overruns.action",
            "must be fault on a real device (usb, hil): a missed deadline leaves the arm on a stale torque",
            describe_value(node));
  }
  if (c.loop.overruns.max_consecutive > kHardwareOverrunsConsecutiveMax) {
    fail_overruns("max_consecutive", kHardwareOverrunsConsecutiveMax);
  }
  const int in_window_most = std::min(kHardwareOverrunsInWindowMax, c.loop.overruns.window_cycles / 5);
  if (c.loop.overruns.max_in_window > in_window_most) fail_overruns("max_in_window", in_window_most);
}

}  // namespace qarm::config
