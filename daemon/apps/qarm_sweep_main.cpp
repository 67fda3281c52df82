// qarm-sweep: a grid of closed-loop runs over one scenario on all cores: one CSV row per run
// and a summary.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string_view>
#include <thread>

#include "qarm/config/config_error.hpp"
#include "qarm/daemon/apps/finite_number.hpp"
#include "qarm/daemon/apps/guarded_main.hpp"
#include "qarm/daemon/offline/sweep.hpp"

namespace {

// "q2=-0.5:0.5:0.1" -> joint 1 (0-based) and its values; "plant.payload_kg=0:0.35:0.175" ->
// that plant key and its values (checked by the scenario's rules when the grid is expanded).
qarm::daemon::SweepAxis parse_axis(const std::string& text) {
  const auto eq = text.find('=');
  constexpr std::string_view plant = "plant.";
  qarm::daemon::SweepAxis axis;
  if (eq != std::string::npos && text.rfind(plant, 0) == 0 && eq > plant.size()) {
    axis.plant_key = text.substr(plant.size(), eq - plant.size());
    axis.values = qarm::daemon::parse_values(text.substr(eq + 1));
    return axis;
  }
  if (eq == std::string::npos || eq < 2 || text[0] != 'q') {
    throw std::invalid_argument("--grid '" + text + "' is not qN=from:to:step, qN=v1,v2,... or plant.KEY=...");
  }
  try {
    axis.joint = std::stoi(text.substr(1, eq - 1)) - 1;
  } catch (const std::exception&) {
    throw std::invalid_argument("--grid '" + text + "': '" + text.substr(1, eq - 1) + "' is not a joint number");
  }
  axis.values = qarm::daemon::parse_values(text.substr(eq + 1));
  return axis;
}

int run(int argc, char** argv) {
  CLI::App app{"Run a grid of closed-loop scenarios (initial positions, gain files, seeds) on all cores."};
  std::string scenario_path;
  std::string out_dir;
  std::vector<std::string> grid;
  std::vector<std::string> gains;
  std::string seeds_text;
  double duration = 0.0;
  int jobs = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  app.add_option("scenario", scenario_path, "Base scenario file")->required();
  app.add_option("--out", out_dir, "Directory for runs.csv and summary.json")->required();
  app.add_option("--grid", grid,
                 "Initial positions of a joint, qN=from:to:step or qN=v1,v2, or a plant option, "
                 "plant.KEY=from:to:step (repeatable)");
  app.add_option("--gains", gains, "Gain file to try instead of the scenario's (repeatable)");
  app.add_option("--seeds", seeds_text, "Plant seeds, from:to:step or v1,v2");
  app.add_option("--duration", duration, "Override the scenario's duration [s]")
      ->check(qarm::daemon::finite_number())
      ->check(CLI::PositiveNumber);
  app.add_option("--jobs", jobs, "Worker threads (default: all cores)")->check(CLI::PositiveNumber);
  std::string supervisor = "enforce";
  app.add_option("--supervisor", supervisor,
                 "enforce: the supervisor stops a run as qarmd's would; observe: it only reports where it would have")
      ->check(CLI::IsMember({"enforce", "observe"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  qarm::daemon::SweepSpec spec;
  std::vector<qarm::config::Scenario> scenarios;
  std::vector<qarm::daemon::SweepRun> runs;
  try {
    spec.base = qarm::config::load_scenario(scenario_path);
    if (duration > 0.0) spec.base.duration_s = duration;
    for (const auto& g : grid) spec.axes.push_back(parse_axis(g));
    spec.gain_files = gains;
    if (!seeds_text.empty()) {
      for (double s : qarm::daemon::parse_values(seeds_text)) {
        if (s < 0 || s != std::floor(s)) throw std::invalid_argument("--seeds must be whole numbers >= 0");
        spec.seeds.push_back(static_cast<std::uint64_t>(s));
      }
    }
    runs = qarm::daemon::expand_sweep(spec, scenarios);
  } catch (const qarm::config::ConfigError& e) {
    std::fprintf(stderr, "qarm-sweep: configuration error: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "qarm-sweep: %s\n", e.what());
    return 2;
  }

  const bool terminal = isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  const auto progress = [&](long done, long total, long failed) {
    if (!terminal) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double eta = done > 0 ? elapsed / static_cast<double>(done) * static_cast<double>(total - done) : 0.0;
    constexpr int width = 30;
    const int filled = static_cast<int>(width * done / std::max(1L, total));
    std::fprintf(stderr, "\r[%.*s%*s] %ld/%ld runs, %ld failed, %.0f s left ", filled, "##############################",
                 width - filled, "", done, total, failed, eta);
    if (done == total) std::fputc('\n', stderr);
  };

  try {
    const auto mode = *qarm::controller::value_in(qarm::daemon::kSupervisorModeNames, supervisor);
    qarm::daemon::run_expanded(runs, scenarios, mode, jobs, progress);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::filesystem::create_directories(out_dir);
    std::ofstream csv(std::filesystem::path(out_dir) / "runs.csv");
    csv << qarm::daemon::sweep_csv_header(spec.base.robot.joint_count(), qarm::daemon::plant_axis_keys(spec));
    for (const auto& r : runs) csv << qarm::daemon::sweep_csv_row(r);
    const nlohmann::json summary = qarm::daemon::sweep_summary(runs, wall);
    std::ofstream(std::filesystem::path(out_dir) / "summary.json") << summary.dump(2) << "\n";
    if (!csv) throw std::runtime_error("could not write " + out_dir + "/runs.csv");
    std::printf(
        "%ld runs: %ld passed, %ld faulted, %ld with envelope violations after Tp, %ld with "
        "velocity-bound violations (%.1f s wall, %d workers)\n",
        summary["runs"].get<long>(), summary["passed"].get<long>(), summary["faulted"].get<long>(),
        summary["with_envelope_violations"].get<long>(), summary["with_velocity_bound_violations"].get<long>(), wall,
        jobs);
    return summary["passed"].get<long>() == summary["runs"].get<long>() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qarm-sweep: %s\n", e.what());
    return 3;
  }
}

}  // namespace

int main(int argc, char** argv) {
  return qarm::daemon::guarded_main("qarm-sweep", 3, [&] { return run(argc, argv); });
}
