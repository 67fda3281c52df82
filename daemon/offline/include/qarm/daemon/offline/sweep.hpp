#pragma once
// A grid of closed-loop runs (initial positions x gain files x seeds) over one base scenario,
// run on all cores, one run per worker at a time.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "qarm/config/scenario.hpp"
#include "qarm/daemon/offline/simulation.hpp"

namespace qarm::daemon::offline {

/// Initial positions [rad] to try for one joint (0-based), or, when `plant_key` is set, the
/// values of that key of the scenario's `plant:` section ("payload_kg", "model_error.delta_M").
struct SweepAxis {
  int joint = 0;
  std::vector<double> values;
  std::string plant_key{};
};

struct SweepSpec {
  config::Scenario base;
  std::vector<SweepAxis> axes;          ///< cartesian product; joints not named keep the base
  std::vector<std::string> gain_files;  ///< empty: the base scenario's gains
  std::vector<std::uint64_t> seeds;     ///< empty: the base scenario's seed
  loop::SupervisorMode supervisor = loop::SupervisorMode::Enforce;
};

struct SweepRun {
  long index = 0;
  std::string gains;
  std::uint64_t seed = 0;
  std::vector<double> initial_q;
  std::vector<double> plant_values;  ///< the plant axes' values, in the order of the axes
  SimulationResult result;

  /// No fault, no envelope violation after T_p, no velocity-bound violation, judged on what
  /// the sensors report and on the true state alike.
  [[nodiscard]] bool passed() const;
};

/// "a:b:step" (inclusive of b) or "v1,v2,..." to values; throws std::invalid_argument.
std::vector<double> parse_values(const std::string& text);

/// Every scenario of the grid, validated (initial positions inside the joint limits);
/// throws std::invalid_argument naming the first bad point.
std::vector<SweepRun> expand_sweep(const SweepSpec& spec, std::vector<config::Scenario>& scenarios);

/// Expands and runs every scenario with `jobs` worker threads; `progress(done, total, failed)`
/// is called from the workers after each run, one call at a time, with `done` counting up.
std::vector<SweepRun> run_sweep(const SweepSpec& spec, int jobs, const std::function<void(long, long, long)>& progress);

/// Runs an expanded grid with the supervisor in `mode`, filling each run's result.
void run_expanded(std::vector<SweepRun>& runs, const std::vector<config::Scenario>& scenarios,
                  loop::SupervisorMode mode, int jobs, const std::function<void(long, long, long)>& progress);

/// The plant keys the axes vary, in order ("payload_kg").
std::vector<std::string> plant_axis_keys(const SweepSpec& spec);

/// The CSV header (the plant axes' columns after the initial positions) and one row per run, and the sweep summary
/// (which says the supervisor's mode and, observing only, how many runs it would have stopped).
std::string sweep_csv_header(int joint_count, const std::vector<std::string>& plant_keys = {});
std::string sweep_csv_row(const SweepRun& run);
nlohmann::json sweep_summary(const std::vector<SweepRun>& runs, double wall_seconds);

}  // namespace qarm::daemon::offline
