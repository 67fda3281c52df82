#include "client_connection.hpp"

#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>

namespace qarm::daemon::service {

ClientConnection::~ClientConnection() { close(false); }

bool ClientConnection::receive(std::size_t max_pending, std::int64_t now_ns) {
  std::array<char, 4096> buffer{};
  for (;;) {
    const ssize_t n = ::recv(fd, buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (n > 0) {
      if (in.empty() && request_started_ns == 0) request_started_ns = now_ns;
      in.append(buffer.data(), static_cast<std::size_t>(n));
      if (in.size() > max_pending) return true;
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return true;
    if (n < 0 && errno == EINTR) continue;
    if (n == 0 || errno == ECONNRESET) {
      // The end of its input: what it sent before is still whole requests to carry out.
      input_ended = true;
      return true;
    }
    close(false);  // an error; a job it started still runs, its answer is dropped
    return false;
  }
}

bool ClientConnection::done() const noexcept {
  if (busy || in.find('\n') != std::string::npos) return false;
  return output_ended || (input_ended && !tail);
}

std::optional<std::string> ClientConnection::take_line(std::int64_t now_ns) {
  const std::size_t newline = in.find('\n');
  if (newline == std::string::npos) return std::nullopt;
  std::string line = in.substr(0, newline);
  in.erase(0, newline + 1);
  request_started_ns = in.empty() ? 0 : now_ns;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

bool ClientConnection::send(const std::string& line) {
  if (closed || output_ended) return true;
  if (out.size() + line.size() > kMaxOutputBytes) return false;
  out += line;
  flush();
  return true;
}

void ClientConnection::flush() {
  while (!closed && !out.empty()) {
    const ssize_t n = ::send(fd, out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      out.erase(0, static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    if (n < 0 && errno == EINTR) continue;
    // EPIPE, ECONNRESET: it reads no more. Requests it sent before are still carried out.
    out.clear();
    output_ended = true;
    break;
  }
  if (closing && out.empty()) close(false);
}

void ClientConnection::close(bool last_try) noexcept {
  if (closed || fd < 0) {
    closed = true;
    return;
  }
  // One last try to hand over the error already queued.
  if (last_try && !out.empty()) {
    [[maybe_unused]] const auto n = ::send(fd, out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  }
  ::close(fd);
  fd = -1;
  closed = true;
}

}  // namespace qarm::daemon::service
