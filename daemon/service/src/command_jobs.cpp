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
#include "qarm/hal/joint_hardware.hpp"
#include "telemetry_writer.hpp"

namespace qarm::daemon {
namespace {

constexpr std::int64_t kLoopAnswerTimeoutNs = 2'000'000'000;
constexpr double kShortestMoveS = 0.1;  ///< a move of nothing, or a tiny one, still takes this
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

}  // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): clang-tidy 14 misreads nlohmann::json's noexcept move (llvm#54956)
struct CommandJobs::Job {
  std::uint64_t client = 0;  ///< 0: SIGHUP
  Request request;
  LoopCommand command;  ///< what goes to the loop; it keeps its objects until handed over
  std::uint64_t command_id = 0;
  std::string detail;  ///< clear-fault: why the recovery failed
  std::string path;    ///< the file a start or reload loaded
  std::int64_t deadline_ns = 0;
  std::vector<double> from_rad, goal_rad;  ///< a move's ends
  double move_s = 0.0;                     ///< and its duration
  std::int64_t not_before_ns = 0;          ///< a move planned again waits for this
  std::int64_t retry_until_ns = 0;         ///< and is planned again until this
};

CommandJobs::CommandJobs(const config::DaemonConfig& config, ControlLoop& loop, CommandChannel& channel,
                         hal::JointHardware& hardware, spdlog::logger& log, Reply reply, LatestStatus status)
    : config_(config),
      loop_(loop),
      channel_(channel),
      hardware_(hardware),
      log_(log),
      reply_(std::move(reply)),
      status_(std::move(status)),
      files_{config.run.controller.source_file, config.source_file, {}} {}

CommandJobs::~CommandJobs() = default;

void CommandJobs::add(std::uint64_t client, const Request& request) {
  auto job = std::make_unique<Job>();
  job->client = client;
  job->request = request;
  // A stop or hold waits behind no file another client asked to be loaded.
  const bool urgent = request.kind == Request::Kind::Stop || request.kind == Request::Kind::Hold;
  if (urgent) {
    const auto after = std::find_if(queued_.begin(), queued_.end(), [](const std::unique_ptr<Job>& j) {
      return j->request.kind != Request::Kind::Stop && j->request.kind != Request::Kind::Hold;
    });
    queued_.insert(after, std::move(job));
  } else {
    queued_.push_back(std::move(job));
  }
}

void CommandJobs::reply(const Job& job, const std::string& line) {
  if (job.client != 0) reply_(job.client, line);  // SIGHUP: the log has it
}

config::ClientFile CommandJobs::read_client_file(const std::string& path) const {
  const std::string base = std::filesystem::absolute(config_.source_file).parent_path().string();
  return config::read_client_file(path, base, config_.commands.allowed_directories);
}

void CommandJobs::turn(std::int64_t now_ns) {
  if (in_flight_ && (now_ns > in_flight_->deadline_ns || loop_.finished())) {
    const bool ended = loop_.finished();
    reply(*in_flight_, error_line(ended ? "the control loop has ended" : "the control loop did not answer within 2 s",
                                  in_flight_->request.id));
    in_flight_.reset();
  }
  if (!in_flight_) start_next();
}

void CommandJobs::abandon() {
  // A reply lets its client's next request in, which may queue another job: drain until none.
  if (in_flight_) {
    const std::unique_ptr<Job> job = std::move(in_flight_);
    reply(*job, error_line("qarmd is shutting down", job->request.id));
  }
  while (!queued_.empty()) {
    const std::unique_ptr<Job> job = std::move(queued_.front());
    queued_.pop_front();
    reply(*job, error_line("qarmd is shutting down", job->request.id));
  }
}

void CommandJobs::start_next() {
  while (!queued_.empty() && !in_flight_) {
    if (queued_.front()->not_before_ns > monotonic_now_ns()) return;
    std::unique_ptr<Job> job = std::move(queued_.front());
    queued_.pop_front();
    LoopCommand& command = job->command;
    try {
      switch (job->request.kind) {
        case Request::Kind::Start:
          command.kind = LoopCommand::Kind::Start;
          if (job->request.stream) {
            command.stream = true;
            command.trajectory = plan_stream_start(*job);
          } else if (!job->request.path.empty()) {
            const config::ClientFile file = read_client_file(job->request.path);
            job->path = file.path;
            // A waypoint CSV the file names is read under the same rules as the file itself.
            const auto read = [this](const std::string& csv) { return read_client_file(csv).text; };
            command.trajectory = std::make_unique<Trajectory>(
                config::load_trajectory_text(file.path, file.text, config_.run.robot.joint_count(), read));
            // Checked whole before any motion: the arm has no brakes, and a reference that
            // leaves the limits would run until the position limit cut the torque.
            const std::string beyond = config::trajectory_beyond_limits(config_, *command.trajectory);
            if (!beyond.empty()) {
              throw config::ConfigError(file.path, 0, 0, "trajectory",
                                        "leaves the joint limits, c_2 or the rated speed or acceleration: " + beyond,
                                        "");
            }
          }
          break;
        case Request::Kind::MoveTo:
        case Request::Kind::Home:
          command.kind = LoopCommand::Kind::Move;
          command.trajectory = plan_move(*job);
          break;
        case Request::Kind::Stop: command.kind = LoopCommand::Kind::Stop; break;
        case Request::Kind::Hold: command.kind = LoopCommand::Kind::Hold; break;
        case Request::Kind::ClearFault: command.kind = LoopCommand::Kind::ParkHardware; break;
        case Request::Kind::Reload: {
          // The configured gain file is the configuration's own; any other was named by a client,
          // and is read (again, on a reload without a file or SIGHUP) under a client's rules.
          const std::string& named = job->request.path.empty() ? files_.gains : job->request.path;
          config::ControllerConfig gains;
          if (job->request.path.empty() && named == config_.run.controller.source_file) {
            job->path = named;
            gains = config::load_reload_gains(config_, named);
          } else {
            const config::ClientFile file = read_client_file(named);
            job->path = file.path;
            gains = config::load_reload_gains_text(config_, file.path, file.text);
          }
          command.kind = LoopCommand::Kind::Reload;
          command.law = loop_.make_law(gains);
          command.blend_s = config_.commands.reload_blend_s;
          break;
        }
        default: break;
      }
    } catch (const std::exception& e) {
      // A client may have named any file: what it is told, and what the log keeps, is the
      // key path, line, column and rule, never a byte of the file.
      const auto* config_error = dynamic_cast<const config::ConfigError*>(&e);
      const std::string why = config_error != nullptr ? config_error->redacted() : std::string(e.what());
      const bool reload = job->request.kind == Request::Kind::Reload;
      const std::string message = reload ? "reload rejected, the running gains stay: " + why
                                         : std::string(to_string(job->request.kind)) + " refused: " + why;
      log_.error("{}{}", escape_for_log(message), job->client == 0 ? " (SIGHUP)" : "");
      reply(*job, error_line(message, job->request.id));
      continue;
    }
    command.id = job->command_id = next_command_id_++;
    // Refused, the command keeps its objects, and the job frees them.
    if (loop_.finished() || !channel_.push(command)) {
      reply(*job, error_line(loop_.finished() ? "the control loop has ended" : "the loop's command queue is full",
                             job->request.id));
      continue;
    }
    job->deadline_ns = monotonic_now_ns() + kLoopAnswerTimeoutNs;
    in_flight_ = std::move(job);
  }
}

std::unique_ptr<Trajectory> CommandJobs::plan_stream_start(Job& job) const {
  if (config_.commands.stream_socket_path.empty()) {
    throw std::runtime_error("no setpoint stream is configured (commands.stream_socket)");
  }
  const LoopStatus* status = status_();
  if (status == nullptr) throw std::runtime_error("qarmd has not read the arm yet; try again");
  if (status->state == SupervisorState::Running || status->state == SupervisorState::Stopping) {
    throw std::runtime_error("a run is under way: qarmctl hold first, then start --stream from where it holds");
  }
  // From ready the run holds where the arm stands until the first setpoint (from holding the
  // loop streams from where the reference holds, and lets this go).
  const auto n = static_cast<std::size_t>(config_.run.robot.joint_count());
  job.from_rad.assign(n, 0.0);
  for (std::size_t i = 0; i < n && i < LoopStatus::kMaxJoints; ++i) {
    job.from_rad[i] = status->state == SupervisorState::Holding ? status->q_ref[i] : status->q[i];
  }
  auto trajectory = std::make_unique<Trajectory>(n);
  for (std::size_t i = 0; i < n; ++i) (*trajectory)[i].offset_rad = job.from_rad[i];
  return trajectory;
}

std::unique_ptr<Trajectory> CommandJobs::plan_move(Job& job) const {
  const config::Scenario& s = config_.run;
  const auto n = static_cast<std::size_t>(s.robot.joint_count());
  const bool home = job.request.kind == Request::Kind::Home;
  // A configuration built in code, not loaded, may leave home empty: all 0, as the loader's default.
  const std::vector<double> home_rad =
      config_.motion.home_rad.empty() ? std::vector<double>(n, 0.0) : config_.motion.home_rad;
  const std::vector<double>& goal = home ? home_rad : job.request.goal_rad;
  if (goal.size() != n) {
    throw std::runtime_error("needs " + std::to_string(n) + " joint angles, one per joint; got " +
                             std::to_string(goal.size()));
  }
  const double margin = config_.safety.position_margin_rad;
  for (std::size_t i = 0; i < n; ++i) {
    const double lo = s.robot.limits[i].position_min_rad + margin;
    const double hi = s.robot.limits[i].position_max_rad - margin;
    if (!(goal[i] >= lo && goal[i] <= hi)) {
      throw std::runtime_error("joint " + std::to_string(i + 1) + ": " + general(goal[i]) + " rad lies outside [" +
                               fixed(lo) + ", " + fixed(hi) +
                               "] rad, its position limits less safety.position_margin_rad");
    }
  }
  const LoopStatus* status = status_();
  if (status == nullptr) throw std::runtime_error("qarmd has not read the arm yet; try again");
  if (status->state == SupervisorState::Running || status->state == SupervisorState::Stopping) {
    throw std::runtime_error(std::string(
        explanation(status->state == SupervisorState::Running ? Reason::MoveWhileRunning : Reason::AlreadyRunning)));
  }
  if (status->state == SupervisorState::Fault) throw std::runtime_error(std::string(explanation(Reason::FaultLatched)));
  // Holding, the move begins where the reference holds; torque off, where the arm stands.
  const bool holding = status->state == SupervisorState::Holding;
  job.from_rad.assign(n, 0.0);
  for (std::size_t i = 0; i < n && i < LoopStatus::kMaxJoints; ++i) {
    job.from_rad[i] = holding ? status->q_ref[i] : status->q[i];
  }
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
  auto trajectory = std::make_unique<Trajectory>(controller::joint_move(job.from_rad, goal, duration));
  // Built inside the limits; checked as every trajectory is (a start inside the position
  // margin shows here).
  const std::string beyond = config::trajectory_beyond_limits(config_, *trajectory);
  if (!beyond.empty()) throw std::runtime_error("the move leaves the limits: " + beyond);
  return trajectory;
}

void CommandJobs::answer(const CommandAck& ack) {
  if (!in_flight_ || ack.id != in_flight_->command_id) return;  // answered by timeout already
  Job& job = *in_flight_;
  if (ack.kind == LoopCommand::Kind::ParkHardware) {
    if (!ack.accepted) {
      reply(job, error_line("clear-fault: no fault is latched", job.request.id));
      in_flight_.reset();
      return;
    }
    // The loop leaves the hardware alone now: recover it here, off the loop.
    job.detail = hardware_.recover();
    job.command = LoopCommand{};
    job.command.kind = LoopCommand::Kind::ClearFault;
    job.command.id = job.command_id = next_command_id_++;
    job.command.recovered = job.detail.empty();
    job.deadline_ns = monotonic_now_ns() + kLoopAnswerTimeoutNs;
    if (!channel_.push(job.command)) {
      reply(job, error_line("the loop's command queue is full", job.request.id));
      in_flight_.reset();
    }
    return;
  }
  const std::string name(to_string(job.request.kind));
  if (!ack.accepted && ack.result.reason == Reason::MoveNotFromHold) {
    const std::int64_t now = monotonic_now_ns();
    if (job.retry_until_ns == 0) {
      job.retry_until_ns =
          now + static_cast<std::int64_t>(config_.safety.stop.decelerate_s * 1e9) + kLoopAnswerTimeoutNs;
    }
    if (now < job.retry_until_ns) {
      job.not_before_ns = now + kMoveRetryNs;
      job.command = LoopCommand{};
      queued_.push_front(std::move(in_flight_));
      return;
    }
  }
  if (!ack.accepted) {
    const std::string message = name + " refused: " + describe(ack.result, job.detail);
    log_.warn("{}{}", escape_for_log(message), job.client == 0 ? " (SIGHUP)" : "");
    reply(job, error_line(message, job.request.id, to_string(ack.result.reason)));
    in_flight_.reset();
    return;
  }
  const Reason result = ack.result.reason;
  nlohmann::json body{{"result", std::string(to_string(result))}, {"cycle", ack.cycle}, {"t", ack.t_s}};
  if (ack.kind == LoopCommand::Kind::Reload) {
    files_.gains = job.path;
    const bool blended = result == Reason::Blending;
    log_.info("reload: {} in use from cycle {} (t = {:.3f} s){}; d_hat and the envelope's time carried over{}",
              escape_for_log(job.path), ack.cycle, ack.t_s,
              blended ? fmt::format(", torque blended over {:.3f} s", config_.commands.reload_blend_s) : "",
              job.client == 0 ? " (SIGHUP)" : "");
    body["gains"] = job.path;
    body["blend_s"] = blended ? config_.commands.reload_blend_s : 0.0;
  } else if (ack.kind == LoopCommand::Kind::Start && job.request.stream) {
    files_.following = "(the setpoint stream on " + config_.commands.stream_socket_path + ")";
    body["trajectory"] = files_.following;
    body["stream_socket"] = config_.commands.stream_socket_path;
  } else if (ack.kind == LoopCommand::Kind::Start && !job.path.empty()) {
    files_.trajectory = job.path;
    files_.following.clear();
    body["trajectory"] = job.path;
  } else if (ack.kind == LoopCommand::Kind::Start && result == Reason::Started) {
    files_.following.clear();
    body["trajectory"] = files_.trajectory;
  }
  if (ack.kind == LoopCommand::Kind::Move) {
    body["from_rad"] = job.from_rad;
    body["goal_rad"] = job.goal_rad;
    body["duration_s"] = job.move_s;
    files_.following = "(" + name + " from " + angles(job.from_rad) + " to " + angles(job.goal_rad) + " rad over " +
                       fixed(job.move_s) + " s)";
    body["trajectory"] = files_.following;
  }
  if ((ack.kind == LoopCommand::Kind::Start || ack.kind == LoopCommand::Kind::Move) && result == Reason::Started) {
    body["telemetry"] = (std::filesystem::path(config_.telemetry.directory) /
                         telemetry_file_name(ack.run, config_.loop.mode == config::DaemonMode::Service))
                            .string();
  }
  if (ack.kind != LoopCommand::Kind::Reload) log_.info("{}: {} at cycle {}", name, to_string(result), ack.cycle);
  reply(job, reply_line(std::move(body), job.request.id));
  in_flight_.reset();
}

}  // namespace qarm::daemon
