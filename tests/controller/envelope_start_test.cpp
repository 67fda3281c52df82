// The envelope's start planned from the measured state (docs/control.md, "Any start"): h_u by
// Remark 2 with a margin, T_p the shortest that carries the error, refusals with what is needed.
#include "qarm/controller/envelope_start.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "qarm/config/robot_loader.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/performance_envelope.hpp"
#include "test_paths.hpp"

namespace qarm::controller {
namespace {

// The hardware gains' envelope (gamma 0.5, lambda0 0.2, lambda_inf 0.05 rad, h_u 10, T_p 1 s).
PerformanceSpec hardware_like(int joints = 2) {
  PerformanceSpec p;
  for (int i = 0; i < joints; ++i) p.joints.push_back({{0.2, 0.05, 0.5}, 10.0, 1.0});
  p.preset_time_s = 1.0;
  p.start_rule = EnvelopeStartRule::Planned;
  p.h_u_max = 100.0;
  p.preset_time_max_s = 30.0;
  return p;
}

// An independent judge of a plan: the error closed at most at v after ramping at a, sampled a
// hundred times finer than the planner does, stays below 0.8 of the barrier and is closed by T_p.
bool carried_on_a_fine_grid(const StartJoint& s, const JointPerformance& p, double tp) {
  const double e0 = std::abs(s.error_rad);
  for (int k = 1; k <= 12800; ++k) {
    const double t = tp * k / 12800.0;
    const double ramp = s.velocity_room_rad_s / s.acceleration_room_rad_s2;
    const double covered =
        t <= ramp ? 0.5 * s.acceleration_room_rad_s2 * t * t : s.velocity_room_rad_s * (t - 0.5 * ramp);
    const double barrier =
        ((p.h_u - 1.0) * time_adjustment(t, tp).value + 1.0) * performance_envelope(p.envelope, t).value;
    if (e0 - covered > 0.8 * barrier * (1.0 + 1e-3)) return false;
    if (k == 12800 && covered < e0) return false;
  }
  return true;
}

TEST(EnvelopeStart, CoverableDistanceRampsThenCruises) {
  EXPECT_DOUBLE_EQ(coverable_distance(1.0, 4.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(coverable_distance(1.0, 4.0, 0.2), 0.5 * 4.0 * 0.04);     // still ramping (ramp 0.25 s)
  EXPECT_DOUBLE_EQ(coverable_distance(1.0, 4.0, 1.0), 1.0 * (1.0 - 0.125));  // cruising at 1 rad/s
  EXPECT_DOUBLE_EQ(coverable_distance(INFINITY, 4.0, 1.0), 2.0);
}

TEST(EnvelopeStart, AStartTheConfiguredEnvelopeCarriesKeepsItsHuAndTp) {
  const PerformanceSpec configured = hardware_like();
  PerformanceSpec run = configured;
  const StartJoint joints[2] = {{0.05, 0.5, 5.0}, {-0.1, 0.5, 5.0}};
  const StartPlan plan = plan_envelope_start(configured, joints, 2, run);
  ASSERT_TRUE(plan.accepted());
  EXPECT_DOUBLE_EQ(run.preset_time_s, 1.0);
  EXPECT_DOUBLE_EQ(run.joints[0].h_u, 10.0);
  EXPECT_DOUBLE_EQ(run.joints[1].h_u, 10.0);
}

TEST(EnvelopeStart, HuPutsTheStartAtHalfTheBarrierAndTpIsTheShortestThatCarriesIt) {
  const PerformanceSpec configured = hardware_like();
  PerformanceSpec run = configured;
  const StartJoint joints[2] = {{1.6, 0.49, 3.0}, {0.0, 0.49, 3.0}};
  const StartPlan plan = plan_envelope_start(configured, joints, 2, run);
  ASSERT_TRUE(plan.accepted());
  EXPECT_DOUBLE_EQ(run.joints[0].h_u, 1.6 / (0.5 * 0.2));  // 16 > the configured 10
  EXPECT_DOUBLE_EQ(run.joints[1].h_u, 10.0);
  EXPECT_NEAR(run.error_bound(0, 0.0), 2.0 * 1.6, 1e-12);
  const double tp = run.preset_time_s;
  EXPECT_GT(tp, 1.6 / 0.49);  // at least the time to close it at full speed
  EXPECT_LT(tp, 30.0);
  EXPECT_TRUE(carried_on_a_fine_grid(joints[0], run.joints[0], tp));
  EXPECT_FALSE(carried_on_a_fine_grid(joints[0], run.joints[0], 0.98 * tp));
  // The lambda and c_2 it was given are untouched; only h_u and T_p are planned.
  EXPECT_DOUBLE_EQ(run.joints[0].envelope.gamma, 0.5);
  EXPECT_DOUBLE_EQ(run.joints[0].velocity_bound_rad_s, 1.0);
}

TEST(EnvelopeStart, TpGrowsWithTheErrorAndShrinksWithTheRoom) {
  const PerformanceSpec configured = hardware_like(1);
  const auto tp_of = [&](StartJoint s) {
    PerformanceSpec run = configured;
    EXPECT_TRUE(plan_envelope_start(configured, &s, 1, run).accepted());
    return run.preset_time_s;
  };
  EXPECT_LT(tp_of({0.8, 0.49, 3.0}), tp_of({1.6, 0.49, 3.0}));
  EXPECT_LT(tp_of({1.6, 0.7, 3.0}), tp_of({1.6, 0.49, 3.0}));
  EXPECT_LT(tp_of({1.6, 0.49, 3.0}), tp_of({1.6, 0.49, 0.2}));
}

TEST(EnvelopeStart, RefusesWhatTheConfiguredBoundsCannotCarryAndSaysWhatItWouldNeed) {
  PerformanceSpec configured = hardware_like(2);
  PerformanceSpec run = configured;
  {  // h_u beyond h_u_max
    configured.h_u_max = 12.0;
    const StartJoint joints[2] = {{0.1, 0.49, 3.0}, {-1.3, 0.49, 3.0}};
    const StartPlan plan = plan_envelope_start(configured, joints, 2, run);
    EXPECT_EQ(plan.verdict, StartVerdict::NeedsWiderEnvelope);
    EXPECT_EQ(plan.joint, 1);
    EXPECT_DOUBLE_EQ(plan.error, 1.3);
    EXPECT_DOUBLE_EQ(plan.needed, 13.0);
    configured.h_u_max = 100.0;
  }
  {  // T_p beyond preset_time_max_s: what it names carries the start, and the cap does not
    configured.preset_time_max_s = 3.0;
    const StartJoint joints[2] = {{0.1, 0.49, 3.0}, {1.6, 0.49, 3.0}};
    const StartPlan plan = plan_envelope_start(configured, joints, 2, run);
    EXPECT_EQ(plan.verdict, StartVerdict::NeedsLongerPresetTime);
    EXPECT_EQ(plan.joint, 1);
    EXPECT_GT(plan.needed, 3.0);
    JointPerformance widened = configured.joints[1];
    widened.h_u = 16.0;
    EXPECT_TRUE(start_is_carried(joints[1], widened, plan.needed));
    EXPECT_FALSE(start_is_carried(joints[1], widened, 0.98 * plan.needed));
    configured.preset_time_max_s = 30.0;
  }
  {  // the reference as fast as the capped demand: nothing is left to close an error with
    const StartJoint joints[2] = {{0.0, -0.01, 3.0}, {0.1, 0.49, 3.0}};
    EXPECT_EQ(plan_envelope_start(configured, joints, 2, run).verdict, StartVerdict::NoVelocityRoom);
  }
  {  // gravity takes the continuous rating
    const StartJoint joints[2] = {{0.1, 0.49, 3.0}, {0.3, 0.49, -0.2}};
    const StartPlan plan = plan_envelope_start(configured, joints, 2, run);
    EXPECT_EQ(plan.verdict, StartVerdict::NoAccelerationRoom);
    EXPECT_EQ(plan.joint, 1);
  }
}

TEST(EnvelopeStart, FixedKeepsTheConfiguredEnvelopeAndChecksRemarkTwo) {
  PerformanceSpec configured = hardware_like(1);
  configured.start_rule = EnvelopeStartRule::Fixed;
  configured.joints[0].h_u = 3.0;  // h_u lambda0 = 0.6 rad
  PerformanceSpec run = configured;
  StartJoint inside{0.59, 0.49, 3.0};
  EXPECT_TRUE(plan_envelope_start(configured, &inside, 1, run).accepted());
  EXPECT_DOUBLE_EQ(run.joints[0].h_u, 3.0);
  EXPECT_DOUBLE_EQ(run.preset_time_s, 1.0);
  StartJoint outside{-0.61, 0.49, 3.0};
  const StartPlan plan = plan_envelope_start(configured, &outside, 1, run);
  EXPECT_EQ(plan.verdict, StartVerdict::OutsideEnvelope);
  EXPECT_NEAR(plan.needed, 0.6, 1e-12);
}

// measure_start against its formulas (envelope_start.hpp) on the QArm, off its reference: the
// error; the velocity room rho c_2 (the capped demand's speed, not c_2) less the trajectory's
// peak speed; the acceleration room, half of what the continuous rating leaves over 1.3 x
// gravity and the friction at rho c_2, per M_ii, and never more than the demand's slew rate.
TEST(EnvelopeStart, MeasuresEachJointsErrorAndRoomAsItsFormulasSay) {
  const RobotModel robot = config::load_robot_model(test::source_path("config/robots/qarm.yaml"));
  RigidBodyDynamics model(robot, {});
  PpcParameters law;
  law.performance = hardware_like(4);
  for (auto& j : law.performance.joints) j.velocity_bound_rad_s = 1.0;
  law.velocity_demand_limit = 0.8;  // rho
  std::vector<JointTrajectory> trajectory(4);
  trajectory[1].kind = TrajectoryKind::Sinusoid;
  trajectory[1].amplitude_rad = 0.1;
  trajectory[1].period_s = 2.0 * M_PI;  // 0.1 rad/s at its peak
  const JointVector q = Eigen::Vector4d(0.2, -0.3, 0.4, 0.1);
  ReferenceSample reference;
  reference.set_zero(4);
  evaluate_trajectory(trajectory, 0.0, reference);

  JointMatrix mass(4, 4);
  JointVector gravity_here(4), gravity_there(4);
  ASSERT_TRUE(model.mass_matrix(q, mass));
  ASSERT_TRUE(model.gravity_torques(q, gravity_here));
  ASSERT_TRUE(model.gravity_torques(reference.position, gravity_there));
  std::array<double, 4> unslewed{};
  for (const double slew : {0.0, 0.05}) {
    law.velocity_demand_rate_rad_s2 = slew;
    std::array<StartJoint, 4> out{};
    ASSERT_TRUE(measure_start(model, law, robot, trajectory, q, reference, out.data()));
    for (int i = 0; i < 4; ++i) {
      const auto k = static_cast<std::size_t>(i);
      EXPECT_DOUBLE_EQ(out[k].error_rad, q[i] - reference.position[i]) << i;
      EXPECT_NEAR(out[k].velocity_room_rad_s, 0.8 * 1.0 - peak_velocity(trajectory[k]), 1e-12)
          << "joint " << i << ": rho c_2 less the peak speed";
      const double sustained = 1.3 * std::max(std::abs(gravity_here[i]), std::abs(gravity_there[i])) +
                               robot.friction[k].viscous_nm_s_per_rad * 0.8 + robot.friction[k].coulomb_nm;
      const double room = 0.5 * (robot.limits[k].torque_continuous_nm - sustained) / mass(i, i);
      if (slew == 0.0) {
        EXPECT_NEAR(out[k].acceleration_room_rad_s2, room, 1e-9 * std::abs(room)) << i;
        unslewed[k] = room;
      } else {
        ASSERT_GT(unslewed[k], slew) << "joint " << i << ": the case needs room above the slew rate";
        EXPECT_DOUBLE_EQ(out[k].acceleration_room_rad_s2, slew) << "joint " << i << ": at most the slew rate";
      }
    }
  }
  EXPECT_DOUBLE_EQ(peak_velocity(trajectory[1]), 0.1);
  // Q2 stands 0.3 rad below a reference rising at 0.1 rad/s: the error first grows at that
  // speed. The others' references stand still.
  std::array<StartJoint, 4> out{};
  ASSERT_TRUE(measure_start(model, law, robot, trajectory, q, reference, out.data()));
  EXPECT_NEAR(out[1].drift_rad_s, 0.1, 1e-12);
  for (int i : {0, 2, 3}) EXPECT_EQ(out[static_cast<std::size_t>(i)].drift_rad_s, 0.0) << i;
  const JointVector above = Eigen::Vector4d(0.2, 0.3, 0.4, 0.1);  // above it, it comes towards the arm
  ASSERT_TRUE(measure_start(model, law, robot, trajectory, above, reference, out.data()));
  EXPECT_EQ(out[1].drift_rad_s, 0.0);
}

TEST(EnvelopeStart, ADriftNeedsALongerTpAndThePlanHandsTheLawItsRoom) {
  const PerformanceSpec configured = hardware_like(2);
  PerformanceSpec run = configured;
  StartJoint joints[2] = {{0.0, 0.49, 3.0}, {0.6, 0.3, 1.5}};
  ASSERT_TRUE(plan_envelope_start(configured, joints, 2, run).accepted());
  const double still = run.preset_time_s;
  EXPECT_EQ(run.joints[0].start_acceleration_rad_s2, 0.0) << "no error: the law's own slew rate";
  EXPECT_DOUBLE_EQ(run.joints[1].start_acceleration_rad_s2, 1.5 / kStartAccelerationShare)
      << "the whole room the plan took its share of";
  joints[1].drift_rad_s = 0.1;
  ASSERT_TRUE(plan_envelope_start(configured, joints, 2, run).accepted());
  EXPECT_GT(run.preset_time_s, still + 0.1) << "0.1 rad/s to overtake first";
  PerformanceSpec fixed = configured;
  fixed.start_rule = EnvelopeStartRule::Fixed;
  for (auto& j : fixed.joints) j.h_u = 10.0;
  ASSERT_TRUE(plan_envelope_start(fixed, joints, 2, run).accepted());
  EXPECT_EQ(run.joints[1].start_acceleration_rad_s2, 0.0) << "a fixed envelope plans nothing";
}

TEST(EnvelopeStart, PeakVelocityBoundsTheTrajectory) {
  JointTrajectory sine;
  sine.kind = TrajectoryKind::Sinusoid;
  sine.amplitude_rad = 0.5;
  sine.period_s = 15.0;
  sine.slope_rad_s = -0.01;
  EXPECT_DOUBLE_EQ(peak_velocity(sine), 0.01 + 0.5 * 2.0 * M_PI / 15.0);
  EXPECT_DOUBLE_EQ(peak_velocity(JointTrajectory{}), 0.0);
}

}  // namespace
}  // namespace qarm::controller
