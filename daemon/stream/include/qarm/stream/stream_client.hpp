#pragma once
// A client of qarmd's setpoint stream (docs/streaming.md): connects to the stream socket
// (commands.stream_socket, a Unix SOCK_SEQPACKET socket), sends setpoints and reads the state
// qarmd sends back every control period. Header-only, POSIX and standard C++ only: installed
// with qarmd (/usr/include/qarm/stream/). Never throws; each call says whether it worked.
//
//   qarm::stream::Client client("/run/qarmd/stream.sock");
//   qarm::stream::Setpoint s; s.sequence = 1; s.t_s = 0.0; s.q = {0, 0.3, 0.3, 0};
//   client.send(s);
//   if (auto state = client.receive(10)) std::printf("e2 %f\n", state->e[1]);

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <optional>
#include <string>
#include <utility>

#include "qarm/stream/stream_layout.hpp"

namespace qarm::stream {

/// CLOCK_MONOTONIC [ns], for Setpoint::sent_ns.
inline std::uint64_t monotonic_ns() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000ULL + static_cast<std::uint64_t>(ts.tv_nsec);
}

class Client {
 public:
  explicit Client(const std::string& path) {
    sockaddr_un address{};
    if (path.size() >= sizeof address.sun_path) {
      error_ = "socket path too long";
      return;
    }
    fd_ = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
    if (fd_ < 0) {
      error_ = std::strerror(errno);
      return;
    }
    address.sun_family = AF_UNIX;
    std::memcpy(address.sun_path, path.c_str(), path.size() + 1);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
      error_ = path + ": " + std::strerror(errno);
      close();
    }
  }
  ~Client() { close(); }
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  Client(Client&& other) noexcept : fd_(other.fd_), error_(std::move(other.error_)) { other.fd_ = -1; }
  Client& operator=(Client&& other) noexcept {
    if (this != &other) {
      close();
      fd_ = other.fd_;
      error_ = std::move(other.error_);
      other.fd_ = -1;
    }
    return *this;
  }

  [[nodiscard]] bool connected() const { return fd_ >= 0; }
  /// Why the last call failed.
  [[nodiscard]] const std::string& error() const { return error_; }

  /// Sends one setpoint (sent_ns stamped here when 0); false if it could not.
  bool send(Setpoint s) {
    if (s.sent_ns == 0) s.sent_ns = monotonic_ns();
    const auto bytes = encode(s);
    if (fd_ < 0 || ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(bytes.size())) {
      error_ = fd_ < 0 ? "not connected" : std::strerror(errno);
      return false;
    }
    return true;
  }

  /// The next state, waiting at most `timeout_ms` (0: only one already waiting). None on a
  /// timeout, a closed connection (connected() turns false) or a message that is not a state.
  std::optional<State> receive(int timeout_ms) {
    if (fd_ < 0) return std::nullopt;
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return std::nullopt;
    std::array<std::uint8_t, 512> buffer{};
    const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (n <= 0) {
      error_ = n == 0 ? "qarmd closed the stream" : std::strerror(errno);
      if (n == 0) close();
      return std::nullopt;
    }
    return decode_state(buffer.data(), static_cast<std::size_t>(n));
  }

  /// The newest state waiting, dropping older ones; none when none waits.
  std::optional<State> latest() {
    std::optional<State> newest;
    while (auto s = receive(0)) newest = s;
    return newest;
  }

  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
  std::string error_;
};

}  // namespace qarm::stream
