// The collision reflex (docs/safety.md) in qarmd's loop on the simulated plant and the virtual
// clock: config/qarmd.yaml's run with a wall in Q3's way. Each reaction is tested against the
// same run without it: the law pressing on the wall, where nothing else stops it soon.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "command_client.hpp"
#include "daemon_test_support.hpp"
#include "qarm/daemon/backends/simulated_backend.hpp"
#include "service_fixture.hpp"

namespace qarm::daemon::service {
namespace {

constexpr int kQ3 = 2;
constexpr double kPeriodS = 0.002;

/// Passes the plant through and keeps, each cycle, the torque the wall puts on Q3 and Q3's angle.
class ContactRecorder final : public hal::JointHardware {
 public:
  explicit ContactRecorder(backends::SimulatedBackend& backend) : backend_(backend) {}
  [[nodiscard]] int joint_count() const noexcept override { return backend_.joint_count(); }
  hal::HalStatus read(controller::JointState& state) noexcept override {
    const hal::HalStatus status = backend_.read(state);
    backend_.plant().contact_torque(contact_);
    wall_nm.push_back(std::abs(contact_[kQ3]));
    q3.push_back(backend_.plant().true_state().position[kQ3]);
    return status;
  }
  hal::HalStatus write(const controller::JointVector& torque) noexcept override { return backend_.write(torque); }
  hal::HalStatus enable() noexcept override { return backend_.enable(); }
  hal::HalStatus disable() noexcept override { return backend_.disable(); }
  [[nodiscard]] bool enabled() const noexcept override { return backend_.enabled(); }

  std::vector<double> wall_nm;  ///< one a read: the start-up read, then one a cycle
  std::vector<double> q3;

 private:
  backends::SimulatedBackend& backend_;
  controller::JointVector contact_;
};

/// config/qarmd.yaml with a wall above Q3 at `wall_rad`: its reference, 0.5 sin(2 pi t / 15),
/// rises through 0.35 rad at about 0.15 rad/s (the tool at about 0.05 m/s) and peaks at 0.5 rad at
/// t = 3.75 s.
config::DaemonConfig wall_config(bool reflex, double wall_rad = 0.35, double duration_s = 4.0) {
  config::DaemonConfig c = test::daemon_config(duration_s);
  c.scenario.plant.walls = {sim::JointWall{kQ3, wall_rad, true, 2000.0, 5.0}};
  c.safety.collision.enabled = reflex;
  return c;
}

struct ContactRun {
  DaemonResult result;
  std::vector<double> wall_nm, q3;
  long first_contact = -1;  ///< the first cycle the wall pushes
  /// The first cycle the wall pushes harder than `nm`, or -1.
  [[nodiscard]] long first_above(double nm) const {
    const auto k = std::find_if(wall_nm.begin(), wall_nm.end(), [nm](double f) { return f > nm; });
    return k == wall_nm.end() ? -1 : static_cast<long>(k - wall_nm.begin());
  }
  /// Cycles from `from` on in which the wall pushes harder than `nm`.
  [[nodiscard]] long pressing(long from, double nm) const {
    long n = 0;
    for (std::size_t k = static_cast<std::size_t>(std::max(0L, from)); k < wall_nm.size(); ++k) n += wall_nm[k] > nm;
    return n;
  }
};

ContactRun run_into_the_wall(const config::DaemonConfig& c) {
  loop::VirtualClock clock;
  std::unique_ptr<ContactRecorder> recorder;
  ContactRun run;
  run.result = test::run_daemon(c, clock, [&](backends::SimulatedBackend& backend) -> hal::JointHardware& {
    recorder = std::make_unique<ContactRecorder>(backend);
    return *recorder;
  });
  // Read k is the start-up read for k = 0, cycle k - 1 after.
  for (std::size_t k = 1; k < recorder->wall_nm.size(); ++k) {
    run.wall_nm.push_back(recorder->wall_nm[k]);
    run.q3.push_back(recorder->q3[k]);
  }
  const auto first = std::find_if(run.wall_nm.begin(), run.wall_nm.end(), [](double f) { return f > 0.0; });
  run.first_contact = first == run.wall_nm.end() ? -1 : first - run.wall_nm.begin();
  return run;
}

long detection_cycle(const DaemonResult& r) {
  for (const auto& t : r.summary["transitions"]) {
    if (t["cause"] == "collision") return t["cycle"].get<long>();
  }
  return -1;
}

constexpr double kQ3ThresholdNm = 1.3;  ///< safety.collision.threshold_nm's default for Q3
constexpr double kPressingNm = 1.5;     ///< 3.75 N at the tool, 0.4 m from Q3

// Without the reflex the law keeps its promise against the wall: with the wall 3 mrad below the
// reference's peak (inside the envelope), nothing stops it, and it presses on for as long as the
// reference stays past the wall. (About 1 N m on Q3, under its collision threshold: the reflex does
// not see this press either; docs/safety.md.)
TEST(CollisionReflex, WithoutItTheLawPressesOnAWallJustInsideTheEnvelope) {
  const ContactRun run = run_into_the_wall(wall_config(false, 0.497, 6.0));
  ASSERT_GE(run.first_contact, 0) << "the reference reaches the wall";
  EXPECT_FALSE(run.result.fault) << run.result.summary["transitions"].dump();
  EXPECT_GT(static_cast<double>(run.pressing(run.first_contact, 0.5)) * kPeriodS, 0.1)
      << "more than 0.5 N m on the wall for longer than 100 ms, unstopped; peak "
      << *std::max_element(run.wall_nm.begin(), run.wall_nm.end());
}

// A wall in the way of the rising reference: seen within 40 ms of its push passing Q3's threshold
// (the observer's lag at K = 50 /s, 20 ms, and its bias from the model's error, about 0.25 N m the
// other way here, add up to that; before, the push is below what it tells from the model), the run
// abandoned; 60 ms after the detection the push is under 5 N at the tool, and nothing presses
// longer than 100 ms. Held to the end of the run with the torque on, then off at its duration.
TEST(CollisionReflex, TheHoldLetsGoOfAWallInTheWayWithinAHundredMilliseconds) {
  const ContactRun run = run_into_the_wall(wall_config(true));
  ASSERT_GE(run.first_contact, 0);
  const long detected = detection_cycle(run.result);
  ASSERT_GE(detected, 0) << run.result.summary["transitions"].dump();
  const long pushed = run.first_above(kQ3ThresholdNm);
  ASSERT_GE(pushed, 0);
  EXPECT_GE(detected, run.first_contact) << "no detection before the contact";
  EXPECT_LE(static_cast<double>(detected - pushed) * kPeriodS, 0.040 + 1e-9)
      << "contact at cycle " << run.first_contact << ", past the threshold at " << pushed << ", detected at "
      << detected;
  ASSERT_TRUE(run.result.fault);
  EXPECT_EQ(run.result.fault->finding.reason, telemetry::Reason::Collision);
  EXPECT_EQ(run.result.fault->finding.joint, kQ3);
  const auto at = static_cast<std::size_t>(detected + 30);
  ASSERT_LT(at, run.wall_nm.size());
  EXPECT_LT(run.wall_nm[at], kPressingNm) << "60 ms after the detection";
  EXPECT_LE(static_cast<double>(run.pressing(run.first_contact, kPressingNm)) * kPeriodS, 0.1);
  const auto& t = run.result.summary["transitions"];
  EXPECT_EQ(t.back()["from"], "reflex") << t.dump();
  EXPECT_EQ(t.back()["cause"], "duration_reached");
}

// Back off: the same contact, and the arm then moves away from the wall by about
// safety.collision.back_off_rad, leaving it; the hold stays on it.
TEST(CollisionReflex, BackOffLeavesTheWallTheHoldStaysOnIt) {
  config::DaemonConfig c = wall_config(true);
  c.safety.collision.reaction = config::CollisionReaction::BackOff;
  c.safety.collision.back_off_rad = 0.03;
  const ContactRun backed = run_into_the_wall(c);
  const ContactRun held = run_into_the_wall(wall_config(true));
  ASSERT_GE(detection_cycle(backed.result), 0);
  EXPECT_LT(backed.q3.back(), 0.35 - 0.01) << "off the wall";
  EXPECT_LT(backed.q3.back(), held.q3.back() - 0.01) << "further from the wall than the hold leaves it";
  EXPECT_EQ(backed.wall_nm.back(), 0.0);
  EXPECT_GT(held.q3.back(), 0.35 - 0.005) << "the hold stays where it met the wall";
}

// The observer takes whatever pushes on the arm for a contact: an unmodelled payload at the rated
// 0.35 kg, held at home, is one (seen at T_p, where the thresholds drop to their own). Declared (a
// start's payload_kg), the law's model carries it and it is not: the run holds its 6 s.
TEST(CollisionReflex, AnUndeclaredPayloadIsAPushADeclaredOneIsNot) {
  config::DaemonConfig c = test::daemon_config(6.0);
  c.scenario.initial.position.setZero();
  c.scenario.trajectory.assign(4, controller::JointTrajectory{});  // hold home
  c.scenario.plant.true_model.payload_kg = 0.35;
  loop::VirtualClock clock;
  const DaemonResult undeclared = test::run_daemon(c, clock);
  EXPECT_GE(detection_cycle(undeclared), 0) << undeclared.summary["transitions"].dump();
  c.scenario.controller_model.payload_kg = 0.35;
  loop::VirtualClock clock2;
  const DaemonResult declared = test::run_daemon(c, clock2);
  EXPECT_EQ(detection_cycle(declared), -1) << declared.summary["transitions"].dump();
  EXPECT_FALSE(declared.fault) << declared.summary["transitions"].dump();
  EXPECT_EQ(declared.cycles, 3000) << "the declared run started and held its 6 s";
}

}  // namespace
}  // namespace qarm::daemon::service

namespace qarm::daemon::service {
namespace {

/// A service on config/qarmd.yaml with the wall above Q3 at 0.35 rad, started and run into it.
nlohmann::json latch_a_collision(Service& s) {
  s.status([](const nlohmann::json& st) { return st.value("cycle", 0L) > 10; });
  EXPECT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  return s.status([](const nlohmann::json& x) { return x.value("state", "") == "reflex"; });
}

config::DaemonConfig service_with_a_wall() {
  config::DaemonConfig c = test::service_config();
  c.scenario.plant.walls = {sim::JointWall{kQ3, 0.35, true, 2000.0, 5.0}};
  return c;
}

// In a service a collision latches: start, hold, move-to and home are refused with
// collision_latched until clear-fault, a reload swaps the law at once (there is nothing to blend
// from), and clear-fault hands the arm back to the law where it stands (a new run, holding),
// from where a move away from the wall goes, and a later reload blends again.
TEST(CollisionReflex, AServiceLatchesUntilClearFault) {
  Service s(service_with_a_wall());
  const nlohmann::json latched = latch_a_collision(s);
  EXPECT_EQ(latched["fault"]["reason"], "collision") << latched.dump();
  EXPECT_EQ(latched["fault"]["joint"], kQ3 + 1);
  EXPECT_EQ(latched["collisions"], 1);
  for (const nlohmann::json& refused :
       {nlohmann::json{{"cmd", "start"}}, nlohmann::json{{"cmd", "hold"}}, nlohmann::json{{"cmd", "home"}},
        nlohmann::json{{"cmd", "move-to"}, {"q_rad", {0.0, 0.0, 0.0, 0.0}}}}) {
    const nlohmann::json answer = s.ask(refused);
    EXPECT_FALSE(answer.value("ok", true)) << answer.dump();
    EXPECT_EQ(answer.value("reason", ""), "collision_latched") << answer.dump();
  }
  const nlohmann::json swapped = s.ask({{"cmd", "reload"}});
  ASSERT_TRUE(swapped.value("ok", false)) << swapped.dump();
  EXPECT_EQ(swapped.value("result", ""), "swapped") << swapped.dump();
  const nlohmann::json cleared = s.ask({{"cmd", "clear-fault"}});
  ASSERT_TRUE(cleared.value("ok", false)) << cleared.dump();
  const nlohmann::json held = s.status([](const nlohmann::json& x) { return x.value("state", "") == "holding"; });
  EXPECT_EQ(held["runs"], 2);
  EXPECT_LT(std::abs(held["joints"][kQ3]["e"].get<double>()), held["joints"][kQ3]["envelope"].get<double>());
  const nlohmann::json moved = s.ask({{"cmd", "move-to"}, {"q_rad", {0.0, 0.2, 0.2, 0.0}}});
  EXPECT_TRUE(moved.value("ok", false)) << moved.dump();
  s.status([](const nlohmann::json& x) { return x.value("state", "") == "holding" && x.value("t", 0.0) > 3.0; });
  const nlohmann::json blended = s.ask({{"cmd", "reload"}});
  EXPECT_EQ(blended.value("result", ""), "blending") << blended.dump();
  const nlohmann::json last = s.status([](const nlohmann::json&) { return true; });
  EXPECT_EQ(last["faults"], 0) << "a collision is latched, not a fault";
  EXPECT_EQ(last["faults_cleared"], 0);
  EXPECT_EQ(s.finish().exit_code, kExitOk);
}

// A stop in the reflex takes the torque off at once and leaves the loop ready: the abandoned
// run is not picked up again in that cycle (its reference would have been far from the arm).
TEST(CollisionReflex, AStopInTheReflexTakesTheTorqueOffAndNothingElse) {
  Service s(service_with_a_wall());
  latch_a_collision(s);
  const nlohmann::json stopped = s.ask({{"cmd", "stop"}});
  ASSERT_TRUE(stopped.value("ok", false)) << stopped.dump();
  EXPECT_EQ(stopped.value("result", ""), "stop_complete");
  const nlohmann::json ready = s.status([](const nlohmann::json& x) { return x.value("state", "") == "ready"; });
  const nlohmann::json later =
      s.status([&](const nlohmann::json& x) { return x.value("cycle", 0L) > ready.value("cycle", 0L) + 200; });
  EXPECT_EQ(later.value("state", ""), "ready") << later.dump();
  EXPECT_EQ(later["fault"]["reason"], "collision") << "the collision is still the last record, no fault after it";
  EXPECT_EQ(later["collisions"], 1);
  EXPECT_EQ(s.finish().exit_code, kExitOk);
}

}  // namespace
}  // namespace qarm::daemon::service
