#include "qarm/controller/ppc_controller.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <limits>

#include "qarm/config/gains_loader.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/controller/ppc_terms.hpp"
#include "qarm/controller/trajectory.hpp"
#include "qarm/sim_backend/plant.hpp"
#include "test_paths.hpp"

namespace qarm::controller {
namespace {

class PpcControllerTest : public ::testing::Test {
 protected:
  PpcControllerTest()
      : model_(config::load_robot_model(test::source_path("config/robots/qarm.yaml"))), dynamics_(model_, {}) {
    params_ = config::load_gains(test::source_path("config/gains/paper_sim.yaml"), 4).ppc;
    params_.control_period_s = 0.002;
    state_.position = Eigen::Vector4d(0.0, 0.3, 0.3, 0.0);
    state_.velocity = Eigen::Vector4d::Zero();
    reference_.position = Eigen::Vector4d::Zero();
    reference_.velocity = Eigen::Vector4d(0.0, 0.2, 0.1, 0.0);
    reference_.acceleration = Eigen::Vector4d::Zero();
  }

  RobotModel model_;
  RigidBodyDynamics dynamics_;
  PpcParameters params_;
  JointState state_;
  ReferenceSample reference_;
  JointVector torque_;
};

TEST_F(PpcControllerTest, FaultsOnNonFiniteStateWithZeroTorque) {
  AdaptivePpcController law(params_, dynamics_);
  state_.velocity[2] = std::numeric_limits<double>::quiet_NaN();
  const StepResult r = law.step(0.0, state_, reference_, torque_);
  EXPECT_FALSE(r.is_ok());
  EXPECT_EQ(r.reason, FaultReason::NonFiniteState);
  ASSERT_EQ(torque_.size(), 4);
  EXPECT_TRUE(torque_.isZero());
}

TEST_F(PpcControllerTest, FaultsOnNonFiniteReference) {
  AdaptivePpcController law(params_, dynamics_);
  reference_.acceleration[1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(law.step(0.0, state_, reference_, torque_).reason, FaultReason::NonFiniteReference);
  EXPECT_TRUE(torque_.isZero());
}

TEST_F(PpcControllerTest, FaultsAtThePositionBarrierNamingTheJoint) {
  AdaptivePpcController law(params_, dynamics_);
  // After T_p the bound is lambda (about 0.03 rad at 1.5 s): an error of 0.3 rad is past it.
  const StepResult r = law.step(1.5, state_, reference_, torque_);
  EXPECT_EQ(r.reason, FaultReason::PositionBarrier);
  EXPECT_EQ(r.joint, 1);
  EXPECT_TRUE(torque_.isZero());
  EXPECT_TRUE(torque_.allFinite());
}

TEST_F(PpcControllerTest, ArbitraryInitialErrorIsInsideTheWidenedEnvelopeAtTheStart) {
  AdaptivePpcController law(params_, dynamics_);
  // h_u lambda0 = 0.6 rad > 0.3 rad: the start is legal though |e(0)| > lambda0 (Lemma 3).
  EXPECT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  EXPECT_TRUE(torque_.allFinite());
  EXPECT_FALSE(torque_.isZero());
}

TEST_F(PpcControllerTest, FaultsAtTheVelocityBarrier) {
  AdaptivePpcController law(params_, dynamics_);
  state_.position = Eigen::Vector4d::Zero();
  state_.velocity[2] = 1.5 * 2.5;  // h_2 c_2
  const StepResult r = law.step(0.0, state_, reference_, torque_);
  EXPECT_EQ(r.reason, FaultReason::VelocityBarrier);
  EXPECT_EQ(r.joint, 2);
}

TEST_F(PpcControllerTest, UnconstrainedJointAcceptsAnyVelocity) {
  AdaptivePpcController law(params_, dynamics_);
  ASSERT_TRUE(std::isinf(params_.performance.joints[0].velocity_bound_rad_s));
  state_.position = Eigen::Vector4d::Zero();
  state_.velocity[0] = 50.0;
  EXPECT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  EXPECT_EQ(law.diagnostics(0).g2, 1.0);
  EXPECT_EQ(law.diagnostics(0).omega2, 1.0);
}

TEST_F(PpcControllerTest, TorqueIsEquationTwentyFive) {
  params_.alphadot = AlphaDotMethod::BackwardDifference;
  AdaptivePpcController law(params_, dynamics_);
  // A first step sets d_hat; the second uses it and a non-zero backward difference.
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  const JointVector d_hat = law.lumped_uncertainty_estimate();
  state_.velocity = Eigen::Vector4d(0.01, 0.2, -0.1, 0.0);
  ASSERT_TRUE(law.step(0.002, state_, reference_, torque_).is_ok());

  JointMatrix m;
  JointVector c, g;
  ASSERT_TRUE(dynamics_.mass_matrix(state_.position, m));
  ASSERT_TRUE(dynamics_.coriolis_torques(state_.position, state_.velocity, c));
  ASSERT_TRUE(dynamics_.gravity_torques(state_.position, g));
  const JointVector f = m.inverse() * (-c - g);  // (2)
  JointVector omega2_inv_alpha(4), omega2_inv_k2z2(4), omega2_inv_coupling(4);
  for (int i = 0; i < 4; ++i) {
    const auto& d = law.diagnostics(i);
    omega2_inv_alpha[i] = (d.alphadot1 - d.beta2) / d.omega2;
    omega2_inv_k2z2[i] = params_.gains[static_cast<std::size_t>(i)].k2 * d.z2 / d.omega2;
    omega2_inv_coupling[i] = d.g2 * d.omega1 * d.z1 / d.omega2;
  }
  const JointVector expected = -m * (f + d_hat) + m * omega2_inv_alpha - m * omega2_inv_k2z2 + m * omega2_inv_coupling;
  EXPECT_LT((torque_ - expected).cwiseAbs().maxCoeff(), 1e-9 * (1 + expected.cwiseAbs().maxCoeff()));
}

TEST_F(PpcControllerTest, BackwardDifferenceIsTheChangeOfAlphaOneOverThePeriod) {
  params_.alphadot = AlphaDotMethod::BackwardDifference;
  AdaptivePpcController law(params_, dynamics_);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  EXPECT_EQ(law.diagnostics(1).alphadot1, 0.0);  // no previous sample yet
  const double alpha_before = law.diagnostics(1).alpha1;
  state_.velocity[1] = 0.05;
  ASSERT_TRUE(law.step(0.002, state_, reference_, torque_).is_ok());
  EXPECT_NEAR(law.diagnostics(1).alphadot1, (law.diagnostics(1).alpha1 - alpha_before) / 0.002, 1e-9);
}

TEST_F(PpcControllerTest, AdaptiveLawDiscretisationsFollowTheirFormulas) {
  for (const auto method : {AdaptiveDiscretisation::ExplicitEuler, AdaptiveDiscretisation::ImplicitEuler,
                            AdaptiveDiscretisation::Exponential}) {
    params_.adaptive = method;
    AdaptivePpcController law(params_, dynamics_);
    ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
    const auto& d = law.diagnostics(2);
    const double kd = 5000.0, bd = 2.0, T = 0.002;
    const double drive = kd * d.omega2 * d.z2;
    const double expected = method == AdaptiveDiscretisation::ExplicitEuler   ? T * drive
                            : method == AdaptiveDiscretisation::ImplicitEuler ? T * drive / (1 + T * bd)
                                                                              : (1 - std::exp(-bd * T)) / bd * drive;
    EXPECT_NEAR(law.lumped_uncertainty_estimate()[2], expected, 1e-12 * std::abs(expected)) << to_string(method);
    EXPECT_NE(expected, 0.0);
  }
}

// (24) away from rest: a second step, from a non-zero d_hat, at a velocity where omega_2 is
// far from 1, against omega_2 as the slope of psi_2 (10) taken numerically. A law without
// omega_2 in the drive, or with B_d scaled, fails here.
TEST_F(PpcControllerTest, AdaptiveLawIncrementIsEquationTwentyFourAwayFromRest) {
  for (const auto method : {AdaptiveDiscretisation::ExplicitEuler, AdaptiveDiscretisation::ImplicitEuler,
                            AdaptiveDiscretisation::Exponential}) {
    params_.adaptive = method;
    AdaptivePpcController law(params_, dynamics_);
    state_.velocity = Eigen::Vector4d::Zero();
    ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
    const double before = law.lumped_uncertainty_estimate()[2];
    state_.velocity = Eigen::Vector4d(0.0, 0.4, -2.4, 0.0);  // Q3 at 0.64 of h_2 c_2 = 3.75 rad/s
    ASSERT_TRUE(law.step(0.002, state_, reference_, torque_).is_ok());
    const auto& d = law.diagnostics(2);
    const double h2 = params_.gains[2].h2, c2 = params_.performance.joints[2].velocity_bound_rad_s;
    const double x2 = state_.velocity[2], eps = 1e-6;
    const double omega2 =
        (velocity_terms<double>(x2 + eps, h2, c2).psi2 - velocity_terms<double>(x2 - eps, h2, c2).psi2) / (2 * eps);
    ASSERT_GT(omega2, 1.5);  // the drive's omega_2 matters at this state
    ASSERT_GT(std::abs(before), 1.0);
    const double kd = params_.gains[2].kd, bd = params_.gains[2].bd, T = 0.002;
    const double drive = kd * omega2 * d.z2;
    const double expected = method == AdaptiveDiscretisation::ExplicitEuler ? before + T * (drive - bd * before)
                            : method == AdaptiveDiscretisation::ImplicitEuler
                                ? (before + T * drive) / (1 + T * bd)
                                : std::exp(-bd * T) * before + (1 - std::exp(-bd * T)) / bd * drive;
    // The B_d term moves the result by T B_d |d_hat| ~ 4e-3 |d_hat|; the tolerance is far below it.
    EXPECT_NEAR(law.lumped_uncertainty_estimate()[2], expected, 1e-6 * (std::abs(expected) + std::abs(before)))
        << to_string(method);
  }
}

TEST_F(PpcControllerTest, ResetClearsTheEstimate) {
  AdaptivePpcController law(params_, dynamics_);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  EXPECT_FALSE(law.lumped_uncertainty_estimate().isZero());
  law.reset(state_);
  EXPECT_TRUE(law.lumped_uncertainty_estimate().isZero());
}

// With the plant equal to the model and no uncertainty to learn (K_d small, so d_hat ~ 0),
// the consistent prediction is the true time derivative of alpha_1 along the motion.
TEST_F(PpcControllerTest, ConsistentPredictionIsTheDerivativeAlongTheTrajectory) {
  params_.alphadot = AlphaDotMethod::ConsistentPrediction;
  params_.control_period_s = 1e-4;
  for (auto& g : params_.gains) g.kd = 1e-6;
  AdaptivePpcController law(params_, dynamics_);
  sim::PlantOptions options;
  options.substeps = 1;
  JointState initial{Eigen::Vector4d(0.0, 0.1, 0.1, 0.0), Eigen::Vector4d::Zero()};
  sim::SimulatedPlant plant(model_, options, initial);
  std::vector<JointTrajectory> traj(4);
  traj[1].kind = TrajectoryKind::Sinusoid;
  traj[1].amplitude_rad = 0.5;
  traj[1].period_s = 7.5;
  traj[2] = traj[1];
  traj[2].period_s = 15.0;
  std::vector<double> alpha, alphadot;
  JointState measured;
  ReferenceSample ref;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * 1e-4;
    plant.measure(measured);
    evaluate_trajectory(traj, t, ref);
    ASSERT_TRUE(law.step(t, measured, ref, torque_).is_ok()) << t;
    alpha.push_back(law.diagnostics(2).alpha1);
    alphadot.push_back(law.diagnostics(2).alphadot1);
    ASSERT_TRUE(plant.advance(torque_, 1e-4));
  }
  double worst = 0.0, scale = 0.0;
  for (std::size_t k = 1; k + 1 < alpha.size(); ++k) {
    const double numeric = (alpha[k + 1] - alpha[k - 1]) / 2e-4;
    worst = std::max(worst, std::abs(numeric - alphadot[k]));
    scale = std::max(scale, std::abs(numeric));
  }
  EXPECT_GT(scale, 0.1);  // alpha_1 really moves
  EXPECT_LT(worst, 0.02 * scale) << "worst " << worst << " of " << scale;
}

// The consistent prediction solves alphadot_1 = a_0 + a_1 xdot_2 with xdot_2 the acceleration
// (25) commands: checked against a_0 (alpha_1's rate with x_2 held) and a_1 = d alpha_1 / d x_2
// taken by central differences of the law's own alpha_1, at a velocity where a_1 is large. A
// sign error in the solution's denominator omega_2 - a_1 fails here.
TEST_F(PpcControllerTest, ConsistentPredictionIsTheFixedPointOfTheCommandedAcceleration) {
  params_.alphadot = AlphaDotMethod::ConsistentPrediction;
  state_.position = Eigen::Vector4d(0.0, 0.25, 0.2, 0.0);
  state_.velocity = Eigen::Vector4d(0.0, -1.8, 2.6, 0.0);
  const double t = 0.3, eps = 1e-6;
  auto alpha1_at = [&](double time, double dx2_q3) {
    AdaptivePpcController fresh(params_, dynamics_);
    JointState s = state_;
    s.position += (time - t) * state_.velocity;  // the joints move on at x_2 ...
    s.velocity[2] += dx2_q3;                     // ... unless x_2 itself is perturbed
    ReferenceSample r = reference_;
    r.position += (time - t) * reference_.velocity;  // a constant-velocity reference
    JointVector tau;
    EXPECT_TRUE(fresh.step(time, s, r, tau).is_ok());
    return fresh.diagnostics(2).alpha1;
  };
  const double a0 = (alpha1_at(t + eps, 0.0) - alpha1_at(t - eps, 0.0)) / (2 * eps);
  const double a1 = (alpha1_at(t, eps) - alpha1_at(t, -eps)) / (2 * eps);

  AdaptivePpcController law(params_, dynamics_);
  ASSERT_TRUE(law.step(t, state_, reference_, torque_).is_ok());
  const auto& d = law.diagnostics(2);
  ASSERT_GT(std::abs(a1), 0.1 * d.omega2);  // the prediction's slope term matters here
  const double xdot2 =
      commanded_acceleration(d.alphadot1, d.beta2, params_.gains[2].k2, d.z2, d.g2, d.omega1, d.z1, d.omega2);
  const double consistent = a0 + a1 * xdot2;
  EXPECT_NEAR(d.alphadot1, consistent, 1e-4 * (std::abs(consistent) + std::abs(a1 * xdot2)))
      << "a0 " << a0 << " a1 " << a1 << " xdot2 " << xdot2;
}

// d_hat learns a constant disturbance: the plant is the law's model plus an acceleration d on
// Q3 alone, so the true lumped uncertainty of (2) is d e_3. At rest, (24)'s stationary point
// is d_hat = K_d omega_2 z_2 / B_d, and the z_2 that d - d_hat leaves is small for
// K_d / (K_2 B_d) ~ 119: d_hat settles within about 1/120 of d. A B_d five times too large
// would leave it 4% short; no adaptation, 100%.
TEST_F(PpcControllerTest, EstimateConvergesToAConstantDisturbance) {
  AdaptivePpcController law(params_, dynamics_);
  sim::PlantOptions options;
  options.substeps = 2;
  const JointState initial{Eigen::Vector4d(0.0, 0.3, -0.2, 0.0), Eigen::Vector4d::Zero()};
  sim::SimulatedPlant plant(model_, options, initial);
  ReferenceSample hold;
  hold.position = initial.position;
  hold.velocity = Eigen::Vector4d::Zero();
  hold.acceleration = Eigen::Vector4d::Zero();
  const double disturbance = 3.0;  // rad/s^2 on Q3
  JointMatrix m;
  JointState measured;
  JointVector applied;
  for (int k = 0; k < 2500; ++k) {  // 5 s at 500 Hz
    measured = plant.true_state();
    ASSERT_TRUE(law.step(k * 0.002, measured, hold, torque_).is_ok()) << k;
    ASSERT_TRUE(dynamics_.mass_matrix(measured.position, m));
    applied = torque_ + m.col(2) * disturbance;  // M (d e_3): qdd gains exactly d on Q3
    ASSERT_TRUE(plant.advance(applied, 0.002));
  }
  const JointVector& d_hat = law.lumped_uncertainty_estimate();
  EXPECT_NEAR(d_hat[2], disturbance, 0.015 * disturbance);
  EXPECT_LT(std::abs(d_hat[1]), 0.01 * disturbance);  // and nothing where there is none
}

}  // namespace
}  // namespace qarm::controller
