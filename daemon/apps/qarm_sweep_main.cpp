// qarm-sweep: a grid of closed-loop runs over one scenario on all cores: one CSV row per run
// and a summary.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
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
qarm::daemon::offline::SweepAxis parse_axis(const std::string& text) {
  const auto eq = text.find('=');
  constexpr std::string_view plant = "plant.";
  qarm::daemon::offline::SweepAxis axis;
  if (eq != std::string::npos && text.rfind(plant, 0) == 0 && eq > plant.size()) {
    axis.plant_key = text.substr(plant.size(), eq - plant.size());
    axis.values = qarm::daemon::offline::parse_values(text.substr(eq + 1));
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
  axis.values = qarm::daemon::offline::parse_values(text.substr(eq + 1));
  return axis;
}

/// What the command line says.
struct Options {
  std::string scenario_path;
  std::string out_dir;
  std::vector<std::string> grid;
  std::vector<std::string> gains;
  std::string seeds_text;
  double duration = 0.0;
  int jobs = static_cast<int>(std::max(1U, std::thread::hardware_concurrency()));
  std::string supervisor = "enforce";
};

void add_options(CLI::App& app, Options& o) {
  app.add_option("scenario", o.scenario_path, "Base scenario file")->required();
  app.add_option("--out", o.out_dir, "Directory for runs.csv and summary.json")->required();
  app.add_option("--grid", o.grid,
                 "Initial positions of a joint, qN=from:to:step or qN=v1,v2, or a plant option, "
                 "plant.KEY=from:to:step (repeatable)");
  app.add_option("--gains", o.gains, "Gain file to try instead of the scenario's (repeatable)");
  app.add_option("--seeds", o.seeds_text, "Plant seeds, from:to:step or v1,v2");
  app.add_option("--duration", o.duration, "Override the scenario's duration [s]")
      ->check(qarm::daemon::apps::finite_number())
      ->check(CLI::PositiveNumber);
  app.add_option("--jobs", o.jobs, "Worker threads (default: all cores)")->check(CLI::PositiveNumber);
  app.add_option("--supervisor", o.supervisor,
                 "enforce: the supervisor stops a run as qarmd's would; observe: it only reports where it would have")
      ->check(CLI::IsMember({"enforce", "observe"}))
      ->capture_default_str();
}

/// The sweep the options describe; throws ConfigError or std::invalid_argument.
qarm::daemon::offline::SweepSpec sweep_spec(const Options& o) {
  qarm::daemon::offline::SweepSpec spec;
  spec.base = qarm::config::load_scenario(o.scenario_path);
  if (o.duration > 0.0) spec.base.duration_s = o.duration;
  for (const auto& g : o.grid) spec.axes.push_back(parse_axis(g));
  spec.gain_files = o.gains;
  if (!o.seeds_text.empty()) {
    for (double s : qarm::daemon::offline::parse_values(o.seeds_text)) {
      if (s < 0 || s != std::floor(s)) throw std::invalid_argument("--seeds must be whole numbers >= 0");
      spec.seeds.push_back(static_cast<std::uint64_t>(s));
    }
  }
  return spec;
}

/// A progress bar with the time left, on a terminal only.
class Progress {
 public:
  Progress() : terminal_(isatty(STDERR_FILENO) != 0), start_(std::chrono::steady_clock::now()) {}
  void operator()(long done, long total, long failed) const {
    if (!terminal_) return;
    const double elapsed = seconds();
    const double eta = done > 0 ? elapsed / static_cast<double>(done) * static_cast<double>(total - done) : 0.0;
    constexpr int width = 30;
    const int filled = static_cast<int>(width * done / std::max(1L, total));
    std::fprintf(stderr, "\r[%.*s%*s] %ld/%ld runs, %ld failed, %.0f s left ", filled, "##############################",
                 width - filled, "", done, total, failed, eta);
    if (done == total) std::fputc('\n', stderr);
  }
  [[nodiscard]] double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  bool terminal_;
  std::chrono::steady_clock::time_point start_;
};

/// runs.csv and summary.json under `out_dir`, and the one-line result; the summary.
nlohmann::json write_results(const std::string& out_dir, const qarm::daemon::offline::SweepSpec& spec,
                             const std::vector<qarm::daemon::offline::SweepRun>& runs, double wall, int jobs) {
  std::filesystem::create_directories(out_dir);
  std::ofstream csv(std::filesystem::path(out_dir) / "runs.csv");
  csv << qarm::daemon::offline::sweep_csv_header(spec.base.robot.joint_count(),
                                                 qarm::daemon::offline::plant_axis_keys(spec));
  for (const auto& r : runs) csv << qarm::daemon::offline::sweep_csv_row(r);
  nlohmann::json summary = qarm::daemon::offline::sweep_summary(runs, wall);
  std::ofstream(std::filesystem::path(out_dir) / "summary.json") << summary.dump(2) << "\n";
  if (!csv) throw std::runtime_error("could not write " + out_dir + "/runs.csv");
  std::printf(
      "%ld runs: %ld passed, %ld faulted, %ld with envelope violations after Tp, %ld with "
      "velocity-bound violations (%.1f s wall, %d workers)\n",
      summary["runs"].get<long>(), summary["passed"].get<long>(), summary["faulted"].get<long>(),
      summary["with_envelope_violations"].get<long>(), summary["with_velocity_bound_violations"].get<long>(), wall,
      jobs);
  return summary;
}

int run(int argc, char** argv) {
  CLI::App app{"Run a grid of closed-loop scenarios (initial positions, gain files, seeds) on all cores."};
  Options o;
  add_options(app, o);
  CLI11_PARSE(app, argc, argv);

  qarm::daemon::offline::SweepSpec spec;
  std::vector<qarm::config::Scenario> scenarios;
  std::vector<qarm::daemon::offline::SweepRun> runs;
  try {
    spec = sweep_spec(o);
    runs = qarm::daemon::offline::expand_sweep(spec, scenarios);
  } catch (const qarm::config::ConfigError& e) {
    std::fprintf(stderr, "qarm-sweep: configuration error: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "qarm-sweep: %s\n", e.what());
    return 2;
  }
  try {
    const Progress progress;
    const auto mode = *qarm::controller::value_in(qarm::daemon::loop::kSupervisorModeNames, o.supervisor);
    qarm::daemon::offline::run_expanded(runs, scenarios, mode, o.jobs, std::cref(progress));
    const nlohmann::json summary = write_results(o.out_dir, spec, runs, progress.seconds(), o.jobs);
    return summary["passed"].get<long>() == summary["runs"].get<long>() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qarm-sweep: %s\n", e.what());
    return 3;
  }
}

}  // namespace

int main(int argc, char** argv) {
  return qarm::daemon::apps::guarded_main("qarm-sweep", 3, [&] { return run(argc, argv); });
}
