#include "qarm/config/client_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>

#include "qarm/config/config_error.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void refuse(const std::string& path, const std::string& rule) {
  throw ConfigError(path, 0, 0, "", rule, "");
}

/// `path` below `directory` (both absolute and normal), as its components; false if outside.
/// Empty components (a trailing separator) are no part of either.
bool components_below(const fs::path& path, const fs::path& directory, std::vector<std::string>& out) {
  const auto parts = [](const fs::path& p) {
    std::vector<std::string> v;
    for (const auto& c : p) {
      if (!c.empty()) v.push_back(c.string());
    }
    return v;
  };
  const std::vector<std::string> whole = parts(path);
  const std::vector<std::string> base = parts(directory);
  if (whole.size() <= base.size() || !std::equal(base.begin(), base.end(), whole.begin())) return false;
  out.assign(whole.begin() + static_cast<std::ptrdiff_t>(base.size()), whole.end());
  return true;
}

}  // namespace

ClientFile read_client_file(const std::string& path, const std::string& base_directory,
                            const std::vector<std::string>& allowed_directories) {
  if (path.empty() || path.size() > 4096 || path.find('\0') != std::string::npos) {
    refuse("(the path given)", "must be a path of 1 to 4096 bytes");
  }
  fs::path requested(path);
  if (requested.is_relative()) requested = fs::path(base_directory) / requested;
  const fs::path normal = requested.lexically_normal();
  std::string allowed_text;
  for (const std::string& a : allowed_directories) allowed_text += (allowed_text.empty() ? "" : ", ") + a;
  const std::string outside = "is not beneath commands.allowed_directories (" + allowed_text + ")";
  for (const std::string& allowed : allowed_directories) {
    std::vector<std::string> parts;
    if (!components_below(normal, fs::path(allowed).lexically_normal(), parts)) continue;
    const std::int64_t deadline = monotonic_ns() + kClientFileReadDeadlineNs;
    // The allowed directory is the configuration's (root's) choice and may be reached through a
    // link; below it nothing is followed, so no link can lead out of it.
    int dir = ::open(allowed.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);  // NOLINT(cppcoreguidelines-pro-type-vararg)
    if (dir < 0) refuse(normal.string(), "cannot be read: its allowed directory " + allowed + " cannot be opened");
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
      const int next = ::openat(dir, parts[i].c_str(),  // NOLINT(cppcoreguidelines-pro-type-vararg)
                                O_RDONLY | O_DIRECTORY | O_NOFOLLOW | O_CLOEXEC);
      const int err = errno;
      ::close(dir);
      if (next < 0) {
        refuse(normal.string(), err == ENOENT ? "file does not exist"
                                : err == ENOTDIR || err == ELOOP
                                    ? "has a component that is a symbolic link or not a directory (below an allowed "
                                      "directory no link is followed)"
                                    : "cannot be read");
      }
      dir = next;
    }
    const int fd = ::openat(dir, parts.back().c_str(),  // NOLINT(cppcoreguidelines-pro-type-vararg)
                            O_RDONLY | O_NONBLOCK | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY);
    const int err = errno;
    ::close(dir);
    if (fd < 0) {
      refuse(normal.string(), err == ENOENT  ? "file does not exist"
                              : err == ELOOP ? "is a symbolic link (a file a client names is never reached through one)"
                                             : "cannot be read");
    }
    return {normal.string(), read_config_text(fd, normal.string(), deadline)};
  }
  refuse(normal.string(), outside);
}

}  // namespace qarm::config
