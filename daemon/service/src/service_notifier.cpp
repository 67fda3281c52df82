#include "qarm/daemon/service/service_notifier.hpp"

#include <systemd/sd-daemon.h>

#include <string>

namespace qarm::daemon::service {

ServiceNotifier::ServiceNotifier()
    : send_([](std::string_view message) { sd_notify(0, std::string(message).c_str()); }) {
  uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_usec_ = usec;
}

ServiceNotifier::ServiceNotifier(std::function<void(std::string_view)> send, std::uint64_t watchdog_usec)
    : send_(std::move(send)), watchdog_usec_(watchdog_usec) {}

void ServiceNotifier::ready(std::string_view status) { send_("READY=1\nSTATUS=" + std::string(status)); }

void ServiceNotifier::stopping() { send_("STOPPING=1"); }

void ServiceNotifier::tick(long progress, std::int64_t now_ns) {
  if (watchdog_usec_ == 0 || now_ns < next_ping_ns_ || progress == last_progress_) return;
  send_("WATCHDOG=1");
  ++pings_;
  last_progress_ = progress;
  next_ping_ns_ = now_ns + static_cast<std::int64_t>(watchdog_usec_) * 1000 / 2;
}

}  // namespace qarm::daemon::service
