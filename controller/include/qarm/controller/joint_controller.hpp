#pragma once
// The seam between the loop and a control law: one noexcept, allocation-free step per period.

#include <cstdint>
#include <string_view>

#include "qarm/controller/types.hpp"

namespace qarm::controller {

enum class FaultReason : std::uint8_t {
  None,
  NonFiniteState,      ///< a measured position or velocity is NaN or infinite
  NonFiniteReference,  ///< the trajectory produced NaN or infinity
  PositionBarrier,     ///< g_1 reached 0: the error reached h_1 lambda
  VelocityBarrier,     ///< g_2 reached 0: the velocity reached h_2 c_2
  SingularPrediction,  ///< the acceleration prediction for alphadot_1 became singular
  DynamicsFailure,     ///< the rigid-body solver refused the state
  NonFiniteCommand,    ///< the computed torque is NaN or infinite
};

std::string_view to_string(FaultReason reason) noexcept;

/// What one step reports to the loop: no fault, or the fault and its joint (0-based, -1 when
/// not joint-specific).
struct StepResult {
  FaultReason reason = FaultReason::None;
  int joint = -1;

  static constexpr StepResult ok() noexcept { return {}; }
  static constexpr StepResult fault(FaultReason why, int joint_index = -1) noexcept { return {why, joint_index}; }
  [[nodiscard]] constexpr bool is_ok() const noexcept { return reason == FaultReason::None; }
};

struct PerformanceSpec;

class JointController {
 public:
  JointController() = default;
  virtual ~JointController() = default;
  JointController(const JointController&) = delete;
  JointController& operator=(const JointController&) = delete;
  JointController(JointController&&) = delete;
  JointController& operator=(JointController&&) = delete;

  /// Clears the law's internal state for a run starting at t = 0; real-time safe.
  virtual void reset(const JointState& initial) noexcept = 0;

  /// One control period at time t [s] since the run started: writes joint torques [N m].
  /// On a fault the torque is zero and the result names the joint and reason. Real-time safe.
  virtual StepResult step(double t_s, const JointState& state, const ReferenceSample& reference,
                          JointVector& torque) noexcept = 0;

  /// Takes over what the law it replaces at a hot reload has built up and the next step needs
  /// from the last one (the adaptive estimate d_hat, the previous torque and virtual control),
  /// so the swap continues the run rather than restarting it. Laws without internal state
  /// have nothing to take. Real-time safe.
  virtual void continue_from(const JointController& previous) noexcept { (void)previous; }

  /// The envelope this run starts with: h_u and T_p as plan_envelope_start chose them from the
  /// measured start (the same joints, lambda and c_2 as the law's own). Laws without h_u and
  /// T_p ignore it. Real-time safe: values are copied, nothing is allocated.
  virtual void use_envelope_start(const PerformanceSpec& run) noexcept { (void)run; }

  /// The torque that was actually written after the last step, when it is not the law's own
  /// (while a reload blends two laws). Real-time safe.
  virtual void torque_applied(const JointVector& torque) noexcept { (void)torque; }

  /// Estimate of the lumped uncertainty d_hat [rad/s^2]; zero for laws without one.
  [[nodiscard]] virtual const JointVector& lumped_uncertainty_estimate() const noexcept = 0;
};

}  // namespace qarm::controller
