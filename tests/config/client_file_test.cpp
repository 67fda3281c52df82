// Reading a file a command-socket client names (config/client_file.hpp): the path rules on
// their own, without a daemon.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "qarm/config/client_file.hpp"
#include "qarm/config/config_error.hpp"
#include "test_paths.hpp"

namespace qarm::config {
namespace {

std::string refusal(const std::string& path, const std::vector<std::string>& allowed) {
  try {
    (void)read_client_file(path, "/", allowed);
  } catch (const ConfigError& e) {
    return e.rule();
  }
  return "read";
}

TEST(ClientFile, TrailingSlashesTheDirectoryItselfAndNeighbouringNamesAreHandled) {
  const std::filesystem::path dir = test::scratch_directory() / "gains";
  std::filesystem::create_directories(dir / "sub");
  test::write_file("gains/a.yaml", "x: 1\n");
  test::write_file("gains/sub/b.yaml", "y: 2\n");
  test::write_file("gains2/c.yaml", "z: 3\n");
  for (const std::string& allowed : {dir.string(), dir.string() + "/", dir.string() + "//"}) {
    SCOPED_TRACE(allowed);
    EXPECT_EQ(read_client_file((dir / "a.yaml").string(), "/", {allowed}).text, "x: 1\n");
    EXPECT_EQ(read_client_file((dir / "sub/b.yaml").string(), "/", {allowed}).text, "y: 2\n");
    EXPECT_EQ(read_client_file(dir.string() + "//sub/./b.yaml", "/", {allowed}).text, "y: 2\n");
    EXPECT_NE(refusal(dir.string(), {allowed}).find("is not beneath"), std::string::npos);
    EXPECT_NE(refusal(dir.string() + "/", {allowed}).find("is not beneath"), std::string::npos);
    EXPECT_NE(refusal((test::scratch_directory() / "gains2/c.yaml").string(), {allowed}).find("is not beneath"),
              std::string::npos);
    EXPECT_NE(refusal((dir / "sub").string(), {allowed}).find("is a directory"), std::string::npos);
    EXPECT_NE(refusal((dir / "missing.yaml").string(), {allowed}).find("does not exist"), std::string::npos);
  }
  // Relative to the base directory given.
  EXPECT_EQ(read_client_file("gains/a.yaml", test::scratch_directory().string(), {dir.string()}).text, "x: 1\n");
}

}  // namespace
}  // namespace qarm::config
