#include "qarm/daemon/telemetry/run_statistics.hpp"

#include <algorithm>
#include <cmath>

namespace qarm::daemon::telemetry {

std::vector<double> instantaneous_torque_limits(const controller::RobotModel& robot) {
  std::vector<double> out;
  for (const auto& l : robot.limits) out.push_back(l.torque_instantaneous_nm);
  return out;
}

RunStatistics::RunStatistics(const controller::PerformanceSpec& performance, std::vector<double> torque_limits)
    : performance_(performance),
      joints_(performance.joints.size()),
      uncertainty_error_sum_(performance.joints.size(), 0.0),
      squared_error_sum_(performance.joints.size(), 0.0) {
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    joints_[i].velocity_bound = performance.joints[i].velocity_bound_rad_s;
    joints_[i].torque_limit = i < torque_limits.size() ? torque_limits[i] : 0.0;
  }
}

void RunStatistics::add(const TelemetrySample& s) noexcept {
  ++samples_;
  // A sample counts as after T_p from T_p on, where h_1 = 1 and the bound is lambda itself.
  const bool after_tp = s.t_s >= performance_.preset_time_s - 1e-9;
  if (after_tp) ++samples_after_tp_;
  for (std::size_t i = 0; i < joints_.size(); ++i) {
    const auto j = static_cast<Eigen::Index>(i);
    JointStatistics& st = joints_[i];
    const double abs_dq = std::abs(s.dq[j]);
    st.peak_abs_velocity = std::max(st.peak_abs_velocity, abs_dq);
    if (!(abs_dq < st.velocity_bound)) ++st.velocity_bound_violations;
    st.peak_abs_torque = std::max(st.peak_abs_torque, std::abs(s.tau[j]));
    if (j < s.external.size()) st.peak_abs_external = std::max(st.peak_abs_external, std::abs(s.external[j]));
    if (s.has_true_state) {
      st.has_true_state = true;
      const double true_dq = std::abs(s.dq_true[j]);
      st.true_peak_abs_velocity = std::max(st.true_peak_abs_velocity, true_dq);
      if (!(true_dq < st.velocity_bound)) ++st.true_velocity_bound_violations;
    }
    if (!after_tp) continue;
    if (j < s.external.size()) {
      st.peak_abs_external_after_tp = std::max(st.peak_abs_external_after_tp, std::abs(s.external[j]));
    }
    const double lambda = performance_.envelope(static_cast<int>(i), s.t_s);
    const double ratio = std::abs(s.e[j]) / lambda;
    st.max_error_ratio_after_tp = std::max(st.max_error_ratio_after_tp, ratio);
    if (!(ratio < 1.0)) ++st.envelope_violations_after_tp;
    if (s.has_true_state) {
      const double true_ratio = std::abs(s.xd[j] - s.q_true[j]) / lambda;
      st.true_max_error_ratio_after_tp = std::max(st.true_max_error_ratio_after_tp, true_ratio);
      if (!(true_ratio < 1.0)) ++st.true_envelope_violations_after_tp;
    }
    uncertainty_error_sum_[i] += std::abs(s.d[j] - s.dhat[j]);
    squared_error_sum_[i] += s.e[j] * s.e[j];
  }
}

void RunStatistics::reset() noexcept {
  for (JointStatistics& j : joints_) {
    const double velocity_bound = j.velocity_bound;
    const double torque_limit = j.torque_limit;
    j = JointStatistics{};
    j.velocity_bound = velocity_bound;
    j.torque_limit = torque_limit;
  }
  std::fill(uncertainty_error_sum_.begin(), uncertainty_error_sum_.end(), 0.0);
  std::fill(squared_error_sum_.begin(), squared_error_sum_.end(), 0.0);
  samples_ = 0;
  samples_after_tp_ = 0;
}

std::vector<JointStatistics> RunStatistics::joints() const {
  std::vector<JointStatistics> out(joints_.size());
  joints_into(out.data(), static_cast<int>(out.size()));
  return out;
}

int RunStatistics::joints_into(JointStatistics* out, int capacity) const noexcept {
  const auto n = std::min(joints_.size(), static_cast<std::size_t>(std::max(capacity, 0)));
  const auto count = static_cast<double>(samples_after_tp_);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = joints_[i];
    out[i].samples_after_tp = samples_after_tp_;
    if (samples_after_tp_ == 0) continue;
    out[i].mean_abs_uncertainty_error = uncertainty_error_sum_[i] / count;
    out[i].rms_error_after_tp = std::sqrt(squared_error_sum_[i] / count);
  }
  return static_cast<int>(n);
}

}  // namespace qarm::daemon::telemetry
