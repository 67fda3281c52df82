#include "stream_server.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <array>
#include <cerrno>
#include <cstring>

#include "log_text.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/daemon/service/command_socket.hpp"
#include "qarm/stream/stream_layout.hpp"

namespace qarm::daemon::service {
namespace {

// With a client the thread wakes every millisecond to pass the loop's states on (the loop may
// not make a system call to wake it); without one, only for a connection or the stop.
constexpr int kClientPollMs = 1;
constexpr int kIdlePollMs = 100;
// A client's connection and its end are logged; a client that connects again and again gets
// ten lines, then one a second.
constexpr int kClientLogBurst = 10;

}  // namespace

StreamServer::StreamServer(const config::DaemonConfig& config, loop::StreamChannel& channel,
                           std::shared_ptr<spdlog::logger> logger)
    : channel_(channel),
      logger_(std::move(logger)),
      refusals_log_(logger_),
      clients_log_(logger_, RateLimitedLog::Level::Info, kClientLogBurst),
      listener_(config.commands.stream_socket_path, config.commands.socket_group, SOCK_SEQPACKET,
                "commands.stream_socket") {}

StreamServer::~StreamServer() { stop(); }

void StreamServer::start() {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (wake_fd_ < 0) throw CommandSocketError(std::string("stream thread: eventfd: ") + std::strerror(errno));
  listener_.open(*logger_);
  thread_ = std::thread([this] { run(); });
}

void StreamServer::stop() noexcept {
  stopping_.store(true, std::memory_order_release);
  if (wake_fd_ >= 0) {
    const std::uint64_t one = 1;
    [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof one);
  }
  if (thread_.joinable()) thread_.join();
  if (client_ >= 0) ::close(client_);
  client_ = -1;
  listener_.close();
  if (wake_fd_ >= 0) ::close(wake_fd_);
  wake_fd_ = -1;
}

void StreamServer::run() noexcept {
  while (!stopping_.load(std::memory_order_acquire)) {
    try {
      serve_once();
    } catch (const std::exception& e) {
      logger_->error("stream thread: {}", e.what());
    }
  }
}

void StreamServer::serve_once() {
  std::array<pollfd, 3> fds{{{wake_fd_, POLLIN, 0}, {listener_.fd(), POLLIN, 0}, {client_, POLLIN, 0}}};
  const nfds_t count = client_ >= 0 ? 3 : 2;
  ::poll(fds.data(), count, client_ >= 0 ? kClientPollMs : kIdlePollMs);
  if ((fds[1].revents & POLLIN) != 0) accept_clients();
  if (client_ >= 0 && (fds[2].revents & (POLLIN | POLLHUP | POLLERR)) != 0) read_client();
  send_states();
}

void StreamServer::accept_clients() {
  for (;;) {
    std::string why;
    bool privileged = false;
    const int fd = listener_.accept(why, privileged);
    if (fd < 0) return;
    // However fast connections are refused, at most a line a second says so.
    if (!why.empty()) {
      channel_.counters.clients_refused.fetch_add(1, std::memory_order_relaxed);
      refusals_log_.log("setpoint stream: connection refused: " + escape_for_log(why), loop::monotonic_now_ns());
      ::close(fd);
      continue;
    }
    if (client_ >= 0 && !(privileged && !client_privileged_)) {
      channel_.counters.clients_refused.fetch_add(1, std::memory_order_relaxed);
      refusals_log_.log("setpoint stream: connection refused: a second client (one at a time)",
                        loop::monotonic_now_ns());
      ::close(fd);
      continue;
    }
    if (client_ >= 0) close_client("root or qarmd's user took the slot");
    stream::State stale;
    while (channel_.pop(stale)) {
    }
    channel_.subscribed.store(true, std::memory_order_relaxed);
    client_ = fd;
    client_privileged_ = privileged;
    channel_.counters.clients.fetch_add(1, std::memory_order_relaxed);
    clients_log_.log("setpoint stream: a client connected", loop::monotonic_now_ns());
  }
}

void StreamServer::read_client() {
  // At most a queue's worth a turn: a flooding client cannot keep the thread from its states,
  // its listener or its stop.
  std::array<std::uint8_t, 512> buffer{};
  for (std::size_t taken = 0; taken < loop::StreamChannel::kSetpointCapacity; ++taken) {
    const ssize_t n = ::recv(client_, buffer.data(), buffer.size(), MSG_DONTWAIT | MSG_TRUNC);
    if (n == 0) return close_client("it left");
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) return;
      return close_client(std::strerror(errno));
    }
    // MSG_TRUNC: n is the message's whole size, so one too long for the buffer is seen as such.
    const auto size = static_cast<std::size_t>(n);
    const std::optional<stream::Setpoint> s =
        size <= buffer.size() ? stream::decode_setpoint(buffer.data(), size) : std::nullopt;
    if (!s) {
      channel_.counters.malformed.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    channel_.push(*s);
  }
}

void StreamServer::send_states() {
  stream::State state;
  while (channel_.pop(state)) {
    if (client_ < 0) continue;
    const auto bytes = stream::encode(state);
    const ssize_t n = ::send(client_, bytes.data(), bytes.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n == static_cast<ssize_t>(bytes.size())) {
      channel_.counters.states_sent.fetch_add(1, std::memory_order_relaxed);
    } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      channel_.counters.states_unsent.fetch_add(1, std::memory_order_relaxed);
    } else {
      close_client(n < 0 ? std::strerror(errno) : "a short send");
    }
  }
}

void StreamServer::close_client(const char* why) {
  if (client_ < 0) return;
  clients_log_.log(std::string("setpoint stream: client closed: ") + why, loop::monotonic_now_ns());
  ::close(client_);
  client_ = -1;
  client_privileged_ = false;
  channel_.subscribed.store(false, std::memory_order_relaxed);
}

}  // namespace qarm::daemon::service
