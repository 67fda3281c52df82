#include "qarm/daemon/offline/simulation.hpp"

#include <chrono>

#include <nlohmann/json.hpp>

#include "qarm/daemon/backends/simulated_backend.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"
#include "qarm/daemon/telemetry/run_summary.hpp"

namespace qarm::daemon::offline {
namespace {

// The loop's records on the loop's own thread: counted, and written to the CSV file if there
// is one. Offline the clock is virtual, so nothing waits on a deadline.
class RunRecorder final : public loop::TelemetrySink {
 public:
  explicit RunRecorder(telemetry::CsvTelemetryWriter* csv) : csv_(csv) {}
  bool push(const loop::TelemetryRecord& record) noexcept override {
    ++samples_;
    if (csv_ != nullptr) csv_->write(record.sample);
    return true;
  }
  bool push(const loop::LoopEvent& /*event*/) noexcept override { return true; }
  void close() noexcept override {}
  [[nodiscard]] long samples() const noexcept { return samples_; }

 private:
  telemetry::CsvTelemetryWriter* csv_;
  long samples_ = 0;
};

}  // namespace

config::DaemonConfig offline_config(const config::Scenario& scenario) {
  config::DaemonConfig c;
  c.source_file = scenario.source_file;
  c.backend = config::BackendKind::Simulated;
  c.scenario = scenario;
  c.loop.mode = config::DaemonMode::Run;
  c.loop.clock = config::ClockKind::Virtual;
  c.safety.stop = {0.0, 0.0};
  c.safety.collision = scenario.collision;  // the scenario's `collision` (qarmd's defaults when absent)
  return c;
}

SimulationResult run_simulation(const config::Scenario& scenario, const SimulationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const config::DaemonConfig config = offline_config(scenario);
  loop::VirtualClock clock;
  backends::SimulatedBackend backend(config.scenario, clock);
  hal::JointHardware& hardware = options.hardware ? options.hardware(backend) : backend;
  RunRecorder recorder(options.telemetry);
  const std::unique_ptr<loop::ControlLoop> made =
      setup::make_loop(config, hardware, clock, recorder, &backend, nullptr, loop::LoopOptions{options.supervisor});
  loop::ControlLoop& loop = *made;
  loop.run();

  SimulationResult result;
  result.joints = loop.statistics().joints();
  result.fault = loop.fault();
  result.cycles = loop.cycles();
  result.samples = recorder.samples();
  result.sim_seconds = static_cast<double>(result.cycles) * scenario.period_s();
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.supervisor = options.supervisor;
  result.observed = loop.observed();
  result.start_refused = loop.start_refused();
  result.envelope_start = telemetry::envelope_start_json(loop.run_performance(), loop.start_refused());
  return result;
}

nlohmann::json supervisor_json(const SimulationResult& result) {
  nlohmann::json observed = nullptr;
  if (result.observed.count > 0) {
    const telemetry::Finding& f = result.observed.first;
    observed = {{"cycles", result.observed.count},
                {"first",
                 {{"time", result.observed.first_t_s},
                  {"joint", f.joint >= 0 ? nlohmann::json(f.joint + 1) : nlohmann::json()},
                  {"reason", to_string(f.reason)}}}};
  }
  return {{"mode", to_string(result.supervisor)}, {"observed", observed}};
}

}  // namespace qarm::daemon::offline
