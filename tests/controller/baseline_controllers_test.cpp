#include "qarm/controller/baseline_controllers.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "qarm/config/robot_loader.hpp"
#include "test_paths.hpp"

namespace qarm::controller {
namespace {

class BaselineTest : public ::testing::Test {
 protected:
  BaselineTest()
      : model_(config::load_robot_model(test::source_path("config/robots/qarm.yaml"))), dynamics_(model_, {}) {
    state_.position = Eigen::Vector4d(0.1, 0.3, -0.2, 0.05);
    state_.velocity = Eigen::Vector4d(0.0, 0.4, -0.3, 0.1);
    reference_.position = Eigen::Vector4d(0.0, 0.35, -0.25, 0.0);
    reference_.velocity = Eigen::Vector4d(0.0, 0.2, 0.1, 0.0);
    reference_.acceleration = Eigen::Vector4d(0.0, -0.5, 0.3, 0.0);
    EXPECT_TRUE(dynamics_.gravity_torques(state_.position, gravity_));
  }
  RobotModel model_;
  RigidBodyDynamics dynamics_;
  JointState state_;
  ReferenceSample reference_;
  JointVector torque_, gravity_;
};

TEST_F(BaselineTest, PdWithGravityCompensation) {
  PdGravityController law({{20, 100, 30, 5}, {1, 6, 1.5, 0.1}}, dynamics_);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  const double kp[] = {20, 100, 30, 5}, kd[] = {1, 6, 1.5, 0.1};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(torque_[i],
                kp[i] * (reference_.position[i] - state_.position[i]) +
                    kd[i] * (reference_.velocity[i] - state_.velocity[i]) + gravity_[i],
                1e-12);
  }
  EXPECT_TRUE(law.lumped_uncertainty_estimate().isZero());
}

TEST_F(BaselineTest, ComputedTorqueLinearisesOnTheModel) {
  ComputedTorqueController law({{900, 900, 900, 900}, {60, 60, 60, 60}}, dynamics_);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  JointMatrix m;
  JointVector c;
  ASSERT_TRUE(dynamics_.mass_matrix(state_.position, m));
  ASSERT_TRUE(dynamics_.coriolis_torques(state_.position, state_.velocity, c));
  const JointVector a = reference_.acceleration + 60 * (reference_.velocity - state_.velocity) +
                        900 * (reference_.position - state_.position);
  EXPECT_LT((torque_ - (m * a + c + gravity_)).cwiseAbs().maxCoeff(), 1e-9);
}

ClassicPpcGains classic_gains() {
  return {{5, 5, 5, 5}, {1, 10, 4, 0.05}, {40, 40, 40, 40}, {20, 20, 20, 20}, {2, 2, 2, 2}, true};
}

PerformanceSpec envelope() {
  PerformanceSpec p;
  p.preset_time_s = 1.0;
  p.joints.assign(4, {{0.2, 0.005, 2.0}, 3.0, 2.5});
  return p;
}

TEST_F(BaselineTest, ClassicPpcFollowsTheLogTransformation) {
  ClassicPpcController law(classic_gains(), envelope(), dynamics_);
  ASSERT_TRUE(law.step(0.0, state_, reference_, torque_).is_ok());
  const auto T = [](double xi) { return 0.5 * std::log((1 + xi) / (1 - xi)); };
  for (int i = 0; i < 4; ++i) {
    const double xi1 = (state_.position[i] - reference_.position[i]) / 0.2;
    const double alpha = -5 * T(xi1);
    const double xi2 = (state_.velocity[i] - alpha) / 40.0;
    const double k2 = classic_gains().k2[static_cast<std::size_t>(i)];
    EXPECT_NEAR(torque_[i], -k2 * T(xi2) + gravity_[i], 1e-12) << i;
  }
}

TEST_F(BaselineTest, ClassicPpcNeedsTheInitialErrorInsideLambdaZero) {
  ClassicPpcController law(classic_gains(), envelope(), dynamics_);
  state_.position[2] = reference_.position[2] + 0.25;  // |e| = 0.25 > lambda0 = 0.2
  const StepResult r = law.step(0.0, state_, reference_, torque_);
  EXPECT_EQ(r.reason, FaultReason::PositionBarrier);
  EXPECT_EQ(r.joint, 2);
  EXPECT_TRUE(torque_.isZero());
}

TEST_F(BaselineTest, NonFiniteInputIsAFaultNotATorque) {
  PdGravityController law({{20, 100, 30, 5}, {1, 6, 1.5, 0.1}}, dynamics_);
  state_.position[1] = std::nan("");
  EXPECT_EQ(law.step(0.0, state_, reference_, torque_).reason, FaultReason::NonFiniteState);
  EXPECT_TRUE(torque_.isZero());
}

}  // namespace
}  // namespace qarm::controller
