#include "status_report.hpp"

#include <array>
#include <cmath>

namespace qarm::daemon::service {
namespace {

const char* stream_mode_name(stream::StreamMode mode) {
  switch (mode) {
    case stream::StreamMode::Off: return "off";
    case stream::StreamMode::Following: return "following";
    case stream::StreamMode::Slowing: return "slowing";
    case stream::StreamMode::Held: return "held";
  }
  return "off";
}

// JSON has no infinity: an unbounded value is null.
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

nlohmann::json timing_json(const loop::TimingSummary& t) {
  const auto us = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-3; };
  return {{"p50", us(t.p50)}, {"p99", us(t.p99)}, {"p99_9", us(t.p99_9)}, {"max", us(t.max)}, {"count", t.count}};
}

/// The loop's three timing summaries, for status and stats alike.
nlohmann::json latency_json(const loop::LoopStatus& s) {
  return {
      {"wake", timing_json(s.wake_latency)}, {"compute", timing_json(s.compute)}, {"hal_io", timing_json(s.hal_io)}};
}

nlohmann::json joints_array(const loop::LoopStatus::Joints& values, int n) {
  nlohmann::json out = nlohmann::json::array();
  for (int i = 0; i < n; ++i) out.push_back(finite_or_null(values[static_cast<std::size_t>(i)]));
  return out;
}

}  // namespace

nlohmann::json status_json(const loop::LoopStatus& s, loop::SupervisorState state, const config::DaemonConfig& config,
                           const RunFiles& files) {
  const int n = s.joint_count;
  nlohmann::json joints = nlohmann::json::array();
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    joints.push_back({{"joint", i + 1},
                      {"q", s.q[k]},
                      {"q_ref", s.q_ref[k]},
                      {"e", s.e[k]},
                      {"bound", s.bound[k]},
                      {"envelope", s.envelope[k]},
                      {"dq", s.dq[k]},
                      {"dq_bound", finite_or_null(s.dq_bound[k])},
                      {"tau", s.tau[k]},
                      {"d_hat", s.dhat[k]},
                      {"thermal_headroom_pct", 100.0 * (1.0 - s.heat[k])},
                      {"external_torque_nm", s.external[k]}});
  }
  nlohmann::json fault = nullptr;
  if (s.has_fault) {
    fault = {{"reason", std::string(to_string(s.fault_reason))},
             {"joint", s.fault_joint >= 0 ? nlohmann::json(s.fault_joint + 1) : nlohmann::json()},
             {"time", s.fault_t_s},
             {"latched", s.state == loop::SupervisorState::Fault || s.state == loop::SupervisorState::Reflex}};
  }
  return {{"state", std::string(to_string(state))},
          {"mode", config::to_string(config.loop.mode)},
          {"cycle", s.cycle},
          {"period_s", config.scenario.period_s()},
          {"uptime", s.uptime_s},
          {"t", s.t_s},
          {"reference_time", s.reference_s},
          {"runs", s.runs},
          {"payload_kg", s.payload_kg},
          {"joints", joints},
          {"fault", fault},
          {"faults", s.faults},
          {"faults_cleared", s.faults_cleared},
          {"collisions", s.collisions},
          {"latency_us", latency_json(s)},
          {"overruns", s.overruns},
          {"gains", files.gains},
          {"trajectory", files.following.empty() ? files.trajectory : files.following},
          {"reloads", s.reloads},
          {"blending", s.blending},
          {"stream", stream_mode_name(s.stream)}};
}

namespace {

nlohmann::json stream_json(const loop::LoopStatus& s, const loop::StreamChannel* channel) {
  if (channel == nullptr) return nullptr;
  const loop::StreamCounters& c = channel->counters;
  nlohmann::json verdicts;
  for (const auto& [verdict, name] : loop::kStreamVerdictNames) {
    verdicts[std::string(name)] = c.verdicts[static_cast<std::size_t>(verdict)].load(std::memory_order_relaxed);
  }
  const auto us = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-3; };
  return {{"setpoints", verdicts},
          {"timeouts", c.timeouts.load(std::memory_order_relaxed)},
          {"malformed", c.malformed.load(std::memory_order_relaxed)},
          {"setpoints_received", c.setpoints_received.load(std::memory_order_relaxed)},
          {"setpoints_dropped", c.setpoints_dropped.load(std::memory_order_relaxed)},
          {"states_sent", c.states_sent.load(std::memory_order_relaxed)},
          {"states_unsent",
           c.states_unsent.load(std::memory_order_relaxed) + c.states_dropped.load(std::memory_order_relaxed)},
          {"clients", c.clients.load(std::memory_order_relaxed)},
          {"clients_refused", c.clients_refused.load(std::memory_order_relaxed)},
          {"latency_us",
           {{"p50", us(s.stream_latency.p50)},
            {"p99", us(s.stream_latency.p99)},
            {"p99_9", us(s.stream_latency.p99_9)},
            {"max", us(s.stream_latency.max)},
            {"count", s.stream_latency.count}}}};
}

}  // namespace

nlohmann::json stats_json(const loop::LoopStatus& s, const SocketFigures& socket,
                          const loop::TelemetryChannel& telemetry, const config::DaemonConfig& config) {
  const CommandServerCounters& k = socket.counters;
  return {{"cycles", s.cycle + (socket.have_status ? 1 : 0)},
          {"uptime", s.uptime_s},
          {"runs", s.runs},
          {"overruns", s.overruns},
          {"missed_periods", s.missed_periods},
          {"hal_errors", s.hal_errors},
          {"faults", s.faults},
          {"faults_cleared", s.faults_cleared},
          {"reloads", s.reloads},
          {"latency_us", latency_json(s)},
          {"telemetry",
           {{"samples_pushed", telemetry.pushed()},
            {"samples_dropped", telemetry.dropped()},
            {"events_dropped", telemetry.events_dropped()},
            {"directory", config.telemetry.directory}}},
          {"status_dropped", socket.status_dropped},
          {"clients",
           {{"connected", socket.connected},
            {"accepted", k.accepted},
            {"refused", k.refused},
            {"requests", k.requests},
            {"malformed", k.malformed},
            {"oversized", k.oversized},
            {"timed_out", k.timed_out},
            {"slow_readers", k.slow_readers},
            {"tail_lines_dropped", k.tail_lines_dropped},
            {"evicted", k.evicted}}},
          {"stream", stream_json(s, socket.stream)}};
}

nlohmann::json tail_json(const loop::LoopStatus& s) {
  const int n = s.joint_count;
  return {{"cycle", s.cycle},
          {"t", s.t_s},
          {"state", std::string(to_string(s.state))},
          {"q", joints_array(s.q, n)},
          {"q_ref", joints_array(s.q_ref, n)},
          {"e", joints_array(s.e, n)},
          {"bound", joints_array(s.bound, n)},
          {"dq", joints_array(s.dq, n)},
          {"tau", joints_array(s.tau, n)},
          {"d_hat", joints_array(s.dhat, n)}};
}

}  // namespace qarm::daemon::service
