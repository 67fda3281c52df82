#pragma once
// What a run summary (summary.json) says, as the loop has it, in a fixed-size value: the loop
// publishes one a second through a LatestValue, and qarmd writes summary.json from it as the run
// goes, so a kill that no signal handler sees (SIGKILL, glibc's reserved signal 32) loses at
// most the last second of it.

#include <array>
#include <optional>

#include "qarm/controller/types.hpp"
#include "qarm/daemon/loop/cycle_timer.hpp"
#include "qarm/daemon/loop/latest_value.hpp"
#include "qarm/daemon/loop/supervisor_state.hpp"
#include "qarm/daemon/telemetry/reason.hpp"
#include "qarm/daemon/telemetry/run_statistics.hpp"
#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon::loop {

/// A state change, kept for the run summary (the loop records at most kRecordedTransitions).
struct Transition {
  long cycle = 0;
  double t_s = 0.0;
  SupervisorState from = SupervisorState::Initialising;
  SupervisorState to = SupervisorState::Initialising;
  telemetry::Reason cause = telemetry::Reason::None;
};

struct RunSnapshot {
  static constexpr int kRecordedTransitions = 16;
  long cycles = 0;
  SupervisorState state = SupervisorState::Initialising;
  long runs = 0;
  long faults_cleared = 0;
  long reloads = 0;
  int joint_count = 0;
  std::array<telemetry::JointStatistics, controller::kMaxJoints> joints{};  ///< the last run's figures
  std::optional<telemetry::FaultRecord> fault;                              ///< the latest fault
  LoopTiming timing;
  int transition_count = 0;  ///< all of them; the first kRecordedTransitions are kept
  std::array<Transition, kRecordedTransitions> transitions{};
  double preset_time_s = 0.0;                        ///< the last run's planned T_p
  std::array<double, controller::kMaxJoints> h_u{};  ///< and h_u
  telemetry::Finding start_refused;                  ///< why the last start was refused, if it was
};

}  // namespace qarm::daemon::loop
