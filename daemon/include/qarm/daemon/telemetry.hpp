#pragma once
// One control period's record, the statistics the run summary reports, and the CSV layout
// shared by qarm-sim and qarmd.

#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::daemon {

using controller::JointVector;

/// Everything written for one control period; SI units, encoder coordinates.
struct TelemetrySample {
  double t_s = 0.0;
  JointVector xd, q, e, bound, dq, dq_bound, tau, dhat, d;
  /// The plant's true position and velocity, when the run is simulated (not written to CSV;
  /// the statistics also judge the true state, which sensors see only up to quantisation).
  bool has_true_state = false;
  JointVector q_true, dq_true;

  /// Sizes every vector for n joints, zeroed. Call before the loop; the loop only writes.
  void resize(int n);
  /// Sizes for the spec's joints and fills dq_bound with their c2, which never changes.
  void prepare(const controller::PerformanceSpec& performance);
  /// One period's measured columns at t [s]: reference, reading, error, envelope bound and
  /// torque (not d_hat, d or the true state). Real-time safe.
  void record(double t, const controller::ReferenceSample& reference, const controller::JointState& state,
              const controller::JointVector& torque, const controller::PerformanceSpec& performance) noexcept;
};

/// Where and why a run stopped on a fault.
struct FaultRecord {
  double t_s = 0.0;
  int joint = -1;           ///< 0-based; -1 when not joint-specific
  std::string_view reason;  ///< a static name, so recording a fault never allocates
};

struct JointStatistics {
  long envelope_violations_after_tp = 0;
  double max_error_ratio_after_tp = 0.0;
  double peak_abs_velocity = 0.0;
  double velocity_bound = 0.0;
  long velocity_bound_violations = 0;
  double peak_abs_torque = 0.0;
  double torque_limit = 0.0;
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
  [[nodiscard]] long samples() const noexcept { return samples_; }
  /// Per-joint figures so far (means and RMS divided out).
  [[nodiscard]] std::vector<JointStatistics> joints() const;

 private:
  controller::PerformanceSpec performance_;
  std::vector<JointStatistics> joints_;
  std::vector<double> uncertainty_error_sum_, squared_error_sum_;
  long samples_ = 0;
  long samples_after_tp_ = 0;
};

/// The instantaneous torque ratings [N m] of the robot's joints, for RunStatistics.
std::vector<double> instantaneous_torque_limits(const controller::RobotModel& robot);

/// Prints "FAULT at t = ..., joint ...: reason" or "no fault".
void print_fault(std::FILE* out, const std::optional<FaultRecord>& fault);

/// A fault as JSON: null, or time [s], joint (1-based, null when not joint-specific), reason.
nlohmann::json fault_json(const std::optional<FaultRecord>& fault);

/// The run summary as JSON: per-joint statistics, fault (or null), control cycles, telemetry
/// samples, simulated and wall seconds.
nlohmann::json summary_json(const std::vector<JointStatistics>& joints, const std::optional<FaultRecord>& fault,
                            long cycles, long samples, double sim_seconds, double wall_seconds);

/// The per-joint figures as a table, one row a joint, for a terminal.
void print_joint_table(std::FILE* out, const std::vector<JointStatistics>& joints);

/// Writes telemetry.csv: a header, then one row a sample. Not real-time safe (file I/O).
class CsvTelemetryWriter {
 public:
  /// Opens `path` for writing; throws std::runtime_error naming the path on failure.
  CsvTelemetryWriter(const std::string& path, int joint_count);
  ~CsvTelemetryWriter();
  CsvTelemetryWriter(const CsvTelemetryWriter&) = delete;
  CsvTelemetryWriter& operator=(const CsvTelemetryWriter&) = delete;

  void write(const TelemetrySample& sample);
  /// Flushes and closes; throws std::runtime_error if the data did not reach the file.
  void close();

  static std::string header(int joint_count);

 private:
  std::FILE* file_ = nullptr;
  std::string path_;
  int joint_count_;
};

}  // namespace qarm::daemon
