// The command-line tools as a user runs them: exit status, files written, messages.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_support.hpp"
#include "test_paths.hpp"

namespace {

using qarm::test::Outcome;

Outcome run(const std::string& command) { return qarm::test::run_command(command); }
std::string read(const std::string& path) { return qarm::test::read_whole_file(path); }
std::string replaced(const std::string& text, const std::string& from, const std::string& to) {
  return qarm::test::replace_first(text, from, to);
}

// The paper's S2 shortened to `duration`, referring to the shipped robot and gains.
std::string short_s2(const std::string& duration) {
  std::string text = read(qarm::test::source_path("config/scenarios/paper_sim_s2.yaml"));
  text = replaced(text, "../robots/qarm.yaml", qarm::test::source_path("config/robots/qarm.yaml"));
  text = replaced(text, "../gains/paper_sim.yaml", qarm::test::source_path("config/gains/paper_sim.yaml"));
  return replaced(text, "duration_s: 60", "duration_s: " + duration);
}

const std::string kSim = qarm::test::binary_path("daemon/qarm-sim");
const std::string kModel = qarm::test::binary_path("daemon/qarm-model");
const std::string kSweep = qarm::test::binary_path("daemon/qarm-sweep");

TEST(QarmSimCli, WritesTelemetryAndSummaryAndExitsZero) {
  const std::string scenario = qarm::test::write_file("s2.yaml", short_s2("0.5"));
  const auto out = qarm::test::scratch_directory() / "out";
  const Outcome o = run(kSim + " " + scenario + " --out " + out.string());
  ASSERT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("no fault"), std::string::npos);
  std::ifstream csv(out / "telemetry.csv");
  std::string line;
  long rows = 0;
  std::getline(csv, line);
  EXPECT_EQ(line.substr(0, 30), "t,xd_1,q_1,e_1,bound_1,dq_1,dq");
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 250);  // 0.5 s / 0.2 ms = 2500 cycles, every 10th written
  const auto summary = nlohmann::json::parse(read((out / "summary.json").string()));
  EXPECT_TRUE(summary["fault"].is_null());
  EXPECT_EQ(summary["samples"], 250);
  EXPECT_EQ(summary["cycles"], 2500);
  EXPECT_DOUBLE_EQ(summary["sim_seconds"].get<double>(), 0.5);
  EXPECT_EQ(summary["joints"].size(), 4u);
}

TEST(QarmSimCli, AStartTheEnvelopeCannotCarryExitsSixWithOneLine) {
  const auto out = qarm::test::scratch_directory() / "refused";
  const Outcome o = run(kSim + " " + qarm::test::source_path("config/scenarios/qarm_hw.yaml") +
                        " --initial-q=0,0.95,-0.9,0 --out " + out.string());
  EXPECT_EQ(o.status, 6) << o.output;
  EXPECT_NE(o.output.find("qarm-sim: start refused before any torque: joint 2: "), std::string::npos) << o.output;
  EXPECT_EQ(std::count(o.output.begin(), o.output.end(), '\n'), 1) << o.output;
}

TEST(QarmSimCli, AFaultedRunExitsNonZeroAndNamesTheFault) {
  std::string text = short_s2("1");
  text = replaced(text, "period_s: 0.0002", "period_s: 0.002");
  text = replaced(text, "q_rad: [0.0, 0.1, 0.1, 0.0]", "q_rad: [0.0, 0.3, 0.3, 0.0]");
  text = replaced(text, "substeps: 1 ", "substeps: 10 ");
  const std::string scenario = qarm::test::write_file("s1_500hz.yaml", text);
  // The paper's law at 500 Hz as it is (the supervisor observing): its own velocity barrier.
  const auto out = qarm::test::scratch_directory() / "out";
  const Outcome o = run(kSim + " " + scenario + " --supervisor observe --out " + out.string());
  EXPECT_EQ(o.status, 1) << o.output;
  EXPECT_NE(o.output.find("FAULT at t ="), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("supervisor: observed only; it would have stopped the run at t ="), std::string::npos)
      << o.output;
  const auto summary = nlohmann::json::parse(read((out / "summary.json").string()));
  EXPECT_EQ(summary["fault"]["reason"], "velocity_barrier");
  EXPECT_EQ(summary["fault"]["joint"], 3);
  EXPECT_EQ(summary["supervisor"]["mode"], "observe");
  EXPECT_EQ(summary["supervisor"]["observed"]["first"]["reason"], "velocity_limit");
  EXPECT_LE(summary["supervisor"]["observed"]["first"]["time"].get<double>(), summary["fault"]["time"].get<double>())
      << "the supervisor would have stopped the run no later than the law's barrier did";
  // As qarmd runs it (the default): the supervisor stops it first, at Q4's hard velocity limit.
  const auto enforced = qarm::test::scratch_directory() / "enforced";
  const Outcome e = run(kSim + " " + scenario + " --out " + enforced.string());
  EXPECT_EQ(e.status, 1) << e.output;
  const auto stopped = nlohmann::json::parse(read((enforced / "summary.json").string()));
  EXPECT_EQ(stopped["supervisor"]["mode"], "enforce");
  EXPECT_TRUE(stopped["supervisor"]["observed"].is_null());
  EXPECT_EQ(stopped["fault"]["reason"], "velocity_limit");
  EXPECT_EQ(stopped["fault"]["joint"], 4);
}

TEST(QarmSimCli, ABadScenarioExitsTwoNamingFileLineAndKey) {
  const std::string text = replaced(short_s2("1"), "substeps: 1 ", "substeps: 0 ");
  const std::string scenario = qarm::test::write_file("bad.yaml", text);
  const Outcome o = run(kSim + " " + scenario + " --out " + (qarm::test::scratch_directory() / "o").string());
  EXPECT_EQ(o.status, 2);
  std::istringstream lines(text);
  std::string l;
  int line_number = 0;
  for (int n = 1; std::getline(lines, l); ++n) {
    if (l.find("substeps: 0") != std::string::npos) line_number = n;
  }
  EXPECT_NE(o.output.find(scenario + ":" + std::to_string(line_number) + ":"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("key 'plant.substeps'"), std::string::npos) << o.output;
  EXPECT_NE(o.output.find("in [1, 1000]"), std::string::npos) << o.output;
}

TEST(QarmModelCli, PrintsDynamicsAsJson) {
  const Outcome o = run(kModel + " --robot " + qarm::test::source_path("config/robots/qarm.yaml") +
                        " --q 0,0,0,0 --dq 0,1,0,0 --json");
  ASSERT_EQ(o.status, 0) << o.output;
  const auto j = nlohmann::json::parse(o.output);
  EXPECT_NEAR(j["end_effector_position_m"][0].get<double>(), 0.45, 1e-12);
  EXPECT_NEAR(j["end_effector_position_m"][2].get<double>(), 0.49, 1e-12);
  EXPECT_EQ(j["mass_matrix_kg_m2"].size(), 4u);
  EXPECT_LT(j["gravity_torque_nm"][1].get<double>(), 0.0);
  EXPECT_EQ(j["coriolis_torque_nm"].size(), 4u);
}

TEST(QarmModelCli, RefusesAWrongNumberOfAngles) {
  const Outcome o = run(kModel + " --robot " + qarm::test::source_path("config/robots/qarm.yaml") + " --q 0,0");
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.output.find("need 4 values"), std::string::npos) << o.output;
}

TEST(QarmSweepCli, RunsTheGridAndWritesARowPerRun) {
  const auto out = qarm::test::scratch_directory() / "grid";
  const Outcome o = run(kSweep + " " + qarm::test::source_path("config/scenarios/qarm_sim_500hz.yaml") +
                        " --grid q2=0.1,0.2 --grid q3=-0.1 --duration 1.5 --jobs 2 --out " + out.string());
  ASSERT_EQ(o.status, 0) << o.output;
  EXPECT_NE(o.output.find("2 runs: 2 passed, 0 faulted"), std::string::npos) << o.output;
  std::ifstream csv(out / "runs.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.substr(0, 35), "run,gains,seed,q0_1,q0_2,q0_3,q0_4,");
  long rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 2);
  const auto summary = nlohmann::json::parse(read((out / "summary.json").string()));
  EXPECT_EQ(summary["passed"], 2);
}

TEST(QarmSweepCli, AFailedRunMakesTheExitStatusOne) {
  const auto out = qarm::test::scratch_directory() / "grid";
  const Outcome o = run(kSweep + " " + qarm::test::source_path("config/scenarios/qarm_sim_500hz.yaml") + " --gains " +
                        qarm::test::source_path("config/gains/baseline_classic_ppc.yaml") +
                        " --grid q3=0.5 --duration 0.2 --out " + out.string());
  EXPECT_EQ(o.status, 1) << o.output;
  EXPECT_NE(o.output.find("1 faulted"), std::string::npos) << o.output;
}

TEST(QarmSweepCli, RefusesAMalformedGrid) {
  const std::string scenario = qarm::test::source_path("config/scenarios/qarm_sim_500hz.yaml");
  const std::string out = (qarm::test::scratch_directory() / "grid").string();
  for (const char* bad : {"q2=0:1", "x2=0.1", "q2=a,b", "q9=0.1", "q2=3.0"}) {
    const Outcome o = run(kSweep + " " + scenario + " --grid " + bad + " --out " + out);
    EXPECT_EQ(o.status, 2) << bad << ": " << o.output;
    EXPECT_NE(o.output.find("qarm-sweep: "), std::string::npos) << o.output;
  }
}

}  // namespace
