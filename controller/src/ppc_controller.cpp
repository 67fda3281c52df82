#include "qarm/controller/ppc_controller.hpp"

#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "dual_number.hpp"
#include "qarm/controller/ppc_terms.hpp"

namespace qarm::controller {
namespace {

bool all_finite(const JointVector& v) noexcept { return v.allFinite(); }

}  // namespace

double PerformanceSpec::error_bound(int joint, double t_s) const noexcept {
  const JointPerformance& p = joints[static_cast<std::size_t>(joint)];
  return position_shape_parameter(p.h_u, t_s, preset_time_s).value * performance_envelope(p.envelope, t_s).value;
}

double PerformanceSpec::envelope(int joint, double t_s) const noexcept {
  return performance_envelope(joints[static_cast<std::size_t>(joint)].envelope, t_s).value;
}

void PerformanceSpec::take_envelope_start(const PerformanceSpec& run) noexcept {
  preset_time_s = run.preset_time_s;
  for (std::size_t i = 0; i < joints.size() && i < run.joints.size(); ++i) {
    joints[i].h_u = run.joints[i].h_u;
    joints[i].start_acceleration_rad_s2 = run.joints[i].start_acceleration_rad_s2;
  }
}

void AdaptivePpcController::use_envelope_start(const PerformanceSpec& run) noexcept {
  parameters_.performance.take_envelope_start(run);
}

AdaptivePpcController::AdaptivePpcController(PpcParameters parameters, RigidBodyDynamics& nominal)
    : parameters_(std::move(parameters)),
      nominal_(nominal),
      n_(nominal.joint_count()),
      mass_factor_(n_),
      clip_factor_(n_),
      diagnostics_(static_cast<std::size_t>(n_)) {
  for (JointVector* v : {&d_hat_, &previous_torque_, &previous_alpha1_, &filtered_alphadot_, &previous_demand_,
                         &alphadot_without_acceleration_, &alpha1_velocity_slope_, &command_, &coriolis_, &gravity_,
                         &bias_, &acceleration_}) {
    v->setZero(n_);
  }
  mass_.setZero(n_, n_);
  if (parameters_.clip_at_torque_limits && parameters_.torque_limits_nm.size() != static_cast<std::size_t>(n_)) {
    throw std::invalid_argument("clipping at torque limits needs one limit per joint");
  }
  if (parameters_.friction_compensation && parameters_.friction.size() != static_cast<std::size_t>(n_)) {
    throw std::invalid_argument("friction compensation needs one friction model per joint");
  }
}

void AdaptivePpcController::reset(const JointState& /*initial*/) noexcept {
  d_hat_.setZero(n_);
  previous_torque_.setZero(n_);
  previous_alpha1_.setZero(n_);
  filtered_alphadot_.setZero(n_);
  previous_demand_.setZero(n_);
  first_step_ = true;
}

void AdaptivePpcController::continue_from(const JointController& previous) noexcept {
  const auto* other = dynamic_cast<const AdaptivePpcController*>(&previous);
  if (other == nullptr || other->n_ != n_) return;
  d_hat_ = other->d_hat_;
  previous_torque_ = other->previous_torque_;
  previous_alpha1_ = other->previous_alpha1_;
  filtered_alphadot_ = other->filtered_alphadot_;
  previous_demand_ = other->previous_demand_;
  first_step_ = other->first_step_;
}

// (10)-(20) for joint i: fills its diagnostics, and the two parts of alphadot_1 that do not
// depend on the method: the part without xdot_2 and the slope d alpha_1 / d x_2.
StepResult AdaptivePpcController::transform_joint(int i, double t_s, const JointState& state,
                                                  const ReferenceSample& reference) noexcept {
  const auto idx = static_cast<std::size_t>(i);
  const JointPerformance& perf = parameters_.performance.joints[idx];
  const PpcJointGains& gains = parameters_.gains[idx];
  const TimeSample lambda = performance_envelope(perf.envelope, t_s);  // (3)
  const TimeSample h1 = position_shape_parameter(perf.h_u, t_s,        // (12)
                                                 parameters_.performance.preset_time_s);
  const double e = reference.position[i] - state.position[i];
  const double x2 = state.velocity[i];

  // Every argument of alpha_1 carries its time derivative, except x_2, whose derivative is
  // what the alphadot method decides; seeding it with 0 gives the rest of alphadot_1.
  const PositionTerms<Dual> p =
      position_terms<Dual>(Dual(e, reference.velocity[i] - x2), Dual(h1.value, h1.first), Dual(h1.first, h1.second),
                           Dual(lambda.value, lambda.first), Dual(lambda.first, lambda.second),
                           Dual(reference.velocity[i], reference.acceleration[i]));
  const VelocityTerms<Dual> v = velocity_terms<Dual>(Dual(x2, 0.0), gains.h2, perf.velocity_bound_rad_s);

  PpcJointDiagnostics& d = diagnostics_[idx];
  d.error = e;
  d.error_bound = h1.value * lambda.value;
  d.g1 = p.g1.value;
  d.g2 = v.g2.value;
  if (!(d.g1 > parameters_.barrier_threshold)) return StepResult::fault(FaultReason::PositionBarrier, i);
  if (!(d.g2 > parameters_.barrier_threshold)) return StepResult::fault(FaultReason::VelocityBarrier, i);

  Dual alpha1 = virtual_control(p, v, gains.k1);  // (20)
  // d alpha_1 / d x_2: alpha_1 depends on x_2 only through g_2 in (Omega_1 G_2)^-1.
  const VelocityTerms<Dual> dv = velocity_terms<Dual>(Dual(x2, 1.0), gains.h2, perf.velocity_bound_rad_s);
  const PositionTerms<Dual> frozen{Dual(p.g1.value), Dual(p.gp1.value), Dual(p.psi1.value), Dual(p.omega1.value),
                                   Dual(p.beta1.value)};
  double alpha1_slope = virtual_control(frozen, dv, gains.k1).derivative;

  // The velocity alpha_1 stands for, capped and slewed (beyond the paper); a demand either
  // changed stands for a new alpha_1 with the demand's own rate and no slope in x_2.
  double demand = inverse_velocity_transform(alpha1.value, gains.h2, perf.velocity_bound_rad_s);
  double demand_rate = 0.0;
  d.velocity_demand_limited = cap_velocity_demand(i, demand);
  d.velocity_demand_slewed = slew_velocity_demand(i, t_s, x2, demand, demand_rate);
  if (d.velocity_demand_limited || d.velocity_demand_slewed) {
    const VelocityTerms<double> shaped = velocity_terms<double>(demand, gains.h2, perf.velocity_bound_rad_s);
    alpha1 = Dual(shaped.psi2, demand_rate * shaped.omega2);
    alpha1_slope = 0.0;
  }
  d.velocity_demand = demand;
  d.omega1 = p.omega1.value;
  d.omega2 = v.omega2.value;
  d.beta1 = p.beta1.value;
  d.beta2 = v.beta2.value;
  d.psi2 = v.psi2.value;
  d.z1 = p.psi1.value;  // (18) z_1 = psi_1
  d.alpha1 = alpha1.value;
  d.z2 = v.psi2.value - alpha1.value;  // (18) z_2 = psi_2 - alpha_1
  alphadot_without_acceleration_[i] = alpha1.derivative;
  alpha1_velocity_slope_[i] = alpha1_slope;
  return StepResult::ok();
}

// Beyond the paper: caps the velocity alpha_1 stands for, psi_2^-1(alpha_1), at a fraction of
// c_2, so that the law never asks for more speed than the actuators can take back within a
// period or two. A capped demand is constant: no time derivative, no slope in x_2.
bool AdaptivePpcController::cap_velocity_demand(int i, double& demand) const noexcept {
  const double cap = parameters_.velocity_demand_limit;
  const double c2 = parameters_.performance.joints[static_cast<std::size_t>(i)].velocity_bound_rad_s;
  if (!(cap > 0.0) || !std::isfinite(c2) || std::abs(demand) <= cap * c2) return false;
  demand = std::copysign(cap * c2, demand);
  return true;
}

// Beyond the paper: the velocity alpha_1 stands for changes by at most velocity_demand_rate T a
// period, from the measured velocity at the first step. A start far from its reference, or a cap
// reached, then asks for its speed at a bounded acceleration instead of in one step: behind a
// read delay and a current loop's lag, a step of demand overshoots by the acceleration it
// commands times the lag. Until T_p a planned start's acceleration room takes the rate's place
// where it is lower (or where the law has no rate): the start then accelerates as planned. A
// slewed demand moves at +-rate (`rate`). Records the demand used, slewed or not.
bool AdaptivePpcController::slew_velocity_demand(int i, double t_s, double velocity, double& demand,
                                                 double& rate) noexcept {
  double limit = parameters_.velocity_demand_rate_rad_s2;
  const double start = parameters_.performance.joints[static_cast<std::size_t>(i)].start_acceleration_rad_s2;
  if (start > 0.0 && t_s < parameters_.performance.preset_time_s && (!(limit > 0.0) || start < limit)) limit = start;
  if (first_step_) previous_demand_[i] = velocity;
  const double change = demand - previous_demand_[i];
  const bool slewed = limit > 0.0 && std::abs(change) > limit * parameters_.control_period_s;
  if (slewed) {
    demand = previous_demand_[i] + std::copysign(limit * parameters_.control_period_s, change);
    rate = std::copysign(limit, change);
  }
  previous_demand_[i] = demand;
  return slewed;
}

StepResult AdaptivePpcController::predict_alphadot() noexcept {
  const double period = parameters_.control_period_s;
  switch (parameters_.alphadot) {
    case AlphaDotMethod::BackwardDifference: {
      const double tc = parameters_.alphadot_filter_time_constant_s;
      const double blend = tc > 0.0 ? period / (tc + period) : 1.0;
      for (int i = 0; i < n_; ++i) {
        auto& d = diagnostics_[static_cast<std::size_t>(i)];
        const double raw = first_step_ ? 0.0 : (d.alpha1 - previous_alpha1_[i]) / period;
        filtered_alphadot_[i] += blend * (raw - filtered_alphadot_[i]);
        d.alphadot1 = filtered_alphadot_[i];
      }
      return StepResult::ok();
    }
    case AlphaDotMethod::ModelPrediction: {
      // xdot_2 = M^-1 tau[k-1] + f + d_hat, f = M^-1 (-C dq - G): the torque still applied.
      mass_factor_.compute(mass_);
      if (mass_factor_.info() != Eigen::Success) return StepResult::fault(FaultReason::DynamicsFailure);
      acceleration_ = mass_factor_.solve(previous_torque_ - bias_) + d_hat_;
      for (int i = 0; i < n_; ++i) {
        auto& d = diagnostics_[static_cast<std::size_t>(i)];
        d.alphadot1 = alphadot_without_acceleration_[i] + alpha1_velocity_slope_[i] * acceleration_[i];
      }
      return StepResult::ok();
    }
    case AlphaDotMethod::ConsistentPrediction: {
      // The acceleration (25) commands is Omega_2^-1 (alphadot_1 - beta_2 - K_2 z_2 +
      // G_2 Omega_1 z_1), and alphadot_1 = a_0 + a_1 xdot_2: solve the pair per joint.
      for (int i = 0; i < n_; ++i) {
        auto& d = diagnostics_[static_cast<std::size_t>(i)];
        const double a0 = alphadot_without_acceleration_[i];
        const double a1 = alpha1_velocity_slope_[i];
        const double denominator = d.omega2 - a1;
        if (!(denominator > parameters_.barrier_threshold)) {
          return StepResult::fault(FaultReason::SingularPrediction, i);
        }
        const double k2 = parameters_.gains[static_cast<std::size_t>(i)].k2;
        const double xdot2 = (a0 - d.beta2 - k2 * d.z2 + d.g2 * d.omega1 * d.z1) / denominator;
        d.alphadot1 = a0 + a1 * xdot2;
      }
      return StepResult::ok();
    }
  }
  return StepResult::fault(FaultReason::SingularPrediction);
}

void AdaptivePpcController::update_adaptive_law() noexcept {
  const double period = parameters_.control_period_s;
  for (int i = 0; i < n_; ++i) {
    const PpcJointGains& g = parameters_.gains[static_cast<std::size_t>(i)];
    const PpcJointDiagnostics& d = diagnostics_[static_cast<std::size_t>(i)];
    if (d.torque_clipped && parameters_.anti_windup == AntiWindup::ConditionalIntegration) continue;
    const double drive = g.kd * d.omega2 * d.z2;  // (24) K_d Omega_2 z_2
    switch (parameters_.adaptive) {
      case AdaptiveDiscretisation::ExplicitEuler:
        d_hat_[i] += period * adaptive_law_rate(g.kd, g.bd, d.omega2, d.z2, d_hat_[i]);
        break;
      case AdaptiveDiscretisation::ImplicitEuler:
        d_hat_[i] = (d_hat_[i] + period * drive) / (1.0 + period * g.bd);
        break;
      case AdaptiveDiscretisation::Exponential: {
        const double decay = std::exp(-g.bd * period);
        d_hat_[i] = decay * d_hat_[i] + (1.0 - decay) / g.bd * drive;
        break;
      }
    }
  }
}

// Beyond the paper. Clipping one joint's torque changes every joint's acceleration through
// M^-1, so a joint at its limit would drag the others off their commands. Instead the clipped
// joints are held at their limits and the free joints' torques are solved for so that, in the
// nominal model, the free joints still get exactly their commanded accelerations:
//   M_SS qdd_S = tau_S - h_S - M_SF a_F,   tau_F = M_FF a_F + M_FS qdd_S + h_F,
// one joint a round while a free torque comes out past its limit (at most n rounds).
void AdaptivePpcController::clip_torque(JointVector& torque) noexcept {
  const auto& limits = parameters_.torque_limits_nm;
  std::array<bool, kMaxJoints> clipped{};
  for (int round = 0; round < n_; ++round) {
    // One joint a round, the worst first: a joint past its limit only through another's
    // demand comes back inside once that one is held.
    int worst = -1;
    double worst_ratio = 1.0;
    for (int i = 0; i < n_; ++i) {
      const double ratio = std::abs(torque[i]) / limits[static_cast<std::size_t>(i)];
      if (!clipped[static_cast<std::size_t>(i)] && ratio > worst_ratio) {
        worst = i;
        worst_ratio = ratio;
      }
    }
    if (worst < 0) return;
    clipped[static_cast<std::size_t>(worst)] = true;
    diagnostics_[static_cast<std::size_t>(worst)].torque_clipped = true;
    torque[worst] = std::copysign(limits[static_cast<std::size_t>(worst)], torque[worst]);
    // Free joints F get command_ (their acceleration); clipped joints S get the acceleration
    // their fixed torque produces. Solve the S block for it.
    int s_count = 0;
    std::array<int, kMaxJoints> s_index{};
    for (int i = 0; i < n_; ++i) {
      if (clipped[static_cast<std::size_t>(i)]) s_index[static_cast<std::size_t>(s_count++)] = i;
    }
    if (s_count == n_) return;  // every joint at its limit: nothing left to solve for
    JointMatrix mss(s_count, s_count);
    JointVector rhs(s_count);
    for (int a = 0; a < s_count; ++a) {
      const int ia = s_index[static_cast<std::size_t>(a)];
      rhs[a] = torque[ia] - bias_[ia];
      for (int j = 0; j < n_; ++j) {
        if (!clipped[static_cast<std::size_t>(j)]) rhs[a] -= mass_(ia, j) * command_[j];
      }
      for (int b = 0; b < s_count; ++b) mss(a, b) = mass_(ia, s_index[static_cast<std::size_t>(b)]);
    }
    clip_factor_.compute(mss);
    const JointVector qdd_s = clip_factor_.solve(rhs);
    acceleration_ = command_;
    for (int a = 0; a < s_count; ++a) acceleration_[s_index[static_cast<std::size_t>(a)]] = qdd_s[a];
    for (int i = 0; i < n_; ++i) {
      if (!clipped[static_cast<std::size_t>(i)]) {
        torque[i] = mass_.row(i).dot(acceleration_) + bias_[i];
      }
    }
  }
}

StepResult AdaptivePpcController::step(double t_s, const JointState& state, const ReferenceSample& reference,
                                       JointVector& torque) noexcept {
  torque.setZero(n_);
  if (!all_finite(state.position) || !all_finite(state.velocity)) {
    return StepResult::fault(FaultReason::NonFiniteState);
  }
  if (!all_finite(reference.position) || !all_finite(reference.velocity) || !all_finite(reference.acceleration)) {
    return StepResult::fault(FaultReason::NonFiniteReference);
  }
  for (int i = 0; i < n_; ++i) {
    if (const StepResult r = transform_joint(i, t_s, state, reference); !r.is_ok()) return r;
  }
  if (!nominal_.mass_matrix(state.position, mass_) ||
      !nominal_.coriolis_torques(state.position, state.velocity, coriolis_) ||
      !nominal_.gravity_torques(state.position, gravity_)) {
    return StepResult::fault(FaultReason::DynamicsFailure);
  }
  // h = C dq + G, plus (beyond the paper) the identified friction at the reference velocity or
  // at the velocity alpha_1 asks for (psi_2^-1(alpha_1), inside h_2 c_2, capped and slewed).
  bias_ = coriolis_ + gravity_;
  if (parameters_.friction_compensation) {
    for (int i = 0; i < n_; ++i) {
      const auto idx = static_cast<std::size_t>(i);
      const JointFriction& f = parameters_.friction[idx];
      const double v = parameters_.friction_velocity == FrictionVelocity::Demand ? diagnostics_[idx].velocity_demand
                                                                                 : reference.velocity[i];
      bias_[i] +=
          f.viscous_nm_s_per_rad * v + f.coulomb_nm * std::tanh(v / parameters_.friction_smoothing_velocity_rad_s);
    }
  }
  if (const StepResult r = predict_alphadot(); !r.is_ok()) return r;

  const double period = parameters_.control_period_s;
  for (int i = 0; i < n_; ++i) {
    const auto idx = static_cast<std::size_t>(i);
    const PpcJointDiagnostics& d = diagnostics_[idx];
    const double k2 = parameters_.gains[idx].k2;
    double acceleration = commanded_acceleration(d.alphadot1, d.beta2, k2, d.z2, d.g2, d.omega1, d.z1, d.omega2);
    if (parameters_.velocity_step == VelocityStep::Secant) {
      // omega_2 * acceleration is the rate r of psi_2 that (25) asks for; aim one period ahead.
      const double psi2_next = d.psi2 + period * d.omega2 * acceleration;
      const double x2_next = inverse_velocity_transform(psi2_next, parameters_.gains[idx].h2,
                                                        parameters_.performance.joints[idx].velocity_bound_rad_s);
      acceleration = (x2_next - state.velocity[i]) / period;
    }
    command_[i] = acceleration - d_hat_[i];
  }
  // (25) tau = -M (f + d_hat) + M Omega_2^-1 (alphadot_1 - beta_2 - K_2 z_2 + G_2 Omega_1 z_1)
  //          = C dq + G + M (Omega_2^-1 (...) - d_hat)
  torque.noalias() = mass_ * command_;
  torque += bias_;
  if (!torque.allFinite()) {
    torque.setZero(n_);
    return StepResult::fault(FaultReason::NonFiniteCommand);
  }
  for (auto& d : diagnostics_) d.torque_clipped = false;
  if (parameters_.clip_at_torque_limits) clip_torque(torque);

  update_adaptive_law();
  for (int i = 0; i < n_; ++i) previous_alpha1_[i] = diagnostics_[static_cast<std::size_t>(i)].alpha1;
  previous_torque_ = torque;
  first_step_ = false;
  return StepResult::ok();
}

}  // namespace qarm::controller
