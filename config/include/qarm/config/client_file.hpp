#pragma once
// A file a command-socket client names (`qarmctl start FILE`, `qarmctl reload FILE`): read only
// from beneath the directories the configuration allows, without following a symbolic link
// anywhere below them, only if regular, at most 1 MiB, within a deadline. Whether a path
// outside those directories exists is never told.

#include <cstdint>
#include <string>
#include <vector>

namespace qarm::config {

/// The text of a file a client named, and its path as resolved.
struct ClientFile {
  std::string path;
  std::string text;
};

/// The longest a client's file may take to read [ns].
inline constexpr std::int64_t kClientFileReadDeadlineNs = 2'000'000'000;

/// Reads `path` (relative to `base_directory` unless absolute) if, normalised, it lies beneath
/// one of `allowed_directories` and no component below that directory is a symbolic link.
/// Throws ConfigError naming the path and the rule; its message never holds the file's text.
ClientFile read_client_file(const std::string& path, const std::string& base_directory,
                            const std::vector<std::string>& allowed_directories);

}  // namespace qarm::config
