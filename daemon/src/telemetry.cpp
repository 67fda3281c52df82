#include "qarm/daemon/telemetry.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace qarm::daemon {

void TelemetrySample::resize(int n) {
  for (JointVector* v : {&xd, &q, &e, &bound, &dq, &dq_bound, &tau, &dhat, &d, &q_true, &dq_true}) {
    v->setZero(n);
  }
}

void TelemetrySample::prepare(const controller::PerformanceSpec& performance) {
  resize(static_cast<int>(performance.joints.size()));
  for (std::size_t i = 0; i < performance.joints.size(); ++i) {
    dq_bound[static_cast<Eigen::Index>(i)] = performance.joints[i].velocity_bound_rad_s;
  }
}

void TelemetrySample::record(double t, const controller::ReferenceSample& reference,
                             const controller::JointState& state, const controller::JointVector& torque,
                             const controller::PerformanceSpec& performance) noexcept {
  t_s = t;
  xd = reference.position;
  q = state.position;
  e = reference.position - state.position;
  dq = state.velocity;
  tau = torque;
  for (int i = 0; i < static_cast<int>(bound.size()); ++i) bound[i] = performance.error_bound(i, t);
}

std::vector<double> instantaneous_torque_limits(const controller::RobotModel& robot) {
  std::vector<double> out;
  for (const auto& l : robot.limits) out.push_back(l.torque_instantaneous_nm);
  return out;
}

void print_fault(std::FILE* out, const std::optional<FaultRecord>& fault) {
  if (!fault) {
    std::fprintf(out, "no fault\n");
    return;
  }
  std::fprintf(out, "FAULT at t = %.3f s, joint %s: %.*s\n", fault->t_s,
               fault->joint >= 0 ? std::to_string(fault->joint + 1).c_str() : "-",
               static_cast<int>(fault->reason.size()), fault->reason.data());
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
    if (s.has_true_state) {
      st.has_true_state = true;
      const double true_dq = std::abs(s.dq_true[j]);
      st.true_peak_abs_velocity = std::max(st.true_peak_abs_velocity, true_dq);
      if (!(true_dq < st.velocity_bound)) ++st.true_velocity_bound_violations;
    }
    if (!after_tp) continue;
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
  std::vector<JointStatistics> out = joints_;
  for (JointStatistics& j : out) j.samples_after_tp = samples_after_tp_;
  if (samples_after_tp_ == 0) return out;
  const auto count = static_cast<double>(samples_after_tp_);
  for (std::size_t i = 0; i < out.size(); ++i) {
    out[i].mean_abs_uncertainty_error = uncertainty_error_sum_[i] / count;
    out[i].rms_error_after_tp = std::sqrt(squared_error_sum_[i] / count);
  }
  return out;
}

namespace {

// JSON has no infinity: an unconstrained velocity bound is written as null.
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

nlohmann::json fault_json(const std::optional<FaultRecord>& fault) {
  if (!fault) return nullptr;
  return {{"time", fault->t_s},
          {"joint", fault->joint >= 0 ? nlohmann::json(fault->joint + 1) : nlohmann::json()},
          {"reason", fault->reason}};
}

nlohmann::json summary_json(const std::vector<JointStatistics>& joints, const std::optional<FaultRecord>& fault,
                            long cycles, long samples, double sim_seconds, double wall_seconds) {
  nlohmann::json out;
  nlohmann::json list = nlohmann::json::array();
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const JointStatistics& j = joints[i];
    // A run that ended before T_p has no after-T_p figures: null, not a reassuring 0.
    const bool after_tp = j.samples_after_tp > 0;
    const auto void_if_none = [after_tp](double v) { return after_tp ? nlohmann::json(v) : nlohmann::json(); };
    list.push_back({{"joint", i + 1},
                    {"envelope_violations_after_tp", j.envelope_violations_after_tp},
                    {"max_error_ratio_after_tp", void_if_none(j.max_error_ratio_after_tp)},
                    {"rms_error_after_tp", void_if_none(j.rms_error_after_tp)},
                    {"peak_abs_velocity", j.peak_abs_velocity},
                    {"velocity_bound", finite_or_null(j.velocity_bound)},
                    {"velocity_bound_violations", j.velocity_bound_violations},
                    {"peak_abs_torque", j.peak_abs_torque},
                    {"torque_limit", j.torque_limit},
                    {"mean_abs_uncertainty_error", void_if_none(j.mean_abs_uncertainty_error)}});
    if (j.has_true_state) {
      list.back()["true_state"] = {{"envelope_violations_after_tp", j.true_envelope_violations_after_tp},
                                   {"max_error_ratio_after_tp", void_if_none(j.true_max_error_ratio_after_tp)},
                                   {"peak_abs_velocity", j.true_peak_abs_velocity},
                                   {"velocity_bound_violations", j.true_velocity_bound_violations}};
    }
  }
  out["joints"] = list;
  out["fault"] = fault_json(fault);
  out["cycles"] = cycles;
  out["samples"] = samples;
  out["sim_seconds"] = sim_seconds;
  out["wall_seconds"] = wall_seconds;
  return out;
}

void print_joint_table(std::FILE* out, const std::vector<JointStatistics>& joints) {
  std::fprintf(out, "joint  max|e|/lambda  env.viol  peak|dq|  bound  vel.viol  peak|tau|  limit  mean|d-dhat|\n");
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const auto& j = joints[i];
    std::fprintf(out, "Q%-4zu  %13.3f  %8ld  %8.3f  %5.2f  %8ld  %9.2f  %5.1f  %12.4f\n", i + 1,
                 j.max_error_ratio_after_tp, j.envelope_violations_after_tp, j.peak_abs_velocity, j.velocity_bound,
                 j.velocity_bound_violations, j.peak_abs_torque, j.torque_limit, j.mean_abs_uncertainty_error);
  }
}

CsvTelemetryWriter::CsvTelemetryWriter(const std::string& path, int joint_count)
    : path_(path), joint_count_(joint_count) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    throw std::runtime_error("cannot write telemetry to " + path + ": " + std::strerror(errno));
  }
  const std::string h = header(joint_count);
  std::fputs(h.c_str(), file_);
}

CsvTelemetryWriter::~CsvTelemetryWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

std::string CsvTelemetryWriter::header(int joint_count) {
  std::string h = "t";
  for (int i = 1; i <= joint_count; ++i) {
    for (const char* c : {"xd", "q", "e", "bound", "dq", "dq_bound", "tau", "dhat", "d"}) {
      h += ',';
      h += c;
      h += '_';
      h += std::to_string(i);
    }
  }
  return h + "\n";
}

void CsvTelemetryWriter::write(const TelemetrySample& s) {
  std::fprintf(file_, "%.6f", s.t_s);
  for (Eigen::Index i = 0; i < joint_count_; ++i) {
    for (const JointVector* v : {&s.xd, &s.q, &s.e, &s.bound, &s.dq, &s.dq_bound, &s.tau, &s.dhat, &s.d}) {
      const double x = (*v)[i];
      if (std::isinf(x)) {
        std::fputs(x > 0 ? ",inf" : ",-inf", file_);
      } else {
        std::fprintf(file_, ",%.9g", x);
      }
    }
  }
  std::fputc('\n', file_);
}

void CsvTelemetryWriter::close() {
  if (file_ == nullptr) return;
  const bool failed = std::ferror(file_) != 0;
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (failed || rc != 0) throw std::runtime_error("writing telemetry to " + path_ + " failed");
}

}  // namespace qarm::daemon
