#pragma once
// A minimal client of qarmd's command socket for tests: raw connections and one-line requests.

#include <sys/socket.h>
#include <sys/time.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <functional>
#include <optional>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "wait_until.hpp"

namespace qarm::test {

/// A connected socket, closed on destruction; reads time out after `timeout_s`.
class RawClient {
 public:
  explicit RawClient(const std::string& path, double timeout_s = 5.0) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un address{};
    address.sun_family = AF_UNIX;
    std::strncpy(address.sun_path, path.c_str(), sizeof address.sun_path - 1);
    connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0;
    timeval tv{};
    tv.tv_sec = static_cast<time_t>(timeout_s);
    tv.tv_usec = static_cast<suseconds_t>((timeout_s - static_cast<double>(tv.tv_sec)) * 1e6);
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RawClient() { close(); }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;

  [[nodiscard]] bool connected() const { return connected_; }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  bool send_raw(const std::string& bytes) {
    return ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(bytes.size());
  }
  /// The next line without its newline; nothing on timeout or when the peer closed.
  std::optional<std::string> read_line() {
    for (;;) {
      const std::size_t newline = buffer_.find('\n');
      if (newline != std::string::npos) {
        std::string line = buffer_.substr(0, newline);
        buffer_.erase(0, newline + 1);
        return line;
      }
      char chunk[4096];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) return std::nullopt;
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }
  /// True once the peer has closed the connection (within the read timeout).
  bool peer_closed() {
    char c;
    for (;;) {
      const ssize_t n = ::recv(fd_, &c, 1, 0);
      if (n == 0) return true;
      if (n < 0) return errno == ECONNRESET;
    }
  }
  /// `request` as one line, and the reply parsed (null when there was none).
  nlohmann::json request(const nlohmann::json& request) {
    // A refusal may already be waiting, with the connection closed behind it: read anyway.
    send_raw(request.dump() + "\n");
    const auto line = read_line();
    if (!line) return nullptr;
    return nlohmann::json::parse(*line, nullptr, false);
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
  std::string buffer_;
};

/// One request on a connection of its own.
inline nlohmann::json request(const std::string& socket, const nlohmann::json& body) {
  RawClient client(socket);
  if (!client.connected()) return nullptr;
  return client.request(body);
}

/// Polls `status` until `done` accepts it; the status accepted. A status never accepted within
/// `timeout_s` fails the test, with the last status seen (which is returned).
inline nlohmann::json wait_for_status(const std::string& socket, const std::function<bool(const nlohmann::json&)>& done,
                                      double timeout_s = kEventTimeoutS) {
  nlohmann::json last;
  const bool accepted = wait_until(
      [&] {
        const nlohmann::json reply = request(socket, {{"cmd", "status"}});
        if (!reply.is_object() || !reply.value("ok", false)) return false;
        last = reply["status"];
        return done(last);
      },
      timeout_s, std::chrono::milliseconds(5));
  if (!accepted) ADD_FAILURE() << "no status on " << socket << " met the wait's condition; the last: " << last.dump();
  return last;
}

}  // namespace qarm::test
