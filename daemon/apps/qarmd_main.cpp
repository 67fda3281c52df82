// qarmd: the QArm's real-time control daemon. Loads config/qarmd.yaml and the files it names,
// runs the adaptive PPC law at a fixed rate against the configured hardware, and writes
// telemetry and summary.json. SIGTERM/SIGINT (and every other signal that would end it) stop it
// under control; a second one takes the torque off at once. SIGHUP reloads the gain file. qarmctl talks to it over its
// socket.

#include <spdlog/spdlog.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <csignal>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <memory>
#include <stdexcept>

#include "qarm/config/config_error.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/daemon/apps/finite_number.hpp"
#include "qarm/daemon/apps/guarded_main.hpp"
#include "qarm/daemon/backends/backend.hpp"
#include "qarm/daemon/backends/hardware_check.hpp"
#include "qarm/daemon/service/config_report.hpp"
#include "qarm/daemon/service/daemon.hpp"
#include "qarm/daemon/service/logging.hpp"
#include "qarm/daemon/service/service_notifier.hpp"
#include "qarm/daemon/telemetry/run_summary.hpp"

namespace qarm::daemon::apps {
namespace {

void print_histogram_row(const char* name, const loop::LatencyHistogram& h) {
  const auto us = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-3; };
  std::printf("%-13s %9.1f %9.1f %9.1f %9.1f\n", name, us(h.quantile(0.5)), us(h.quantile(0.99)), us(h.quantile(0.999)),
              us(h.max()));
}

void print_report(const qarm::config::DaemonConfig& config, const service::Daemon& daemon,
                  const service::DaemonResult& r) {
  const auto& loop = daemon.loop();
  const double sim_s = static_cast<double>(r.cycles) * config.scenario.period_s();
  std::printf("qarmd: %ld cycles (%.3f s at %.0f Hz, %s clock), final state %.*s\n", r.cycles, sim_s,
              config.scenario.rate_hz(), std::string(qarm::config::to_string(config.loop.clock)).c_str(),
              static_cast<int>(to_string(r.state).size()), to_string(r.state).data());
  std::printf("telemetry: %ld samples written, %ld dropped, in %s\n", r.samples_written, r.samples_dropped,
              config.telemetry.directory.c_str());
  telemetry::print_joint_table(stdout, loop.statistics().joints());
  const loop::LoopTiming& t = loop.timing();
  std::printf("timing [us]        p50       p99     p99.9       max\n");
  print_histogram_row("wake latency", t.wake_latency);
  print_histogram_row("compute", t.compute);
  print_histogram_row("HAL I/O", t.hal_io);
  std::printf("overruns: %ld (missed periods %ld, longest run %d)", t.overruns, t.missed_periods,
              t.max_consecutive_overruns);
  if (config.loop.overruns.action == qarm::config::OverrunAction::Count) {
    std::printf("; counted only, and %ld stalls (%.1f ms in all) paused the simulated arm", t.stalls_absorbed,
                static_cast<double>(t.absorbed_ns) * 1e-6);
  }
  std::printf("\n");
  if (r.fault && r.state != loop::SupervisorState::Fault) std::printf("(cleared) ");
  qarm::daemon::telemetry::print_fault(stdout, r.fault);
  if (loop.runs() > 1 || loop.reloads() > 0) {
    std::printf("runs: %ld, reloads: %ld, faults cleared: %ld (the figures above are the last run's)\n", loop.runs(),
                loop.reloads(), loop.faults_cleared());
  }
}

// Signals are taken synchronously on the main thread: every other thread has them blocked.
// Every signal whose default would end the process, other than the faults a thread raises on
// itself (SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT, SIGTRAP, SIGSYS), is a controlled stop:
// nothing sent to qarmd drops the arm without its stop, its summary and its socket removed.
sigset_t stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  for (const int sig : {SIGINT, SIGTERM, SIGHUP /* reload the gain file */, SIGQUIT, SIGUSR1, SIGUSR2, SIGALRM,
                        SIGVTALRM, SIGPROF, SIGIO, SIGPWR, SIGSTKFLT, SIGXCPU, SIGXFSZ}) {
    sigaddset(&set, sig);
  }
  for (int sig = SIGRTMIN; sig <= SIGRTMAX; ++sig) sigaddset(&set, sig);
  return set;
}

void wait_for_end(service::Daemon& daemon, const sigset_t& signals, spdlog::logger& log,
                  service::ServiceNotifier& notifier) {
  int received = 0;
  bool ready = false;
  const timespec poll{0, 20'000'000};
  while (!daemon.finished()) {
    // Ready for systemd once the loop cycles: the real-time set-up, the hardware and the
    // first reading have all been checked by then (running, or in service mode ready).
    if (!ready && daemon.loop().progress() > 0) {
      notifier.ready(std::string(to_string(daemon.state())));
      ready = true;
    }
    if (ready) notifier.tick(daemon.loop().progress(), loop::monotonic_now_ns());
    siginfo_t info{};
    const int sig = sigtimedwait(&signals, &info, &poll);
    if (sig <= 0) continue;
    if (sig == SIGHUP) {
      log.info("SIGHUP: reloading the gain file");
      daemon.request_reload();
      continue;
    }
    ++received;
    if (received == 1) {
      log.info("{}: controlled stop (a second signal takes the torque off at once)", strsignal(sig));
      notifier.stopping();
      daemon.request_stop();
    } else {
      log.warn("{} again: torque off now", strsignal(sig));
      daemon.request_torque_off();
    }
  }
}

int check_configured_hardware(const qarm::config::DaemonConfig& config) {
  loop::MonotonicClock clock;  // the simulated plant's time does not move: nothing is run
  std::unique_ptr<backends::Backend> backend;
  try {
    backend = backends::make_backend(config, clock);
  } catch (const backends::HardwareUnavailable& e) {
    std::fprintf(stderr, "qarmd: %s\n", e.what());
    return service::kExitHardwareUnavailable;
  }
  const backends::HardwareCheck check = backends::check_hardware(backend->hardware(), backend->description(), config);
  std::fputs(check.report.c_str(), stdout);
  if (!check.device_ok) return service::kExitHardwareUnavailable;
  return check.readings_ok ? service::kExitOk : service::kExitFault;
}

/// What the command line says; each option set overrides the configuration file.
struct CliOptions {
  std::string config_path = "config/qarmd.yaml";
  std::optional<double> duration;
  std::string clock_name;
  std::string mode_name;
  std::string telemetry_dir;
  std::optional<std::string> socket_path;
  std::optional<std::string> stream_socket_path;
  bool check_only = false;
  bool check_hardware_only = false;
};

void add_options(CLI::App& app, CliOptions& o) {
  app.add_option("--config", o.config_path, "Daemon configuration file")->capture_default_str();
  app.add_option("--duration", o.duration, "Run for S seconds, then stop (0: until SIGTERM/SIGINT)")
      ->check(finite_number())
      ->check(CLI::NonNegativeNumber);
  app.add_option("--clock", o.clock_name, "real (wall time, 500 Hz) or virtual (as fast as it computes)")
      ->check(CLI::IsMember({"real", "virtual"}));
  app.add_option("--mode", o.mode_name, "run (start at launch, end with the run) or service (wait for qarmctl)")
      ->check(CLI::IsMember({"run", "service"}));
  app.add_option("--socket", o.socket_path, "The command socket (an empty string: none)");
  app.add_option("--stream-socket", o.stream_socket_path, "The setpoint stream's socket (an empty string: none)");
  app.add_option("--telemetry", o.telemetry_dir, "Directory for telemetry.csv and summary.json");
  app.add_flag("--check-config", o.check_only, "Validate every file, print the resolved configuration, exit");
  app.add_flag("--check-hardware", o.check_hardware_only,
               "Open the configured device, read it a few times with the torque never enabled, print each joint's "
               "position, speed, current and temperature against the robot file's limits, exit (0: all inside)");
  app.set_version_flag("--version", std::string("qarmd ") + QARM_VERSION);
}

/// The configuration file with the command line's overrides, into `config`; an exit status
/// (said on stderr) when it is not valid.
std::optional<int> configure(const CliOptions& o, qarm::config::DaemonConfig& config) {
  try {
    config = qarm::config::load_daemon_config(o.config_path);
  } catch (const qarm::config::ConfigError& e) {
    std::fprintf(stderr, "qarmd: configuration error: %s\n", e.what());
    return service::kExitConfigError;
  }
  if (o.duration) config.scenario.duration_s = *o.duration;
  if (!o.clock_name.empty()) config.loop.clock = *qarm::controller::value_in(qarm::config::kClockNames, o.clock_name);
  if (!o.telemetry_dir.empty()) config.telemetry.directory = o.telemetry_dir;
  if (!o.mode_name.empty()) {
    config.loop.mode = *qarm::controller::value_in(qarm::config::kDaemonModeNames, o.mode_name);
  }
  if (o.socket_path) config.commands.socket_path = *o.socket_path;
  if (o.stream_socket_path) config.commands.stream_socket_path = *o.stream_socket_path;
  if (const std::string broken = qarm::config::clock_rule_broken(config); !broken.empty()) {
    std::fprintf(stderr, "qarmd: %s\n", broken.c_str());
    return service::kExitConfigError;
  }
  return std::nullopt;
}

/// The clocks a run may take, and the one it takes: the simulated arm whose overruns are only
/// counted pauses over a stall, with its reference (docs/daemon.md, "Over a stall"); a real
/// device never does.
class Clocks {
 public:
  explicit Clocks(const qarm::config::DaemonConfig& config)
      : real_(config.loop.clock == qarm::config::ClockKind::Real),
        pausing_(real_ && config.backend == qarm::config::BackendKind::Simulated &&
                 config.loop.overruns.action == qarm::config::OverrunAction::Count),
        simulated_arm_(real_clock_) {}

  loop::LoopClock& chosen() {
    if (pausing_) return simulated_arm_;
    if (real_) return real_clock_;
    return virtual_clock_;
  }

  /// On the real clock without PREEMPT_RT: what that means for this run.
  void warn_without_preempt_rt(spdlog::logger& log) const {
    if (std::string kernel; real_ && !service::kernel_is_preempt_rt(kernel)) {
      if (pausing_) {
        log.warn(
            "the kernel is not PREEMPT_RT ({}): deadlines will be missed under load. On this simulated arm they are "
            "counted and reported (loop.overruns.action: count) and a stall pauses the simulated run; on the robot "
            "PC every hardware configuration faults on them, so run a PREEMPT_RT kernel there (docs/performance.md)",
            kernel);
      } else {
        log.warn(
            "the kernel is not PREEMPT_RT ({}): deadlines may be missed under load, and past "
            "loop.overruns each is a fault (docs/performance.md)",
            kernel);
      }
    }
  }

 private:
  bool real_;
  bool pausing_;
  loop::MonotonicClock real_clock_;
  loop::VirtualClock virtual_clock_;
  loop::PausingClock simulated_arm_;
};

/// The daemon on the configured backend until it ends; its exit status. Every error becomes
/// an exit status here, logged and said on stderr.
int serve(const qarm::config::DaemonConfig& config, const std::string& config_path, loop::LoopClock& clock,
          const std::shared_ptr<spdlog::logger>& logger, bool journal, const sigset_t& signals) {
  const auto fail = [&](const std::string& what, const char* prefix, int status) {
    logger->error("{}", what);
    spdlog::shutdown();
    std::fprintf(stderr, "qarmd: %s%s\n", prefix, what.c_str());
    return status;
  };
  service::DaemonResult result;
  try {
    std::unique_ptr<backends::Backend> backend;
    try {
      backend = backends::make_backend(config, clock);
    } catch (const backends::HardwareUnavailable& e) {
      logger->error("{}", e.what());
      spdlog::shutdown();
      return service::kExitHardwareUnavailable;
    }
    service::DaemonOptions options;
    options.telemetry_directory = config.telemetry.directory;
    options.live_status = !journal && isatty(STDOUT_FILENO) == 1;
    options.logger = logger;
    logger->info("{}: {} on the {} at {:.0f} Hz, {}", config_path, config.scenario.controller.law,
                 backend->description(), config.scenario.rate_hz(),
                 config.scenario.duration_s > 0 ? fmt::format("for {:.3f} s", config.scenario.duration_s)
                                                : std::string("until stopped"));
    service::Daemon daemon(config, backend->hardware(), clock, backend->truth(), options);
    daemon.start();
    service::ServiceNotifier notifier;
    wait_for_end(daemon, signals, *logger, notifier);
    result = daemon.join();
    logger->flush();
    spdlog::shutdown();
    print_report(config, daemon, result);
  } catch (const service::CommandSocketError& e) {
    return fail(e.what(), "", service::kExitConfigError);
  } catch (const std::invalid_argument& e) {
    // The files were valid one by one, but the dynamics or the law refused what they make.
    return fail(e.what(), "configuration error: ", service::kExitConfigError);
  } catch (const std::exception& e) {
    return fail(e.what(), "", service::kExitOutputError);
  }
  if (!result.error.empty()) std::fprintf(stderr, "qarmd: %s\n", result.error.c_str());
  return result.exit_code;
}

int run(int argc, char** argv) {
  CLI::App app{"qarmd: real-time adaptive prescribed performance control of the Quanser QArm."};
  CliOptions o;
  add_options(app, o);
  CLI11_PARSE(app, argc, argv);

  qarm::config::DaemonConfig config;
  if (const std::optional<int> refused = configure(o, config)) return *refused;
  if (o.check_only) {
    std::cout << service::resolved_config_json(config).dump(2) << "\n";
    std::fprintf(stderr, "qarmd: %s and every file it names are valid\n", o.config_path.c_str());
    return service::kExitOk;
  }
  if (o.check_hardware_only) return check_configured_hardware(config);

  const sigset_t signals = stop_signals();
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);  // before any thread, the logger's included
  std::signal(SIGPIPE, SIG_IGN);                  // a closed pipe is a write error, not an exit
  const bool journal = service::journal_requested();
  auto logger = service::make_logger(journal);
  Clocks clocks(config);
  clocks.warn_without_preempt_rt(*logger);
  return serve(config, o.config_path, clocks.chosen(), logger, journal, signals);
}

}  // namespace
}  // namespace qarm::daemon::apps

int main(int argc, char** argv) {
  return qarm::daemon::apps::guarded_main("qarmd", qarm::daemon::service::kExitOutputError,
                                          [&] { return qarm::daemon::apps::run(argc, argv); });
}
