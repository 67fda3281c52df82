#include "qarm/daemon/protocol/command_client.hpp"

#include <sys/socket.h>
#include <sys/time.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

namespace qarm::daemon::protocol {

CommandClient::CommandClient(const std::string& path, double timeout_s) {
  fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    error_ = std::string("socket: ") + std::strerror(errno);
    return;
  }
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  if (path.size() >= sizeof address.sun_path) {
    error_ = "socket path too long: " + path;
    return;
  }
  std::memcpy(address.sun_path, path.c_str(), path.size() + 1);
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
    const int e = errno;
    error_ = "cannot connect to " + path + ": " + std::strerror(e) +
             (e == ENOENT || e == ECONNREFUSED ? " (is qarmd running? --socket names another socket)"
              : e == EACCES                    ? " (root or group qarm only)"
                                               : "");
    return;
  }
  connected_ = true;
  set_timeout(timeout_s);
}

CommandClient::~CommandClient() { close(); }

void CommandClient::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  connected_ = false;
}

bool CommandClient::finish_sending() noexcept { return fd_ >= 0 && ::shutdown(fd_, SHUT_WR) == 0; }

void CommandClient::set_timeout(double timeout_s) {
  timeval tv{};
  tv.tv_sec = static_cast<time_t>(timeout_s);
  tv.tv_usec = static_cast<suseconds_t>((timeout_s - std::floor(timeout_s)) * 1e6);
  ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::setsockopt(fd_, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
}

bool CommandClient::send(std::string_view bytes) {
  std::size_t sent = 0;
  while (sent < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error_ = std::string("sending to qarmd: ") + std::strerror(errno);
      return false;
    }
    sent += static_cast<std::size_t>(n);
  }
  return true;
}

std::optional<std::string> CommandClient::read_line(const volatile std::sig_atomic_t* interrupted) {
  end_ = End::None;
  for (;;) {
    const std::size_t newline = buffer_.find('\n');
    if (newline != std::string::npos) {
      std::string line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      return line;
    }
    char chunk[4096];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n > 0) {
      buffer_.append(chunk, static_cast<std::size_t>(n));
      continue;
    }
    if (n == 0) {
      end_ = End::Closed;
      return std::nullopt;
    }
    if (errno == EINTR) {
      if (interrupted != nullptr && *interrupted != 0) {
        end_ = End::Interrupted;
        return std::nullopt;
      }
      continue;
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      end_ = End::Timeout;
      error_ = "qarmd did not answer in time";
    } else {
      end_ = End::Error;
      error_ = std::string("reading from qarmd: ") + std::strerror(errno);
    }
    return std::nullopt;
  }
}

bool CommandClient::peer_closed() {
  char c;
  for (;;) {
    const ssize_t n = ::recv(fd_, &c, 1, 0);
    if (n == 0) return true;
    if (n < 0) return errno == ECONNRESET;
  }
}

nlohmann::json CommandClient::request(const Request& request) { return exchange(request_line(request)); }

nlohmann::json CommandClient::request(const nlohmann::json& body) { return exchange(body.dump() + "\n"); }

nlohmann::json CommandClient::exchange(const std::string& line) {
  send(line);
  const std::optional<std::string> reply = read_line();
  if (!reply) return nullptr;
  nlohmann::json parsed = nlohmann::json::parse(*reply, nullptr, false);
  return parsed.is_discarded() ? nlohmann::json() : parsed;
}

}  // namespace qarm::daemon::protocol
