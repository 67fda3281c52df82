#include "qarm/daemon/offline/sweep.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "qarm/config/gains_loader.hpp"
#include "qarm/daemon/telemetry/run_summary.hpp"

namespace qarm::daemon::offline {

bool SweepRun::passed() const {
  if (result.fault || !result.start_refused.ok()) return false;
  for (const telemetry::JointStatistics& j : result.joints) {
    if (j.envelope_violations_after_tp > 0 || j.velocity_bound_violations > 0 ||
        j.true_envelope_violations_after_tp > 0 || j.true_velocity_bound_violations > 0) {
      return false;
    }
  }
  return true;
}

std::vector<double> parse_values(const std::string& text) {
  std::vector<double> out;
  const auto number = [&text](const std::string& item) {
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v)) {
      throw std::invalid_argument("'" + item + "' in '" + text + "' is not a number");
    }
    return v;
  };
  if (text.find(':') != std::string::npos) {
    std::vector<std::string> parts;
    std::stringstream in(text);
    for (std::string p; std::getline(in, p, ':');) parts.push_back(p);
    if (parts.size() != 3) throw std::invalid_argument("'" + text + "' is not from:to:step");
    const double from = number(parts[0]);
    const double to = number(parts[1]);
    const double step = number(parts[2]);
    if (!(step > 0.0) || to < from) throw std::invalid_argument("'" + text + "' needs step > 0 and to >= from");
    const long count = std::lround(std::floor((to - from) / step + 1e-9)) + 1;
    for (long i = 0; i < count; ++i) {
      // Rounded to 1e-12 so 0.1 steps print as 0.1, not 0.30000000000000004.
      out.push_back(std::round((from + static_cast<double>(i) * step) * 1e12) / 1e12);
    }
    return out;
  }
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.push_back(number(item));
  if (out.empty()) throw std::invalid_argument("no values in '" + text + "'");
  return out;
}

std::vector<SweepRun> expand_sweep(const SweepSpec& spec, std::vector<config::Scenario>& scenarios) {
  std::vector<config::Scenario> by_gains;
  std::vector<std::string> gain_names;
  if (spec.gain_files.empty()) {
    by_gains.push_back(spec.base);
    gain_names.push_back(spec.base.controller.source_file);
  }
  for (const std::string& file : spec.gain_files) {
    config::Scenario s = spec.base;
    config::use_gains(s, file);
    by_gains.push_back(std::move(s));
    gain_names.push_back(file);
  }
  const std::vector<std::uint64_t> seeds =
      spec.seeds.empty() ? std::vector<std::uint64_t>{spec.base.plant.seed} : spec.seeds;

  // Odometer over the axes.
  std::vector<std::vector<double>> points{{}};
  for (const SweepAxis& axis : spec.axes) {
    if (axis.plant_key.empty() && (axis.joint < 0 || axis.joint >= spec.base.robot.joint_count())) {
      throw std::invalid_argument("grid joint " + std::to_string(axis.joint + 1) + " does not exist");
    }
    std::vector<std::vector<double>> next;
    for (const auto& p : points) {
      for (double v : axis.values) {
        auto q = p;
        q.push_back(v);
        next.push_back(q);
      }
    }
    points = std::move(next);
  }

  std::vector<SweepRun> runs;
  for (std::size_t g = 0; g < by_gains.size(); ++g) {
    for (std::uint64_t seed : seeds) {
      for (const auto& point : points) {
        config::Scenario s = by_gains[g];
        s.plant.seed = seed;
        SweepRun run;
        for (std::size_t a = 0; a < spec.axes.size(); ++a) {
          if (!spec.axes[a].plant_key.empty()) {
            config::set_plant_option(s, spec.axes[a].plant_key, point[a], "--grid plant." + spec.axes[a].plant_key);
            run.plant_values.push_back(point[a]);
            continue;
          }
          const int j = spec.axes[a].joint;
          const auto& lim = s.robot.limits[static_cast<std::size_t>(j)];
          if (point[a] < lim.position_min_rad || point[a] > lim.position_max_rad) {
            throw std::invalid_argument("grid value " + std::to_string(point[a]) + " for joint " +
                                        std::to_string(j + 1) + " is outside its position limits");
          }
          s.initial.position[j] = point[a];
        }
        run.index = static_cast<long>(runs.size());
        run.gains = gain_names[g];
        run.seed = seed;
        run.initial_q.assign(s.initial.position.data(), s.initial.position.data() + s.initial.position.size());
        runs.push_back(run);
        scenarios.push_back(std::move(s));
      }
    }
  }
  return runs;
}

std::vector<SweepRun> run_sweep(const SweepSpec& spec, int jobs,
                                const std::function<void(long, long, long)>& progress) {
  std::vector<config::Scenario> scenarios;
  std::vector<SweepRun> runs = expand_sweep(spec, scenarios);
  run_expanded(runs, scenarios, spec.supervisor, jobs, progress);
  return runs;
}

void run_expanded(std::vector<SweepRun>& runs, const std::vector<config::Scenario>& scenarios,
                  loop::SupervisorMode mode, int jobs, const std::function<void(long, long, long)>& progress) {
  SimulationOptions options;
  options.supervisor = mode;
  std::atomic<long> next{0};
  std::mutex reporting;  // one progress call at a time, in the order of the counts it reports
  long done = 0;
  long failed = 0;
  const auto total = static_cast<long>(runs.size());
  const auto worker = [&] {
    for (long i = next.fetch_add(1); i < total; i = next.fetch_add(1)) {
      const auto k = static_cast<std::size_t>(i);
      runs[k].result = run_simulation(scenarios[k], options);
      const std::lock_guard lock(reporting);
      ++done;
      if (!runs[k].passed()) ++failed;
      if (progress) progress(done, total, failed);
    }
  };
  const int count = std::max(1, std::min<int>(jobs, static_cast<int>(total)));
  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(count));
  for (int t = 0; t < count; ++t) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
}

std::vector<std::string> plant_axis_keys(const SweepSpec& spec) {
  std::vector<std::string> keys;
  for (const SweepAxis& axis : spec.axes) {
    if (!axis.plant_key.empty()) keys.push_back(axis.plant_key);
  }
  return keys;
}

std::string sweep_csv_header(int joint_count, const std::vector<std::string>& plant_keys) {
  std::string h = "run,gains,seed";
  for (int i = 1; i <= joint_count; ++i) h += ",q0_" + std::to_string(i);
  for (const std::string& key : plant_keys) h += ",plant." + key;
  h += ",passed,fault_time,fault_joint,fault_reason,start_refused,preset_time_s";
  for (int i = 1; i <= joint_count; ++i) {
    for (const char* c : {"envelope_violations", "max_error_ratio", "rms_error", "peak_abs_velocity",
                          "velocity_violations", "peak_abs_torque"}) {
      h += ',';
      h += c;
      h += '_';
      h += std::to_string(i);
    }
  }
  // The momentum observer's peak per joint, after every joint's columns (docs/safety.md).
  for (int i = 1; i <= joint_count; ++i) h += ",peak_abs_external_torque_" + std::to_string(i);
  for (int i = 1; i <= joint_count; ++i) h += ",peak_abs_external_torque_after_tp_" + std::to_string(i);
  return h + "\n";
}

std::string sweep_csv_row(const SweepRun& run) {
  std::ostringstream out;
  out.precision(9);
  out << run.index << ',' << run.gains << ',' << run.seed;
  for (double q : run.initial_q) out << ',' << q;
  for (double v : run.plant_values) out << ',' << v;
  out << ',' << (run.passed() ? 1 : 0) << ',';
  if (run.result.fault) {
    const telemetry::FaultRecord& f = *run.result.fault;
    out << f.t_s << ',' << (f.finding.joint + 1) << ',' << to_string(f.finding.reason);
  } else {
    out << ",,";
  }
  out << ',' << (run.result.start_refused.ok() ? "" : to_string(run.result.start_refused.reason)) << ','
      << run.result.envelope_start.value("preset_time_s", 0.0);
  for (const telemetry::JointStatistics& j : run.result.joints) {
    out << ',' << j.envelope_violations_after_tp << ',' << j.max_error_ratio_after_tp << ',' << j.rms_error_after_tp
        << ',' << j.peak_abs_velocity << ',' << j.velocity_bound_violations << ',' << j.peak_abs_torque;
  }
  for (const telemetry::JointStatistics& j : run.result.joints) out << ',' << j.peak_abs_external;
  for (const telemetry::JointStatistics& j : run.result.joints) out << ',' << j.peak_abs_external_after_tp;
  return out.str() + "\n";
}

nlohmann::json sweep_summary(const std::vector<SweepRun>& runs, double wall_seconds) {
  nlohmann::json out;
  long faulted = 0, envelope = 0, velocity = 0, passed = 0, observed = 0, refused = 0;
  std::size_t n = runs.empty() ? 0 : runs.front().result.joints.size();
  std::vector<double> worst_ratio(n, 0.0), worst_velocity(n, 0.0), worst_torque(n, 0.0);
  nlohmann::json failures = nlohmann::json::array();
  for (const SweepRun& r : runs) {
    bool env = false, vel = false;
    for (std::size_t i = 0; i < r.result.joints.size() && i < n; ++i) {
      const telemetry::JointStatistics& j = r.result.joints[i];
      env = env || j.envelope_violations_after_tp > 0 || j.true_envelope_violations_after_tp > 0;
      vel = vel || j.velocity_bound_violations > 0 || j.true_velocity_bound_violations > 0;
      worst_ratio[i] = std::max({worst_ratio[i], j.max_error_ratio_after_tp, j.true_max_error_ratio_after_tp});
      worst_velocity[i] = std::max({worst_velocity[i], j.peak_abs_velocity, j.true_peak_abs_velocity});
      worst_torque[i] = std::max(worst_torque[i], j.peak_abs_torque);
    }
    faulted += r.result.fault ? 1 : 0;
    refused += r.result.start_refused.ok() ? 0 : 1;
    observed += r.result.observed.count > 0 ? 1 : 0;
    envelope += env ? 1 : 0;
    velocity += vel ? 1 : 0;
    if (r.passed()) {
      ++passed;
    } else {
      nlohmann::json f = {{"run", r.index}, {"gains", r.gains}, {"seed", r.seed}, {"initial_q", r.initial_q}};
      if (!r.plant_values.empty()) f["plant_values"] = r.plant_values;
      f["fault"] = telemetry::fault_json(r.result.fault);
      if (!r.result.start_refused.ok()) {
        f["start_refused"] = {{"reason", to_string(r.result.start_refused.reason)},
                              {"joint", r.result.start_refused.joint + 1},
                              {"message", telemetry::describe(r.result.start_refused)}};
      }
      failures.push_back(f);
    }
  }
  out["runs"] = runs.size();
  out["passed"] = passed;
  out["faulted"] = faulted;
  out["start_refused"] = refused;
  out["with_envelope_violations"] = envelope;
  out["with_velocity_bound_violations"] = velocity;
  out["worst_max_error_ratio_after_tp"] = worst_ratio;
  out["worst_peak_abs_velocity"] = worst_velocity;
  out["worst_peak_abs_torque"] = worst_torque;
  out["failures"] = failures;
  const loop::SupervisorMode mode = runs.empty() ? loop::SupervisorMode::Enforce : runs.front().result.supervisor;
  out["supervisor"] = {{"mode", to_string(mode)}, {"runs_it_would_have_stopped", observed}};
  out["wall_seconds"] = wall_seconds;
  return out;
}

}  // namespace qarm::daemon::offline
