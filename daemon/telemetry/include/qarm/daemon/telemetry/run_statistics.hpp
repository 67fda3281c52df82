#pragma once
// The figures of a run summary, folded sample by sample: allocation-free once built.

#include <vector>

#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/robot_model.hpp"
#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon::telemetry {

struct JointStatistics {
  long envelope_violations_after_tp = 0;
  double max_error_ratio_after_tp = 0.0;
  double peak_abs_velocity = 0.0;
  double velocity_bound = 0.0;
  long velocity_bound_violations = 0;
  double peak_abs_torque = 0.0;
  double torque_limit = 0.0;
  double peak_abs_external = 0.0;           ///< the momentum observer's largest |external torque| [N m]
  double peak_abs_external_after_tp = 0.0;  ///< the same from T_p on
  double mean_abs_uncertainty_error = 0.0;
  double rms_error_after_tp = 0.0;
  long samples_after_tp = 0;  ///< 0 when the run ended before T_p: the after-T_p figures are void
  // The same judged on the true state, when known (simulation).
  bool has_true_state = false;
  long true_envelope_violations_after_tp = 0;
  double true_max_error_ratio_after_tp = 0.0;
  double true_peak_abs_velocity = 0.0;
  long true_velocity_bound_violations = 0;
};

/// Folds samples into the figures of the run summary; allocation-free after construction.
class RunStatistics {
 public:
  RunStatistics(const controller::PerformanceSpec& performance, std::vector<double> torque_limits);

  /// Adds one sample; real-time safe.
  void add(const TelemetrySample& sample) noexcept;
  /// Forgets every sample, for a new run; real-time safe.
  void reset() noexcept;
  /// The run's planned envelope start (T_p, h_u), for what counts as after T_p; real-time safe.
  void use_envelope_start(const controller::PerformanceSpec& run) noexcept { performance_.take_envelope_start(run); }
  [[nodiscard]] long samples() const noexcept { return samples_; }
  /// Per-joint figures so far (means and RMS divided out).
  [[nodiscard]] std::vector<JointStatistics> joints() const;
  /// The same into `out` (at most `capacity` joints), without allocating: the number of joints
  /// written. Real-time safe.
  int joints_into(JointStatistics* out, int capacity) const noexcept;

 private:
  controller::PerformanceSpec performance_;
  std::vector<JointStatistics> joints_;
  std::vector<double> uncertainty_error_sum_, squared_error_sum_;
  long samples_ = 0;
  long samples_after_tp_ = 0;
};

/// The instantaneous torque ratings [N m] of the robot's joints, for RunStatistics.
std::vector<double> instantaneous_torque_limits(const controller::RobotModel& robot);

}  // namespace qarm::daemon::telemetry
