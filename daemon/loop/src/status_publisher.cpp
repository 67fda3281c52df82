#include "qarm/daemon/loop/status_publisher.hpp"

namespace qarm::daemon::loop {

StatusPublisher::StatusPublisher(CommandChannel* commands, StreamChannel* stream, double period_s,
                                 const controller::PerformanceSpec& configured, StatusSources sources) noexcept
    : commands_(commands), stream_(stream), period_s_(period_s), sources_(sources) {
  const auto n = static_cast<int>(configured.joints.size());
  status_.joint_count = n;
  for (int i = 0; i < n && i < LoopStatus::kMaxJoints; ++i) {
    status_.dq_bound[static_cast<std::size_t>(i)] = configured.joints[static_cast<std::size_t>(i)].velocity_bound_rad_s;
  }
}

void StatusPublisher::publish(const CycleStatus& c) noexcept {
  if (commands_ == nullptr) return;
  if (c.index % kStatusDecimation != 0 && c.state == published_state_) return;
  published_state_ = c.state;
  LoopStatus& st = status_;
  const bool active = c.torque_on;
  const StatusSources& src = sources_;
  st.cycle = c.index;
  st.uptime_s = static_cast<double>(c.index) * period_s_;
  st.t_s = active ? c.t_s : st.t_s;
  st.reference_s = active ? c.reference_s : st.reference_s;
  st.state = c.state;
  st.runs = src.counters.runs;
  st.payload_kg = src.nominal.added_payload_kg();
  const telemetry::TelemetrySample& sample = src.sample;
  for (int i = 0; i < st.joint_count && i < LoopStatus::kMaxJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    st.q[k] = src.reading.position[i];
    st.dq[k] = src.reading.velocity[i];
    st.q_ref[k] = active ? sample.xd[i] : 0.0;
    st.e[k] = active ? sample.e[i] : 0.0;
    st.bound[k] = active ? sample.bound[i] : 0.0;
    st.envelope[k] = active ? src.envelope.envelope(i, c.t_s) : 0.0;
    st.tau[k] = active ? src.torque[i] : 0.0;
    st.dhat[k] = c.dhat != nullptr ? (*c.dhat)[i] : 0.0;
    st.heat[k] = src.heat.load(i);
    st.external[k] = active && src.observer.primed() ? src.observer.external_torque()[i] : 0.0;
  }
  st.has_fault = src.fault.has_value();
  if (src.fault) {
    st.fault_t_s = src.fault->t_s;
    st.fault_joint = src.fault->finding.joint;
    st.fault_reason = src.fault->finding.reason;
  }
  st.faults = src.counters.faults;
  st.faults_cleared = src.counters.faults_cleared;
  st.collisions = src.counters.collisions;
  st.overruns = src.timing.overruns;
  st.missed_periods = src.timing.missed_periods;
  st.hal_errors = src.counters.hal_errors;
  st.reloads = src.counters.reloads;
  st.blending = c.blending;
  st.hardware_parked = c.hardware_parked;
  if (c.index % kTimingRefreshCycles == 0) {
    const auto summarise = [](const LatencyHistogram& h, TimingSummary& out) {
      out = TimingSummary{h.quantile(0.5), h.quantile(0.99), h.quantile(0.999), h.max(), h.count()};
    };
    summarise(src.timing.wake_latency, st.wake_latency);
    summarise(src.timing.compute, st.compute);
    summarise(src.timing.hal_io, st.hal_io);
    summarise(src.stream_latency, st.stream_latency);
  }
  st.stream = c.stream;
  commands_->push(st);
}

void StatusPublisher::publish_stream(const CycleStatus& c, const StreamReference& reference) noexcept {
  if (stream_ == nullptr || !stream_->subscribed.load(std::memory_order_relaxed)) return;
  stream::State& out = stream_state_;
  const bool active = c.torque_on;
  const StatusSources& src = sources_;
  out.state = stream_state_number(c.state);
  out.cycle = static_cast<std::uint64_t>(c.index);
  out.sequence = reference.sequence();
  out.t_s = c.t_s;
  out.mode = c.stream;
  out.rejected = reference.rejected();
  for (std::size_t i = 0; i < out.q.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    const bool have = k < src.reading.position.size();
    out.q[i] = have ? src.reading.position[k] : 0.0;
    out.dq[i] = have ? src.reading.velocity[k] : 0.0;
    out.q_ref[i] = have && active ? src.reference.position[k] : 0.0;
    out.e[i] = have && active ? src.sample.e[k] : 0.0;
    out.bound[i] = have && active ? src.sample.bound[k] : 0.0;
    out.tau[i] = have && active ? src.torque[k] : 0.0;
  }
  stream_->push(out);
}

}  // namespace qarm::daemon::loop
