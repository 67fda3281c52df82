// daemon/'s layout is its architecture (docs/daemon.md, Layout): what runs in the cycle
// (daemon/loop/) uses no JSON, sockets, logging, files or locks, and libraries include only
// what lies below them.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "test_paths.hpp"

namespace {

namespace fs = std::filesystem;

std::vector<fs::path> sources(const std::string& folder) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(qarm::test::source_path(folder))) {
    const auto ext = e.path().extension();
    if (e.is_regular_file() && (ext == ".cpp" || ext == ".hpp")) out.push_back(e.path());
  }
  return out;
}

std::string text_of(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Every file of `folder` that includes one of `forbidden`.
void expect_none_includes(const std::string& folder, const std::vector<std::string>& forbidden) {
  const auto files = sources(folder);
  ASSERT_FALSE(files.empty()) << folder;
  for (const fs::path& f : files) {
    const std::string text = text_of(f);
    for (const std::string& what : forbidden) {
      EXPECT_EQ(text.find("#include " + what), std::string::npos) << f.string() << " includes " << what;
    }
  }
}

TEST(Layering, TheLoopHasNoJsonSocketsLoggingFilesOrLocks) {
  expect_none_includes("daemon/loop", {"<nlohmann/", "<spdlog/", "<sys/socket.h>", "<fstream>", "<iostream>", "<mutex>",
                                       "<condition_variable>", "<filesystem>", "\"qarm/daemon/service/",
                                       "\"qarm/daemon/offline/", "\"qarm/daemon/backends/", "\"qarm/daemon/setup/"});
}

// The loop owns its settings (loop_settings.hpp) and never sees the file format: daemon/setup
// fills them from config's validated structs, the one place that reads both.
TEST(Layering, TheLoopNeverSeesTheConfigurationSchema) {
  expect_none_includes("daemon/loop", {"\"qarm/config/", "<yaml-cpp/"});
  expect_none_includes("daemon/setup", {"\"qarm/daemon/service/", "\"qarm/daemon/offline/", "\"qarm/daemon/backends/"});
}

TEST(Layering, LibrariesIncludeOnlyWhatLiesBelowThem) {
  expect_none_includes("daemon/telemetry", {"\"qarm/daemon/loop/", "\"qarm/daemon/service/", "\"qarm/daemon/offline/",
                                            "\"qarm/daemon/backends/", "\"qarm/daemon/protocol/"});
  expect_none_includes("daemon/protocol", {"\"qarm/daemon/loop/", "\"qarm/daemon/service/", "\"qarm/daemon/telemetry/",
                                           "\"qarm/config/", "\"qarm/controller/"});
  expect_none_includes("daemon/backends", {"\"qarm/daemon/service/", "\"qarm/daemon/offline/"});
  expect_none_includes("daemon/offline", {"\"qarm/daemon/service/"});
}

// One folder, one namespace: daemon/LIB/ declares qarm::daemon::LIB and no other of the daemon's
// (daemon/stream/, the installable stream header, keeps qarm::stream).
TEST(Layering, EachLibraryIsANamespaceOfItsOwn) {
  const std::regex declared(R"(^namespace (qarm::daemon[\w:]*) \{)");
  int libraries = 0;
  for (const auto& dir : fs::directory_iterator(qarm::test::source_path("daemon"))) {
    const std::string lib = dir.path().filename().string();
    if (!dir.is_directory() || lib == "stream") continue;
    ++libraries;
    int declarations = 0;
    for (const fs::path& f : sources("daemon/" + lib)) {
      std::istringstream lines(text_of(f));
      std::string line;
      for (int n = 1; std::getline(lines, line); ++n) {
        std::smatch m;
        if (!std::regex_search(line, m, declared)) continue;
        ++declarations;
        EXPECT_EQ(m[1].str(), "qarm::daemon::" + lib) << f.string() << ":" << n;
      }
    }
    EXPECT_GT(declarations, 0) << "daemon/" << lib;
  }
  EXPECT_EQ(libraries, 8) << "apps, backends, loop, offline, protocol, service, setup, telemetry";
}

TEST(Layering, NoRawOwningNewOrDeleteInTheDaemon) {
  // On the code alone: comments and string literals may say the words.
  const std::regex comment("//.*"), literal(R"("([^"\\]|\\.)*")");
  // A deleted member (`= delete`) is not a deletion.
  const std::regex owning(R"(\bnew\s+[A-Za-z_:]|\bdelete\s*[A-Za-z_(\[]|\bconst_cast\b)");
  for (const fs::path& f : sources("daemon")) {
    std::istringstream lines(text_of(f));
    std::string line;
    for (int n = 1; std::getline(lines, line); ++n) {
      const std::string code = std::regex_replace(std::regex_replace(line, comment, ""), literal, "\"\"");
      EXPECT_FALSE(std::regex_search(code, owning)) << f.string() << ":" << n << ": " << line;
    }
  }
}

}  // namespace
