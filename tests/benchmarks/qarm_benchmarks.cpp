// What one 2 ms cycle costs, piece by piece, on the QArm model: the law with its dynamics,
// the dynamics alone, the supervisor, the simulated plant, and a telemetry push.
//   build/release/tests/qarm-benchmarks
// docs/performance.md has the figures and the machine they were taken on.

#include <benchmark/benchmark.h>

#include <cmath>

#include "qarm/config/daemon_config.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/controller/chain_dynamics.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/trajectory.hpp"
#include "qarm/daemon/loop/supervisor.hpp"
#include "qarm/daemon/loop/telemetry_channel.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"
#include "qarm/sim_backend/plant.hpp"
#include "test_paths.hpp"

namespace {

using namespace qarm;

const config::DaemonConfig& shipped() {
  static const config::DaemonConfig c = config::load_daemon_config(test::source_path("config/qarmd.yaml"));
  return c;
}

// A state that moves along the reference with a small error, as in a tracking run.
void state_at(double t, const controller::ReferenceSample& ref, controller::JointState& s) {
  for (Eigen::Index i = 0; i < s.position.size(); ++i) {
    s.position[i] = ref.position[i] - 0.001 * std::sin(3.0 * t + static_cast<double>(i));
    s.velocity[i] = ref.velocity[i];
  }
}

void BM_ControllerStepWithDynamics(benchmark::State& bench) {
  const auto& c = shipped();
  controller::RigidBodyDynamics nominal(c.scenario.robot, c.scenario.controller_model);
  auto law = config::make_controller(c.scenario.controller, nominal);
  controller::JointState s;
  s.position = c.scenario.initial.position;
  s.velocity.setZero(4);
  controller::ReferenceSample ref;
  controller::JointVector tau = controller::JointVector::Zero(4);
  law->reset(s);
  long k = 0;
  for (auto _ : bench) {
    const double t = 2.0 + static_cast<double>(k++ % 25000) * 0.002;  // after T_p, over 50 s
    controller::evaluate_trajectory(c.scenario.trajectory, t, ref);
    state_at(t, ref, s);
    benchmark::DoNotOptimize(law->step(t, s, ref, tau));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ControllerStepWithDynamics);

void BM_DynamicsMassCoriolisGravity(benchmark::State& bench) {
  const auto& c = shipped();
  controller::RigidBodyDynamics dyn(c.scenario.robot, c.scenario.controller_model);
  controller::JointVector q = c.scenario.initial.position;
  controller::JointVector dq = controller::JointVector::Constant(4, 0.3);
  controller::JointMatrix m;
  controller::JointVector cdq, g;
  for (auto _ : bench) {
    q[1] += 1e-6;
    benchmark::DoNotOptimize(dyn.mass_matrix(q, m));
    benchmark::DoNotOptimize(dyn.coriolis_torques(q, dq, cdq));
    benchmark::DoNotOptimize(dyn.gravity_torques(q, g));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_DynamicsMassCoriolisGravity);

// The same three by the plant's recursive Newton-Euler passes, with its rotor inertia.
void BM_PlantDynamicsMassCoriolisGravity(benchmark::State& bench) {
  const auto& c = shipped();
  controller::ChainDynamics dyn(c.scenario.robot, c.scenario.plant.true_model);
  controller::JointVector q = c.scenario.initial.position;
  controller::JointVector dq = controller::JointVector::Constant(4, 0.3);
  controller::JointMatrix m;
  controller::JointVector cdq, g;
  for (auto _ : bench) {
    q[1] += 1e-6;
    benchmark::DoNotOptimize(dyn.evaluate(q, dq, m, cdq, g));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_PlantDynamicsMassCoriolisGravity);

void BM_SupervisorChecks(benchmark::State& bench) {
  const auto& c = shipped();
  const daemon::loop::LoopSettings settings = daemon::setup::loop_settings(c);
  daemon::loop::Supervisor sup(settings.safety, settings.robot, settings.law.performance, settings.period_s());
  controller::JointState s;
  s.position = c.scenario.initial.position;
  s.velocity.setZero(4);
  controller::ReferenceSample ref;
  controller::JointVector tau = controller::JointVector::Constant(4, 1.0);
  (void)sup.check_start(s);
  long k = 0;
  for (auto _ : bench) {
    const double t = 2.0 + static_cast<double>(k++ % 25000) * 0.002;
    controller::evaluate_trajectory(c.scenario.trajectory, t, ref);
    state_at(t, ref, s);
    benchmark::DoNotOptimize(sup.check_reading(t, s, ref));
    benchmark::DoNotOptimize(sup.check_command(tau));
  }
}
BENCHMARK(BM_SupervisorChecks);

// One 2 ms period of the simulated plant: the shipped RK4 substeps of the true dynamics (torque off,
// so the arm swings under gravity and friction).
void BM_PlantPeriod(benchmark::State& bench) {
  const auto& c = shipped();
  sim::SimulatedPlant plant(c.scenario.robot, c.scenario.plant, c.scenario.initial);
  const controller::JointVector tau = controller::JointVector::Zero(4);
  for (auto _ : bench) {
    if (!plant.advance(tau, 0.002)) {
      bench.SkipWithError("plant integration failed");
      break;
    }
  }
}
BENCHMARK(BM_PlantPeriod);

// One sample into the SPSC queue; emptied, untimed, before it fills.
void BM_TelemetryPush(benchmark::State& bench) {
  constexpr int kCapacity = 4096;
  daemon::loop::TelemetryChannel channel(kCapacity, 4, false);
  daemon::loop::TelemetryRecord record, out;
  record.sample.resize(4);
  out.sample.resize(4);
  int queued = 0;
  for (auto _ : bench) {
    benchmark::DoNotOptimize(channel.push(record));
    if (++queued == kCapacity) {
      bench.PauseTiming();
      while (channel.pop(out)) {
      }
      queued = 0;
      bench.ResumeTiming();
    }
  }
}
BENCHMARK(BM_TelemetryPush);

}  // namespace

BENCHMARK_MAIN();
