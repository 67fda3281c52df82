// qarm-sim: runs one scenario closed loop on the simulated plant, on a virtual clock, and
// writes DIR/telemetry.csv and DIR/summary.json.

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "qarm/config/config_error.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/config/scenario.hpp"
#include "qarm/daemon/apps/finite_number.hpp"
#include "qarm/daemon/apps/guarded_main.hpp"
#include "qarm/daemon/offline/simulation.hpp"
#include "qarm/daemon/telemetry/run_summary.hpp"

namespace {

void print_summary(const qarm::config::Scenario& s, const qarm::daemon::offline::SimulationResult& r) {
  std::printf(
      "%s: %.3f s simulated in %.3f s wall (%.1fx real time), %ld cycles of %.4g s, "
      "%ld samples\n",
      s.name.c_str(), r.sim_seconds, r.wall_seconds, r.wall_seconds > 0 ? r.sim_seconds / r.wall_seconds : 0.0,
      r.cycles, s.period_s(), r.samples);
  qarm::daemon::telemetry::print_joint_table(stdout, r.joints);
  qarm::daemon::telemetry::print_fault(stdout, r.fault);
  if (r.supervisor == qarm::daemon::loop::SupervisorMode::Enforce) {
    std::printf("supervisor: enforced, as in qarmd\n");
  } else if (r.observed.count == 0) {
    std::printf("supervisor: observed only; it found nothing\n");
  } else {
    const qarm::daemon::telemetry::Finding& f = r.observed.first;
    std::printf("supervisor: observed only; it would have stopped the run at t = %.3f s: %s (%ld cycles found)\n",
                r.observed.first_t_s, qarm::daemon::telemetry::describe(f).c_str(), r.observed.count);
  }
}

int run(int argc, char** argv) {
  CLI::App app{"Run a scenario closed loop on the simulated QArm, faster than real time."};
  std::string scenario_path;
  std::string out_dir;
  bool quiet = false;
  std::string gains_path;
  std::vector<double> initial_q;
  app.add_option("scenario", scenario_path, "Scenario file (config/scenarios/*.yaml)")->required();
  app.add_option("--gains", gains_path, "Gain file to use instead of the scenario's");
  app.add_option("--initial-q", initial_q, "Initial joint angles [rad] instead of the scenario's")
      ->delimiter(',')
      ->check(qarm::daemon::apps::finite_number());
  app.add_option("--out", out_dir, "Directory for telemetry.csv and summary.json")->required();
  app.add_flag("--quiet", quiet, "Do not print the summary table");
  std::string supervisor = "enforce";
  app.add_option("--supervisor", supervisor,
                 "enforce: the supervisor stops the run as qarmd's would; observe: it only reports where it would have")
      ->check(CLI::IsMember({"enforce", "observe"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  qarm::config::Scenario scenario;
  try {
    scenario = qarm::config::load_scenario(scenario_path);
    if (!gains_path.empty()) qarm::config::use_gains(scenario, gains_path);
    if (!initial_q.empty()) {
      if (static_cast<int>(initial_q.size()) != scenario.robot.joint_count()) {
        std::fprintf(stderr, "qarm-sim: --initial-q needs %d values\n", scenario.robot.joint_count());
        return 2;
      }
      for (std::size_t i = 0; i < initial_q.size(); ++i) {
        const auto& lim = scenario.robot.limits[i];
        if (initial_q[i] < lim.position_min_rad || initial_q[i] > lim.position_max_rad) {
          std::fprintf(stderr, "qarm-sim: --initial-q: joint %zu is outside its position limits\n", i + 1);
          return 2;
        }
        scenario.initial.position[static_cast<Eigen::Index>(i)] = initial_q[i];
      }
    }
  } catch (const qarm::config::ConfigError& e) {
    std::fprintf(stderr, "qarm-sim: configuration error: %s\n", e.what());
    return 2;
  }
  try {
    std::filesystem::create_directories(out_dir);
    qarm::daemon::telemetry::CsvTelemetryWriter csv((std::filesystem::path(out_dir) / "telemetry.csv").string(),
                                                    scenario.robot.joint_count());
    qarm::daemon::offline::SimulationOptions options;
    options.supervisor = *qarm::controller::value_in(qarm::daemon::loop::kSupervisorModeNames, supervisor);
    options.telemetry = &csv;
    const qarm::daemon::offline::SimulationResult result = qarm::daemon::offline::run_simulation(scenario, options);
    csv.close();
    nlohmann::json summary = qarm::daemon::telemetry::summary_json(
        result.joints, result.fault, result.cycles, result.samples, result.sim_seconds, result.wall_seconds);
    summary["supervisor"] = qarm::daemon::offline::supervisor_json(result);
    summary["envelope_start"] = result.envelope_start;
    const auto summary_path = std::filesystem::path(out_dir) / "summary.json";
    std::ofstream(summary_path) << summary.dump(2) << "\n";
    if (!result.start_refused.ok()) {
      std::fprintf(stderr, "qarm-sim: start refused before any torque: %s\n",
                   qarm::daemon::telemetry::describe(result.start_refused).c_str());
      return 6;  // as qarmd (docs/daemon.md)
    }
    if (!quiet) print_summary(scenario, result);
    return result.fault ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qarm-sim: %s\n", e.what());
    return 3;
  }
}

}  // namespace

int main(int argc, char** argv) {
  return qarm::daemon::apps::guarded_main("qarm-sim", 3, [&] { return run(argc, argv); });
}
