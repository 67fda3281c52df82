#pragma once
// Joint velocity from encoder angles alone, for hardware without a velocity channel. One
// 4096-count encoder step in a 2 ms period is 0.77 rad/s, so a plain difference is noisy; the
// tracking observer trades that noise for a bounded lag.

#include <string_view>

#include "qarm/controller/enum_names.hpp"
#include "qarm/controller/types.hpp"

namespace qarm::controller {

enum class VelocityEstimatorKind {
  Channel,           ///< use the velocity the hardware reports (no estimation)
  Difference,        ///< (q[k] - q[k-1]) / T, optionally low-pass filtered
  TrackingObserver,  ///< second-order observer: qhat' = vhat + l1 (q - qhat), vhat' = l2 (q - qhat)
};

/// The names the configuration files use.
inline constexpr EnumNames<VelocityEstimatorKind, 3> kVelocityEstimatorKindNames{{
    {VelocityEstimatorKind::Channel, "channel"},
    {VelocityEstimatorKind::Difference, "difference"},
    {VelocityEstimatorKind::TrackingObserver, "tracking_observer"},
}};
constexpr std::string_view to_string(VelocityEstimatorKind kind) noexcept {
  return name_in(kVelocityEstimatorKindNames, kind);
}

struct VelocityEstimatorOptions {
  VelocityEstimatorKind kind = VelocityEstimatorKind::Channel;
  double period_s = 0.002;
  double filter_cutoff_hz = 0.0;   ///< Difference: first-order low-pass; 0 = none
  double bandwidth_rad_s = 100.0;  ///< TrackingObserver: l2 = w^2, l1 = 2 zeta w
  double damping = 1.0;            ///< TrackingObserver: zeta
};

class VelocityEstimator {
 public:
  VelocityEstimator(const VelocityEstimatorOptions& options, int joint_count);

  /// Starts from a measured position at rest; real-time safe.
  void reset(const JointVector& position) noexcept;
  /// Replaces state.velocity by the estimate from state.position (Channel: leaves it);
  /// real-time safe.
  void update(JointState& state) noexcept;

  [[nodiscard]] const VelocityEstimatorOptions& options() const noexcept { return options_; }

 private:
  VelocityEstimatorOptions options_;
  JointVector previous_position_, position_estimate_, velocity_estimate_;
  bool primed_ = false;
};

}  // namespace qarm::controller
