#include "test_paths.hpp"

#include <gtest/gtest.h>

#include <fstream>

namespace qarm::test {

std::string source_path(const std::string& relative) {
  return (std::filesystem::path(QARM_SOURCE_DIR) / relative).string();
}

std::string binary_path(const std::string& relative) {
  return (std::filesystem::path(QARM_BINARY_DIR) / relative).string();
}

std::filesystem::path scratch_directory() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name =
      info != nullptr ? std::string(info->test_suite_name()) + "." + info->name() : std::string("no_test");
  // One tree per build (release, asan, tsan), so suites of two builds run at once never share a
  // scratch file or socket.
  const auto dir =
      std::filesystem::temp_directory_path() / "qarm-tests" / std::filesystem::path(QARM_BINARY_DIR).filename() / name;
  // Emptied on the test's first call, so nothing a previous run left behind is read back.
  static std::string emptied_for;
  if (emptied_for != name) {
    std::filesystem::remove_all(dir);
    emptied_for = name;
  }
  std::filesystem::create_directories(dir);
  return dir;
}

std::string write_file(const std::string& name, const std::string& text) {
  const auto path = scratch_directory() / name;
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path) << text;
  return path.string();
}

}  // namespace qarm::test
