#include "command_server.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "log_text.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "status_report.hpp"

namespace qarm::daemon::service {
namespace {

constexpr std::size_t kMaxPendingInput = 4 * protocol::kMaxRequestBytes;
constexpr int kPollMs = 10;

}  // namespace

CommandServer::CommandServer(const config::DaemonConfig& config, loop::ControlLoop& loop, loop::CommandChannel& channel,
                             loop::TelemetryChannel& telemetry, hal::JointHardware& hardware,
                             std::shared_ptr<spdlog::logger> logger, const loop::StreamChannel* stream,
                             CommandJobs::PrepareRunFile prepare_run_file)
    : config_(config),
      loop_(loop),
      channel_(channel),
      telemetry_(telemetry),
      stream_(stream),
      logger_(std::move(logger)),
      refusals_log_(logger_),
      listener_(config.commands.socket_path, config.commands.socket_group),
      jobs_(
          config, loop, channel, hardware, *logger_,
          [this](std::uint64_t client, const std::string& line) { reply_to(client, line); },
          [this]() -> const loop::LoopStatus* { return have_status_ ? &status_ : nullptr; },
          std::move(prepare_run_file)) {}

CommandServer::~CommandServer() { stop(); }

void CommandServer::start() {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw CommandSocketError(std::string("command thread: eventfd: ") + std::strerror(errno));
  jobs_.set_wake_fd(wake_fd_);
  listener_.open(*logger_);
  thread_ = std::thread([this] { run(); });
}

void CommandServer::stop() {
  if (thread_.joinable()) {
    stopping_.store(true, std::memory_order_release);
    const std::uint64_t one = 1;
    [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof one);
    thread_.join();
  }
  clients_.clear();  // each closes its connection
  listener_.close();
  if (wake_fd_ >= 0) {
    jobs_.set_wake_fd(-1);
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
    jobs_.abandon();
    for (auto& c : clients_) c->flush();
    drain_loop();
  } catch (const std::exception& e) {
    logger_->error("command thread, shutting down: {}", e.what());
  }
}

void CommandServer::serve_once(int timeout_ms) {
  std::vector<pollfd> fds;
  fds.push_back({wake_fd_, POLLIN, 0});
  if (listener_.fd() >= 0) fds.push_back({listener_.fd(), POLLIN, 0});
  const std::size_t first_client = fds.size();
  std::vector<ClientConnection*> polled;
  for (const auto& c : clients_) {
    // A client whose input has ended is polled only while it is owed replies.
    const short events = static_cast<short>((c->input_ended ? 0 : POLLIN) | (c->out.empty() ? 0 : POLLOUT));
    if (events == 0 || c->output_ended) continue;
    fds.push_back({c->fd, events, 0});
    polled.push_back(c.get());
  }
  const int ready = ::poll(fds.data(), fds.size(), timeout_ms);
  if (ready > 0) {
    if ((fds[0].revents & POLLIN) != 0) {
      std::uint64_t value = 0;
      [[maybe_unused]] const auto n = ::read(wake_fd_, &value, sizeof value);
    }
    if (listener_.fd() >= 0 && (fds[1].revents & POLLIN) != 0) accept_clients();
    for (std::size_t i = first_client; i < fds.size(); ++i) {
      ClientConnection& c = *polled[i - first_client];
      if (c.closed) continue;
      if (!c.input_ended && (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) != 0) read_client(c);
      if (!c.closed && (fds[i].revents & (POLLOUT | POLLHUP | POLLERR)) != 0) c.flush();
    }
  }
  if (reload_requested_.exchange(false, std::memory_order_acq_rel)) {
    protocol::Request reload;
    reload.kind = protocol::Request::Kind::Reload;
    jobs_.add(0, reload);
  }
  drain_loop();
  for (auto& c : clients_) {
    if (!c->closed && !c->busy && c->in.find('\n') != std::string::npos) handle_lines(*c);
  }
  const std::int64_t now = loop::monotonic_now_ns();
  jobs_.turn(now);
  emit_tails(now);
  expire_clients(now);
  for (auto& c : clients_) {
    // Everything it sent has been carried out and answered: close once the answers are out.
    if (!c->closed && c->done()) {
      c->closing = true;
      if (c->output_ended) c->close(false);
      c->flush();
    }
  }
  std::erase_if(clients_, [](const std::unique_ptr<ClientConnection>& c) { return c->closed; });
}

void CommandServer::accept_clients() {
  for (;;) {
    std::string why;
    bool privileged = false;
    const int fd = listener_.accept(why, privileged);
    if (fd < 0) return;
    if (why.empty()) why = make_room(privileged);
    if (!why.empty()) {
      ++counters_.refused;
      const std::string line = protocol::error_line(why);
      [[maybe_unused]] const auto n = ::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::close(fd);
      refusals_log_.log("command socket: connection refused: " + escape_for_log(why), loop::monotonic_now_ns());
      continue;
    }
    ++counters_.accepted;
    clients_.push_back(std::make_unique<ClientConnection>(next_client_id_++, fd, loop::monotonic_now_ns(), privileged));
  }
}

std::string CommandServer::make_room(bool privileged) {
  const auto taken =
      static_cast<int>(std::count_if(clients_.begin(), clients_.end(), [](const auto& c) { return !c->closed; }));
  const int slots = config_.commands.max_clients;
  if (!privileged) {
    // The last slot stays free for root and qarmd's user: no group member can lock out a stop.
    if (taken < slots - 1) return {};
    return "too many clients (commands.max_clients; the last slot is kept for root and qarmd's user)";
  }
  if (taken < slots) return {};
  // Root or qarmd's user, and every slot taken: the client that has gone longest without a
  // request (a tail stream counts as idle) makes way, unless every one waits for the loop.
  ClientConnection* oldest = nullptr;
  for (auto& c : clients_) {
    if (c->closed || c->busy || c->privileged) continue;
    if (oldest == nullptr || c->last_request_ns < oldest->last_request_ns) oldest = c.get();
  }
  if (oldest == nullptr) {
    return "too many clients (commands.max_clients), each root's or qarmd's user's or with a request under way";
  }
  ++counters_.evicted;
  oldest->out += protocol::error_line("connection closed to make room for root or qarmd's own user");
  close_client(*oldest, "made room for root or qarmd's user");
  return {};
}

void CommandServer::read_client(ClientConnection& c) {
  if (!c.receive(kMaxPendingInput, loop::monotonic_now_ns())) return;
  handle_lines(c);
}

void CommandServer::handle_lines(ClientConnection& c) {
  const std::string too_long =
      "request longer than " + std::to_string(protocol::kMaxRequestBytes) + " bytes; connection closed";
  while (!c.busy && !c.closing && !c.closed) {
    std::optional<std::string> line = c.take_line(loop::monotonic_now_ns());
    if (!line) {
      if (c.in.size() >= protocol::kMaxRequestBytes) {
        ++counters_.oversized;
        send(c, protocol::error_line(too_long));
        c.in.clear();
        close_client(c, "oversized request");
      }
      return;
    }
    if (line->empty()) continue;
    if (line->size() + 1 > protocol::kMaxRequestBytes) {
      ++counters_.oversized;
      send(c, protocol::error_line(too_long));
      close_client(c, "oversized request");
      return;
    }
    const protocol::ParsedRequest parsed = protocol::parse_request(*line);
    if (!parsed.ok) {
      ++counters_.malformed;
      send(c, protocol::error_line(parsed.error, parsed.request.id));
      continue;
    }
    c.last_request_ns = loop::monotonic_now_ns();  // only a request that parses is one
    handle_request(c, parsed.request);
  }
}

void CommandServer::handle_request(ClientConnection& c, const protocol::Request& request) {
  ++counters_.requests;
  switch (request.kind) {
    case protocol::Request::Kind::Status: {
      const loop::SupervisorState state = have_status_ ? status_.state : loop_.state();
      send(c, protocol::reply_line({{"status", status_json(status_, state, config_, jobs_.files())}}, request.id));
      return;
    }
    case protocol::Request::Kind::Stats: {
      const SocketFigures socket{counters_, clients_.size(), channel_.dropped(), have_status_, stream_};
      send(c, protocol::reply_line({{"stats", stats_json(status_, socket, telemetry_, config_)}}, request.id));
      return;
    }
    case protocol::Request::Kind::Tail: {
      const auto tails = std::count_if(clients_.begin(), clients_.end(),
                                       [&](const auto& o) { return o.get() != &c && !o->closed && o->tail; });
      if (!c.tail && tails >= config_.commands.max_tail_clients) {
        send(c, protocol::error_line("too many tail streams (commands.max_tail_clients = " +
                                         std::to_string(config_.commands.max_tail_clients) + ")",
                                     request.id));
        return;
      }
      c.tail = true;
      c.tail_rate_hz = request.rate_hz;
      c.next_tail_ns = loop::monotonic_now_ns();
      send(c, protocol::reply_line({{"tail", {{"rate_hz", request.rate_hz}}}}, request.id));
      return;
    }
    default:
      c.busy = true;
      jobs_.add(c.id, request);
      return;
  }
}

void CommandServer::send(ClientConnection& c, const std::string& line, bool droppable) {
  if (c.send(line)) return;
  if (droppable) {
    ++counters_.tail_lines_dropped;
    return;
  }
  ++counters_.slow_readers;
  close_client(c, "it does not read its replies");
}

void CommandServer::close_client(ClientConnection& c, const char* why) {
  if (c.closed) return;
  logger_->warn("command socket: client {} closed: {}", c.id, why);
  c.close(true);
}

ClientConnection* CommandServer::find_client(std::uint64_t id) {
  for (auto& c : clients_) {
    if (c->id == id && !c->closed) return c.get();
  }
  return nullptr;
}

void CommandServer::reply_to(std::uint64_t client, const std::string& line) {
  ClientConnection* c = find_client(client);
  if (c == nullptr) return;  // gone: the answer is dropped
  c->busy = false;
  send(*c, line);
  // Its next line waits for the next turn (serve_once), not this call: a client that pipelines
  // many failing commands gets one a turn and cannot keep the thread from its poll.
}

void CommandServer::drain_loop() {
  loop::LoopStatus status;
  while (channel_.pop(status)) {
    status_ = status;
    have_status_ = true;
  }
  channel_.free_retired();
  loop::CommandAck ack;
  while (channel_.pop(ack)) jobs_.answer(ack);
}

void CommandServer::emit_tails(std::int64_t now_ns) {
  if (!have_status_) return;
  std::string line;
  for (auto& c : clients_) {
    if (c->closed || !c->tail || now_ns < c->next_tail_ns || status_.cycle == c->last_tail_cycle) continue;
    if (line.empty()) line = tail_json(status_).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
    send(*c, line, true);
    c->last_tail_cycle = status_.cycle;
    const auto period = static_cast<std::int64_t>(1e9 / c->tail_rate_hz);
    c->next_tail_ns = std::max(c->next_tail_ns + period, now_ns - period);
  }
}

void CommandServer::expire_clients(std::int64_t now_ns) {
  const auto idle = static_cast<std::int64_t>(config_.commands.client_idle_timeout_s * 1e9);
  const auto whole = static_cast<std::int64_t>(config_.commands.request_timeout_s * 1e9);
  for (auto& c : clients_) {
    if (c->closed || c->busy) continue;
    // However slowly its bytes trickle in, a request is whole within request_timeout_s.
    if (c->request_started_ns > 0 && now_ns - c->request_started_ns >= whole) {
      ++counters_.timed_out;
      c->out +=
          protocol::error_line(fmt::format("a request not whole (no newline) {:g} s after its first byte; connection "
                                           "closed",
                                           config_.commands.request_timeout_s));
      close_client(*c, "incomplete request");
      continue;
    }
    if (c->tail || c->request_started_ns > 0 || now_ns - c->last_request_ns < idle) continue;
    ++counters_.timed_out;
    c->out += protocol::error_line(
        fmt::format("no request for {:g} s; connection closed", config_.commands.client_idle_timeout_s));
    close_client(*c, "idle");
  }
}

}  // namespace qarm::daemon::service
