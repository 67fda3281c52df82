// Zero heap allocations in the cycle: the controller step, the plant, the whole closed loop.

#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "allocation_counter.hpp"
#include "command_client.hpp"
#include "daemon_test_support.hpp"
#include "fake_hil_board.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/config/scenario.hpp"
#include "qarm/daemon/backends/simulated_backend.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/offline/simulation.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"
#include "qarm/stream/stream_client.hpp"
#include "test_paths.hpp"

namespace qarm::daemon::loop {
namespace {

config::Scenario s2_at_500hz() {
  config::Scenario s = config::load_scenario(test::source_path("config/scenarios/paper_sim_s2.yaml"));
  s.period_ns = 2'000'000;
  s.controller.ppc.control_period_s = 0.002;
  s.plant.substeps = 10;
  return s;
}

// Drops what the loop records; the offline runs' telemetry is not what is counted here.
class DiscardingSink final : public TelemetrySink {
 public:
  bool push(const TelemetryRecord& /*record*/) noexcept override { return true; }
  bool push(const LoopEvent& /*event*/) noexcept override { return true; }
  void close() noexcept override {}
};

/// `scenario` run for `cycles` periods through the loop qarm-sim runs (the loop and the
/// simulated backend built first); the allocations of the whole run: start-up, every cycle,
/// the end. `faults` says whether the run is to end on a fault.
long allocations_during_run(config::Scenario scenario, long cycles, bool faults = false,
                            SupervisorMode mode = SupervisorMode::Enforce) {
  scenario.duration_s = static_cast<double>(cycles) * scenario.period_s();
  const config::DaemonConfig c = offline::offline_config(scenario);
  VirtualClock clock;
  backends::SimulatedBackend backend(c.scenario, clock);
  DiscardingSink sink;
  const std::unique_ptr<ControlLoop> made =
      setup::make_loop(c, backend, clock, sink, &backend, nullptr, LoopOptions{mode});
  ControlLoop& loop = *made;
  test::start_counting_allocations_on_this_thread();
  loop.run();
  const long count = test::stop_counting_allocations_on_this_thread();
  EXPECT_EQ(loop.fault().has_value(), faults)
      << (loop.fault() ? telemetry::describe(loop.fault()->finding) + " at t = " + std::to_string(loop.fault()->t_s)
                       : "");
  if (!faults) {
    EXPECT_EQ(loop.cycles(), cycles) << "the run ended early: the cycles counted are not the ones asked for";
  }
  return count;
}

TEST(Allocation, CounterSeesAnAllocation) {
  test::start_counting_allocations();
  std::vector<double> v(100);
  asm volatile("" : : "g"(v.data()) : "memory");  // keep the allocation from being elided
  const long count = test::stop_counting_allocations();
  EXPECT_GE(count, 1);
}

TEST(Allocation, ClosedLoopCyclesDoNotAllocate) { EXPECT_EQ(allocations_during_run(s2_at_500hz(), 5000), 0); }

TEST(Allocation, EveryAlphaDotMethodAndAdaptiveDiscretisationIsAllocationFree) {
  using controller::AdaptiveDiscretisation;
  using controller::AlphaDotMethod;
  for (const auto method :
       {AlphaDotMethod::BackwardDifference, AlphaDotMethod::ModelPrediction, AlphaDotMethod::ConsistentPrediction}) {
    for (const auto adaptive : {AdaptiveDiscretisation::ExplicitEuler, AdaptiveDiscretisation::ImplicitEuler,
                                AdaptiveDiscretisation::Exponential}) {
      config::Scenario s = s2_at_500hz();
      s.controller.ppc.alphadot = method;
      s.controller.ppc.adaptive = adaptive;
      s.controller.ppc.alphadot_filter_time_constant_s = method == AlphaDotMethod::BackwardDifference ? 0.004 : 0.0;
      EXPECT_EQ(allocations_during_run(s, 1000), 0)
          << controller::to_string(method) << " / " << controller::to_string(adaptive);
    }
  }
}

TEST(Allocation, PlantWithEveryEffectOnIsAllocationFree) {
  config::Scenario s = s2_at_500hz();
  s.plant.friction = true;
  s.plant.torque_saturation = true;
  s.plant.encoder_quantisation = true;
  s.plant.position_noise_counts = 0.5;
  s.plant.velocity_noise_rad_s = 0.001;
  // Rotor inertia and payload in the plant and, so that the law can hold the arm, in its model.
  s.plant.true_model = {true, 0.2};
  s.controller_model = s.plant.true_model;
  s.plant.nominal_model = s.plant.true_model;
  // Observed only: whatever the supervisor finds on the paper's gains here, the run goes on, and
  // so does the count.
  EXPECT_EQ(allocations_during_run(s, 2000, false, SupervisorMode::Observe), 0);
}

TEST(Allocation, ShippedSampledLawAndEstimatorAreAllocationFree) {
  // Secant step, demand cap, coupling-aware clipping, anti-windup, friction compensation, and
  // the velocity observer: every option beyond the paper, as shipped.
  for (const char* file : {"config/scenarios/qarm_sim_500hz.yaml", "config/scenarios/qarm_hw.yaml"}) {
    const config::Scenario s = config::load_scenario(test::source_path(file));
    EXPECT_EQ(allocations_during_run(s, 2000), 0) << file;
  }
  // The estimators, on a run that holds with them: the 500 Hz gains from S2's start with an
  // unquantised encoder.
  using controller::VelocityEstimatorKind;
  for (const auto kind : {VelocityEstimatorKind::Difference, VelocityEstimatorKind::TrackingObserver}) {
    config::Scenario s = config::load_scenario(test::source_path("config/scenarios/qarm_sim_500hz.yaml"));
    s.plant.encoder_quantisation = false;
    s.initial.position = Eigen::Vector4d(0.0, 0.1, 0.1, 0.0);
    s.velocity_estimator = {kind, 0.002, 100.0, 200.0, 1.0};
    EXPECT_EQ(allocations_during_run(s, 2000), 0) << controller::to_string(kind);
  }
}

TEST(Allocation, BaselineControllersAreAllocationFree) {
  for (const char* gains : {"config/gains/baseline_pd_gravity.yaml", "config/gains/baseline_computed_torque.yaml",
                            "config/gains/baseline_classic_ppc.yaml"}) {
    config::Scenario s = s2_at_500hz();
    config::use_gains(s, test::source_path(gains));
    EXPECT_EQ(allocations_during_run(s, 500), 0) << gains;
  }
}

TEST(Allocation, FaultPathDoesNotAllocate) {
  config::Scenario s = s2_at_500hz();
  s.initial.position[2] = 0.55;  // |e| near h_u lambda0 = 0.6 rad: the paper's gains fault at 2 ms
  EXPECT_EQ(allocations_during_run(s, 5000, true), 0);
}

TEST(Allocation, ARefusedStartDoesNotAllocate) {
  config::Scenario s = s2_at_500hz();
  s.initial.position[2] = 0.7;  // |e| > h_u lambda0 = 0.6 rad: refused before any torque (Remark 2)
  s.duration_s = 1.0;
  const config::DaemonConfig c = offline::offline_config(s);
  VirtualClock clock;
  backends::SimulatedBackend backend(c.scenario, clock);
  DiscardingSink sink;
  const std::unique_ptr<ControlLoop> made = setup::make_loop(c, backend, clock, sink, &backend, nullptr, LoopOptions{});
  ControlLoop& loop = *made;
  test::start_counting_allocations_on_this_thread();
  loop.run();
  EXPECT_EQ(test::stop_counting_allocations_on_this_thread(), 0);
  EXPECT_EQ(loop.start_refused().reason, telemetry::Reason::StartOutsideEnvelope);
  EXPECT_FALSE(loop.fault().has_value());
}

}  // namespace
}  // namespace qarm::daemon::loop

namespace qarm::daemon::loop {
namespace {

// Passes the plant through and counts the loop thread's allocations from its `first` read to
// its `last` (or, with last < 0, until the test sets `stop`).
class CountingHardware final : public hal::JointHardware {
 public:
  CountingHardware(hal::JointHardware& inner, long first_read, long last_read = -1)
      : inner_(inner), first_(first_read), last_(last_read) {}
  [[nodiscard]] int joint_count() const noexcept override { return inner_.joint_count(); }
  hal::HalStatus read(controller::JointState& state) noexcept override {
    if (reads_ == first_) {
      test::start_counting_allocations_on_this_thread();
      counting.store(true);
    }
    if (counting.load() && (reads_ == last_ || (last_ < 0 && stop.load()))) {
      counted.store(test::stop_counting_allocations_on_this_thread());
      counting.store(false);
    }
    ++reads_;
    return inner_.read(state);
  }
  hal::HalStatus write(const controller::JointVector& torque) noexcept override { return inner_.write(torque); }
  hal::HalStatus enable() noexcept override { return inner_.enable(); }
  hal::HalStatus disable() noexcept override { return inner_.disable(); }
  [[nodiscard]] bool enabled() const noexcept override { return inner_.enabled(); }
  bool read_actuators(hal::ActuatorReadings& out) const noexcept override { return inner_.read_actuators(out); }
  [[nodiscard]] long reads() const noexcept { return reads_; }
  std::atomic<bool> counting{false}, stop{false};
  std::atomic<long> counted{-1};

 private:
  hal::JointHardware& inner_;
  long first_, last_;
  long reads_ = 0;
};

// qarmd on `c` (service mode, the command socket) on the simulated arm, behind hardware that
// counts the loop thread's allocations from its 20th read; constructed once it has run 30 cycles.
struct CountedService {
  explicit CountedService(const config::DaemonConfig& c)
      : backend(c.scenario, clock),
        hardware(backend, 20),
        daemon(c, hardware, clock, &backend, test::quiet_options(c)) {
    daemon.start();
    test::wait_for_status(c.commands.socket_path, [](const nlohmann::json& x) { return x.value("cycle", 0L) > 30; });
  }
  // Ends the counting at the loop's next read, then qarmd.
  service::DaemonResult finish() {
    hardware.stop.store(true);
    EXPECT_TRUE(test::wait_until([&] { return hardware.counted.load() >= 0; })) << "the counting never ended";
    daemon.request_stop();
    return daemon.join();
  }

  VirtualClock clock;
  backends::SimulatedBackend backend;
  CountingHardware hardware;
  service::Daemon daemon;
};

/// `collision`: the run is to end latched in the reflex, not faultless.
long loop_thread_allocations(config::DaemonConfig c, LoopClock& clock, long first, long last, bool collision = false) {
  std::unique_ptr<CountingHardware> counter;
  const service::DaemonResult r =
      test::run_daemon(c, clock, [&](backends::SimulatedBackend& backend) -> hal::JointHardware& {
        counter = std::make_unique<CountingHardware>(backend, first, last);
        return *counter;
      });
  if (collision) {
    EXPECT_TRUE(r.fault && r.fault->finding.reason == telemetry::Reason::Collision);
  } else {
    EXPECT_FALSE(r.fault);
  }
  EXPECT_GT(counter->reads(), last) << "the run ended before the counted cycles did";
  return counter->counted.load();
}

TEST(Allocation, PerThreadCounterSeesOnlyItsOwnThread) {
  std::atomic<bool> go{false}, done{false};
  std::thread other([&] {
    while (!go.load()) std::this_thread::yield();
    for (int k = 0; k < 100; ++k) {
      std::vector<double> v(100);
      asm volatile("" : : "g"(v.data()) : "memory");
    }
    done.store(true);
  });
  test::start_counting_allocations_on_this_thread();
  go.store(true);
  while (!done.load()) std::this_thread::yield();
  const long others = test::stop_counting_allocations_on_this_thread();
  other.join();
  test::start_counting_allocations_on_this_thread();
  std::vector<double> mine(100);
  asm volatile("" : : "g"(mine.data()) : "memory");
  const long own = test::stop_counting_allocations_on_this_thread();
  EXPECT_EQ(others, 0);
  EXPECT_GE(own, 1);
}

TEST(Allocation, TheLoopThreadDoesNotAllocateWhileRunning) {
  VirtualClock clock;
  // 5000 cycles from 2 s on: the law, the supervisor, the plant, telemetry and event pushes.
  EXPECT_EQ(loop_thread_allocations(test::daemon_config(15.0), clock, 1000, 6000), 0);
}

// The collision reflex's cycles too: the detection (a wall above Q3 at 0.35 rad, met at about
// 1.85 s), the change of state and the compliant hold after it.
TEST(Allocation, TheLoopThreadDoesNotAllocateThroughACollisionAndTheReflex) {
  VirtualClock clock;
  config::DaemonConfig c = test::daemon_config(4.0);
  c.scenario.plant.walls = {sim::JointWall{2, 0.35, true, 2000.0, 5.0}};
  EXPECT_EQ(loop_thread_allocations(c, clock, 600, 1900, true), 0);
}

TEST(Allocation, TheLoopThreadDoesNotAllocateOnTheRealClockEither) {
  // What is counted is allocations, not timing: the run has no duration (periods a loaded
  // machine skips would shorten it) and ends when the counted reads are done; late cycles are
  // counted, not faults; the loop thread is not pinned to a CPU other tests may be busy on.
  config::DaemonConfig c = test::daemon_config(0.0);
  c.loop.clock = config::ClockKind::Real;
  c.loop.overruns = test::kCountOverrunsOnly;
  c.loop.cpu = -1;
  MonotonicClock clock;
  backends::SimulatedBackend backend(c.scenario, clock);
  CountingHardware counter(backend, 50, 650);
  service::Daemon d(c, counter, clock, &backend, test::quiet_options(c));
  d.start();
  const bool counted = test::wait_until([&] { return counter.counted.load() >= 0 || d.finished(); });
  d.request_stop();
  const service::DaemonResult r = d.join();
  ASSERT_TRUE(counted) << "the loop never ran the 600 counted cycles";
  EXPECT_FALSE(r.fault) << r.summary["fault"].dump();
  EXPECT_EQ(counter.counted.load(), 0);
}

TEST(Allocation, NoHeapAllocationInHilCycles) {
  // Through the hil backend on the fake HIL board, loaded by dlopen: the driver's hil_read and
  // hil_write_other (PWM drive) and the motor checks, 3000 cycles from 2 s on.
  const config::DaemonConfig c = test::hil_daemon_config(10.0);
  test::FakeHilBoard board(c);
  VirtualClock clock;
  CountingHardware counter(*board.driver, 1000, 4000);
  service::Daemon d(c, counter, clock, nullptr, test::quiet_options(c));
  d.start();
  const service::DaemonResult r = d.join();
  EXPECT_FALSE(r.fault) << r.summary["fault"].dump();
  EXPECT_GT(board.control.writes(), 4000) << "the torque was on in the counted cycles";
  EXPECT_EQ(counter.counted.load(), 0);
}

TEST(Allocation, TheLoopThreadDoesNotAllocateWhileStopping) {
  config::DaemonConfig c = test::daemon_config(2.0, false);  // stops from 2 s to 3 s
  VirtualClock clock;
  EXPECT_EQ(loop_thread_allocations(c, clock, 900, 1400), 0);
}

TEST(Allocation, TheLoopThreadDoesNotAllocateWhileTakingCommands) {
  using nlohmann::json;
  const config::DaemonConfig c = test::service_config();
  CountedService service(c);
  CountingHardware& hardware = service.hardware;
  const std::string& socket = c.commands.socket_path;
  const auto state_is = [](const char* s) {
    return [s](const json& x) { return x.value("state", std::string()) == s; };
  };
  const auto ok = [&](const json& request) {
    const json reply = test::request(socket, request);
    EXPECT_TRUE(reply.value("ok", false)) << request.dump() << " -> " << reply.dump();
    return reply;
  };
  ASSERT_TRUE(hardware.counting.load());
  // Every command the loop takes, each with its cycles after: start, hold, resume, a reload
  // and its blend, stop, a start with a new trajectory, moves, waypoints, and the stops.
  ok({{"cmd", "start"}});
  test::wait_for_status(socket, [](const json& x) { return x.value("t", 0.0) > 0.5; });
  ok({{"cmd", "hold"}});
  test::wait_for_status(socket, state_is("holding"));
  ok({{"cmd", "start"}});
  const json reloaded = ok({{"cmd", "reload"}, {"gains", test::source_path("config/gains/qarm_sim_500hz.yaml")}});
  const double at = reloaded.value("t", 0.0);
  test::wait_for_status(socket,
                        [&](const json& x) { return x.value("t", 0.0) > at + 0.3 && !x.value("blending", true); });
  ok({{"cmd", "stop"}});
  test::wait_for_status(socket, state_is("ready"));
  ok({{"cmd", "start"}, {"trajectory", test::source_path("config/trajectories/home.yaml")}});
  test::wait_for_status(socket, [](const json& x) { return x.value("runs", 0) == 2 && x.value("t", 0.0) > 0.3; });
  ok({{"cmd", "stop"}});
  test::wait_for_status(socket, state_is("ready"));
  // A move from ready (a new run) to its end and the hold it ends in, a move from holding, a
  // waypoint run to its last point.
  ok({{"cmd", "move-to"}, {"q_rad", {0.2, 0.4, 0.1, -0.2}}});
  test::wait_for_status(socket, state_is("holding"));
  ok({{"cmd", "home"}});
  test::wait_for_status(socket, [](const json& x) {
    return x.value("state", std::string()) == "holding" && x["joints"][1]["q_ref"].get<double>() == 0.0;
  });
  ok({{"cmd", "stop"}});
  test::wait_for_status(socket, state_is("ready"));
  ok({{"cmd", "start"}, {"trajectory", test::source_path("config/trajectories/pick_and_place.yaml")}});
  test::wait_for_status(socket, [](const json& x) { return x.value("runs", 0) == 4 && x.value("t", 0.0) > 14.2; });
  ok({{"cmd", "stop"}});
  test::wait_for_status(socket, state_is("ready"));
  const service::DaemonResult r = service.finish();
  EXPECT_EQ(r.exit_code, service::kExitOk);
  EXPECT_EQ(service.daemon.loop().reloads(), 1);
  EXPECT_EQ(service.daemon.loop().runs(), 4);
  EXPECT_EQ(hardware.counted.load(), 0);
}

// The streaming path: setpoints taken and refused, the state published every cycle, a stream
// gone silent slowing to rest.
TEST(Allocation, TheLoopThreadDoesNotAllocateWhileStreaming) {
  using nlohmann::json;
  config::DaemonConfig c = test::service_config();
  c.commands.stream_socket_path = (test::scratch_directory() / "stream.sock").string();
  // The loop runs as fast as it computes: no silence between two of the client's setpoints.
  c.commands.stream_timeout_s = 10.0;
  CountedService service(c);
  CountingHardware& hardware = service.hardware;
  const std::string& socket = c.commands.socket_path;
  ASSERT_TRUE(hardware.counting.load());
  const json started = test::request(socket, {{"cmd", "start"}, {"stream", true}});
  ASSERT_TRUE(started.value("ok", false)) << started.dump();
  const json running =
      test::wait_for_status(socket, [](const json& x) { return x.value("state", std::string()) == "running"; });
  stream::Client client(c.commands.stream_socket_path);
  ASSERT_TRUE(client.connected()) << client.error();
  const StreamCounters& counters = *service.daemon.stream_counters();
  const auto verdicts = [&] {
    long n = 0;
    for (const auto& v : counters.verdicts) n += v.load();
    return n;
  };
  const auto count = [&](StreamVerdict v) { return counters.verdicts[static_cast<std::size_t>(v)].load(); };
  stream::Setpoint sp;
  stream::Joints start{};
  for (std::size_t i = 0; i < 4; ++i) start[i] = running["joints"][i]["q_ref"].get<double>();
  for (std::uint64_t k = 1; k <= 300; ++k) {
    // Where it holds; every 50th a jump of 1 rad, refused. (The loop runs on as fast as it
    // computes between two setpoints: a moving stream would be refused for the reference's own
    // coasting, not for what it sends.)
    sp.sequence = k;
    sp.t_s = static_cast<double>(k - 1) * 0.002;
    sp.q = start;
    sp.q[1] += k % 50 == 0 ? 1.0 : 0.0;
    const long before = verdicts();
    ASSERT_TRUE(client.send(sp)) << client.error();
    // One setpoint a cycle: each is checked, none superseded.
    ASSERT_TRUE(test::wait_until([&] { return verdicts() > before; }, 20.0)) << k;
    client.latest();
  }
  EXPECT_EQ(count(StreamVerdict::Superseded), 0);
  // Silent now: slows to rest and holds.
  test::wait_for_status(socket, [](const json& x) { return x.value("stream", std::string()) == "held"; });
  const service::DaemonResult r = service.finish();
  EXPECT_EQ(r.exit_code, service::kExitOk);
  EXPECT_GT(count(StreamVerdict::Accepted), 0);
  EXPECT_GT(count(StreamVerdict::Jump) + count(StreamVerdict::OutsideLimits), 0) << "the jumps refused";
  EXPECT_GE(counters.timeouts.load(), 1);
  EXPECT_GT(counters.states_sent.load(), 0);
  EXPECT_EQ(hardware.counted.load(), 0);
}

}  // namespace
}  // namespace qarm::daemon::loop
