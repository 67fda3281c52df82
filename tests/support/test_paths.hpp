#pragma once
// Paths the tests need: the source tree (shipped configs) and the build tree (executables),
// and a scratch directory per test for files written on purpose.

#include <filesystem>
#include <string>

namespace qarm::test {

/// Absolute path of a file in the source tree, e.g. source_path("config/robots/qarm.yaml").
std::string source_path(const std::string& relative);
/// Absolute path of a file in the build tree, e.g. binary_path("daemon/qarm-sim").
std::string binary_path(const std::string& relative);
/// A fresh, empty directory for the running test case, of this build tree alone.
std::filesystem::path scratch_directory();
/// Writes `text` to `name` inside the running test's scratch directory; returns its path.
std::string write_file(const std::string& name, const std::string& text);

}  // namespace qarm::test
