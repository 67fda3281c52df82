#include "qarm/sim_backend/plant.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <numbers>
#include <vector>

#include "qarm/config/robot_loader.hpp"
#include "qarm/controller/chain_dynamics.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/sim_backend/simulated_hardware.hpp"
#include "test_paths.hpp"

namespace qarm::sim {
namespace {

controller::RobotModel qarm_model() { return config::load_robot_model(test::source_path("config/robots/qarm.yaml")); }

JointState moving_start() { return {Eigen::Vector4d(0.1, 0.4, -0.3, 0.2), Eigen::Vector4d(0.5, -0.8, 1.0, 2.0)}; }

TEST(SimulatedPlant, FrictionlessUnforcedPlantConservesEnergy) {
  PlantOptions options;
  options.substeps = 10;
  SimulatedPlant plant(qarm_model(), options, moving_start());
  double e0 = 0.0;
  ASSERT_TRUE(plant.mechanical_energy(e0));
  const JointVector zero = JointVector::Zero(4);
  double worst = 0.0;
  for (int k = 0; k < 5000; ++k) {  // 10 s at 2 ms
    ASSERT_TRUE(plant.advance(zero, 0.002));
    double e = 0.0;
    ASSERT_TRUE(plant.mechanical_energy(e));
    worst = std::max(worst, std::abs(e - e0));
  }
  EXPECT_NEAR(plant.time_s(), 10.0, 1e-9);
  EXPECT_LT(worst, 1e-6 * std::max(1.0, std::abs(e0))) << "E0 = " << e0;
  // The arm really moved: not a trivially conserved state.
  EXPECT_GT((plant.true_state().position - moving_start().position).norm(), 0.1);
}

TEST(SimulatedPlant, FrictionDissipatesEnergy) {
  PlantOptions options;
  options.friction = true;
  SimulatedPlant plant(qarm_model(), options, moving_start());
  double previous = 0.0;
  ASSERT_TRUE(plant.mechanical_energy(previous));
  const JointVector zero = JointVector::Zero(4);
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(plant.advance(zero, 0.002));
    double e = 0.0;
    ASSERT_TRUE(plant.mechanical_energy(e));
    EXPECT_LE(e, previous + 1e-9) << "t = " << plant.time_s();
    previous = e;
  }
}

TEST(SimulatedPlant, ModelErrorScalesTheTrueTerms) {
  // Held still by exactly (1 + dG) G, the plant with model error does not move.
  const auto model = qarm_model();
  PlantOptions options;
  options.delta_mass = 0.2;
  options.delta_coriolis = 0.1;
  options.delta_gravity = 0.3;
  const JointState still{Eigen::Vector4d(0.0, 0.3, 0.3, 0.0), Eigen::Vector4d::Zero()};
  SimulatedPlant plant(model, options, still);
  controller::RigidBodyDynamics nominal(model, {});
  JointVector g;
  ASSERT_TRUE(nominal.gravity_torques(still.position, g));
  ASSERT_TRUE(plant.advance(1.3 * g, 0.002));
  EXPECT_LT((plant.true_state().position - still.position).cwiseAbs().maxCoeff(), 1e-12);
  // At rest with tau = 1.3 G: d = qdd - M^-1 (tau - C dq - G) = -M^-1 (0.3 G), the
  // gravity the nominal model does not know about.
  JointVector d;
  ASSERT_TRUE(plant.lumped_uncertainty(1.3 * g, d));
  JointMatrix m;
  ASSERT_TRUE(nominal.mass_matrix(still.position, m));
  const JointVector expected = -m.inverse() * (0.3 * g);
  EXPECT_LT((d - expected).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(SimulatedPlant, SaturationClampsAtTheInstantaneousLimit) {
  const auto model = qarm_model();
  PlantOptions options;
  options.torque_saturation = true;
  SimulatedPlant plant(model, options, moving_start());
  JointVector applied;
  plant.saturate(Eigen::Vector4d(100.0, -100.0, 5.0, -1.0), applied);
  EXPECT_DOUBLE_EQ(applied[0], 10.6);
  EXPECT_DOUBLE_EQ(applied[1], -21.2);
  EXPECT_DOUBLE_EQ(applied[2], 5.0);
  EXPECT_DOUBLE_EQ(applied[3], -1.0);
}

TEST(SimulatedPlant, QuantisedEncoderReportsWholeCounts) {
  PlantOptions options;
  options.encoder_quantisation = true;
  SimulatedPlant plant(qarm_model(), options, moving_start());
  JointState measured;
  plant.measure(measured);
  const double count = 2.0 * std::numbers::pi / 4096.0;
  for (int i = 0; i < 4; ++i) {
    const double counts = measured.position[i] / count;
    EXPECT_NEAR(counts, std::round(counts), 1e-9);
    EXPECT_LE(std::abs(measured.position[i] - moving_start().position[i]), 0.5 * count + 1e-12);
  }
}

TEST(SimulatedPlant, NoiseIsDeterministicForASeed) {
  PlantOptions options;
  options.encoder_quantisation = true;
  options.position_noise_counts = 2.0;
  options.velocity_noise_rad_s = 0.01;
  options.seed = 77;
  SimulatedPlant a(qarm_model(), options, moving_start());
  SimulatedPlant b(qarm_model(), options, moving_start());
  options.seed = 78;
  SimulatedPlant c(qarm_model(), options, moving_start());
  JointState ma, mb, mc;
  bool any_difference = false;
  for (int k = 0; k < 100; ++k) {
    a.measure(ma);
    b.measure(mb);
    c.measure(mc);
    EXPECT_EQ(ma.position, mb.position);
    EXPECT_EQ(ma.velocity, mb.velocity);
    any_difference = any_difference || ma.velocity != mc.velocity;
  }
  EXPECT_TRUE(any_difference);
}

TEST(SimulatedPlant, MoreSubstepsConvergeToTheSameMotion) {
  PlantOptions coarse;
  coarse.substeps = 2;
  PlantOptions fine;
  fine.substeps = 50;
  SimulatedPlant a(qarm_model(), coarse, moving_start());
  SimulatedPlant b(qarm_model(), fine, moving_start());
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(a.advance(JointVector::Zero(4), 0.002));
    ASSERT_TRUE(b.advance(JointVector::Zero(4), 0.002));
  }
  EXPECT_LT((a.true_state().position - b.true_state().position).cwiseAbs().maxCoeff(), 1e-6);
}

// What a real arm adds (the plant options issue 16 names), each against its formula through
// the lumped uncertainty d = qdd - M^-1 (sat(tau) - C dq - G): the plant's true model equals
// the nominal here, so d is exactly what the option adds, M^-1 times its torque.
JointMatrix nominal_mass(const JointState& s) {
  controller::RigidBodyDynamics dyn(qarm_model(), {});
  JointMatrix m;
  EXPECT_TRUE(dyn.mass_matrix(s.position, m));
  return m;
}

JointVector uncertainty(const PlantOptions& options, const JointState& start, const JointVector& torque) {
  SimulatedPlant plant(qarm_model(), options, start);
  JointVector d;
  EXPECT_TRUE(plant.lumped_uncertainty(torque, d));
  return d;
}

TEST(SimulatedPlant, FrictionScaleScalesThePlantsFrictionPerJoint) {
  PlantOptions nominal;
  nominal.friction = true;
  PlantOptions scaled = nominal;
  scaled.friction_scale = {0.5, 1.5, 0.0, 2.0};
  const JointVector zero = JointVector::Zero(4);
  const JointVector d1 = uncertainty(nominal, moving_start(), zero);
  const JointVector ds = uncertainty(scaled, moving_start(), zero);
  const JointMatrix m = nominal_mass(moving_start());
  const JointVector friction = -(m * d1);  // F(dq) of the robot file
  const JointVector expected = -m.inverse() * (Eigen::Vector4d(0.5, 1.5, 0.0, 2.0).asDiagonal() * friction);
  EXPECT_LT((ds - expected).cwiseAbs().maxCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff());
  EXPECT_GT(friction.cwiseAbs().minCoeff(), 0.01);  // every joint moves, so every joint has friction
  scaled.friction_scale = {1.0, 2.0};
  EXPECT_THROW(SimulatedPlant(qarm_model(), scaled, moving_start()), std::invalid_argument);
}

TEST(SimulatedPlant, StictionAddsABreakawayThatFadesWithSpeed) {
  PlantOptions options;
  options.stiction_nm = {0.3};
  options.stiction_velocity_rad_s = 0.02;
  const JointState slow{moving_start().position, Eigen::Vector4d(0.01, -0.02, 0.03, 0.005)};
  const JointVector d = uncertainty(options, slow, JointVector::Zero(4));
  JointVector torque(4);
  for (int i = 0; i < 4; ++i) {
    const double v = slow.velocity[i];
    torque[i] = 0.3 * std::exp(-(v / 0.02) * (v / 0.02)) * std::tanh(v / options.coulomb_smoothing_velocity_rad_s);
  }
  const JointVector expected = -nominal_mass(slow).inverse() * torque;
  EXPECT_LT((d - expected).cwiseAbs().maxCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff());
  // At 0.1 rad/s (5 v_S) the breakaway is gone.
  const JointState fast{moving_start().position, Eigen::Vector4d::Constant(0.1)};
  EXPECT_LT(uncertainty(options, fast, JointVector::Zero(4)).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(SimulatedPlant, TorqueConstantScaleScalesTheProducedTorque) {
  PlantOptions options;
  options.torque_constant_scale = {0.85, 1.15, 1.0, 0.9};
  const JointVector tau = Eigen::Vector4d(0.5, -3.0, 2.0, 0.2);
  const JointVector d = uncertainty(options, moving_start(), tau);
  const JointVector expected =
      nominal_mass(moving_start()).inverse() * (Eigen::Vector4d(-0.15, 0.15, 0.0, -0.1).asDiagonal() * tau);
  EXPECT_LT((d - expected).cwiseAbs().maxCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff());
}

TEST(SimulatedPlant, CurrentLoopLagsTheCommandByItsTimeConstant) {
  PlantOptions options;
  options.current_lag_s = 0.002;
  const JointState rest{moving_start().position, Eigen::Vector4d::Zero()};
  SimulatedPlant plant(qarm_model(), options, rest);
  const JointVector tau = Eigen::Vector4d(0.5, -3.0, 2.0, 0.2);
  ASSERT_TRUE(plant.advance(tau, 0.002));  // from no current: after one time constant, 1 - 1/e of it
  JointVector d;
  ASSERT_TRUE(plant.lumped_uncertainty(tau, d));
  const JointVector expected = -nominal_mass(plant.true_state()).inverse() * (std::exp(-1.0) * tau);
  EXPECT_LT((d - expected).cwiseAbs().maxCoeff(), 1e-9 * expected.cwiseAbs().maxCoeff());
  // Over that period the joints got on average 1 - (1 - 1/e) = 0.368 of the command: the
  // velocity it adds (beyond gravity's, from a plant with no torque) is that fraction.
  SimulatedPlant direct(qarm_model(), {}, rest);
  SimulatedPlant unforced(qarm_model(), {}, rest);
  ASSERT_TRUE(direct.advance(tau, 0.002));
  ASSERT_TRUE(unforced.advance(JointVector::Zero(4), 0.002));
  const double lagged = plant.true_state().velocity[1] - unforced.true_state().velocity[1];
  const double immediate = direct.true_state().velocity[1] - unforced.true_state().velocity[1];
  EXPECT_NEAR(lagged / immediate, std::exp(-1.0), 0.01);
}

TEST(SimulatedPlant, ReadDelayReportsTheStateOfEarlierPeriods) {
  PlantOptions options;
  options.read_delay_cycles = 2;
  SimulatedPlant plant(qarm_model(), options, moving_start());
  std::vector<JointState> truth{plant.true_state()};
  JointState measured;
  for (int k = 1; k <= 6; ++k) {
    ASSERT_TRUE(plant.advance(JointVector::Zero(4), 0.002));
    truth.push_back(plant.true_state());
    plant.measure(measured);
    const JointState& seen = truth[static_cast<std::size_t>(std::max(0, k - 2))];
    EXPECT_LT((measured.position - seen.position).cwiseAbs().maxCoeff(), 1e-12) << k;
    EXPECT_LT((measured.velocity - seen.velocity).cwiseAbs().maxCoeff(), 1e-12) << k;
  }
  EXPECT_GT((truth.back().position - truth[4].position).cwiseAbs().maxCoeff(), 1e-4);  // the delay is visible
}

TEST(SimulatedPlant, VelocityResolutionReportsWholeSpeedSteps) {
  PlantOptions options;
  options.velocity_resolution_rad_s = 0.024;
  SimulatedPlant plant(qarm_model(), options, moving_start());
  JointState measured;
  for (int k = 0; k < 20; ++k) {
    ASSERT_TRUE(plant.advance(JointVector::Zero(4), 0.002));
    plant.measure(measured);
    for (int i = 0; i < 4; ++i) {
      const double steps = measured.velocity[i] / 0.024;
      EXPECT_NEAR(steps, std::round(steps), 1e-9);
      EXPECT_LE(std::abs(measured.velocity[i] - plant.true_state().velocity[i]), 0.012 + 1e-12);
    }
  }
}

TEST(SimulatedPlant, RotorInertiaScaleScalesTheReflectedInertiaOnTheDiagonal) {
  const controller::RobotModel model = qarm_model();
  controller::DynamicsOptions one{.include_rotor_inertia = true};
  controller::DynamicsOptions twice = one;
  twice.rotor_inertia_scale = 2.0;
  controller::ChainDynamics a(model, one), b(model, twice);
  JointMatrix ma, mb;
  JointVector c, g;
  const JointState s = moving_start();
  ASSERT_TRUE(a.evaluate(s.position, s.velocity, ma, c, g));
  ASSERT_TRUE(b.evaluate(s.position, s.velocity, mb, c, g));
  JointMatrix expected = JointMatrix::Zero(4, 4);
  for (int i = 0; i < 4; ++i)
    expected(i, i) = model.actuators[static_cast<std::size_t>(i)].reflected_rotor_inertia_kg_m2;
  EXPECT_LT((mb - ma - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(expected.maxCoeff(), 0.0);
}

TEST(SimulatedJointHardware, HoldsNoTorqueUntilEnabled) {
  SimulatedPlant plant(qarm_model(), {}, moving_start());
  SimulatedJointHardware hw(plant);
  EXPECT_FALSE(hw.enabled());
  EXPECT_EQ(hw.write(Eigen::Vector4d(1, 2, 3, 4)), hal::HalStatus::Ok);
  EXPECT_TRUE(hw.held_torque().isZero());
  hw.enable();
  hw.write(Eigen::Vector4d(1, 2, 3, 4));
  EXPECT_EQ(hw.held_torque(), JointVector(Eigen::Vector4d(1, 2, 3, 4)));
  hw.disable();
  EXPECT_TRUE(hw.held_torque().isZero());
  EXPECT_EQ(hw.write(Eigen::Vector3d(1, 2, 3)), hal::HalStatus::BadFrame);
}

}  // namespace
}  // namespace qarm::sim

namespace qarm::sim {
namespace {

// Stiction on the wrist (0.0007 kg m^2 of link inertia, no published rotor inertia) makes its
// smoothed friction stiff: time constant M / c of 54 us at 0.1 N m, below a 0.4 ms RK4 step. The
// plant then integrates in steps short enough (h c / M <= 2), and a joint creeping under a torque
// below its breakaway moves as its velocity says; at 5 steps of 0.4 ms its velocity chattered
// while its position stood still, which the supervisor reads as a frozen sensor.
TEST(SimulatedPlant, StiffFrictionGetsShortEnoughStepsAndTheVelocityMatchesTheMotion) {
  const controller::RobotModel robot = qarm_model();
  PlantOptions options;
  options.friction = true;
  const JointState rest{Eigen::Vector4d(0.0, 0.2, 0.2, 0.0), Eigen::Vector4d::Zero()};
  EXPECT_EQ(SimulatedPlant(robot, options, rest).substeps_for(0.002), 5);  // nothing stiff: as configured
  options.stiction_nm = {0.1};
  SimulatedPlant plant(robot, options, rest);
  EXPECT_GE(plant.substeps_for(0.002), 19);
  controller::RigidBodyDynamics model(robot, options.true_model);
  JointVector torque(4);
  ASSERT_TRUE(model.gravity_torques(rest.position, torque));  // the other joints held where they are
  torque[3] = 0.5 * robot.friction[3].coulomb_nm;             // the wrist below its breakaway: it creeps
  double integrated = 0.0;
  int sign_changes = 0;
  double last = 0.0;
  for (int k = 0; k < 500; ++k) {
    ASSERT_TRUE(plant.advance(torque, 0.002));
    const double v = plant.true_state().velocity[3];
    integrated += v * 0.002;
    if (k > 50 && v * last < 0.0) ++sign_changes;
    last = v;
  }
  const double moved = plant.true_state().position[3] - rest.position[3];
  EXPECT_GT(moved, 0.0);
  EXPECT_NEAR(integrated, moved, 0.05 * moved);
  EXPECT_EQ(sign_changes, 0);
}

}  // namespace
}  // namespace qarm::sim
