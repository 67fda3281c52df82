#include "command_jobs.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "log_text.hpp"
#include "qarm/config/client_file.hpp"
#include "qarm/config/config_error.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/daemon/setup/loop_setup.hpp"
#include "qarm/hal/joint_hardware.hpp"
#include "telemetry_writer.hpp"

namespace qarm::daemon::service {
namespace {

constexpr std::int64_t kLoopAnswerTimeoutNs = 2'000'000'000;
constexpr double kShortestMoveS = 0.1;      ///< a move of nothing, or a tiny one, still takes this
constexpr double kShortestRecoveryS = 0.5;  ///< and a recovery this
// A move asked for while the reference still slows to rest after a hold is planned again from
// where it has got to, every 20 ms, for as long as the slowest stop could take.
constexpr std::int64_t kMoveRetryNs = 20'000'000;

std::string fixed(double v, int digits = 3) {
  std::array<char, 48> text{};
  std::snprintf(text.data(), text.size(), "%.*f", digits, v);
  return text.data();
}

std::string general(double v) {
  std::array<char, 48> text{};
  std::snprintf(text.data(), text.size(), "%.4g", v);
  return text.data();
}

std::string angles(const std::vector<double>& q) {
  std::string out = "[";
  for (std::size_t i = 0; i < q.size(); ++i) out += (i == 0 ? "" : ", ") + fixed(q[i]);
  return out + "]";
}

bool is_urgent(protocol::Request::Kind kind) {
  return kind == protocol::Request::Kind::Stop || kind == protocol::Request::Kind::Hold;
}

bool is_motion(protocol::Request::Kind kind) {
  return kind == protocol::Request::Kind::Start || kind == protocol::Request::Kind::MoveTo ||
         kind == protocol::Request::Kind::Home;
}

/// The joints' positions as the loop last saw them, one per joint.
std::vector<double> positions(const loop::LoopStatus& status, std::size_t n, bool reference) {
  std::vector<double> q(n, 0.0);
  for (std::size_t i = 0; i < n && i < loop::LoopStatus::kMaxJoints; ++i)
    q[i] = reference ? status.q_ref[i] : status.q[i];
  return q;
}

}  // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): clang-tidy 14 misreads nlohmann::json's noexcept move (llvm#54956)
struct CommandJobs::Job {
  std::uint64_t client = 0;  ///< 0: SIGHUP
  protocol::Request request;
  loop::LoopCommand command;  ///< what goes to the loop; it keeps its objects until handed over
  std::uint64_t command_id = 0;
  std::string detail;     ///< clear-fault, recover: why the recovery failed
  std::string path;       ///< the file a start or reload loaded
  std::string gain_file;  ///< a reload: the gain file to read, chosen when it was started
  std::string refusal;    ///< why it was refused while it was prepared; empty: it was not
  protocol::Request::Kind superseded_by =
      protocol::Request::Kind::Status;  ///< a stop or hold that ended it (Status: none)
  std::int64_t deadline_ns = 0;
  std::vector<double> from_rad, goal_rad;  ///< a move's ends
  double move_s = 0.0;                     ///< and its duration
  std::int64_t not_before_ns = 0;          ///< a move planned again waits for this
  std::int64_t retry_until_ns = 0;         ///< and is planned again until this
  double file_payload_kg = std::nan("");   ///< a start's trajectory file's payload_kg (NaN: none)
};

CommandJobs::CommandJobs(const config::DaemonConfig& config, loop::ControlLoop& loop, loop::CommandChannel& channel,
                         hal::JointHardware& hardware, spdlog::logger& log, Reply reply, LatestStatus status,
                         PrepareRunFile prepare_run_file)
    : config_(config),
      loop_(loop),
      channel_(channel),
      hardware_(hardware),
      log_(log),
      reply_(std::move(reply)),
      status_(std::move(status)),
      prepare_run_file_(std::move(prepare_run_file)),
      files_{config.scenario.controller.source_file, config.source_file, {}} {}

CommandJobs::~CommandJobs() {
  // The loader's work writes into loading_: it is stopped (and joined) first.
  loader_.cancel();
}

void CommandJobs::add(std::uint64_t client, const protocol::Request& request) {
  auto job = std::make_unique<Job>();
  job->client = client;
  job->request = request;
  if (is_urgent(request.kind)) return hand_over_urgent(std::move(job));
  queued_.push_back(std::move(job));
}

void CommandJobs::reply(const Job& job, const std::string& line) {
  if (job.client != 0) reply_(job.client, line);  // SIGHUP: the log has it
}

void CommandJobs::refuse(const Job& job, const std::string& why) {
  log_.error("{}{}", escape_for_log(why), job.client == 0 ? " (SIGHUP)" : "");
  reply(job, protocol::error_line(why, job.request.id));
}

config::ClientFile CommandJobs::read_client_file(const std::string& path) const {
  const std::string base = std::filesystem::absolute(config_.source_file).parent_path().string();
  return config::read_client_file(path, base, config_.commands.allowed_directories);
}

void CommandJobs::turn(std::int64_t now_ns) {
  const bool ended = loop_.finished();
  const std::string unanswered = ended ? "the control loop has ended" : "the control loop did not answer within 2 s";
  if (in_flight_ && (now_ns > in_flight_->deadline_ns || ended)) {
    reply(*in_flight_, protocol::error_line(unanswered, in_flight_->request.id));
    in_flight_.reset();
  }
  std::erase_if(urgent_, [&](const std::unique_ptr<Job>& job) {
    if (now_ns <= job->deadline_ns && !ended) return false;
    reply(*job, protocol::error_line(unanswered, job->request.id));
    return true;
  });
  start_next();
}

void CommandJobs::abandon() {
  // A reply lets its client's next request in, which may queue another job: drain until none.
  const auto shutting_down = [this](const Job& job) {
    reply(job, protocol::error_line("qarmd is shutting down", job.request.id));
  };
  if (in_flight_) {
    const std::unique_ptr<Job> job = std::move(in_flight_);
    shutting_down(*job);
  }
  for (const auto& job : urgent_) shutting_down(*job);
  urgent_.clear();
  if (loading_) {
    // The loader still writes into it: it is answered now and freed after the loader stops.
    loader_.cancel();
    shutting_down(*loading_);
    loading_->client = 0;
  }
  while (!queued_.empty()) {
    const std::unique_ptr<Job> job = std::move(queued_.front());
    queued_.pop_front();
    shutting_down(*job);
  }
}

void CommandJobs::supersede_motion(protocol::Request::Kind by) {
  const std::string why = "superseded by a " + std::string(to_string(by)) + " that came while it waited its turn";
  std::erase_if(queued_, [&](const std::unique_ptr<Job>& job) {
    if (!is_motion(job->request.kind)) return false;
    refuse(*job, std::string(to_string(job->request.kind)) + " refused: " + why);
    return true;
  });
  if (loading_ && is_motion(loading_->request.kind)) {
    loading_->superseded_by = by;
    loader_.cancel();
  }
}

void CommandJobs::hand_over_urgent(std::unique_ptr<Job> job) {
  supersede_motion(job->request.kind);
  job->command.kind = job->request.kind == protocol::Request::Kind::Stop ? loop::LoopCommand::Kind::Stop
                                                                         : loop::LoopCommand::Kind::Hold;
  if (push_to_loop(*job)) urgent_.push_back(std::move(job));
}

bool CommandJobs::push_to_loop(Job& job) {
  job.command.id = job.command_id = next_command_id_++;
  // Refused, the command keeps its objects, and the job frees them.
  if (loop_.finished() || !channel_.push(job.command)) {
    reply(job,
          protocol::error_line(loop_.finished() ? "the control loop has ended" : "the loop's command queue is full",
                               job.request.id));
    return false;
  }
  job.deadline_ns = loop::monotonic_now_ns() + kLoopAnswerTimeoutNs;
  return true;
}

void CommandJobs::start_next() {
  while (!in_flight_) {
    std::unique_ptr<Job> job;
    if (loading_) {
      if (!loader_.collect()) return;  // still loading: the loader wakes the thread when done
      job = std::move(loading_);
    } else {
      if (queued_.empty() || queued_.front()->not_before_ns > loop::monotonic_now_ns()) return;
      job = std::move(queued_.front());
      queued_.pop_front();
      const bool reads_a_file =
          (job->request.kind == protocol::Request::Kind::Start && !job->request.path.empty() && !job->request.stream) ||
          job->request.kind == protocol::Request::Kind::Reload;
      if (reads_a_file) {
        // The configured gain file for SIGHUP (as qarmd.yaml names it), the one in use for a
        // reload without a file, or the one named; chosen here, where files_ lives.
        job->gain_file = job->client == 0            ? config_.scenario.controller.source_file
                         : job->request.path.empty() ? files_.gains
                                                     : job->request.path;
        loading_ = std::move(job);
        Job& loading = *loading_;
        loader_.run([this, &loading](const std::stop_token& stop) { prepare(loading, stop); });
        return;  // back to the sockets while it loads
      }
      prepare(*job, {});
    }
    if (job->superseded_by != protocol::Request::Kind::Status) {
      refuse(*job, std::string(to_string(job->request.kind)) + " refused: superseded by a " +
                       std::string(to_string(job->superseded_by)) + " that came while its file loaded");
      continue;
    }
    if (!job->refusal.empty()) {
      refuse(*job, job->refusal);
      continue;
    }
    hand_over(std::move(job));
  }
}

void CommandJobs::prepare(Job& job, const std::stop_token& stop) const {
  loop::LoopCommand& command = job.command;
  try {
    switch (job.request.kind) {
      case protocol::Request::Kind::Start:
        command.kind = loop::LoopCommand::Kind::Start;
        if (job.request.stream) {
          command.stream = true;
          command.trajectory = plan_stream_start(job);
        } else if (!job.request.path.empty()) {
          prepare_file(job, stop);
        }
        declare_payload(job, stop);
        break;
      case protocol::Request::Kind::MoveTo:
      case protocol::Request::Kind::Home:
        command.kind = loop::LoopCommand::Kind::Move;
        command.trajectory = plan_move(job);
        break;
      case protocol::Request::Kind::ClearFault:
        if (const loop::LoopStatus* status = status_();
            status != nullptr && status->state == loop::SupervisorState::Reflex) {
          // After a collision the hardware stays the loop's: the law takes the arm back where it stands.
          command.kind = loop::LoopCommand::Kind::ClearFault;
          const auto n = static_cast<std::size_t>(config_.scenario.robot.joint_count());
          job.from_rad = positions(*status, n, false);
          job.goal_rad = job.from_rad;
          job.move_s = kShortestMoveS;
          command.trajectory =
              std::make_unique<loop::Trajectory>(controller::joint_move(job.from_rad, job.goal_rad, job.move_s));
        } else {
          command.kind = loop::LoopCommand::Kind::ParkHardware;
        }
        break;
      case protocol::Request::Kind::Recover:
        check_recoverable();
        command.kind = loop::LoopCommand::Kind::ParkHardware;
        break;
      case protocol::Request::Kind::Reload: prepare_file(job, stop); break;
      default: break;
    }
  } catch (const config::LoadCancelled&) {
    job.refusal = std::string(to_string(job.request.kind)) + " refused: its load was cancelled";
  } catch (const std::exception& e) {
    // A client may have named any file: what it is told, and what the log keeps, is the
    // key path, line, column and rule, never a byte of the file.
    const auto* config_error = dynamic_cast<const config::ConfigError*>(&e);
    const std::string why = config_error != nullptr ? config_error->redacted() : std::string(e.what());
    job.refusal = job.request.kind == protocol::Request::Kind::Reload
                      ? "reload rejected, the running gains stay: " + why
                      : std::string(to_string(job.request.kind)) + " refused: " + why;
  }
}

void CommandJobs::prepare_file(Job& job, const std::stop_token& stop) const {
  loop::LoopCommand& command = job.command;
  if (job.request.kind == protocol::Request::Kind::Reload) {
    // The configured gain file is the configuration's own; any other was named by a client, and
    // is read under a client's rules.
    config::ControllerConfig gains;
    if (job.gain_file == config_.scenario.controller.source_file) {
      job.path = job.gain_file;
      gains = config::load_reload_gains(config_, job.gain_file);
    } else {
      const config::ClientFile file = read_client_file(job.gain_file);
      job.path = file.path;
      gains = config::load_reload_gains_text(config_, file.path, file.text);
    }
    command.kind = loop::LoopCommand::Kind::Reload;
    command.law = setup::make_law(gains, loop_.settings(), loop_.nominal());
    command.blend_s = config_.commands.reload_blend_s;
    return;
  }
  const config::ClientFile file = read_client_file(job.request.path);
  job.path = file.path;
  // A waypoint CSV the file names is read under the same rules as the file itself.
  const auto read = [this](const std::string& csv) { return read_client_file(csv).text; };
  command.trajectory = std::make_unique<loop::Trajectory>(config::load_trajectory_text(
      file.path, file.text, config_.scenario.robot.joint_count(), read, stop, &job.file_payload_kg));
  // Checked whole before any motion: the arm has no brakes, and a reference that leaves the
  // limits would run until the position limit cut the torque.
  const auto beyond = config::trajectory_violation(config_, *command.trajectory, config::TrajectoryCheck::Whole, stop);
  if (beyond) {
    throw config::ConfigError(file.path, 0, 0, "trajectory",
                              "leaves the goal range, c_2 or the rated speed or acceleration: " + beyond->text, "");
  }
}

void CommandJobs::declare_payload(Job& job, const std::stop_token& stop) const {
  loop::LoopCommand& command = job.command;
  const double declared = job.request.payload_kg ? *job.request.payload_kg : job.file_payload_kg;
  command.payload_kg = declared;  // NaN: none declared (a new run: none; a resume: the held run's)
  if (!(declared > 0.0)) return;
  const double rating = config_.scenario.robot.payload_max_kg;
  if (!(declared <= rating)) {
    throw std::runtime_error("a payload of " + general(declared) + " kg is more than the arm's rating, the robot " +
                             "file's payload_max_kg " + general(rating) + " kg");
  }
  // The arm must be able to hold the payload anywhere along the run within its continuous
  // ratings. Without a file a start with a payload runs the configured trajectory.
  if (!command.trajectory) command.trajectory = std::make_unique<loop::Trajectory>(config_.scenario.trajectory);
  if (const auto excess = config::static_torque_excess(config_, *command.trajectory, declared, stop)) {
    throw std::runtime_error("the payload cannot be held along this trajectory: " + excess->text);
  }
}

long CommandJobs::next_run() const {
  const loop::LoopStatus* status = status_();
  return std::max(runs_seen_, status != nullptr ? status->runs : 0L) + 1;
}

void CommandJobs::hand_over(std::unique_ptr<Job> job) {
  loop::LoopCommand& command = job->command;
  // A run whose telemetry cannot be recorded does not start: its file is made before the torque.
  const bool new_run = command.kind == loop::LoopCommand::Kind::Start ||
                       command.kind == loop::LoopCommand::Kind::Move ||
                       (command.kind == loop::LoopCommand::Kind::ClearFault && command.trajectory);
  if (new_run && prepare_run_file_) {
    const std::string why = prepare_run_file_(next_run());
    if (!why.empty()) {
      refuse(*job, std::string(to_string(job->request.kind)) + " refused before any torque: " + why);
      return;
    }
  }
  if (push_to_loop(*job)) in_flight_ = std::move(job);
}

std::unique_ptr<loop::Trajectory> CommandJobs::plan_stream_start(Job& job) const {
  if (config_.commands.stream_socket_path.empty()) {
    throw std::runtime_error("no setpoint stream is configured (commands.stream_socket)");
  }
  const loop::LoopStatus* status = status_();
  if (status == nullptr) throw std::runtime_error("qarmd has not read the arm yet; try again");
  if (status->state == loop::SupervisorState::Running || status->state == loop::SupervisorState::Stopping) {
    throw std::runtime_error("a run is under way: qarmctl hold first, then start --stream from where it holds");
  }
  // From ready the run holds where the arm stands until the first setpoint (from holding the
  // loop streams from where the reference holds, and lets this go).
  const auto n = static_cast<std::size_t>(config_.scenario.robot.joint_count());
  job.from_rad = positions(*status, n, status->state == loop::SupervisorState::Holding);
  auto trajectory = std::make_unique<loop::Trajectory>(n);
  for (std::size_t i = 0; i < n; ++i) (*trajectory)[i].offset_rad = job.from_rad[i];
  return trajectory;
}

std::unique_ptr<loop::Trajectory> CommandJobs::plan_move(Job& job) const {
  const config::Scenario& s = config_.scenario;
  const auto n = static_cast<std::size_t>(s.robot.joint_count());
  const bool home = job.request.kind == protocol::Request::Kind::Home;
  // A configuration built in code, not loaded, may leave home empty: all 0, as the loader's default.
  const std::vector<double> home_rad =
      config_.motion.home_rad.empty() ? std::vector<double>(n, 0.0) : config_.motion.home_rad;
  const std::vector<double>& goal = home ? home_rad : job.request.goal_rad;
  if (goal.size() != n) {
    throw std::runtime_error("needs " + std::to_string(n) + " joint angles, one per joint; got " +
                             std::to_string(goal.size()));
  }
  for (std::size_t i = 0; i < n; ++i) {
    const config::PositionRange range = config::goal_range(config_, i);
    if (!(goal[i] >= range.min_rad && goal[i] <= range.max_rad)) {
      throw std::runtime_error("joint " + std::to_string(i + 1) + ": " + general(goal[i]) + " rad lies outside " +
                               config::goal_range_text(config_, i));
    }
  }
  const loop::LoopStatus* status = status_();
  if (status == nullptr) throw std::runtime_error("qarmd has not read the arm yet; try again");
  if (status->state == loop::SupervisorState::Running || status->state == loop::SupervisorState::Stopping) {
    throw std::runtime_error(std::string(telemetry::explanation(status->state == loop::SupervisorState::Running
                                                                    ? telemetry::Reason::MoveWhileRunning
                                                                    : telemetry::Reason::AlreadyRunning)));
  }
  if (status->state == loop::SupervisorState::Fault)
    throw std::runtime_error(std::string(telemetry::explanation(telemetry::Reason::FaultLatched)));
  // Holding, the move begins where the reference holds; torque off, where the arm stands.
  job.from_rad = positions(*status, n, status->state == loop::SupervisorState::Holding);
  job.goal_rad = goal;
  const controller::MoveLimits limits = config::move_limits(config_);
  const controller::MoveDuration shortest = controller::shortest_move(job.from_rad, goal, limits);
  double duration = job.request.duration_s;
  if (duration > 0.0 && duration + 1e-9 < shortest.duration_s) {
    const auto j = static_cast<std::size_t>(shortest.joint);
    throw std::runtime_error(fixed(duration) + " s is too short: joint " + std::to_string(j + 1) + " moves " +
                             fixed(std::abs(goal[j] - job.from_rad[j])) + " rad and needs at least " +
                             fixed(shortest.duration_s) + " s at " + fixed(limits.speed_rad_s[j]) + " rad/s and " +
                             fixed(limits.acceleration_rad_s2[j]) +
                             " rad/s^2 (motion.speed_fraction, motion.acceleration_max_rad_s2)");
  }
  if (duration <= 0.0) duration = std::max(kShortestMoveS, std::ceil(shortest.duration_s * 1000.0) / 1000.0);
  job.move_s = duration;
  auto trajectory = std::make_unique<loop::Trajectory>(controller::joint_move(job.from_rad, goal, duration));
  // A minimum-jerk move runs straight from where it starts (inside the supervisor's limits, or
  // the arm would have faulted) to a goal inside the goal range: its speed and acceleration are
  // what remain to check.
  const auto beyond = config::trajectory_violation(config_, *trajectory, config::TrajectoryCheck::Motion);
  if (beyond) throw std::runtime_error("the move leaves the limits: " + beyond->text);
  return trajectory;
}

void CommandJobs::check_recoverable() const {
  const loop::LoopStatus* status = status_();
  if (status == nullptr) throw std::runtime_error("qarmd has not read the arm yet; try again");
  if (status->state != loop::SupervisorState::Fault)
    throw std::runtime_error(std::string(telemetry::explanation(telemetry::Reason::NoFault)));
  const auto n = static_cast<std::size_t>(config_.scenario.robot.joint_count());
  bool outside = false;
  for (std::size_t i = 0; i < n && i < loop::LoopStatus::kMaxJoints; ++i) {
    const auto& l = config_.scenario.robot.limits[i];
    const double lo = l.position_min_rad + config_.safety.position_margin_rad;
    const double hi = l.position_max_rad - config_.safety.position_margin_rad;
    const double q = status->q[i];
    const double out = q < lo ? lo - q : (q > hi ? q - hi : 0.0);
    if (out > config_.safety.recover_max_rad) {
      throw std::runtime_error(telemetry::describe(
          telemetry::Finding::of(telemetry::Reason::RecoverTooFar, static_cast<int>(i), q, q < lo ? lo : hi)));
    }
    outside = outside || out > 0.0;
  }
  if (!outside) {
    throw std::runtime_error(
        "no joint is outside its limits (each within [min + safety.position_margin_rad, max - "
        "safety.position_margin_rad]): qarmctl clear-fault");
  }
}

std::unique_ptr<loop::Trajectory> CommandJobs::plan_recovery(Job& job) const {
  check_recoverable();
  const loop::LoopStatus& status = *status_();
  const auto n = static_cast<std::size_t>(config_.scenario.robot.joint_count());
  job.from_rad = positions(status, n, false);
  job.goal_rad = job.from_rad;
  controller::MoveLimits limits;
  for (std::size_t i = 0; i < n; ++i) {
    const config::PositionRange range = config::goal_range(config_, i);
    job.goal_rad[i] = std::clamp(job.from_rad[i], range.min_rad, range.max_rad);
    limits.speed_rad_s.push_back(config_.safety.recover_speed_rad_s);
    limits.acceleration_rad_s2.push_back(config_.motion.acceleration_max_rad_s2);
  }
  // Only the joints outside their goal range move; the others hold where they stand.
  const controller::MoveDuration shortest = controller::shortest_move(job.from_rad, job.goal_rad, limits);
  job.move_s = std::max(kShortestRecoveryS, std::ceil(shortest.duration_s * 1000.0) / 1000.0);
  auto trajectory = std::make_unique<loop::Trajectory>(controller::joint_move(job.from_rad, job.goal_rad, job.move_s));
  const auto beyond = config::trajectory_violation(config_, *trajectory, config::TrajectoryCheck::Motion);
  if (beyond) throw std::runtime_error("the recovery leaves the limits: " + beyond->text);
  return trajectory;
}

void CommandJobs::after_park(Job& job) {
  // The loop leaves the hardware alone now: recover it here, off the loop.
  job.detail = hardware_.recover();
  const bool recover = job.request.kind == protocol::Request::Kind::Recover;
  job.command = loop::LoopCommand{};
  job.command.kind = recover ? loop::LoopCommand::Kind::Recover : loop::LoopCommand::Kind::ClearFault;
  job.command.recovered = job.detail.empty();
  if (recover && job.detail.empty()) {
    try {
      job.command.trajectory = plan_recovery(job);
      const std::string why = prepare_run_file_ ? prepare_run_file_(next_run()) : std::string();
      if (!why.empty()) throw std::runtime_error(why);
    } catch (const std::exception& e) {
      // The hardware goes back to the loop all the same, and the fault stays latched.
      job.refusal = "recover refused: " + std::string(e.what());
      job.command.kind = loop::LoopCommand::Kind::ClearFault;
      job.command.recovered = false;
      job.command.trajectory.reset();
    }
  }
  if (!push_to_loop(job)) in_flight_.reset();
}

bool CommandJobs::answer_urgent(const loop::CommandAck& ack) {
  const auto urgent = std::find_if(urgent_.begin(), urgent_.end(),
                                   [&](const std::unique_ptr<Job>& job) { return job->command_id == ack.id; });
  if (urgent == urgent_.end()) return false;
  const Job& job = **urgent;
  const std::string name(to_string(job.request.kind));
  if (ack.accepted) {
    log_.info("{}: {} at cycle {}", name, to_string(ack.result.reason), ack.cycle);
    reply(job, protocol::reply_line(
                   {{"result", std::string(to_string(ack.result.reason))}, {"cycle", ack.cycle}, {"t", ack.t_s}},
                   job.request.id));
  } else {
    const std::string message = name + " refused: " + telemetry::describe(ack.result);
    log_.warn("{}", escape_for_log(message));
    reply(job, protocol::error_line(message, job.request.id, to_string(ack.result.reason)));
  }
  urgent_.erase(urgent);
  return true;
}

bool CommandJobs::retry_later(const loop::CommandAck& ack) {
  if (ack.accepted || ack.result.reason != telemetry::Reason::MoveNotFromHold) return false;
  Job& job = *in_flight_;
  const std::int64_t now = loop::monotonic_now_ns();
  if (job.retry_until_ns == 0) {
    job.retry_until_ns = now + static_cast<std::int64_t>(config_.safety.stop.decelerate_s * 1e9) + kLoopAnswerTimeoutNs;
  }
  if (now >= job.retry_until_ns) return false;
  job.not_before_ns = now + kMoveRetryNs;
  job.command = loop::LoopCommand{};
  queued_.push_front(std::move(in_flight_));
  return true;
}

nlohmann::json CommandJobs::accepted_reply(const Job& job, const loop::CommandAck& ack) {
  const std::string name(to_string(job.request.kind));
  const telemetry::Reason result = ack.result.reason;
  nlohmann::json body{{"result", std::string(to_string(result))}, {"cycle", ack.cycle}, {"t", ack.t_s}};
  if (ack.kind == loop::LoopCommand::Kind::Reload) {
    files_.gains = job.path;
    const bool blended = result == telemetry::Reason::Blending;
    log_.info("reload: {} in use from cycle {} (t = {:.3f} s){}; d_hat and the envelope's time carried over{}",
              escape_for_log(job.path), ack.cycle, ack.t_s,
              blended ? fmt::format(", torque blended over {:.3f} s", config_.commands.reload_blend_s) : "",
              job.client == 0 ? " (SIGHUP)" : "");
    body["gains"] = job.path;
    body["blend_s"] = blended ? config_.commands.reload_blend_s : 0.0;
  } else if (ack.kind == loop::LoopCommand::Kind::Start && job.request.stream) {
    files_.following = "(the setpoint stream on " + config_.commands.stream_socket_path + ")";
    body["trajectory"] = files_.following;
    body["stream_socket"] = config_.commands.stream_socket_path;
  } else if (ack.kind == loop::LoopCommand::Kind::Start && !job.path.empty()) {
    files_.trajectory = job.path;
    files_.following.clear();
    body["trajectory"] = job.path;
  } else if (ack.kind == loop::LoopCommand::Kind::Start && result == telemetry::Reason::Started) {
    files_.following.clear();
    body["trajectory"] = files_.trajectory;
  }
  const bool moved = ack.kind == loop::LoopCommand::Kind::Move ||
                     (ack.kind == loop::LoopCommand::Kind::Recover && result == telemetry::Reason::Recovering);
  if (moved) {
    body["from_rad"] = job.from_rad;
    body["goal_rad"] = job.goal_rad;
    body["duration_s"] = job.move_s;
    files_.following = "(" + name + " from " + angles(job.from_rad) + " to " + angles(job.goal_rad) + " rad over " +
                       fixed(job.move_s) + " s)";
    body["trajectory"] = files_.following;
  }
  const bool new_run = ((ack.kind == loop::LoopCommand::Kind::Start || ack.kind == loop::LoopCommand::Kind::Move ||
                         ack.kind == loop::LoopCommand::Kind::Recover) &&
                        (result == telemetry::Reason::Started || result == telemetry::Reason::Recovering)) ||
                       (ack.kind == loop::LoopCommand::Kind::ClearFault && !job.from_rad.empty());
  if (new_run) {
    body["telemetry"] = (std::filesystem::path(config_.telemetry.directory) /
                         telemetry_file_name(ack.run, config_.loop.mode == config::DaemonMode::Service))
                            .string();
  }
  if (ack.kind != loop::LoopCommand::Kind::Reload) log_.info("{}: {} at cycle {}", name, to_string(result), ack.cycle);
  return body;
}

void CommandJobs::answer(const loop::CommandAck& ack) {
  runs_seen_ = std::max(runs_seen_, ack.run);
  if (answer_urgent(ack)) return;
  if (!in_flight_ || ack.id != in_flight_->command_id) return;  // answered by timeout already
  Job& job = *in_flight_;
  if (!job.refusal.empty()) {
    // A recover that could not be planned once the hardware was parked: it is the loop's again.
    refuse(job, job.refusal);
    in_flight_.reset();
    return;
  }
  if (ack.kind == loop::LoopCommand::Kind::ParkHardware) {
    if (!ack.accepted) {
      reply(job,
            protocol::error_line(std::string(to_string(job.request.kind)) + ": no fault is latched", job.request.id));
      in_flight_.reset();
      return;
    }
    after_park(job);
    return;
  }
  if (retry_later(ack)) return;
  if (!ack.accepted) {
    const std::string message =
        std::string(to_string(job.request.kind)) + " refused: " + telemetry::describe(ack.result, job.detail);
    log_.warn("{}{}", escape_for_log(message), job.client == 0 ? " (SIGHUP)" : "");
    reply(job, protocol::error_line(message, job.request.id, to_string(ack.result.reason)));
  } else {
    reply(job, protocol::reply_line(accepted_reply(job, ack), job.request.id));
  }
  in_flight_.reset();
}

}  // namespace qarm::daemon::service
