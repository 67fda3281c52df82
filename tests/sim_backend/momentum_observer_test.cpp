// The momentum observer against the simulated plant: on the plant's own model it reads no push
// while the arm swings, and a constant push the plant adds shows as that torque, at the rate K.

#include <gtest/gtest.h>

#include <cmath>

#include "qarm/config/robot_loader.hpp"
#include "qarm/controller/momentum_observer.hpp"
#include "qarm/sim_backend/plant.hpp"
#include "test_paths.hpp"

namespace qarm::sim {
namespace {

struct Swing {
  double worst_error = 0.0;  ///< max over joints and periods of |r - the push|
  controller::JointVector last;
  controller::JointVector at_one_time_constant;  ///< the estimate 1 / K after the start
};

/// 2 s of a swing driven by gravity compensation plus a sinusoid, with `push` [N m] added to
/// every joint's torque in the plant only; the observer sees the torque without it.
Swing swing(const controller::JointVector& push, double gain, double settle_s) {
  const controller::RobotModel robot = config::load_robot_model(test::source_path("config/robots/qarm.yaml"));
  PlantOptions options;
  options.friction = true;
  controller::JointState start;
  start.position = controller::JointVector::Constant(4, 0.2);
  start.velocity = controller::JointVector::Zero(4);
  SimulatedPlant plant(robot, options, start);
  controller::RigidBodyDynamics model(robot, {});
  controller::MomentumObserver observer(robot, gain);
  controller::JointVector torque = controller::JointVector::Zero(4), gravity(4), applied(4);
  Swing out;
  const double period = 0.002;
  for (int k = 0; k <= 1000; ++k) {
    const double t = k * period;
    observer.update(model, plant.true_state(), torque, period);
    if (k == static_cast<int>(std::lround(1.0 / (gain * period))))
      out.at_one_time_constant = observer.external_torque();
    if (t >= settle_s) {
      out.worst_error = std::max(out.worst_error, (observer.external_torque() - push).cwiseAbs().maxCoeff());
    }
    model.gravity_torques(plant.true_state().position, gravity);
    for (int i = 0; i < 4; ++i) torque[i] = gravity[i] + 0.5 * std::sin(2.0 * 3.14159 * (0.5 + 0.3 * i) * t);
    applied = torque + push;
    plant.advance(applied, period);
  }
  out.last = observer.external_torque();
  return out;
}

TEST(MomentumObserver, OnThePlantsOwnModelAFreeSwingReadsNoPush) {
  const Swing free = swing(controller::JointVector::Zero(4), 150.0, 0.0);
  // What is left is the trapezoid over periods in which the Coulomb friction turns with the velocity.
  EXPECT_LT(free.worst_error, 0.1) << "N m, friction and all";
}

TEST(MomentumObserver, AConstantPushShowsAsItselfAfterAFewTimeConstants) {
  controller::JointVector push(4);
  push << 0.3, -1.0, 0.8, 0.1;
  const Swing pushed = swing(push, 50.0, 5.0 / 50.0);
  EXPECT_LT(pushed.worst_error, 0.02 + 0.01 * 1.0) << "within 1 % of the push after 5 / K";
  // One time constant in (10 periods at K = 50 /s), 1 - 1/e of it.
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(pushed.at_one_time_constant[i], (1.0 - std::exp(-1.0)) * push[i], 0.03) << i;
}

}  // namespace
}  // namespace qarm::sim
