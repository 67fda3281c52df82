// The loop's time keeping on its own, on the virtual clock: deadlines one period apart, a
// stall judged at the time it ends, and the graded overrun policy.

#include "qarm/daemon/loop/cycle_timer.hpp"

#include <gtest/gtest.h>

namespace qarm::daemon::loop {
namespace {

constexpr std::int64_t kPeriod = 2'000'000;

struct Timed {
  VirtualClock clock;
  LoopTiming timing;
  CycleTimer timer{clock, kPeriod, OverrunPolicy{3, 4, 100}, timing};
  /// One cycle that takes `work_ns`, judged as with the torque on.
  CycleTimer::Lateness cycle(std::int64_t work_ns, CycleTimer::Wake& wake, bool judge = true) {
    wake = timer.wait();
    clock.advance(work_ns);
    const std::int64_t end = clock.now_ns();
    const CycleTimer::Lateness late = timer.account(wake, end, judge);
    timer.advance(end);
    return late;
  }
};

TEST(CycleTimer, WakesOnAbsoluteDeadlinesOnePeriodApart) {
  Timed t;
  t.clock.advance(123);
  t.timer.start();
  CycleTimer::Wake wake;
  for (long k = 0; k < 5; ++k) {
    EXPECT_FALSE(t.cycle(500'000, wake).overran);
    EXPECT_EQ(wake.index, k);
    EXPECT_EQ(wake.deadline_ns, 123 + k * kPeriod) << "from the start, not from the last wake";
    EXPECT_EQ(wake.wake_ns, wake.deadline_ns);
  }
  EXPECT_EQ(t.timing.overruns, 0);
  EXPECT_EQ(t.timing.missed_periods, 0);
}

TEST(CycleTimer, AStallSkipsTheMissedPeriodsBeforeTheCycle) {
  Timed t;
  t.timer.start();
  CycleTimer::Wake wake;
  t.cycle(0, wake);                     // cycle 0 at t = 0; the next deadline is one period on
  t.clock.advance(4 * kPeriod + 1000);  // not scheduled again until three periods after it
  wake = t.timer.wait();
  EXPECT_EQ(wake.index, 4) << "the cycle runs at the last deadline passed, not the one slept for";
  EXPECT_EQ(wake.deadline_ns, kPeriod) << "lateness still counts from the deadline slept for";
  EXPECT_EQ(t.timing.missed_periods, 3);
  const CycleTimer::Lateness late = t.timer.account(wake, t.clock.now_ns(), true);
  EXPECT_TRUE(late.overran);
  EXPECT_EQ(late.policy.reason, telemetry::Reason::OverrunConsecutive) << "a stall of 3 periods is 3 overruns in a row";
  EXPECT_EQ(late.policy.value, 3.0);
}

TEST(CycleTimer, ACycleLatePastTheNextDeadlineResumesOnTheGrid) {
  Timed t;
  t.timer.start();
  CycleTimer::Wake wake;
  const CycleTimer::Lateness late = t.cycle(kPeriod + kPeriod / 2, wake);  // 1.5 periods of work
  EXPECT_TRUE(late.overran) << "it ended after the next deadline";
  EXPECT_DOUBLE_EQ(late.late_s, 1.5 * kPeriod * 1e-9);
  EXPECT_TRUE(late.policy.ok()) << "one overrun";
  t.cycle(0, wake);
  EXPECT_EQ(wake.index, 2) << "the deadline it missed is skipped, not run late";
  EXPECT_EQ(t.timing.missed_periods, 1);
}

// The simulated arm on a real clock (loop.overruns.action: count): a stall before a cycle or
// inside one is taken out of the clock's time, so the next cycle is the next period of the
// simulated run, and overruns are counted, never a fault.
TEST(CycleTimer, APausingClockTakesStallsOutOfTheSimulatedArmsTime) {
  VirtualClock inner;
  PausingClock clock(inner);
  LoopTiming timing;
  CycleTimer timer{clock, kPeriod, OverrunPolicy{3, 4, 100, OverrunAction::Count}, timing};
  timer.start();
  CycleTimer::Wake wake = timer.wait();
  timer.advance(clock.now_ns());
  inner.advance(100 * kPeriod + 1000);  // stopped for 200 ms before cycle 1
  wake = timer.wait();
  EXPECT_EQ(wake.index, 1) << "the next period of the run, not the one the wall clock reached";
  EXPECT_EQ(clock.now_ns(), kPeriod) << "on time: exactly the lateness is taken out";
  EXPECT_EQ(wake.wake_ns, kPeriod);
  EXPECT_EQ(timing.stalls_absorbed, 1);
  EXPECT_EQ(timing.absorbed_ns, 99 * kPeriod + 1000);
  EXPECT_EQ(timing.missed_periods, 0);
  inner.advance(5 * kPeriod);  // and for 10 ms inside it
  const std::int64_t end = clock.now_ns();
  const CycleTimer::Lateness late = timer.account(wake, end, true);
  EXPECT_TRUE(late.overran) << "counted";
  EXPECT_TRUE(late.policy.ok()) << "5 late periods in a row, and still no fault: counted only";
  timer.advance(end);
  wake = timer.wait();
  EXPECT_EQ(wake.index, 2);
  EXPECT_EQ(wake.wake_ns, 2 * kPeriod);
  EXPECT_EQ(timing.stalls_absorbed, 2);
  EXPECT_EQ(clock.paused_ns(), 103 * kPeriod + 1000);
  // Time never goes back past a deadline already run: the simulated plant never stands still
  // for a cycle (the frozen-sensor check would see it).
  EXPECT_GE(clock.now_ns(), 2 * kPeriod);
}

TEST(CycleTimer, TheOverrunPolicyTripsOnARunAndOnAWindow) {
  {
    Timed t;
    t.timer.start();
    CycleTimer::Wake wake;
    // Each ends just after the next deadline: one overrun each, in a row.
    for (int k = 0; k < 2; ++k) EXPECT_TRUE(t.cycle(kPeriod + 1, wake).policy.ok());
    EXPECT_EQ(t.cycle(kPeriod + 1, wake).policy.reason, telemetry::Reason::OverrunConsecutive);
  }
  {
    Timed t;
    t.timer.start();
    CycleTimer::Wake wake;
    // Single overruns with good cycles between: four within 100 cycles trip the window.
    for (int k = 0; k < 3; ++k) {
      EXPECT_TRUE(t.cycle(kPeriod + 1, wake).policy.ok());
      t.cycle(0, wake);
    }
    const CycleTimer::Lateness fourth = t.cycle(kPeriod + 1, wake);
    EXPECT_EQ(fourth.policy.reason, telemetry::Reason::OverrunWindow);
    EXPECT_EQ(t.timing.overruns, 4);
    EXPECT_EQ(t.timing.overrun_cycles[0], 0);
  }
}

TEST(CycleTimer, LateCyclesWithTheTorqueOffAreCountedNotJudged) {
  Timed t;
  t.timer.start();
  CycleTimer::Wake wake;
  for (int k = 0; k < 10; ++k) {
    const CycleTimer::Lateness late = t.cycle(2 * kPeriod + 1, wake, false);
    EXPECT_TRUE(late.overran);
    EXPECT_TRUE(late.policy.ok());
  }
  EXPECT_EQ(t.timing.overruns, 10);
}

}  // namespace
}  // namespace qarm::daemon::loop
