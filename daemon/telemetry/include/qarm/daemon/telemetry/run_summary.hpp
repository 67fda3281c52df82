#pragma once
// A run's summary: summary.json and the tables a terminal shows. Not real-time safe.

#include <cstdio>
#include <optional>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "qarm/daemon/telemetry/reason.hpp"
#include "qarm/daemon/telemetry/run_statistics.hpp"
#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon::telemetry {

/// Prints "FAULT at t = ..., joint ...: reason" or "no fault".
void print_fault(std::FILE* out, const std::optional<FaultRecord>& fault);

/// A fault as JSON: null, or time [s], joint (1-based, null when not joint-specific), reason.
nlohmann::json fault_json(const std::optional<FaultRecord>& fault);

/// The run summary as JSON: per-joint statistics, fault (or null), control cycles, telemetry
/// samples, simulated and wall seconds.
/// The envelope a run started with (T_p, each joint's h_u) and, if the start was refused before
/// any torque, why: {"preset_time_s", "h_u", "start_refused": null or {reason, joint, message}}.
nlohmann::json envelope_start_json(const controller::PerformanceSpec& run, const Finding& refused);

nlohmann::json summary_json(const std::vector<JointStatistics>& joints, const std::optional<FaultRecord>& fault,
                            long cycles, long samples, double sim_seconds, double wall_seconds);

/// The per-joint figures as a table, one row a joint, for a terminal.
void print_joint_table(std::FILE* out, const std::vector<JointStatistics>& joints);

}  // namespace qarm::daemon::telemetry
