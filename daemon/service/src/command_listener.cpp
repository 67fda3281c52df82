#include "command_listener.hpp"

#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "qarm/daemon/service/command_socket.hpp"

namespace qarm::daemon::service {
namespace {

std::string errno_text() { return std::strerror(errno); }

}  // namespace

CommandListener::CommandListener(std::string path, std::string group, int type, std::string key)
    : path_(std::move(path)), group_(std::move(group)), type_(type), key_(std::move(key)) {}

CommandListener::~CommandListener() { close(); }

void CommandListener::open(spdlog::logger& log) {
  if (path_.empty()) return;
  if (group_.empty()) {
    allowed_gid_ = ::getegid();
  } else {
    std::array<char, 4096> buffer{};
    group entry{};
    group* found = nullptr;
    if (::getgrnam_r(group_.c_str(), &entry, buffer.data(), buffer.size(), &found) != 0 || found == nullptr) {
      throw CommandSocketError("commands.group: no group named '" + group_ +
                               "' (systemd-sysusers creates qarm from /usr/lib/sysusers.d/qarmd.conf)");
    }
    allowed_gid_ = found->gr_gid;
  }
  if (path_.size() >= sizeof(sockaddr_un::sun_path)) {
    throw CommandSocketError(key_ + ": " + path_ + " is too long for a Unix socket address");
  }
  const std::filesystem::path path(path_);
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::memcpy(address.sun_path, path_.c_str(), path_.size() + 1);
  const auto* sa = reinterpret_cast<const sockaddr*>(&address);
  struct stat existing {};
  if (::lstat(path_.c_str(), &existing) == 0) {
    if (!S_ISSOCK(existing.st_mode)) {
      throw CommandSocketError(key_ + ": " + path_ + " exists and is not a socket");
    }
    const int probe = ::socket(AF_UNIX, type_ | SOCK_CLOEXEC, 0);
    const bool live = probe >= 0 && ::connect(probe, sa, sizeof address) == 0;
    if (probe >= 0) ::close(probe);
    if (live) throw CommandSocketError(key_ + ": another qarmd listens on " + path_);
    ::unlink(path_.c_str());  // left by a qarmd that did not end cleanly
  }
  fd_ = ::socket(AF_UNIX, type_ | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw CommandSocketError(key_ + ": socket: " + errno_text());
  if (::bind(fd_, sa, sizeof address) != 0) {
    throw CommandSocketError(key_ + ": cannot bind " + path_ + ": " + errno_text());
  }
  // chown only when the group differs from qarmd's own: under systemd (Group=qarm) it does
  // not, and the unit's system call filter leaves chown out.
  struct stat made {};
  const bool chown_needed = ::stat(path_.c_str(), &made) != 0 || made.st_gid != allowed_gid_;
  if (::chmod(path_.c_str(), 0660) != 0 ||
      (chown_needed && ::chown(path_.c_str(), static_cast<uid_t>(-1), allowed_gid_) != 0)) {
    const std::string why = errno_text();
    ::unlink(path_.c_str());
    throw CommandSocketError(key_ + ": cannot give " + path_ + " mode 0660 and its group: " + why);
  }
  if (::listen(fd_, 16) != 0) throw CommandSocketError(key_ + ": listen: " + errno_text());
  log.info("{} on {} (mode 0660, group {}; root, qarmd's user and the group may connect)",
           type_ == SOCK_STREAM ? "commands" : "setpoint stream", path_,
           group_.empty() ? std::to_string(allowed_gid_) : group_);
}

void CommandListener::close() noexcept {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
  ::unlink(path_.c_str());
}

int CommandListener::accept(std::string& why, bool& privileged) const {
  const int fd = ::accept4(fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
  if (fd < 0) return -1;  // EAGAIN: no more; anything else: the next poll tries again
  why.clear();
  privileged = false;
  if (!peer_allowed(fd, why, privileged) && why.empty()) why = "permission denied";
  return fd;
}

bool CommandListener::peer_allowed(int fd, std::string& why, bool& privileged) const {
  ucred cred{};
  socklen_t length = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &length) != 0) {
    why = "cannot read the peer's credentials: " + errno_text();
    return false;
  }
  privileged = cred.uid == 0 || cred.uid == ::geteuid();
  if (privileged || cred.gid == allowed_gid_) return true;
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
                    group_.empty() ? std::to_string(allowed_gid_) : group_);
  return false;
}

}  // namespace qarm::daemon::service
