// The simulated plant as qarmd's hardware, read on a clock whose reads do not fall on the
// plant's grid: each cycle must move the arm one period, never none and then two.

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "daemon_test_support.hpp"
#include "qarm/daemon/backends/simulated_backend.hpp"

namespace qarm::daemon::backends {
namespace {

/// A real clock as the loop sees it: the test says what time each read happens at.
class SetClock final : public loop::LoopClock {
 public:
  [[nodiscard]] std::int64_t now_ns() noexcept override { return now; }
  void sleep_until(std::int64_t deadline_ns) noexcept override { now = deadline_ns; }
  [[nodiscard]] bool is_real() const noexcept override { return true; }
  std::int64_t now = 0;
};

constexpr std::int64_t kPeriod = 2'000'000;  // config/qarmd.yaml's 500 Hz

TEST(SimulatedBackend, EachCycleMovesTheArmOnePeriodWhateverItsWakeUpLatency) {
  const config::DaemonConfig c = test::daemon_config(1.0);
  ASSERT_EQ(c.scenario.period_ns, kPeriod);
  SetClock clock;
  SimulatedBackend backend(c.scenario, clock);
  controller::JointState state;
  state.set_zero(backend.joint_count());
  ASSERT_EQ(backend.read(state), hal::HalStatus::Ok);  // start-up, before the loop's grid
  ASSERT_EQ(backend.enable(), hal::HalStatus::Ok);
  controller::JointVector torque = controller::JointVector::Zero(backend.joint_count());
  ASSERT_EQ(backend.write(torque), hal::HalStatus::Ok);  // unpowered: gravity moves the arm

  // The loop's first deadline 1.5 ms after the start-up read; its cycles wake 0.1 or 0.8 ms late.
  const std::int64_t first_deadline = 1'500'000;
  // The reading is in encoder counts; the plant's own state shows every period's motion.
  double previous_q2 = backend.plant().true_state().position[1];
  for (int k = 0; k < 40; ++k) {
    SCOPED_TRACE(k);
    clock.now = first_deadline + k * kPeriod + (k % 2 == 0 ? 100'000 : 800'000);
    ASSERT_EQ(backend.read(state), hal::HalStatus::Ok);
    EXPECT_EQ(backend.periods(), k + 1);
    const double q2 = backend.plant().true_state().position[1];
    EXPECT_NE(q2, previous_q2) << "a falling arm left standing still for a cycle";
    previous_q2 = q2;
  }
  // Two periods missed (a real clock that keeps time over a stall): the arm moved over them.
  clock.now += 3 * kPeriod;
  ASSERT_EQ(backend.read(state), hal::HalStatus::Ok);
  EXPECT_EQ(backend.periods(), 43);
  // A second read at the same instant moves it none.
  ASSERT_EQ(backend.read(state), hal::HalStatus::Ok);
  EXPECT_EQ(backend.periods(), 43);
}

}  // namespace
}  // namespace qarm::daemon::backends
