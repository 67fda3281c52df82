#pragma once
// One control period's record: what telemetry.csv holds for it, and where a run stopped on a
// fault. Sized before the loop; the loop only writes.

#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/types.hpp"
#include "qarm/daemon/telemetry/reason.hpp"

namespace qarm::daemon::telemetry {

using controller::JointVector;

/// Everything written for one control period; SI units, encoder coordinates.
struct TelemetrySample {
  double t_s = 0.0;
  JointVector xd, q, e, bound, dq, dq_bound, tau, dhat, d;
  JointVector heat;      ///< each motor's modelled heat, 1 = its limit
  JointVector external;  ///< the momentum observer's external torque [N m] (0 with the reflex off)
  JointVector contact;   ///< the simulated plant's walls' torque on the joints [N m] (0 elsewhere)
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

/// When a run stopped on a fault, and the finding that stopped it.
struct FaultRecord {
  double t_s = 0.0;
  Finding finding;
};

}  // namespace qarm::daemon::telemetry
