// The guarantees at a real 500 Hz on the shipped gains, over the grid of initial positions,
// and the paper's reproduction at the fine step.

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <thread>

#include "qarm/config/scenario.hpp"
#include "qarm/daemon/offline/sweep.hpp"
#include "randomizer.hpp"
#include "test_paths.hpp"

namespace qarm::daemon::offline {
namespace {

// `count` points of the grid q2, q3 in {-0.5, ..., 0.5} (all 121 at most), drawn without
// replacement.
std::vector<std::pair<double, double>> grid_subset(test::Randomizer& random) {
  std::vector<std::pair<double, double>> all;
  for (int a = -5; a <= 5; ++a) {
    for (int b = -5; b <= 5; ++b) all.emplace_back(a / 10.0, b / 10.0);
  }
  std::shuffle(all.begin(), all.end(), random.engine());
  all.resize(std::min(all.size(), static_cast<std::size_t>(random.count())));
  return all;
}

void expect_every_point_holds(const std::string& scenario_file, std::size_t count, std::uint64_t seed) {
  const config::Scenario base = config::load_scenario(test::source_path(scenario_file));
  test::Randomizer random(seed, static_cast<long>(count));
  // Each point expanded as qarm-sweep would, then all of them run on every core.
  std::vector<SweepRun> all;
  std::vector<config::Scenario> scenarios;
  for (const auto& [q2, q3] : grid_subset(random)) {
    SweepSpec spec;
    spec.base = base;
    spec.axes = {{1, {q2}}, {2, {q3}}};
    std::vector<config::Scenario> one;
    all.push_back(expand_sweep(spec, one).front());
    all.back().index = static_cast<long>(scenarios.size());
    scenarios.push_back(one.front());
  }
  run_expanded(all, scenarios, loop::SupervisorMode::Enforce,
               static_cast<int>(std::max(1U, std::thread::hardware_concurrency())), nullptr);
  for (const SweepRun& r : all) {
    EXPECT_TRUE(r.passed()) << scenario_file << " from q2 = " << r.initial_q[1] << ", q3 = " << r.initial_q[2]
                            << (r.result.fault
                                    ? std::string(": ") + std::string(to_string(r.result.fault->finding.reason))
                                    : "");
    EXPECT_EQ(r.result.cycles, base.cycles());
  }
}

TEST(Grid500Hz, ShippedGainsHoldOnASeededSubsetOfTheGrid) {
  expect_every_point_holds("config/scenarios/qarm_sim_500hz.yaml", 12, 2026);
}

TEST(Grid500Hz, HardwareGainsHoldOnASeededSubsetOfTheGrid) {
  expect_every_point_holds("config/scenarios/qarm_hw.yaml", 6, 7);
}

TEST(Grid500Hz, CornersOfTheGridHold) {
  const config::Scenario base = config::load_scenario(test::source_path("config/scenarios/qarm_sim_500hz.yaml"));
  SweepSpec spec;
  spec.base = base;
  spec.axes = {{1, {-0.5, 0.5}}, {2, {-0.5, 0.5}}};
  const auto runs = run_sweep(spec, static_cast<int>(std::max(1U, std::thread::hardware_concurrency())), nullptr);
  ASSERT_EQ(runs.size(), 4u);
  for (const SweepRun& r : runs) EXPECT_TRUE(r.passed()) << r.initial_q[1] << ", " << r.initial_q[2];
}

class FineReproduction : public ::testing::TestWithParam<const char*> {};

TEST_P(FineReproduction, PaperScenarioStaysInsideTheEnvelopeAfterTp) {
  const config::Scenario s =
      config::load_scenario(test::source_path(std::string("config/scenarios/") + GetParam() + ".yaml"));
  ASSERT_EQ(s.period_ns, 200'000);
  const SimulationResult r = run_simulation(s);
  ASSERT_FALSE(r.fault.has_value()) << to_string(r.fault->finding.reason);
  for (std::size_t i = 0; i < r.joints.size(); ++i) {
    EXPECT_EQ(r.joints[i].envelope_violations_after_tp, 0) << i + 1;
    EXPECT_EQ(r.joints[i].true_envelope_violations_after_tp, 0) << i + 1;
    EXPECT_EQ(r.joints[i].velocity_bound_violations, 0) << i + 1;
  }
}

INSTANTIATE_TEST_SUITE_P(PaperSimulation, FineReproduction, ::testing::Values("paper_sim_s1", "paper_sim_s3"));

}  // namespace
}  // namespace qarm::daemon::offline
