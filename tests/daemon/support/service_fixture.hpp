#pragma once
// qarmd in-process in loop.mode service on the simulated plant and the virtual clock, with its
// command socket, for the tests that talk to it (tests/daemon/service/), and what they read of its
// status and telemetry.

#include <atomic>
#include <chrono>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "command_client.hpp"
#include "daemon_test_support.hpp"

namespace qarm::daemon::service {

/// The state a status reply names.
inline std::string state_of(const nlohmann::json& status) { return status.value("state", std::string()); }

/// The rows of a telemetry CSV after its header, as numbers.
inline std::vector<std::vector<double>> csv_rows(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(std::move(row));
  }
  return rows;
}

/// Column of joint j (0-based) for one of xd, q, e, bound, dq, dq_bound, tau, dhat, d (0..8).
inline std::size_t column(int joint, int field) {
  return 1 + static_cast<std::size_t>(joint) * 9 + static_cast<std::size_t>(field);
}
inline constexpr int kTau = 6;
inline constexpr int kDhat = 7;

/// A client idle this long is closed: long enough that a test's own connection is never closed
/// under it while the machine is busy; the test of silent clients sets a short one.
inline config::DaemonConfig service_config() {
  config::DaemonConfig c = test::service_config();
  c.commands.client_idle_timeout_s = 30.0;
  return c;
}

/// The plant, with reads that fail on demand and a recovery that counts its calls. A recovery
/// can be held open (`hold_recovery`) to see whether the loop keeps off the hardware meanwhile.
class SwitchableHardware final : public hal::JointHardware {
 public:
  explicit SwitchableHardware(hal::JointHardware& inner) : inner_(inner) {}
  [[nodiscard]] int joint_count() const noexcept override { return inner_.joint_count(); }
  hal::HalStatus read(controller::JointState& state) noexcept override {
    note_call();
    const hal::HalStatus s = inner_.read(state);
    return failing.load() ? hal::HalStatus::DeviceFault : s;
  }
  hal::HalStatus write(const controller::JointVector& torque) noexcept override {
    note_call();
    return inner_.write(torque);
  }
  hal::HalStatus enable() noexcept override {
    note_call();
    return inner_.enable();
  }
  hal::HalStatus disable() noexcept override {
    note_call();
    return inner_.disable();
  }
  [[nodiscard]] bool enabled() const noexcept override { return inner_.enabled(); }
  std::string recover() override {
    ++recoveries;
    recovering = true;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (hold_recovery.load() && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    recovering = false;
    return {};
  }
  std::atomic<bool> failing{false};
  std::atomic<int> recoveries{0};
  std::atomic<bool> hold_recovery{false};
  std::atomic<bool> recovering{false};
  std::atomic<int> calls_while_recovering{0};

 private:
  void note_call() noexcept {
    if (recovering.load()) ++calls_while_recovering;
  }
  hal::JointHardware& inner_;
};

/// qarmd in-process, started; a controlled stop and join at the end.
struct Service {
  explicit Service(config::DaemonConfig c, std::shared_ptr<spdlog::logger> logger = nullptr)
      : config(std::move(c)),
        backend(config.scenario, clock),
        hardware(backend),
        daemon(config, hardware, clock, &backend, options(config, std::move(logger))) {
    daemon.start();
  }
  static DaemonOptions options(const config::DaemonConfig& c, std::shared_ptr<spdlog::logger> logger) {
    DaemonOptions o = test::quiet_options(c);
    if (logger) o.logger = std::move(logger);
    return o;
  }
  ~Service() {
    if (!joined) finish();
  }
  DaemonResult finish() {
    daemon.request_stop();
    joined = true;
    return daemon.join();
  }
  nlohmann::json ask(const nlohmann::json& body) const { return test::request(config.commands.socket_path, body); }
  nlohmann::json status(const std::function<bool(const nlohmann::json&)>& done) const {
    return test::wait_for_status(config.commands.socket_path, done);
  }

  config::DaemonConfig config;
  loop::VirtualClock clock;
  backends::SimulatedBackend backend;
  SwitchableHardware hardware;
  Daemon daemon;
  bool joined = false;
};

}  // namespace qarm::daemon::service
