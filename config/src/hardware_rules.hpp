#pragma once
// What a configuration for the real arm (backend usb or hil) must keep beyond every simulated
// one: the QArm's published ratings as hard ceilings, a robot file that describes a QArm (each
// model value within a stated tolerance of the published one), every joint velocity-bounded,
// a planned envelope start no narrower than the encoders can measure, and safety settings that
// stay checks. Each failure is a ConfigError naming file, line, key and rule.

#include "parsed_file.hpp"
#include "qarm/config/daemon_config.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {

/// The robot file (`robot`, read from `file`): the QArm's 4 joints, inside its ratings, each
/// model value near the published one.
void check_robot_ratings(const controller::RobotModel& robot, const ParsedFile& file);
void check_robot_describes_a_qarm(const controller::RobotModel& robot, const ParsedFile& file);
/// The gain file (`s`'s, read from `gains`): c_2 finite and within the rated speed, the start
/// planned, lambda_inf at least kHardwareEnvelopeMinCounts encoder counts.
void check_hardware_velocity_bounds(const Scenario& s, const ParsedFile& gains);
void check_hardware_envelope_start(const Scenario& s, const ParsedFile& gains);
void check_hardware_envelope_floor(const Scenario& s, const ParsedFile& gains);
/// qarmd.yaml's safety and overrun settings (`top` is its top-level map).
void check_hardware_safety(const MapReader& top, const DaemonConfig& c);

}  // namespace qarm::config
