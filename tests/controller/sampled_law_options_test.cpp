// The changes beyond the paper for a sampled 500 Hz loop: secant velocity step, velocity
// demand cap, coupling-aware torque clipping with anti-windup, friction compensation.

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <random>

#include "qarm/config/gains_loader.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/ppc_terms.hpp"
#include "randomizer.hpp"
#include "test_paths.hpp"

namespace qarm::controller {
namespace {

TEST(InverseVelocityTransform, UndoesPsiTwoAndStaysInsideTheBarrier) {
  test::Randomizer random(5, 2000);
  for (long k = 0; k < random.count(); ++k) {
    const double x2 = random.uniform(-0.999, 0.999) * 1.5 * 2.5;
    const double psi2 = velocity_terms<double>(x2, 1.5, 2.5).psi2;
    EXPECT_NEAR(inverse_velocity_transform(psi2, 1.5, 2.5), x2, 1e-9 * (1 + std::abs(x2))) << psi2;
  }
  for (double psi : {1e3, -1e3, 1e8, -1e8}) {
    const double x2 = inverse_velocity_transform(psi, 1.0, 2.5);
    EXPECT_LT(std::abs(x2), 2.5) << psi;
    EXPECT_GT(std::abs(x2), 2.0) << psi;
  }
  EXPECT_EQ(inverse_velocity_transform(7.0, 1.0, std::numeric_limits<double>::infinity()), 7.0);
}

class SampledLawTest : public ::testing::Test {
 protected:
  SampledLawTest()
      : model_(config::load_robot_model(test::source_path("config/robots/qarm.yaml"))), dynamics_(model_, {}) {
    config::ControllerConfig c = config::load_gains(test::source_path("config/gains/paper_sim.yaml"), 4);
    config::attach_robot_data(c, model_);
    params_ = c.ppc;
    params_.control_period_s = 0.002;
    state_.position = Eigen::Vector4d(0.0, 0.3, 0.3, 0.0);
    state_.velocity = Eigen::Vector4d(0.0, 0.5, -0.2, 0.0);
    reference_.position = Eigen::Vector4d::Zero();
    reference_.velocity = Eigen::Vector4d(0.0, 0.2, 0.1, 0.0);
    reference_.acceleration = Eigen::Vector4d::Zero();
  }

  /// Q2 and Q3 at rest `offset` rad from a reference standing still at 0, with the demand capped
  /// at `cap` c_2 and slewed at `rate` rad/s^2.
  void at_rest_towards_a_still_reference(double offset, double cap, double rate) {
    reference_.velocity.setZero();
    state_.position = Eigen::Vector4d(0.0, offset, offset, 0.0);
    state_.velocity.setZero();
    params_.velocity_demand_limit = cap;
    params_.velocity_demand_rate_rad_s2 = rate;
  }

  // The torque of one step of a new law with params_ from state_ towards reference_.
  JointVector first_torque() {
    AdaptivePpcController law(params_, dynamics_);
    EXPECT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
    return torque_;
  }

  // The acceleration the law commands, read back from its torque through the model.
  JointVector commanded_acceleration(const JointVector& torque) {
    JointMatrix m;
    JointVector c, g;
    EXPECT_TRUE(dynamics_.mass_matrix(state_.position, m));
    EXPECT_TRUE(dynamics_.coriolis_torques(state_.position, state_.velocity, c));
    EXPECT_TRUE(dynamics_.gravity_torques(state_.position, g));
    return m.inverse() * (torque - c - g);
  }

  RobotModel model_;
  RigidBodyDynamics dynamics_;
  PpcParameters params_;
  JointState state_;
  ReferenceSample reference_;
  JointVector torque_;
};

TEST_F(SampledLawTest, SecantStepAimsPsiTwoOnePeriodAhead) {
  params_.velocity_step = VelocityStep::Secant;
  AdaptivePpcController law(params_, dynamics_);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  const JointVector a = commanded_acceleration(torque_);  // d_hat = 0 on the first step
  for (int i : {1, 2}) {
    const auto& d = law.diagnostics(i);
    // The tangent law's psi_2 rate r = omega_2 * (its acceleration); the secant's next x_2 has
    // psi_2 = psi_2 + T r.
    const double r =
        d.alphadot1 - d.beta2 - params_.gains[static_cast<std::size_t>(i)].k2 * d.z2 + d.g2 * d.omega1 * d.z1;
    const double x2_next = state_.velocity[i] + 0.002 * a[i];
    EXPECT_NEAR(velocity_terms<double>(x2_next, 1.5, 2.5).psi2, d.psi2 + 0.002 * r, 1e-6) << i;
  }
}

TEST_F(SampledLawTest, VelocityDemandIsCappedAtAFractionOfTheBound) {
  params_.velocity_demand_limit = 0.6;
  for (auto& g : params_.gains) g.k1 = 60.0;  // stiff enough that the errors ask for speed
  AdaptivePpcController law(params_, dynamics_);
  state_.position = Eigen::Vector4d(0.0, -0.5, 0.5, 0.0);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  for (int i : {1, 2}) {
    const auto& d = law.diagnostics(i);
    EXPECT_TRUE(d.velocity_demand_limited) << i;
    EXPECT_NEAR(std::abs(inverse_velocity_transform(d.alpha1, 1.5, 2.5)), 0.6 * 2.5, 1e-9) << i;
  }
  EXPECT_FALSE(law.diagnostics(0).velocity_demand_limited);  // c2 = inf: nothing to cap
}

TEST_F(SampledLawTest, ClippingHoldsTheWorstJointAndKeepsTheOthersOnTheirCommands) {
  // The unclipped law, then the clipped one on the same state: every joint left free gets the
  // acceleration the unclipped law commanded for it.
  AdaptivePpcController free_law(params_, dynamics_);
  ASSERT_TRUE(free_law.step(0.0, state_, reference_, torque_).is_ok());
  const JointVector wanted = commanded_acceleration(torque_);
  const JointVector unclipped = torque_;
  params_.torque_limits_nm = {10.6, 0.5 * std::abs(unclipped[1]), 10.6, 4.1};
  params_.clip_at_torque_limits = true;
  AdaptivePpcController law(params_, dynamics_);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  EXPECT_TRUE(law.diagnostics(1).torque_clipped);
  EXPECT_DOUBLE_EQ(std::abs(torque_[1]), params_.torque_limits_nm[1]);
  const JointVector got = commanded_acceleration(torque_);
  for (int i : {0, 2, 3}) {
    EXPECT_FALSE(law.diagnostics(i).torque_clipped) << i;
    EXPECT_NEAR(got[i], wanted[i], 1e-6 * (1 + std::abs(wanted[i]))) << i;
  }
}

TEST_F(SampledLawTest, AntiWindupHoldsTheEstimateOfAClippedJoint) {
  params_.clip_at_torque_limits = true;
  params_.torque_limits_nm = {10.6, 1e-3, 10.6, 4.1};
  params_.anti_windup = AntiWindup::ConditionalIntegration;
  AdaptivePpcController law(params_, dynamics_);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  ASSERT_TRUE(law.diagnostics(1).torque_clipped);
  EXPECT_EQ(law.lumped_uncertainty_estimate()[1], 0.0);
  EXPECT_NE(law.lumped_uncertainty_estimate()[2], 0.0);  // the free joint still adapts
}

TEST_F(SampledLawTest, FrictionCompensationAddsTheModelFrictionAtTheReferenceVelocity) {
  const JointVector without = first_torque();
  params_.friction_compensation = true;
  torque_ = first_torque();
  for (int i = 0; i < 4; ++i) {
    const auto& f = model_.friction[static_cast<std::size_t>(i)];
    const double v = reference_.velocity[i];
    EXPECT_NEAR(torque_[i] - without[i], f.viscous_nm_s_per_rad * v + f.coulomb_nm * std::tanh(v / 0.01), 1e-9) << i;
  }
}

// A reference at rest with the arm away from it: at the reference velocity there is nothing to
// compensate, at the demanded velocity the friction the joint will meet as it closes the error.
TEST_F(SampledLawTest, FrictionAtTheDemandedVelocityPushesTheWayTheLawDrives) {
  reference_.velocity.setZero();
  state_.position = Eigen::Vector4d(0.0, 0.4, 0.4, 0.0);
  state_.velocity.setZero();
  params_.velocity_demand_limit = 0.1;  // the demand on Q2 and Q3 is capped: exactly -0.1 c_2
  const JointVector without = first_torque();
  params_.friction_compensation = true;
  EXPECT_NEAR((first_torque() - without).norm(), 0.0, 1e-12) << "xdot_d = 0: no friction at the reference velocity";
  params_.friction_velocity = FrictionVelocity::Demand;
  AdaptivePpcController at_demand(params_, dynamics_);
  ASSERT_TRUE(at_demand.step(0.0, state_, reference_, torque_).is_ok());
  for (int i : {1, 2}) {
    ASSERT_TRUE(at_demand.diagnostics(i).velocity_demand_limited) << i;
    const double c2 = params_.performance.joints[static_cast<std::size_t>(i)].velocity_bound_rad_s;
    const double v = std::copysign(0.1 * c2, reference_.position[i] - state_.position[i]);
    const auto& f = model_.friction[static_cast<std::size_t>(i)];
    EXPECT_NEAR(torque_[i] - without[i], f.viscous_nm_s_per_rad * v + f.coulomb_nm * std::tanh(v / 0.01), 1e-9) << i;
    EXPECT_LT(torque_[i] - without[i], -0.5 * f.coulomb_nm) << i;  // e < 0: the push is negative
  }
  for (int i : {0, 3}) {  // no error, no velocity: no demand, nothing added
    EXPECT_NEAR(torque_[i] - without[i], 0.0, 1e-9) << i;
  }
}

// From rest, a capped demand of -0.1 c_2 = -0.25 rad/s reached at 5 rad/s^2: 0.01 rad/s a period
// for 24 periods, each with alphadot_1 = Omega_2 (-5); then the cap, unslewed, with no derivative.
TEST_F(SampledLawTest, TheVelocityDemandMovesAtItsSlewRateAndAlphadotFollows) {
  at_rest_towards_a_still_reference(0.4, 0.1, 5.0);
  AdaptivePpcController law(params_, dynamics_);
  for (int k = 1; k <= 30; ++k) {
    ASSERT_TRUE(law.step(0.002 * (k - 1), state_, reference_, torque_).is_ok()) << k;
    for (int i : {1, 2}) {
      const auto& d = law.diagnostics(i);
      const double c2 = params_.performance.joints[static_cast<std::size_t>(i)].velocity_bound_rad_s;
      const double h2 = params_.gains[static_cast<std::size_t>(i)].h2;
      const double expected = -std::min(0.01 * k, 0.1 * c2);
      ASSERT_NEAR(d.velocity_demand, expected, 1e-12) << "joint " << i << ", period " << k;
      EXPECT_NEAR(d.alpha1, velocity_terms<double>(expected, h2, c2).psi2, 1e-9) << i << " " << k;
      if (k < 25) {  // the 25th step lands on the cap within one step: not slewed
        EXPECT_TRUE(d.velocity_demand_slewed) << i << " " << k;
        EXPECT_NEAR(d.alphadot1, -5.0 * velocity_terms<double>(expected, h2, c2).omega2, 1e-9) << i << " " << k;
      } else {
        EXPECT_FALSE(d.velocity_demand_slewed) << i << " " << k;
        EXPECT_TRUE(d.velocity_demand_limited) << i << " " << k;
        EXPECT_EQ(d.alphadot1, 0.0) << i << " " << k;
      }
    }
  }
  // Without a rate the demand is the cap from the first period: the paper's law with the cap.
  params_.velocity_demand_rate_rad_s2 = 0.0;
  AdaptivePpcController unslewed(params_, dynamics_);
  ASSERT_TRUE(unslewed.step(0.0, state_, reference_, torque_).is_ok());
  EXPECT_NEAR(unslewed.diagnostics(1).velocity_demand, -0.1 * params_.performance.joints[1].velocity_bound_rad_s,
              1e-12);
  EXPECT_FALSE(unslewed.diagnostics(1).velocity_demand_slewed);
}

// A planned start's acceleration room takes the slew rate's place until T_p: Q2's demand moves
// at 2 rad/s^2 (its room) and Q3's at the law's 5 (its room is wider); from T_p Q2's at 5 too.
// 1 cm of error asks for about 0.1 rad/s, more than either reaches in the periods checked.
TEST_F(SampledLawTest, UntilTpTheDemandMovesNoFasterThanTheStartsRoom) {
  at_rest_towards_a_still_reference(0.01, 0.5, 5.0);
  params_.performance.preset_time_s = 0.02;  // 10 periods
  params_.performance.joints[1].start_acceleration_rad_s2 = 2.0;
  params_.performance.joints[2].start_acceleration_rad_s2 = 8.0;
  AdaptivePpcController law(params_, dynamics_);
  double previous[4] = {0.0, 0.0, 0.0, 0.0};
  for (int k = 1; k <= 14; ++k) {
    const double t = 0.002 * (k - 1);
    ASSERT_TRUE(law.step(t, state_, reference_, torque_).is_ok()) << k;
    for (int i : {1, 2}) {
      if (i == 2 && k > 8) continue;  // Q3's demand nears what it asks for
      const double demand = law.diagnostics(i).velocity_demand;
      const double rate = t < 0.02 - 1e-12 && i == 1 ? 2.0 : 5.0;
      EXPECT_NEAR(std::abs(demand - previous[i]) / 0.002, rate, 1e-9) << "joint " << i << ", period " << k;
      previous[i] = demand;
    }
  }
}

TEST_F(SampledLawTest, DefaultsAreThePapersLaw) {
  const PpcParameters defaults;
  EXPECT_EQ(defaults.velocity_step, VelocityStep::Tangent);
  EXPECT_EQ(defaults.velocity_demand_limit, 0.0);
  EXPECT_FALSE(defaults.clip_at_torque_limits);
  EXPECT_EQ(defaults.anti_windup, AntiWindup::None);
  EXPECT_FALSE(defaults.friction_compensation);
  EXPECT_EQ(defaults.friction_velocity, FrictionVelocity::Reference);
  EXPECT_EQ(defaults.velocity_demand_rate_rad_s2, 0.0);
  EXPECT_EQ(params_.velocity_step, VelocityStep::Tangent);  // paper_sim.yaml sets none of them
  EXPECT_FALSE(params_.clip_at_torque_limits);
}

TEST_F(SampledLawTest, ClippingWithoutLimitsIsRefusedAtConstruction) {
  params_.clip_at_torque_limits = true;
  params_.torque_limits_nm.clear();
  EXPECT_THROW(AdaptivePpcController(params_, dynamics_), std::invalid_argument);
}

}  // namespace
}  // namespace qarm::controller
