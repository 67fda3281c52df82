#pragma once
// systemd's side of Type=notify (sd_notify): READY=1 once the loop runs on a checked state,
// WATCHDOG=1 only while the loop itself makes progress, STOPPING=1 on a stop. Outside systemd
// (no NOTIFY_SOCKET) every call does nothing. Called from the main thread, never the loop.

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

namespace qarm::daemon::service {

class ServiceNotifier {
 public:
  /// `send` delivers one notify message (sd_notify by default); `watchdog_usec` is the
  /// service's WatchdogSec (by default read from WATCHDOG_USEC; 0: no watchdog).
  ServiceNotifier();
  ServiceNotifier(std::function<void(std::string_view)> send, std::uint64_t watchdog_usec);

  void ready(std::string_view status);
  void stopping();
  /// Sends WATCHDOG=1 if `progress` (the loop's cycle count) has moved since the last ping and
  /// half the watchdog interval has passed at `now_ns`; a stuck loop gets no ping.
  void tick(long progress, std::int64_t now_ns);

  [[nodiscard]] long pings() const { return pings_; }

 private:
  std::function<void(std::string_view)> send_;
  std::uint64_t watchdog_usec_ = 0;
  long last_progress_ = -1;
  std::int64_t next_ping_ns_ = 0;
  long pings_ = 0;
};

}  // namespace qarm::daemon::service
