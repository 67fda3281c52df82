#include "qarm/daemon/offline/sweep.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "qarm/config/config_error.hpp"
#include "test_paths.hpp"

namespace qarm::daemon::offline {
namespace {

TEST(Sweep, ParsesRangesInclusiveOfTheEnd) {
  const auto v = parse_values("-0.5:0.5:0.1");
  ASSERT_EQ(v.size(), 11u);
  EXPECT_DOUBLE_EQ(v.front(), -0.5);
  EXPECT_DOUBLE_EQ(v[3], -0.2);
  EXPECT_DOUBLE_EQ(v.back(), 0.5);
  EXPECT_EQ(parse_values("0.1,0.3"), (std::vector<double>{0.1, 0.3}));
  EXPECT_EQ(parse_values("2"), std::vector<double>{2.0});
}

TEST(Sweep, RefusesMalformedValues) {
  EXPECT_THROW(parse_values("0.1,x"), std::invalid_argument);
  EXPECT_THROW(parse_values("0:1"), std::invalid_argument);
  EXPECT_THROW(parse_values("1:0:0.1"), std::invalid_argument);
  EXPECT_THROW(parse_values("0:1:0"), std::invalid_argument);
  EXPECT_THROW(parse_values(""), std::invalid_argument);
}

TEST(Sweep, ExpandsTheCartesianProductOverGainsAndSeeds) {
  SweepSpec spec;
  spec.base = config::load_scenario(test::source_path("config/scenarios/qarm_sim_500hz.yaml"));
  spec.axes = {{1, {-0.1, 0.0, 0.1}}, {2, {0.2, 0.3}}};
  spec.gain_files = {test::source_path("config/gains/qarm_sim_500hz.yaml"),
                     test::source_path("config/gains/baseline_pd_gravity.yaml")};
  spec.seeds = {1, 2};
  std::vector<config::Scenario> scenarios;
  const auto runs = expand_sweep(spec, scenarios);
  ASSERT_EQ(runs.size(), 24u);
  ASSERT_EQ(scenarios.size(), 24u);
  EXPECT_EQ(scenarios[23].controller.law, "pd_gravity");
  EXPECT_EQ(scenarios[23].plant.seed, 2u);
  EXPECT_DOUBLE_EQ(scenarios[23].initial.position[1], 0.1);
  EXPECT_DOUBLE_EQ(scenarios[23].initial.position[2], 0.3);
  EXPECT_EQ(scenarios[0].controller.ppc.torque_limits_nm.size(), 4u);
}

TEST(Sweep, RefusesPointsOutsideTheJointLimits) {
  SweepSpec spec;
  spec.base = config::load_scenario(test::source_path("config/scenarios/qarm_sim_500hz.yaml"));
  spec.axes = {{1, {2.0}}};
  std::vector<config::Scenario> scenarios;
  EXPECT_THROW(expand_sweep(spec, scenarios), std::invalid_argument);
  spec.axes = {{7, {0.0}}};
  EXPECT_THROW(expand_sweep(spec, scenarios), std::invalid_argument);
}

TEST(Sweep, WritesARowPerRunAndCountsFailures) {
  SweepSpec spec;
  spec.base = config::load_scenario(test::source_path("config/scenarios/qarm_sim_500hz.yaml"));
  spec.base.duration_s = 0.5;
  spec.axes = {{1, {0.0}}, {2, {0.0, 0.7}}};                                        // e(0) = 0, and -0.7 rad on Q3
  spec.gain_files = {test::source_path("config/gains/baseline_classic_ppc.yaml")};  // needs |e(0)| < 0.2
  std::vector<long> reported;  // the workers' calls, one at a time, counting up
  const auto runs = run_sweep(spec, 2, [&](long done, long total, long) {
    reported.push_back(done);
    EXPECT_EQ(total, 2);
  });
  EXPECT_EQ(reported, (std::vector<long>{1, 2}));
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_TRUE(runs[0].passed());
  EXPECT_FALSE(runs[1].passed());
  ASSERT_TRUE(runs[1].result.fault.has_value());
  EXPECT_EQ(runs[1].result.fault->finding.reason, telemetry::Reason::PositionBarrier);
  const std::string row = sweep_csv_row(runs[1]);
  EXPECT_NE(row.find(",0,0,3,position_barrier"), std::string::npos) << row;  // not passed, t = 0, Q3
  const std::string header = sweep_csv_header(4);
  EXPECT_EQ(std::count(header.begin(), header.end(), ','), std::count(row.begin(), row.end(), ','));
  const auto summary = sweep_summary(runs, 1.0);
  EXPECT_EQ(summary["runs"], 2);
  EXPECT_EQ(summary["passed"], 1);
  EXPECT_EQ(summary["faulted"], 1);
  EXPECT_EQ(summary["failures"].size(), 1u);
}

TEST(Sweep, TakesPlantOptionsAsAxes) {
  SweepSpec spec;
  spec.base = config::load_scenario(test::source_path("config/scenarios/qarm_sim_500hz.yaml"));
  spec.axes = {{0, {0.0, 0.175, 0.35}, "payload_kg"}, {0, {0.5, 1.5}, "friction_scale"}, {2, {0.1}}};
  std::vector<config::Scenario> scenarios;
  const auto runs = expand_sweep(spec, scenarios);
  ASSERT_EQ(runs.size(), 6u);
  EXPECT_DOUBLE_EQ(scenarios[5].plant.true_model.payload_kg, 0.35);
  EXPECT_EQ(scenarios[5].plant.friction_scale, std::vector<double>{1.5});
  EXPECT_DOUBLE_EQ(scenarios[5].initial.position[2], 0.1);
  EXPECT_DOUBLE_EQ(scenarios[5].controller_model.payload_kg, spec.base.controller_model.payload_kg);  // law unchanged
  EXPECT_EQ(runs[5].plant_values, (std::vector<double>{0.35, 1.5}));
  const std::string header = sweep_csv_header(4, plant_axis_keys(spec));
  EXPECT_NE(header.find(",q0_4,plant.payload_kg,plant.friction_scale,passed"), std::string::npos) << header;
  // A value outside the key's rule, or a key the plant does not have, is refused naming it.
  spec.axes = {{0, {0.5}, "payload_kg"}};
  try {
    expand_sweep(spec, scenarios);
    ADD_FAILURE() << "a 0.5 kg payload was accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("payload_max_kg"), std::string::npos) << e.what();
  }
  spec.axes = {{0, {1.0}, "no_such_key"}};
  EXPECT_THROW(expand_sweep(spec, scenarios), config::ConfigError);
}

}  // namespace
}  // namespace qarm::daemon::offline
