#include "command_server.hpp"

#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "qarm/config/config_error.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/hal/joint_hardware.hpp"
#include "telemetry_writer.hpp"

namespace qarm::daemon {
namespace {

constexpr std::size_t kMaxOutputBytes = 256u << 10;  ///< unread replies a client may owe
constexpr std::size_t kMaxPendingInput = 4 * kMaxRequestBytes;
constexpr std::int64_t kLoopAnswerTimeoutNs = 2'000'000'000;
constexpr int kPollMs = 10;

std::string errno_text() { return std::strerror(errno); }

nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

nlohmann::json timing_json(const TimingSummary& t) {
  const auto us = [](std::int64_t ns) { return static_cast<double>(ns) * 1e-3; };
  return {{"p50", us(t.p50)}, {"p99", us(t.p99)}, {"p99_9", us(t.p99_9)}, {"max", us(t.max)}, {"count", t.count}};
}

/// The loop's three timing summaries, for status and stats alike.
nlohmann::json latency_json(const LoopStatus& s) {
  return {
      {"wake", timing_json(s.wake_latency)}, {"compute", timing_json(s.compute)}, {"hal_io", timing_json(s.hal_io)}};
}

nlohmann::json joints_array(const LoopStatus::Joints& values, int n) {
  nlohmann::json out = nlohmann::json::array();
  for (int i = 0; i < n; ++i) out.push_back(finite_or_null(values[static_cast<std::size_t>(i)]));
  return out;
}

}  // namespace

struct CommandServer::Client {
  std::uint64_t id = 0;
  int fd = -1;
  std::string in, out;
  bool busy = false;     ///< a request waits for the loop
  bool closing = false;  ///< close once `out` is sent
  bool closed = false;
  bool tail = false;
  double tail_rate_hz = 10.0;
  std::int64_t next_tail_ns = 0;
  long last_tail_cycle = -1;
  std::int64_t last_activity_ns = 0;
};

// NOLINTNEXTLINE(bugprone-exception-escape): clang-tidy 14 misreads nlohmann::json's noexcept move (llvm#54956)
struct CommandServer::Job {
  std::uint64_t client = 0;  ///< 0: SIGHUP
  Request request;
  LoopCommand command;
  bool parked = false;  ///< clear-fault: the hardware is parked, the recovery done
  std::string detail;   ///< clear-fault: why the recovery failed
  std::string path;     ///< the file a start or reload loaded
  std::int64_t deadline_ns = 0;
};

CommandServer::CommandServer(const config::DaemonConfig& config, ControlLoop& loop, CommandChannel& channel,
                             TelemetryChannel& telemetry, hal::JointHardware& hardware,
                             std::shared_ptr<spdlog::logger> logger)
    : config_(config),
      loop_(loop),
      channel_(channel),
      telemetry_(telemetry),
      hardware_(hardware),
      logger_(std::move(logger)),
      socket_path_(config.commands.socket_path),
      group_name_(config.commands.socket_group),
      gains_file_(config.run.controller.source_file),
      trajectory_file_(config.source_file) {}

CommandServer::~CommandServer() { stop(); }

void CommandServer::start() {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw CommandSocketError("command thread: eventfd: " + errno_text());
  if (!socket_path_.empty()) {
    if (group_name_.empty()) {
      allowed_gid_ = ::getegid();
    } else {
      std::array<char, 4096> buffer{};
      group entry{};
      group* found = nullptr;
      if (::getgrnam_r(group_name_.c_str(), &entry, buffer.data(), buffer.size(), &found) != 0 || found == nullptr) {
        throw CommandSocketError("commands.group: no group named '" + group_name_ +
                                 "' (systemd-sysusers creates qarm from /usr/lib/sysusers.d/qarmd.conf)");
      }
      allowed_gid_ = found->gr_gid;
    }
    if (socket_path_.size() >= sizeof(sockaddr_un::sun_path)) {
      throw CommandSocketError("commands.socket: " + socket_path_ + " is too long for a Unix socket address");
    }
    const std::filesystem::path path(socket_path_);
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::memcpy(address.sun_path, socket_path_.c_str(), socket_path_.size() + 1);
    const auto* sa = reinterpret_cast<const sockaddr*>(&address);
    struct stat existing {};
    if (::lstat(socket_path_.c_str(), &existing) == 0) {
      if (!S_ISSOCK(existing.st_mode)) {
        throw CommandSocketError("commands.socket: " + socket_path_ + " exists and is not a socket");
      }
      const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
      const bool live = probe >= 0 && ::connect(probe, sa, sizeof address) == 0;
      if (probe >= 0) ::close(probe);
      if (live) throw CommandSocketError("commands.socket: another qarmd listens on " + socket_path_);
      ::unlink(socket_path_.c_str());  // left by a qarmd that did not end cleanly
    }
    listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (listen_fd_ < 0) throw CommandSocketError("commands.socket: socket: " + errno_text());
    if (::bind(listen_fd_, sa, sizeof address) != 0) {
      throw CommandSocketError("commands.socket: cannot bind " + socket_path_ + ": " + errno_text());
    }
    // chown only when the group differs from qarmd's own: under systemd (Group=qarm) it does
    // not, and the unit's system call filter leaves chown out.
    struct stat made {};
    const bool chown_needed = ::stat(socket_path_.c_str(), &made) != 0 || made.st_gid != allowed_gid_;
    if (::chmod(socket_path_.c_str(), 0660) != 0 ||
        (chown_needed && ::chown(socket_path_.c_str(), static_cast<uid_t>(-1), allowed_gid_) != 0)) {
      const std::string why = errno_text();
      ::unlink(socket_path_.c_str());
      throw CommandSocketError("commands.socket: cannot give " + socket_path_ + " mode 0660 and its group: " + why);
    }
    if (::listen(listen_fd_, 16) != 0) throw CommandSocketError("commands.socket: listen: " + errno_text());
    logger_->info("commands on {} (mode 0660, group {}; root, qarmd's user and the group may connect)", socket_path_,
                  group_name_.empty() ? std::to_string(allowed_gid_) : group_name_);
  }
  thread_ = std::thread([this] { run(); });
}

void CommandServer::stop() {
  if (thread_.joinable()) {
    stopping_.store(true, std::memory_order_release);
    const std::uint64_t one = 1;
    [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof one);
    thread_.join();
  }
  for (auto& c : clients_) {
    if (c->fd >= 0) ::close(c->fd);
  }
  clients_.clear();
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    listen_fd_ = -1;
    ::unlink(socket_path_.c_str());
  }
  if (wake_fd_ >= 0) {
    ::close(wake_fd_);
    wake_fd_ = -1;
  }
}

void CommandServer::request_reload() noexcept {
  reload_requested_.store(true, std::memory_order_release);
  const std::uint64_t one = 1;
  if (wake_fd_ >= 0) [[maybe_unused]]
    const auto n = ::write(wake_fd_, &one, sizeof one);
}

CommandServerCounters CommandServer::counters() const { return counters_; }

void CommandServer::run() noexcept {
  while (!stopping_.load(std::memory_order_acquire)) {
    try {
      serve_once(kPollMs);
    } catch (const std::exception& e) {
      // Nothing a client sends may end the command thread; a failure here is logged and the
      // thread carries on.
      logger_->error("command thread: {}", e.what());
    }
  }
  try {
    // Answer what still waits, so no client hangs on a qarmd that is going away.
    if (in_flight_) reply_to_job(*in_flight_, error_line("qarmd is shutting down", in_flight_->request.id));
    for (const auto& job : jobs_) reply_to_job(*job, error_line("qarmd is shutting down", job->request.id));
    for (auto& c : clients_) flush(*c);
    drain_loop();
  } catch (const std::exception& e) {
    logger_->error("command thread, shutting down: {}", e.what());
  }
}

void CommandServer::serve_once(int timeout_ms) {
  std::vector<pollfd> fds;
  fds.push_back({wake_fd_, POLLIN, 0});
  if (listen_fd_ >= 0) fds.push_back({listen_fd_, POLLIN, 0});
  const std::size_t first_client = fds.size();
  for (const auto& c : clients_) {
    fds.push_back({c->fd, static_cast<short>(POLLIN | (c->out.empty() ? 0 : POLLOUT)), 0});
  }
  const int ready = ::poll(fds.data(), fds.size(), timeout_ms);
  if (ready > 0) {
    if ((fds[0].revents & POLLIN) != 0) {
      std::uint64_t value = 0;
      [[maybe_unused]] const auto n = ::read(wake_fd_, &value, sizeof value);
    }
    if (listen_fd_ >= 0 && (fds[1].revents & POLLIN) != 0) accept_clients();
    for (std::size_t i = first_client; i < fds.size(); ++i) {
      Client& c = *clients_[i - first_client];
      if (c.closed) continue;
      if ((fds[i].revents & (POLLIN | POLLHUP | POLLERR)) != 0) read_client(c);
      if (!c.closed && (fds[i].revents & POLLOUT) != 0) flush(c);
    }
  }
  if (reload_requested_.exchange(false, std::memory_order_acq_rel)) {
    auto job = std::make_unique<Job>();
    job->request.kind = Request::Kind::Reload;
    jobs_.push_back(std::move(job));
  }
  drain_loop();
  const std::int64_t now = monotonic_now_ns();
  if (in_flight_ && (now > in_flight_->deadline_ns || loop_.finished())) {
    const bool ended = loop_.finished();
    reply_to_job(*in_flight_,
                 error_line(ended ? "the control loop has ended" : "the control loop did not answer within 2 s",
                            in_flight_->request.id));
    in_flight_.reset();
  }
  if (!in_flight_) start_next_job();
  emit_tails(now);
  expire_clients(now);
  std::erase_if(clients_, [](const std::unique_ptr<Client>& c) { return c->closed; });
}

void CommandServer::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: no more; anything else: the next poll tries again
    std::string why;
    const bool allowed = peer_allowed(fd, why);
    const bool room = static_cast<int>(clients_.size()) < config_.commands.max_clients;
    if (!allowed || !room) {
      ++counters_.refused;
      const std::string line = error_line(allowed ? "too many clients (commands.max_clients)" : why);
      [[maybe_unused]] const auto n = ::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::close(fd);
      logger_->warn("command socket: connection refused: {}", allowed ? "too many clients" : why);
      continue;
    }
    ++counters_.accepted;
    auto client = std::make_unique<Client>();
    client->id = next_client_id_++;
    client->fd = fd;
    client->last_activity_ns = monotonic_now_ns();
    clients_.push_back(std::move(client));
  }
}

bool CommandServer::peer_allowed(int fd, std::string& why) const {
  ucred cred{};
  socklen_t length = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &length) != 0) {
    why = "cannot read the peer's credentials: " + errno_text();
    return false;
  }
  if (cred.uid == 0 || cred.uid == ::geteuid() || cred.gid == allowed_gid_) return true;
  std::array<gid_t, 256> groups{};
  length = sizeof groups;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &length) == 0) {
    const std::size_t count = length / sizeof(gid_t);
    if (std::find(groups.begin(), groups.begin() + static_cast<std::ptrdiff_t>(count), allowed_gid_) !=
        groups.begin() + static_cast<std::ptrdiff_t>(count)) {
      return true;
    }
  }
  why = fmt::format("permission denied: uid {} (pid {}) is neither root nor in group {}", cred.uid, cred.pid,
                    group_name_.empty() ? std::to_string(allowed_gid_) : group_name_);
  return false;
}

void CommandServer::read_client(Client& c) {
  std::array<char, 4096> buffer{};
  for (;;) {
    const ssize_t n = ::recv(c.fd, buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (n > 0) {
      c.in.append(buffer.data(), static_cast<std::size_t>(n));
      c.last_activity_ns = monotonic_now_ns();
      if (c.in.size() > kMaxPendingInput) break;
      continue;
    }
    if (n == 0) {
      close_client(c, nullptr);  // gone; a job it started still runs, its answer is dropped
      return;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK) break;
    if (errno == EINTR) continue;
    close_client(c, nullptr);
    return;
  }
  handle_lines(c);
}

void CommandServer::handle_lines(Client& c) {
  while (!c.busy && !c.closing && !c.closed) {
    const std::size_t newline = c.in.find('\n');
    if (newline == std::string::npos) {
      if (c.in.size() >= kMaxRequestBytes) {
        ++counters_.oversized;
        send(c, error_line("request longer than " + std::to_string(kMaxRequestBytes) + " bytes; connection closed"));
        c.in.clear();
        close_client(c, "oversized request");
      }
      return;
    }
    std::string line = c.in.substr(0, newline);
    c.in.erase(0, newline + 1);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line.size() + 1 > kMaxRequestBytes) {
      ++counters_.oversized;
      send(c, error_line("request longer than " + std::to_string(kMaxRequestBytes) + " bytes; connection closed"));
      close_client(c, "oversized request");
      return;
    }
    const ParsedRequest parsed = parse_request(line);
    if (!parsed.ok) {
      ++counters_.malformed;
      send(c, error_line(parsed.error, parsed.request.id));
      continue;
    }
    handle_request(c, parsed.request);
  }
}

void CommandServer::handle_request(Client& c, const Request& request) {
  ++counters_.requests;
  switch (request.kind) {
    case Request::Kind::Status: send(c, reply_line({{"status", status_json()}}, request.id)); return;
    case Request::Kind::Stats: send(c, reply_line({{"stats", stats_json()}}, request.id)); return;
    case Request::Kind::Tail:
      c.tail = true;
      c.tail_rate_hz = request.rate_hz;
      c.next_tail_ns = monotonic_now_ns();
      send(c, reply_line({{"tail", {{"rate_hz", request.rate_hz}}}}, request.id));
      return;
    default: {
      auto job = std::make_unique<Job>();
      job->client = c.id;
      job->request = request;
      c.busy = true;
      jobs_.push_back(std::move(job));
      return;
    }
  }
}

void CommandServer::send(Client& c, const std::string& line, bool droppable) {
  if (c.closed) return;
  if (c.out.size() + line.size() > kMaxOutputBytes) {
    if (droppable) {
      ++counters_.tail_lines_dropped;
      return;
    }
    ++counters_.slow_readers;
    close_client(c, "it does not read its replies");
    return;
  }
  c.out += line;
  flush(c);
}

void CommandServer::flush(Client& c) {
  while (!c.closed && !c.out.empty()) {
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.out.erase(0, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n < 0 && errno == EINTR) continue;
    close_client(c, nullptr);  // EPIPE, ECONNRESET: gone
    return;
  }
  if (c.closing && c.out.empty()) close_client(c, nullptr);
}

void CommandServer::close_client(Client& c, const char* why) {
  if (c.closed) return;
  if (why != nullptr) {
    logger_->warn("command socket: client {} closed: {}", c.id, why);
    // One last try to hand over the error already queued.
    if (!c.out.empty()) {
      [[maybe_unused]] const auto n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    }
  }
  ::close(c.fd);
  c.fd = -1;
  c.closed = true;
}

CommandServer::Client* CommandServer::find_client(std::uint64_t id) {
  for (auto& c : clients_) {
    if (c->id == id && !c->closed) return c.get();
  }
  return nullptr;
}

void CommandServer::drain_loop() {
  LoopStatus status;
  while (channel_.pop(status)) {
    status_ = status;
    have_status_ = true;
  }
  channel_.free_retired();
  CommandAck ack;
  while (channel_.pop(ack)) finish_job(ack);
}

void CommandServer::reply_to_job(const Job& job, const std::string& line) {
  if (job.client == 0) return;  // SIGHUP: the log has it
  Client* c = find_client(job.client);
  if (c == nullptr) return;
  c->busy = false;
  send(*c, line);
  handle_lines(*c);
}

std::string CommandServer::resolve_path(const std::string& path) const {
  const std::filesystem::path p(path);
  if (p.is_absolute()) return path;
  return (std::filesystem::path(config_.source_file).parent_path() / p).lexically_normal().string();
}

void CommandServer::start_next_job() {
  while (!jobs_.empty() && !in_flight_) {
    std::unique_ptr<Job> job = std::move(jobs_.front());
    jobs_.pop_front();
    LoopCommand& command = job->command;
    command.id = next_command_id_++;
    try {
      switch (job->request.kind) {
        case Request::Kind::Start:
          command.kind = LoopCommand::Kind::Start;
          if (!job->request.path.empty()) {
            job->path = resolve_path(job->request.path);
            command.trajectory =
                std::make_unique<Trajectory>(config::load_trajectory_file(job->path, config_.run.robot.joint_count()));
          }
          break;
        case Request::Kind::Stop: command.kind = LoopCommand::Kind::Stop; break;
        case Request::Kind::Hold: command.kind = LoopCommand::Kind::Hold; break;
        case Request::Kind::ClearFault: command.kind = LoopCommand::Kind::ParkHardware; break;
        case Request::Kind::Reload: {
          job->path = job->request.path.empty() ? gains_file_ : resolve_path(job->request.path);
          const config::ControllerConfig gains = config::load_reload_gains(config_, job->path);
          command.kind = LoopCommand::Kind::Reload;
          command.law = loop_.make_law(gains);
          command.blend_s = config_.commands.reload_blend_s;
          break;
        }
        default: break;
      }
    } catch (const std::exception& e) {
      const bool reload = job->request.kind == Request::Kind::Reload;
      const std::string message = reload ? "reload rejected, the running gains stay: " + std::string(e.what())
                                         : std::string(to_string(job->request.kind)) + " refused: " + e.what();
      logger_->error("{}{}", message, job->client == 0 ? " (SIGHUP)" : "");
      reply_to_job(*job, error_line(message, job->request.id));
      continue;
    }
    // Refused, the command keeps its objects, and the job frees them.
    if (loop_.finished() || !channel_.push(command)) {
      reply_to_job(*job,
                   error_line(loop_.finished() ? "the control loop has ended" : "the loop's command queue is full",
                              job->request.id));
      continue;
    }
    job->deadline_ns = monotonic_now_ns() + kLoopAnswerTimeoutNs;
    in_flight_ = std::move(job);
  }
}

void CommandServer::finish_job(const CommandAck& ack) {
  if (!in_flight_ || ack.id != in_flight_->command.id) return;  // answered by timeout already
  Job& job = *in_flight_;
  if (ack.kind == LoopCommand::Kind::ParkHardware) {
    if (!ack.accepted) {
      reply_to_job(job, error_line("clear-fault: no fault is latched", job.request.id));
      in_flight_.reset();
      return;
    }
    // The loop leaves the hardware alone now: recover it here, off the loop.
    job.detail = hardware_.recover();
    job.command = LoopCommand{};
    job.command.kind = LoopCommand::Kind::ClearFault;
    job.command.id = next_command_id_++;
    job.command.recovered = job.detail.empty();
    job.deadline_ns = monotonic_now_ns() + kLoopAnswerTimeoutNs;
    if (!channel_.push(job.command)) {
      reply_to_job(job, error_line("the loop's command queue is full", job.request.id));
      in_flight_.reset();
    }
    return;
  }
  const std::string name(to_string(job.request.kind));
  if (!ack.accepted) {
    const std::string message = name + " refused: " + describe(ack.result, job.detail);
    logger_->warn("{}{}", message, job.client == 0 ? " (SIGHUP)" : "");
    reply_to_job(job, error_line(message, job.request.id));
    in_flight_.reset();
    return;
  }
  const Reason result = ack.result.reason;
  nlohmann::json body{{"result", std::string(to_string(result))}, {"cycle", ack.cycle}, {"t", ack.t_s}};
  if (ack.kind == LoopCommand::Kind::Reload) {
    gains_file_ = job.path;
    const bool blended = result == Reason::Blending;
    logger_->info("reload: {} in use from cycle {} (t = {:.3f} s){}; d_hat and the envelope's time carried over{}",
                  job.path, ack.cycle, ack.t_s,
                  blended ? fmt::format(", torque blended over {:.3f} s", config_.commands.reload_blend_s) : "",
                  job.client == 0 ? " (SIGHUP)" : "");
    body["gains"] = job.path;
    body["blend_s"] = blended ? config_.commands.reload_blend_s : 0.0;
  } else if (ack.kind == LoopCommand::Kind::Start && !job.path.empty()) {
    trajectory_file_ = job.path;
    body["trajectory"] = job.path;
  } else if (ack.kind == LoopCommand::Kind::Start && result == Reason::Started) {
    body["trajectory"] = trajectory_file_;
  }
  if (ack.kind == LoopCommand::Kind::Start && result == Reason::Started) {
    body["telemetry"] = (std::filesystem::path(config_.telemetry.directory) /
                         telemetry_file_name(ack.run, config_.loop.mode == config::DaemonMode::Service))
                            .string();
  }
  if (ack.kind != LoopCommand::Kind::Reload) logger_->info("{}: {} at cycle {}", name, to_string(result), ack.cycle);
  reply_to_job(job, reply_line(std::move(body), job.request.id));
  in_flight_.reset();
}

void CommandServer::emit_tails(std::int64_t now_ns) {
  if (!have_status_) return;
  std::string line;
  for (auto& c : clients_) {
    if (c->closed || !c->tail || now_ns < c->next_tail_ns || status_.cycle == c->last_tail_cycle) continue;
    if (line.empty()) line = tail_json().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    send(*c, line, true);
    c->last_tail_cycle = status_.cycle;
    const auto period = static_cast<std::int64_t>(1e9 / c->tail_rate_hz);
    c->next_tail_ns = std::max(c->next_tail_ns + period, now_ns - period);
  }
}

void CommandServer::expire_clients(std::int64_t now_ns) {
  const auto timeout = static_cast<std::int64_t>(config_.commands.client_idle_timeout_s * 1e9);
  for (auto& c : clients_) {
    if (c->closed || c->busy || c->tail || now_ns - c->last_activity_ns < timeout) continue;
    ++counters_.timed_out;
    const std::string text = fmt::format("{} for {:g} s; connection closed",
                                         c->in.empty() ? "no request" : "an incomplete request (no newline)",
                                         config_.commands.client_idle_timeout_s);
    c->out += error_line(text);
    close_client(*c, c->in.empty() ? "idle" : "incomplete request");
  }
}

nlohmann::json CommandServer::status_json() const {
  const LoopStatus& s = status_;
  const int n = s.joint_count;
  nlohmann::json joints = nlohmann::json::array();
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    joints.push_back({{"joint", i + 1},
                      {"q", s.q[k]},
                      {"q_ref", s.q_ref[k]},
                      {"e", s.e[k]},
                      {"bound", s.bound[k]},
                      {"envelope", s.envelope[k]},
                      {"dq", s.dq[k]},
                      {"dq_bound", finite_or_null(s.dq_bound[k])},
                      {"tau", s.tau[k]},
                      {"d_hat", s.dhat[k]}});
  }
  nlohmann::json fault = nullptr;
  if (s.has_fault) {
    fault = {{"reason", std::string(to_string(s.fault_reason))},
             {"joint", s.fault_joint >= 0 ? nlohmann::json(s.fault_joint + 1) : nlohmann::json()},
             {"time", s.fault_t_s},
             {"latched", s.state == SupervisorState::Fault}};
  }
  return {{"state", std::string(to_string(have_status_ ? s.state : loop_.state()))},
          {"mode", config_.loop.mode == config::DaemonMode::Service ? "service" : "run"},
          {"cycle", s.cycle},
          {"uptime", s.uptime_s},
          {"t", s.t_s},
          {"reference_time", s.reference_s},
          {"runs", s.runs},
          {"joints", joints},
          {"fault", fault},
          {"faults", s.faults},
          {"faults_cleared", s.faults_cleared},
          {"latency_us", latency_json(s)},
          {"overruns", s.overruns},
          {"gains", gains_file_},
          {"trajectory", trajectory_file_},
          {"reloads", s.reloads},
          {"blending", s.blending}};
}

nlohmann::json CommandServer::stats_json() const {
  const LoopStatus& s = status_;
  const CommandServerCounters& k = counters_;
  return {{"cycles", s.cycle + (have_status_ ? 1 : 0)},
          {"uptime", s.uptime_s},
          {"runs", s.runs},
          {"overruns", s.overruns},
          {"missed_periods", s.missed_periods},
          {"hal_errors", s.hal_errors},
          {"faults", s.faults},
          {"faults_cleared", s.faults_cleared},
          {"reloads", s.reloads},
          {"latency_us", latency_json(s)},
          {"telemetry",
           {{"samples_pushed", telemetry_.pushed()},
            {"samples_dropped", telemetry_.dropped()},
            {"events_dropped", telemetry_.events_dropped()},
            {"directory", config_.telemetry.directory}}},
          {"status_dropped", channel_.dropped()},
          {"clients",
           {{"connected", clients_.size()},
            {"accepted", k.accepted},
            {"refused", k.refused},
            {"requests", k.requests},
            {"malformed", k.malformed},
            {"oversized", k.oversized},
            {"timed_out", k.timed_out},
            {"slow_readers", k.slow_readers},
            {"tail_lines_dropped", k.tail_lines_dropped}}}};
}

nlohmann::json CommandServer::tail_json() const {
  const LoopStatus& s = status_;
  const int n = s.joint_count;
  return {{"cycle", s.cycle},
          {"t", s.t_s},
          {"state", std::string(to_string(s.state))},
          {"q", joints_array(s.q, n)},
          {"q_ref", joints_array(s.q_ref, n)},
          {"e", joints_array(s.e, n)},
          {"bound", joints_array(s.bound, n)},
          {"dq", joints_array(s.dq, n)},
          {"tau", joints_array(s.tau, n)},
          {"d_hat", joints_array(s.dhat, n)}};
}

}  // namespace qarm::daemon
