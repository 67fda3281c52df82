#pragma once
// What `status`, `stats` and `tail` answer (docs/commands.md), from the loop's latest status
// and the command socket's own counters. Not real-time: the command thread.

#include <cstddef>
#include <string>

#include <nlohmann/json.hpp>

#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/loop/command_channel.hpp"
#include "qarm/daemon/loop/telemetry_channel.hpp"
#include "qarm/daemon/service/command_socket.hpp"

namespace qarm::daemon::service {

/// The files the runs use now: the gain file of the last reload, the trajectory of the last start
/// (a file, or the configured one), and what the reference follows instead of it, if anything (a
/// move, a stream).
struct RunFiles {
  std::string gains;
  std::string trajectory;
  std::string following;  ///< empty: the trajectory
};

/// `status`: state, run time, per joint the error against the envelope, faults, latency.
/// `state` is the loop's own when no status has arrived yet (`status` has cycle 0 then).
nlohmann::json status_json(const loop::LoopStatus& status, loop::SupervisorState state,
                           const config::DaemonConfig& config, const RunFiles& files);

/// `stats`: the counters of the loop, the telemetry and the socket's clients.
struct SocketFigures {
  CommandServerCounters counters;
  std::size_t connected = 0;
  long status_dropped = 0;  ///< statuses and answers the loop could not hand over
  bool have_status = false;
  const loop::StreamChannel* stream = nullptr;  ///< the setpoint stream's counters, when configured
};
nlohmann::json stats_json(const loop::LoopStatus& status, const SocketFigures& socket,
                          const loop::TelemetryChannel& telemetry, const config::DaemonConfig& config);

/// One `tail` line: cycle, time, state and the per-joint figures.
nlohmann::json tail_json(const loop::LoopStatus& status);

}  // namespace qarm::daemon::service
