// The plant's recursive dynamics against KDL's (RigidBodyDynamics) and against a pendulum
// worked by hand.

#include "qarm/controller/chain_dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "qarm/config/robot_loader.hpp"
#include "qarm/controller/dynamics.hpp"
#include "randomizer.hpp"
#include "test_paths.hpp"

namespace qarm::controller {
namespace {

RobotModel qarm_model() { return config::load_robot_model(test::source_path("config/robots/qarm.yaml")); }

// The largest entry's error against KDL, relative to the largest entry (at least 1).
double relative_error(const JointMatrix& a, const JointMatrix& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}
double relative_error(const JointVector& a, const JointVector& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

void expect_same_as_kdl(const RobotModel& model, const DynamicsOptions& options, std::uint64_t seed) {
  ChainDynamics fast(model, options);
  RigidBodyDynamics kdl(model, options);
  test::Randomizer random(seed, 300);
  const int n = model.joint_count();
  JointMatrix mass, kdl_mass;
  JointVector coriolis, kdl_coriolis, gravity, kdl_gravity;
  for (long k = 0; k < random.count(); ++k) {
    JointVector q(n), dq(n);
    for (int i = 0; i < n; ++i) {
      const JointLimits& l = model.limits[static_cast<std::size_t>(i)];
      q[i] = random.uniform(l.position_min_rad, l.position_max_rad);
      dq[i] = random.uniform(-3.0, 3.0);
    }
    ASSERT_TRUE(fast.evaluate(q, dq, mass, coriolis, gravity));
    ASSERT_TRUE(kdl.mass_matrix(q, kdl_mass));
    ASSERT_TRUE(kdl.coriolis_torques(q, dq, kdl_coriolis));
    ASSERT_TRUE(kdl.gravity_torques(q, kdl_gravity));
    EXPECT_LT(relative_error(mass, kdl_mass), 1e-12) << "M at case " << k;
    EXPECT_LT(relative_error(coriolis, kdl_coriolis), 1e-12) << "C dq at case " << k;
    EXPECT_LT(relative_error(gravity, kdl_gravity), 1e-12) << "G at case " << k;
  }
}

TEST(ChainDynamics, MatchesKdlOnTheQArm) { expect_same_as_kdl(qarm_model(), {}, 11); }

TEST(ChainDynamics, MatchesKdlWithRotorInertiaAndAPayload) {
  expect_same_as_kdl(qarm_model(), {.include_rotor_inertia = true, .payload_kg = 0.35}, 12);
}

TEST(ChainDynamics, MatchesKdlOnAChainWithEveryDhParameterAndOffCentreMasses) {
  RobotModel model = qarm_model();
  test::Randomizer random(13, 1);
  for (LinkModel& l : model.links) {
    l.dh_a_m = random.uniform(-0.3, 0.3);
    l.dh_alpha_rad = random.uniform(-3.0, 3.0);
    l.dh_d_m = random.uniform(-0.3, 0.3);
    l.theta_offset_rad = random.uniform(-3.0, 3.0);
    for (double& c : l.com_m) c = random.uniform(-0.2, 0.2);
  }
  model.gravity_m_s2 = {1.0, -2.0, -9.0};
  expect_same_as_kdl(model, {.include_rotor_inertia = true, .payload_kg = 0.2}, 14);
}

// One link swinging about the base's z axis in a field along -y: its centre of mass at l from
// the joint, so V = m g l sin(q), G = m g l cos(q), M = Izz + m l^2 (+ the rotor), C = 0.
TEST(ChainDynamics, APendulumAsWorkedByHand) {
  RobotModel model;
  model.name = "pendulum";
  LinkModel link;
  link.dh_a_m = 0.5;
  link.mass_kg = 2.0;
  link.com_m = {-0.2, 0.0, 0.0};  // 0.3 m from the joint, in the tip frame
  link.inertia_diag_kg_m2 = {0.01, 0.02, 0.03};
  model.links = {link};
  model.limits = {JointLimits{}};
  model.friction = {JointFriction{}};
  JointActuator actuator;
  actuator.reflected_rotor_inertia_kg_m2 = 0.4;
  model.actuators = {actuator};
  model.gravity_m_s2 = {0.0, -9.81, 0.0};
  ChainDynamics dyn(model, {.include_rotor_inertia = true, .payload_kg = 0.0});
  JointMatrix m;
  JointVector c, g;
  for (const double q : {-2.0, -0.3, 0.0, 0.7, 1.9}) {
    ASSERT_TRUE(dyn.evaluate(JointVector::Constant(1, q), JointVector::Constant(1, 1.5), m, c, g));
    EXPECT_NEAR(m(0, 0), 0.03 + 2.0 * 0.3 * 0.3 + 0.4, 1e-14);
    EXPECT_NEAR(c[0], 0.0, 1e-14);
    EXPECT_NEAR(g[0], 2.0 * 9.81 * 0.3 * std::cos(q), 1e-13);
  }
}

TEST(ChainDynamics, ANonFiniteStateIsRefused) {
  ChainDynamics dyn(qarm_model(), {});
  JointMatrix m;
  JointVector c, g;
  JointVector q = JointVector::Zero(4);
  q[2] = std::nan("");
  EXPECT_FALSE(dyn.evaluate(q, JointVector::Zero(4), m, c, g));
  EXPECT_FALSE(dyn.evaluate(JointVector::Zero(4), JointVector::Constant(4, HUGE_VAL), m, c, g));
}

TEST(ChainDynamics, RefusesAModelWithoutJoints) {
  RobotModel model;
  model.name = "empty";
  EXPECT_THROW(ChainDynamics(model, {}), std::invalid_argument);
}

}  // namespace
}  // namespace qarm::controller
