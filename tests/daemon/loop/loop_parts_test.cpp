// The loop's parts one at a time: the reload's blend, the reference's source, the start's plan
// and the status it publishes, each with what it is handed and nothing else.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "daemon_test_support.hpp"
#include "qarm/daemon/loop/law_blend.hpp"
#include "qarm/daemon/loop/loop_reference.hpp"
#include "qarm/daemon/loop/start_planner.hpp"
#include "qarm/daemon/loop/status_publisher.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"

namespace qarm::daemon::loop {
namespace {

/// A law that writes one torque on every joint, or faults from a given time on, and keeps the
/// torque it was told was written.
class FixedLaw final : public controller::JointController {
 public:
  explicit FixedLaw(double torque, double fault_from_s = std::numeric_limits<double>::infinity())
      : torque_(torque), fault_from_s_(fault_from_s) {
    ++alive;
  }
  ~FixedLaw() override { --alive; }
  FixedLaw(const FixedLaw&) = delete;
  FixedLaw& operator=(const FixedLaw&) = delete;
  void reset(const controller::JointState&) noexcept override {}
  controller::StepResult step(double t_s, const controller::JointState&, const controller::ReferenceSample&,
                              controller::JointVector& torque) noexcept override {
    torque.setConstant(2, torque_);
    if (t_s >= fault_from_s_) {
      torque.setZero();
      return controller::StepResult::fault(controller::FaultReason::PositionBarrier, 1);
    }
    return controller::StepResult::ok();
  }
  void torque_applied(const controller::JointVector& torque) noexcept override { applied = torque[0]; }
  [[nodiscard]] const controller::JointVector& lumped_uncertainty_estimate() const noexcept override { return none_; }

  double applied = std::numeric_limits<double>::quiet_NaN();
  static inline int alive = 0;

 private:
  double torque_;
  double fault_from_s_;
  controller::JointVector none_ = controller::JointVector::Zero(2);
};

struct BlendBench {
  controller::JointState state;
  controller::ReferenceSample reference;
  controller::JointVector torque = controller::JointVector::Zero(2);
  BlendBench() {
    state.position.setZero(2);
    state.velocity.setZero(2);
    reference.set_zero(2);
  }
};

TEST(LawBlend, TheTorqueMovesLinearlyFromTheOldLawsToTheNewOnesAPeriodAhead) {
  CommandChannel channel;
  LawBlend blend(2, &channel);
  FixedLaw law(1.0);
  BlendBench b;
  blend.begin(std::make_unique<FixedLaw>(0.0), 0.0, 1.0);
  ASSERT_TRUE(blend.active());
  const double period = 0.1;
  for (int k = 0; k < 9; ++k) {
    const double t = period * k;
    ASSERT_TRUE(blend.step(law, t, period, b.state, b.reference, b.torque).is_ok());
    EXPECT_NEAR(b.torque[0], t + period, 1e-12) << "the weight a period ahead, at t = " << t;
    EXPECT_NEAR(law.applied, b.torque[0], 1e-12) << "the new law is told what was written";
    EXPECT_TRUE(blend.active());
  }
  ASSERT_TRUE(blend.step(law, 0.9, period, b.state, b.reference, b.torque).is_ok());
  EXPECT_DOUBLE_EQ(b.torque[0], 1.0) << "at weight 1 the torque is the new law's alone";
  EXPECT_FALSE(blend.active());
  EXPECT_EQ(channel.free_retired(), 1) << "the old law went back through the channel to be freed off the loop";
}

TEST(LawBlend, EitherLawsFaultEndsTheBlendWithTheNewLawsResult) {
  BlendBench b;
  {
    LawBlend blend(2, nullptr);
    FixedLaw law(1.0);
    const int before = FixedLaw::alive;
    blend.begin(std::make_unique<FixedLaw>(0.0, 0.2), 0.0, 1.0);
    EXPECT_EQ(FixedLaw::alive, before + 1);
    ASSERT_TRUE(blend.step(law, 0.0, 0.1, b.state, b.reference, b.torque).is_ok());
    EXPECT_NEAR(b.torque[0], 0.1, 1e-12);
    const controller::StepResult r = blend.step(law, 0.2, 0.1, b.state, b.reference, b.torque);
    EXPECT_TRUE(r.is_ok()) << "the result is the new law's";
    EXPECT_DOUBLE_EQ(b.torque[0], 1.0) << "the old law's fault leaves the new law's torque unblended";
    EXPECT_FALSE(blend.active());
    EXPECT_EQ(FixedLaw::alive, before) << "without a channel the old law is freed at the end";
  }
  {
    LawBlend blend(2, nullptr);
    FixedLaw law(1.0, 0.2);
    blend.begin(std::make_unique<FixedLaw>(0.0), 0.0, 1.0);
    const controller::StepResult r = blend.step(law, 0.2, 0.1, b.state, b.reference, b.torque);
    EXPECT_FALSE(r.is_ok());
    EXPECT_EQ(r.joint, 1);
    EXPECT_DOUBLE_EQ(b.torque[0], 0.0) << "a faulted law's zero torque is not blended back up";
    EXPECT_FALSE(blend.active());
  }
}

controller::JointTrajectory constant(double q) {
  controller::JointTrajectory j;
  j.offset_rad = q;
  return j;
}

std::unique_ptr<Trajectory> held_at(double q) { return std::make_unique<Trajectory>(2, constant(q)); }

StreamReference::Limits stream_limits() {
  StreamReference::Limits l;
  l.position_min.fill(-1.0);
  l.position_max.fill(1.0);
  l.speed.fill(1.0);
  l.acceleration = 2.0;
  l.period_s = 0.01;
  l.timeout_s = 0.05;
  return l;
}

TEST(LoopReference, AMovesTrajectoryIsTransientAndAPlainStartRunsTheLastFileOrTheConfiguredOne) {
  const Trajectory configured(2, constant(0.1));
  CommandChannel channel;
  LoopReference ref(configured, stream_limits(), &channel);
  controller::ReferenceSample out;
  out.set_zero(2);
  ref.evaluate(0.0, out);
  EXPECT_DOUBLE_EQ(out.position[0], 0.1);

  ref.follow(held_at(0.2), false);  // a start FILE
  ref.evaluate(0.0, out);
  EXPECT_DOUBLE_EQ(out.position[0], 0.2);
  EXPECT_DOUBLE_EQ(ref.base()[0].offset_rad, 0.2) << "a plain start now repeats the file";

  ref.follow(held_at(0.3), true);  // a move
  ref.evaluate(0.0, out);
  EXPECT_DOUBLE_EQ(out.position[0], 0.3);
  EXPECT_DOUBLE_EQ(ref.base()[0].offset_rad, 0.2) << "a move is not what a plain start repeats";

  ref.follow_base();
  ref.evaluate(0.0, out);
  EXPECT_DOUBLE_EQ(out.position[0], 0.2);
  EXPECT_EQ(channel.free_retired(), 1) << "the move's trajectory went back";

  ref.follow(held_at(0.4), false);  // another file replaces the first
  EXPECT_EQ(channel.free_retired(), 1);
}

TEST(LoopReference, ATrajectoryWithAnEndEndsOnItsOwnTimeAndAStopSlowsThatTime) {
  const Trajectory configured(2, constant(0.0));
  LoopReference ref(configured, stream_limits(), nullptr);
  EXPECT_FALSE(ref.trajectory_ended(1e6)) << "a constant reference never ends";
  ref.follow(std::make_unique<Trajectory>(controller::joint_move({0.0, 0.0}, {0.5, -0.5}, 1.0)), true);
  EXPECT_FALSE(ref.trajectory_ended(0.99));
  EXPECT_TRUE(ref.trajectory_ended(1.0));

  ref.timing().reset();
  ref.slow_to_rest(0.5, 0.2);  // from 0.5 s, rate 1 -> 0 over 0.2 s: 0.1 s more of reference time
  EXPECT_NEAR(ref.reference_time(0.6), 0.575, 1e-12);
  EXPECT_NEAR(ref.reference_time(0.7), 0.6, 1e-12);
  EXPECT_NEAR(ref.reference_time(5.0), 0.6, 1e-12) << "at rest its time stands";
  EXPECT_FALSE(ref.trajectory_ended(5.0)) << "stopped half way, it has not ended";
  controller::ReferenceSample out;
  out.set_zero(2);
  ref.evaluate(5.0, out);
  EXPECT_DOUBLE_EQ(out.velocity[0], 0.0);
  EXPECT_GT(out.position[0], 0.0);
  EXPECT_LT(out.position[0], 0.5);
}

TEST(LoopReference, AStreamThatGoesSilentForItsTimeoutBeginsToSlow) {
  const Trajectory configured(2, constant(0.0));
  LoopReference ref(configured, stream_limits(), nullptr);
  EXPECT_EQ(ref.stream_mode(), stream::StreamMode::Off);
  controller::ReferenceSample from;
  from.set_zero(static_cast<int>(stream::kJoints));
  ref.begin_stream(from, 1.0);
  EXPECT_TRUE(ref.streaming());
  stream::Setpoint first;
  first.sequence = 1;
  first.t_s = 0.01;
  ASSERT_EQ(ref.stream().offer(first, 1.0), StreamVerdict::Accepted) << "the silence is timed from the last setpoint";
  EXPECT_FALSE(ref.trajectory_ended(1e6)) << "a stream never ends by itself";
  controller::ReferenceSample out;
  out.set_zero(static_cast<int>(stream::kJoints));
  bool timed_out = false;
  int timed_out_at = -1;
  for (int k = 0; k <= 10 && !timed_out; ++k) {
    timed_out = ref.evaluate(1.0 + 0.01 * k, out);
    if (timed_out) timed_out_at = k;
  }
  EXPECT_TRUE(timed_out);
  EXPECT_GE(timed_out_at, 5) << "not before its 0.05 s timeout";
  EXPECT_LE(timed_out_at, 6);
  ref.follow_base();
  EXPECT_FALSE(ref.streaming());
  EXPECT_EQ(ref.stream_mode(), stream::StreamMode::Off);
}

TEST(StartPlanner, AStartOnTheReferenceIsAcceptedAndAFarOneWidensTheEnvelopeOrIsRefused) {
  config::DaemonConfig c = test::daemon_config(1.0);
  setup::LoopParts parts = setup::loop_parts(c);
  LoopSettings& s = parts.settings;
  ASSERT_EQ(s.law.performance.start_rule, controller::EnvelopeStartRule::Planned);
  StartPlanner planner(s, *parts.nominal);
  controller::ReferenceSample reference;
  reference.set_zero(4);
  controller::evaluate_trajectory(s.trajectory, 0.0, reference);
  const controller::JointVector on_reference = reference.position;
  const controller::PerformanceSpec& configured = s.law.performance;

  controller::PerformanceSpec run = configured;
  EXPECT_TRUE(planner.plan(s.trajectory, on_reference, reference, run).ok());
  EXPECT_DOUBLE_EQ(run.joints[1].h_u, configured.joints[1].h_u) << "no error to carry: the configured h_u";

  controller::JointVector far = on_reference;
  far[1] -= 0.6;
  run = configured;
  const telemetry::Finding widened = planner.plan(s.trajectory, far, reference, run);
  ASSERT_TRUE(widened.ok()) << to_string(widened.reason);
  EXPECT_GT(run.joints[1].h_u, configured.joints[1].h_u) << "the envelope opened to carry 0.6 rad";
  EXPECT_GT(run.joints[1].h_u * configured.joints[1].envelope.lambda0, 0.6);
  EXPECT_DOUBLE_EQ(reference.position[1], on_reference[1]) << "the reference is the trajectory's at t = 0";

  s.law.performance.h_u_max = configured.joints[1].h_u;  // nothing wider allowed
  s.law.performance.preset_time_max_s = configured.preset_time_s;
  run = s.law.performance;
  run.joints[1].h_u = 55.0;
  const telemetry::Finding refused = planner.plan(s.trajectory, far, reference, run);
  EXPECT_EQ(refused.reason, telemetry::Reason::StartNeedsWiderEnvelope);
  EXPECT_EQ(refused.joint, 1);
  EXPECT_NEAR(refused.value, 0.6, 1e-12) << "the error it would carry";
  EXPECT_DOUBLE_EQ(run.joints[1].h_u, configured.joints[1].h_u) << "refused, the run keeps the configured envelope";
}

struct StatusBench {
  controller::JointState reading;
  telemetry::TelemetrySample sample;
  controller::JointVector torque = controller::JointVector::Constant(4, 0.7);
  controller::ReferenceSample reference;
  controller::PerformanceSpec envelope;
  std::optional<telemetry::FaultRecord> fault;
  LoopCounters counters;
  LoopTiming timing;
  LatencyHistogram stream_latency;
  MotorHeat heat{HeatSettings{}, setup::loop_settings(test::daemon_config(1.0)).robot, 0.002};
  controller::RigidBodyDynamics nominal{setup::loop_settings(test::daemon_config(1.0)).robot, {}};
  controller::MomentumObserver observer{setup::loop_settings(test::daemon_config(1.0)).robot, 50.0};
  CommandChannel commands;
  StreamChannel stream;

  StatusBench() {
    reading.position = controller::JointVector::Constant(4, 0.25);
    reading.velocity = controller::JointVector::Constant(4, -0.5);
    sample.resize(4);
    sample.xd.setConstant(0.3);
    sample.e.setConstant(0.05);
    reference.set_zero(4);
    reference.position.setConstant(0.3);
    envelope = setup::loop_settings(test::daemon_config(1.0)).law.performance;
    counters.runs = 3;
  }
  StatusPublisher publisher() {
    return {&commands, &stream, 0.002, envelope,
            StatusSources{reading, sample, torque, reference, envelope, fault, counters, timing, stream_latency, heat,
                          observer, nominal}};
  }
  int drain() {
    int n = 0;
    LoopStatus st;
    while (commands.pop(st)) {
      last = st;
      ++n;
    }
    return n;
  }
  LoopStatus last;
};

TEST(StatusPublisher, AStatusEveryTenthCycleAndAtEveryChangeOfState) {
  StatusBench b;
  StatusPublisher p = b.publisher();
  CycleStatus c;
  c.state = SupervisorState::Ready;
  for (c.index = 1; c.index < 30; ++c.index) p.publish(c);
  EXPECT_EQ(b.drain(), 3) << "cycle 1 (a new state), 10 and 20";
  c.state = SupervisorState::Running;
  c.index = 31;
  p.publish(c);
  EXPECT_EQ(b.drain(), 1) << "the change to running at once";
  p.publish(c);
  EXPECT_EQ(b.drain(), 0);
  p.publish_next();
  p.publish(c);
  EXPECT_EQ(b.drain(), 1) << "after a command's answer the next status goes out";
  EXPECT_EQ(b.last.state, SupervisorState::Running);
  EXPECT_EQ(b.last.runs, 3);
  EXPECT_DOUBLE_EQ(b.last.uptime_s, 31 * 0.002);
}

TEST(StatusPublisher, WithTheTorqueOffOnlyTheReadingIsReportedAndTheRunsTimeStands) {
  StatusBench b;
  StatusPublisher p = b.publisher();
  CycleStatus c;
  c.index = 0;
  c.state = SupervisorState::Running;
  c.torque_on = true;
  c.t_s = 4.0;
  p.publish(c);
  ASSERT_EQ(b.drain(), 1);
  EXPECT_DOUBLE_EQ(b.last.q_ref[2], 0.3);
  EXPECT_DOUBLE_EQ(b.last.tau[2], 0.7);
  EXPECT_DOUBLE_EQ(b.last.t_s, 4.0);
  EXPECT_GT(b.last.envelope[2], 0.0);
  c.index = 10;
  c.state = SupervisorState::Ready;
  c.torque_on = false;
  c.t_s = 9.0;
  p.publish(c);
  ASSERT_EQ(b.drain(), 1);
  EXPECT_DOUBLE_EQ(b.last.q[2], 0.25);
  EXPECT_DOUBLE_EQ(b.last.dq[2], -0.5);
  EXPECT_DOUBLE_EQ(b.last.q_ref[2], 0.0);
  EXPECT_DOUBLE_EQ(b.last.tau[2], 0.0);
  EXPECT_DOUBLE_EQ(b.last.t_s, 4.0) << "the last run's time, not the idle loop's";
  EXPECT_DOUBLE_EQ(b.last.dq_bound[2], b.envelope.joints[2].velocity_bound_rad_s);
}

TEST(StatusPublisher, TheStreamsStateGoesOnlyToASubscriber) {
  StatusBench b;
  StatusPublisher p = b.publisher();
  const Trajectory configured(4, constant(0.0));
  LoopReference ref(configured, stream_limits(), nullptr);
  CycleStatus c;
  c.index = 7;
  c.state = SupervisorState::Holding;
  c.torque_on = true;
  p.publish_stream(c, ref.stream());
  stream::State st;
  EXPECT_FALSE(b.stream.pop(st)) << "nobody listens";
  b.stream.subscribed.store(true);
  p.publish_stream(c, ref.stream());
  ASSERT_TRUE(b.stream.pop(st));
  EXPECT_EQ(st.state, 3U);
  EXPECT_EQ(st.cycle, 7U);
  EXPECT_DOUBLE_EQ(st.q[1], 0.25);
  EXPECT_DOUBLE_EQ(st.q_ref[1], 0.3);
  EXPECT_DOUBLE_EQ(st.tau[1], 0.7);
}

}  // namespace
}  // namespace qarm::daemon::loop
