#include "qarm/sim_backend/plant.hpp"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <numbers>

#include "qarm/config/robot_loader.hpp"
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
