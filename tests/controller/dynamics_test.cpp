#include "qarm/controller/dynamics.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <random>

#include "qarm/config/robot_loader.hpp"
#include "randomizer.hpp"
#include "test_paths.hpp"

namespace qarm::controller {
namespace {

RobotModel qarm_model() { return config::load_robot_model(test::source_path("config/robots/qarm.yaml")); }

JointVector random_pose(test::Randomizer& random, const RobotModel& model) {
  JointVector q(model.joint_count());
  for (int i = 0; i < model.joint_count(); ++i) {
    const auto& l = model.limits[static_cast<std::size_t>(i)];
    q[i] = random.uniform(l.position_min_rad, l.position_max_rad);
  }
  return q;
}

// Forward kinematics written out from the DH table, independent of KDL: T_i = T_{i-1}
// Rz(theta) Tz(d) Tx(a) Rx(alpha) with theta = q + offset. Returns the potential energy.
double hand_potential_energy(const RobotModel& model, const JointVector& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const Eigen::Vector3d g(model.gravity_m_s2[0], model.gravity_m_s2[1], model.gravity_m_s2[2]);
  double energy = 0.0;
  for (int i = 0; i < model.joint_count(); ++i) {
    const LinkModel& l = model.links[static_cast<std::size_t>(i)];
    T = T * Eigen::AngleAxisd(q[i] + l.theta_offset_rad, Eigen::Vector3d::UnitZ()) *
        Eigen::Translation3d(l.dh_a_m, 0, l.dh_d_m) * Eigen::AngleAxisd(l.dh_alpha_rad, Eigen::Vector3d::UnitX());
    const Eigen::Vector3d com = T * Eigen::Vector3d(l.com_m[0], l.com_m[1], l.com_m[2]);
    energy -= l.mass_kg * g.dot(com);
  }
  return energy;
}

// A payload declared for a run, added through the unit-mass chain, is the model built with it.
TEST(RigidBodyDynamics, ADeclaredPayloadIsTheModelBuiltWithIt) {
  const RobotModel model = qarm_model();
  RigidBodyDynamics built(model, {true, 0.25});
  RigidBodyDynamics added(model, {true, 0.1});
  added.set_added_payload(0.15);
  EXPECT_DOUBLE_EQ(added.added_payload_kg(), 0.15);
  const JointVector q = (JointVector(4) << 0.3, -0.7, 0.9, 1.1).finished();
  const JointVector dq = (JointVector(4) << 0.4, -0.2, 0.5, -0.3).finished();
  JointMatrix m_built(4, 4), m_added(4, 4);
  JointVector a(4), b(4);
  ASSERT_TRUE(built.mass_matrix(q, m_built));
  ASSERT_TRUE(added.mass_matrix(q, m_added));
  EXPECT_LT((m_built - m_added).cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_TRUE(built.gravity_torques(q, a));
  ASSERT_TRUE(added.gravity_torques(q, b));
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
  ASSERT_TRUE(built.coriolis_torques(q, dq, a));
  ASSERT_TRUE(added.coriolis_torques(q, dq, b));
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12);
  double e_built = 0.0, e_added = 0.0;
  ASSERT_TRUE(built.potential_energy(q, e_built));
  ASSERT_TRUE(added.potential_energy(q, e_added));
  EXPECT_NEAR(e_built, e_added, 1e-12);
  added.set_added_payload(-1.0);
  EXPECT_DOUBLE_EQ(added.added_payload_kg(), 0.0) << "no negative mass";
}

TEST(RigidBodyDynamics, HomePoseEndEffectorIsWherePublished) {
  RigidBodyDynamics dyn(qarm_model(), {});
  Eigen::Vector3d tip;
  ASSERT_TRUE(dyn.end_effector_position(JointVector::Zero(4), tip));
  // Home: L3 + L4 + L5 = 0.45 m forward, L1 + L2 = 0.49 m up.
  EXPECT_NEAR(tip.x(), 0.45, 1e-12);
  EXPECT_NEAR(tip.y(), 0.0, 1e-12);
  EXPECT_NEAR(tip.z(), 0.49, 1e-12);
}

TEST(RigidBodyDynamics, MassMatrixIsSymmetricPositiveDefiniteOverRandomPoses) {
  const RobotModel model = qarm_model();
  RigidBodyDynamics dyn(model, {});
  test::Randomizer random(1234, 500);
  JointMatrix m;
  for (long k = 0; k < random.count(); ++k) {
    const JointVector q = random_pose(random, model);
    ASSERT_TRUE(dyn.mass_matrix(q, m));
    EXPECT_LT((m - m.transpose()).cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::VectorXd eig = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m).eigenvalues();
    EXPECT_GT(eig.minCoeff(), 1e-5) << q.transpose();
  }
}

TEST(RigidBodyDynamics, GravityEqualsTheGradientOfAHandComputedPotential) {
  const RobotModel model = qarm_model();
  RigidBodyDynamics dyn(model, {});
  const double h = 1e-6;
  for (const JointVector& q : {JointVector(JointVector::Zero(4)), JointVector(Eigen::Vector4d(0.3, 0.5, -0.4, 1.0)),
                               JointVector(Eigen::Vector4d(-1.2, -0.8, 0.9, -2.0))}) {
    JointVector g;
    ASSERT_TRUE(dyn.gravity_torques(q, g));
    for (int j = 0; j < 4; ++j) {
      JointVector plus = q, minus = q;
      plus[j] += h;
      minus[j] -= h;
      const double expected = (hand_potential_energy(model, plus) - hand_potential_energy(model, minus)) / (2 * h);
      EXPECT_NEAR(g[j], expected, 1e-6) << "joint " << j + 1 << " at " << q.transpose();
    }
    double v = 0.0;
    ASSERT_TRUE(dyn.potential_energy(q, v));
    EXPECT_NEAR(v, hand_potential_energy(model, q), 1e-12);
  }
}

TEST(RigidBodyDynamics, HomePoseGravityByHand) {
  // At home the upper arm leans forward by beta and the forearm is horizontal: the elbow
  // carries links 3 and 4 at their horizontal lever arms from the elbow axis.
  const RobotModel model = qarm_model();
  RigidBodyDynamics dyn(model, {});
  JointVector g;
  ASSERT_TRUE(dyn.gravity_torques(JointVector::Zero(4), g));
  const double g0 = 9.80665;
  // Frame 3 at home: z3 points forward (+x0), x3 up (+z0), y3 = z3 x x3 = -y0... forward
  // component of a CoM in frame 3 is its z; link 4's frame is frame 3 moved 0.40 m along z3.
  const double lever3 = model.links[2].com_m[2];
  const double lever4 = 0.40 + model.links[3].com_m[2];
  const double expected_elbow = -g0 * (model.links[2].mass_kg * lever3 + model.links[3].mass_kg * lever4);
  EXPECT_NEAR(g[2], expected_elbow, 1e-9);
}

TEST(RigidBodyDynamics, CoriolisTermsArePassive) {
  // dq' (Mdot - 2 C) dq = 0, with Mdot = dM/dq . dq by central differences.
  const RobotModel model = qarm_model();
  RigidBodyDynamics dyn(model, {});
  test::Randomizer random(99, 100);
  const double h = 1e-6;
  for (long k = 0; k < random.count(); ++k) {
    const JointVector q = random_pose(random, model);
    JointVector dq(4);
    for (int i = 0; i < 4; ++i) dq[i] = random.uniform(-2.0, 2.0);
    JointMatrix m_plus, m_minus;
    JointVector c;
    ASSERT_TRUE(dyn.mass_matrix(q + h * dq, m_plus));
    ASSERT_TRUE(dyn.mass_matrix(q - h * dq, m_minus));
    ASSERT_TRUE(dyn.coriolis_torques(q, dq, c));
    const JointMatrix m_dot = (m_plus - m_minus) / (2 * h);
    const double power = dq.dot(m_dot * dq) - 2.0 * dq.dot(c);
    EXPECT_NEAR(power, 0.0, 1e-7) << q.transpose();
  }
}

TEST(RigidBodyDynamics, RotorInertiaAddsToTheDiagonal) {
  const RobotModel model = qarm_model();
  RigidBodyDynamics plain(model, {});
  RigidBodyDynamics geared(model, {true, 0.0});
  const JointVector q = Eigen::Vector4d(0.2, 0.4, -0.3, 0.5);
  JointMatrix a, b;
  ASSERT_TRUE(plain.mass_matrix(q, a));
  ASSERT_TRUE(geared.mass_matrix(q, b));
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(b(i, i) - a(i, i), model.actuators[static_cast<std::size_t>(i)].reflected_rotor_inertia_kg_m2, 1e-12);
  }
  EXPECT_LT(((b - a) - (b - a).diagonal().asDiagonal().toDenseMatrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RigidBodyDynamics, PayloadGravityIsItsWeightTimesTheTipJacobian) {
  const RobotModel model = qarm_model();
  RigidBodyDynamics plain(model, {});
  const double payload = 0.35;
  RigidBodyDynamics loaded(model, {false, payload});
  const JointVector q = Eigen::Vector4d(0.1, 0.3, 0.2, 0.0);
  JointVector g0, g1;
  ASSERT_TRUE(plain.gravity_torques(q, g0));
  ASSERT_TRUE(loaded.gravity_torques(q, g1));
  const double h = 1e-6;
  for (int j = 0; j < 4; ++j) {
    JointVector plus = q, minus = q;
    plus[j] += h;
    minus[j] -= h;
    Eigen::Vector3d tp, tm;
    ASSERT_TRUE(plain.end_effector_position(plus, tp));
    ASSERT_TRUE(plain.end_effector_position(minus, tm));
    EXPECT_NEAR(g1[j] - g0[j], payload * 9.80665 * (tp.z() - tm.z()) / (2 * h), 1e-6) << j;
  }
}

TEST(RigidBodyDynamics, RefusesModelsWithoutJointsOrWithTooMany) {
  RobotModel model = qarm_model();
  RobotModel empty = model;
  empty.links.clear();
  EXPECT_THROW(RigidBodyDynamics(empty, {}), std::invalid_argument);
  RobotModel big = model;
  while (big.joint_count() <= kMaxJoints) {
    big.links.push_back(model.links[3]);
    big.limits.push_back(model.limits[3]);
    big.friction.push_back(model.friction[3]);
    big.actuators.push_back(model.actuators[3]);
  }
  EXPECT_THROW(RigidBodyDynamics(big, {}), std::invalid_argument);
  RobotModel eight = big;
  eight.links.resize(kMaxJoints);
  RigidBodyDynamics ok(eight, {});
  EXPECT_EQ(ok.joint_count(), kMaxJoints);
}

}  // namespace
}  // namespace qarm::controller
