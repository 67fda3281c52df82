#pragma once
// A scenario that uses every key, naming the shipped robot and gain files by absolute path, so
// it can be written anywhere; the bad-scenario tests replace one substring of it.

#include <string>

#include "config_test_support.hpp"

namespace qarm::test {

/// A valid scenario with every key set to a non-default value; `gains` names a shipped gain
/// file (paper_sim: c2 = [.inf, 2.5, 2.5, .inf]).
inline std::string full_scenario(const std::string& gains = "paper_sim") {
  return "name: full\n"
         "description: every key a scenario can hold\n"
         "robot: \"" +
         shipped_robot_path() +
         "\"\n"
         "gains: \"" +
         shipped_gains_path(gains) +
         "\"\n"
         "duration_s: 2.0\n"
         "control:\n"
         "  period_s: 0.001\n"
         "controller_model:\n"
         "  rotor_inertia: true\n"
         "  payload_kg: 0.1\n"
         "plant:\n"
         "  substeps: 5\n"
         "  seed: 42\n"
         "  model_error: {delta_M: 0.2, delta_C: 0.1, delta_G: 0.3}\n"
         "  friction: true\n"
         "  coulomb_smoothing_velocity_rad_s: 0.02\n"
         "  rotor_inertia: false\n"
         "  payload_kg: 0.25\n"
         "  torque_saturation: true\n"
         "  encoder_quantisation: true\n"
         "  position_noise_counts: 0.5\n"
         "  velocity_noise_rad_s: 0.001\n"
         "initial_state:\n"
         "  q_rad: [0.1, 0.3, -0.3, 0.2]\n"
         "  dq_rad_s: [0.5, 1.0, -1.0, 0.0]\n"
         "trajectory:\n"
         "  - {type: constant, value_rad: 0.1}\n"
         "  - {type: sinusoid, amplitude_rad: 0.5, period_s: 7.5, phase_rad: 0.25, offset_rad: "
         "0.05, slope_rad_s: 0.01}\n"
         "  - {type: sinusoid, amplitude_rad: 0.4, period_s: 15.0}\n"
         "  - {type: paper_experiment}\n"
         "telemetry:\n"
         "  decimation: 4\n";
}

/// The full scenario with `from` replaced by `to`, expected to fail at `key` with `rule` on
/// the line holding `marker` (by default `to` itself).
inline void expect_full_scenario_rejected(const std::string& from, const std::string& to, const std::string& key,
                                          const std::string& rule, const std::string& marker = "",
                                          std::source_location where = std::source_location::current()) {
  expect_scenario_error(replaced(full_scenario(), from, to), key, rule, marker.empty() ? to : marker, where);
}

inline config::Scenario load_full_scenario_with(const std::string& from, const std::string& to) {
  return config::load_scenario(write_file("scenario.yaml", replaced(full_scenario(), from, to)));
}

}  // namespace qarm::test
