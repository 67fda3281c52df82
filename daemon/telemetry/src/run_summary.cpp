#include "qarm/daemon/telemetry/run_summary.hpp"

#include <cmath>
#include <string>

#include <nlohmann/json.hpp>

namespace qarm::daemon::telemetry {

void print_fault(std::FILE* out, const std::optional<FaultRecord>& fault) {
  if (!fault) {
    std::fprintf(out, "no fault\n");
    return;
  }
  const Finding& f = fault->finding;
  const std::string_view reason = to_string(f.reason);
  std::fprintf(out, "FAULT at t = %.3f s, joint %s: %.*s\n", fault->t_s,
               f.joint >= 0 ? std::to_string(f.joint + 1).c_str() : "-", static_cast<int>(reason.size()),
               reason.data());
}

namespace {

// JSON has no infinity: an unconstrained velocity bound is written as null.
nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

nlohmann::json fault_json(const std::optional<FaultRecord>& fault) {
  if (!fault) return nullptr;
  const Finding& f = fault->finding;
  return {{"time", fault->t_s},
          {"joint", f.joint >= 0 ? nlohmann::json(f.joint + 1) : nlohmann::json()},
          {"reason", to_string(f.reason)}};
}

nlohmann::json envelope_start_json(const controller::PerformanceSpec& run, const Finding& refused) {
  nlohmann::json h_u = nlohmann::json::array();
  for (const auto& j : run.joints) h_u.push_back(j.h_u);
  nlohmann::json out{
      {"rule", controller::to_string(run.start_rule)}, {"preset_time_s", run.preset_time_s}, {"h_u", h_u}};
  out["start_refused"] = refused.ok() ? nlohmann::json()
                                      : nlohmann::json{{"reason", to_string(refused.reason)},
                                                       {"joint", refused.joint + 1},
                                                       {"message", describe(refused)}};
  return out;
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
                    {"peak_abs_external_torque", j.peak_abs_external},
                    {"peak_abs_external_torque_after_tp", void_if_none(j.peak_abs_external_after_tp)},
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

}  // namespace qarm::daemon::telemetry
