#pragma once
// The adaptive prescribed performance controller of the paper, equations (3), (8)-(25).

#include <cstdint>
#include <string_view>
#include <vector>

#include <Eigen/Cholesky>

#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/enum_names.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/performance_envelope.hpp"
#include "qarm/controller/robot_model.hpp"

namespace qarm::controller {

/// How alphadot_1, the time derivative of the virtual control (20), is obtained. The paper
/// does not say; alpha_1 depends on x_2, whose derivative contains the torque itself.
enum class AlphaDotMethod {
  BackwardDifference,    ///< (alpha_1[k] - alpha_1[k-1]) / T, optionally low-pass filtered
  ModelPrediction,       ///< exact total derivative, xdot_2 = M^-1 tau[k-1] + f + d_hat
  ConsistentPrediction,  ///< exact total derivative, xdot_2 the one (25) itself commands
};

/// How the adaptive law (24) d_hat' = K_d Omega_2 z_2 - B_d d_hat is stepped over one period.
enum class AdaptiveDiscretisation {
  ExplicitEuler,  ///< d_hat += T (K_d Omega_2 z_2 - B_d d_hat)
  ImplicitEuler,  ///< d_hat = (d_hat + T K_d Omega_2 z_2) / (1 + T B_d)
  Exponential,    ///< exact for an input held over the period (zero-order hold)
};

/// How the acceleration that moves psi_2 at the rate (25) asks for is formed. Beyond the paper
/// (docs/control.md): the paper's continuous law divides by the tangent omega_2.
enum class VelocityStep {
  Tangent,  ///< the paper: xdot_2 = Omega_2^-1 r, r = alphadot_1 - beta_2 - K_2 z_2 + G_2 Omega_1 z_1
  Secant,   ///< xdot_2 = (psi_2^-1(psi_2 + T r) - x_2) / T: the velocity one period ahead is
            ///< the one whose psi_2 is on the commanded path, and is always inside h_2 c_2
};

/// What the adaptive law does while the law's own torque is clipped at an actuator limit.
enum class AntiWindup {
  None,                    ///< (24) as it stands
  ConditionalIntegration,  ///< d_hat of a clipped joint is held for that period
};

/// The velocity at which the friction compensation evaluates the robot file's friction.
enum class FrictionVelocity {
  Reference,  ///< xdot_d: none while the reference stands still, whatever the error
  Demand,     ///< psi_2^-1(alpha_1), the velocity the law asks for: the direction it drives in
};

/// The names the gain files use.
inline constexpr EnumNames<AlphaDotMethod, 3> kAlphaDotMethodNames{{
    {AlphaDotMethod::ConsistentPrediction, "consistent_prediction"},
    {AlphaDotMethod::ModelPrediction, "model_prediction"},
    {AlphaDotMethod::BackwardDifference, "backward_difference"},
}};
inline constexpr EnumNames<AdaptiveDiscretisation, 3> kAdaptiveDiscretisationNames{{
    {AdaptiveDiscretisation::Exponential, "exponential"},
    {AdaptiveDiscretisation::ImplicitEuler, "implicit_euler"},
    {AdaptiveDiscretisation::ExplicitEuler, "explicit_euler"},
}};
inline constexpr EnumNames<VelocityStep, 2> kVelocityStepNames{{
    {VelocityStep::Tangent, "tangent"},
    {VelocityStep::Secant, "secant"},
}};
inline constexpr EnumNames<AntiWindup, 2> kAntiWindupNames{{
    {AntiWindup::None, "none"},
    {AntiWindup::ConditionalIntegration, "conditional_integration"},
}};

inline constexpr EnumNames<FrictionVelocity, 2> kFrictionVelocityNames{{
    {FrictionVelocity::Reference, "reference"},
    {FrictionVelocity::Demand, "demand"},
}};

constexpr std::string_view to_string(AlphaDotMethod m) noexcept { return name_in(kAlphaDotMethodNames, m); }
constexpr std::string_view to_string(AdaptiveDiscretisation m) noexcept {
  return name_in(kAdaptiveDiscretisationNames, m);
}
constexpr std::string_view to_string(VelocityStep m) noexcept { return name_in(kVelocityStepNames, m); }
constexpr std::string_view to_string(AntiWindup m) noexcept { return name_in(kAntiWindupNames, m); }
constexpr std::string_view to_string(FrictionVelocity m) noexcept { return name_in(kFrictionVelocityNames, m); }

/// The prescribed performance of one joint: envelope (3), h_u of (12), velocity bound c_2.
struct JointPerformance {
  EnvelopeParameters envelope;
  double h_u = 1.0;                 ///< h_1(0); > 1 lets the initial error be arbitrary
  double velocity_bound_rad_s = 0;  ///< c_2 [rad/s]; +infinity leaves the joint unconstrained
  /// A planned start's acceleration room [rad/s^2] (plan_envelope_start): until T_p the velocity
  /// demand moves no faster than this, so the law asks the start for no more acceleration than
  /// the plan that accepted it assumed. 0: no start of its own (the law's slew rate, if any).
  double start_acceleration_rad_s2 = 0.0;
};

/// How a run's envelope starts (docs/control.md, "Any start").
enum class EnvelopeStartRule : std::uint8_t {
  Fixed,    ///< h_u and T_p as configured; a start with |e(0)| >= h_u lambda0 is refused (Remark 2)
  Planned,  ///< h_u and T_p widened from the measured start, within h_u_max and preset_time_max_s
};
inline constexpr EnumNames<EnvelopeStartRule, 2> kEnvelopeStartRuleNames{{
    {EnvelopeStartRule::Fixed, "fixed"},
    {EnvelopeStartRule::Planned, "planned"},
}};
constexpr std::string_view to_string(EnvelopeStartRule r) noexcept { return name_in(kEnvelopeStartRuleNames, r); }

struct PerformanceSpec {
  std::vector<JointPerformance> joints;
  double preset_time_s = 1.0;  ///< T_p [s]
  EnvelopeStartRule start_rule = EnvelopeStartRule::Fixed;
  double h_u_max = 1.0;            ///< Planned: the widest h_u a start may get
  double preset_time_max_s = 1.0;  ///< Planned: the longest T_p a start may get [s]

  /// The error bound h_1(t) lambda(t) [rad] of joint i; real-time safe.
  [[nodiscard]] double error_bound(int joint, double t_s) const noexcept;
  /// lambda(t) [rad] of joint i; real-time safe.
  [[nodiscard]] double envelope(int joint, double t_s) const noexcept;
  /// Takes T_p and every joint's h_u from `run` (a run's planned start); real-time safe.
  void take_envelope_start(const PerformanceSpec& run) noexcept;
};

struct PpcJointGains {
  double k1 = 0.0;  ///< K_1 of (20) [1/s]
  double k2 = 0.0;  ///< K_2 of (25) [1/s]
  double kd = 0.0;  ///< K_d of (24)
  double bd = 2.0;  ///< B_d of (24) [1/s]; B_d - 1 > 0
  double h2 = 1.0;  ///< h_2 of (11); 1 gives the strongest velocity guarantee
};

struct PpcParameters {
  PerformanceSpec performance;
  std::vector<PpcJointGains> gains;
  double control_period_s = 0.002;
  AlphaDotMethod alphadot = AlphaDotMethod::ConsistentPrediction;
  double alphadot_filter_time_constant_s = 0.0;  ///< BackwardDifference only; 0 = unfiltered
  AdaptiveDiscretisation adaptive = AdaptiveDiscretisation::Exponential;
  double barrier_threshold = 1e-6;  ///< g_1 or g_2 at or below this is a barrier fault
  // Beyond the paper; the defaults are the paper's law. docs/control.md says why each exists.
  VelocityStep velocity_step = VelocityStep::Tangent;
  bool clip_at_torque_limits = false;    ///< clip tau at +-torque_limits_nm inside the law
  std::vector<double> torque_limits_nm;  ///< per joint; set from the robot model by the loader
  AntiWindup anti_windup = AntiWindup::None;
  /// > 0: the velocity alpha_1 asks for is capped at this fraction of c_2; 0 = the paper.
  double velocity_demand_limit = 0.0;
  /// > 0: that velocity changes by at most this much a second [rad/s^2]; 0 = the paper.
  double velocity_demand_rate_rad_s2 = 0.0;
  /// Adds the robot file's friction Bv v + Bc tanh(v / v_s) to the model's C dq + G, with v
  /// the velocity `friction_velocity` names.
  bool friction_compensation = false;
  FrictionVelocity friction_velocity = FrictionVelocity::Reference;
  std::vector<JointFriction> friction;  ///< per joint; set from the robot model by the loader
  double friction_smoothing_velocity_rad_s = 0.01;
};

/// Per-joint intermediate quantities of the last step, for telemetry and tests.
struct PpcJointDiagnostics {
  double error = 0, error_bound = 0;
  double g1 = 0, g2 = 0, omega1 = 0, omega2 = 0, beta1 = 0, beta2 = 0;
  double psi2 = 0, z1 = 0, z2 = 0, alpha1 = 0, alphadot1 = 0;
  double velocity_demand = 0;  ///< psi_2^-1(alpha_1) [rad/s], the velocity alpha_1 stands for
  bool torque_clipped = false;
  bool velocity_demand_limited = false;
  bool velocity_demand_slewed = false;
};

class AdaptivePpcController final : public JointController {
 public:
  /// `nominal` is the model the law believes in (M, C dq, G of (2)); it must outlive this.
  AdaptivePpcController(PpcParameters parameters, RigidBodyDynamics& nominal);

  void reset(const JointState& initial) noexcept override;
  StepResult step(double t_s, const JointState& state, const ReferenceSample& reference,
                  JointVector& torque) noexcept override;
  /// From another adaptive PPC law of the same size: d_hat, the previous torque and alpha_1
  /// and the alphadot filter; from any other law, nothing.
  void continue_from(const JointController& previous) noexcept override;
  void use_envelope_start(const PerformanceSpec& run) noexcept override;
  /// The next alphadot_1 prediction uses `torque` as tau[k-1].
  void torque_applied(const JointVector& torque) noexcept override { previous_torque_ = torque; }
  [[nodiscard]] const JointVector& lumped_uncertainty_estimate() const noexcept override { return d_hat_; }
  [[nodiscard]] const PpcJointDiagnostics& diagnostics(int joint) const noexcept {
    return diagnostics_[static_cast<std::size_t>(joint)];
  }
  [[nodiscard]] const PpcParameters& parameters() const noexcept { return parameters_; }

 private:
  StepResult transform_joint(int i, double t_s, const JointState& state, const ReferenceSample& reference) noexcept;
  StepResult predict_alphadot() noexcept;
  bool cap_velocity_demand(int i, double& demand) const noexcept;
  bool slew_velocity_demand(int i, double t_s, double velocity, double& demand, double& rate) noexcept;
  void update_adaptive_law() noexcept;
  void clip_torque(JointVector& torque) noexcept;

  PpcParameters parameters_;
  RigidBodyDynamics& nominal_;
  int n_;
  JointVector d_hat_, previous_torque_, previous_alpha1_, filtered_alphadot_, previous_demand_;
  JointVector alphadot_without_acceleration_, alpha1_velocity_slope_;
  JointVector command_, coriolis_, gravity_, bias_, acceleration_;
  JointMatrix mass_;
  Eigen::LDLT<JointMatrix> mass_factor_;
  Eigen::LDLT<JointMatrix> clip_factor_;
  std::vector<PpcJointDiagnostics> diagnostics_;
  bool first_step_ = true;
};

}  // namespace qarm::controller
