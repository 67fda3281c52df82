// scripts/live_plot.py against an in-process qarmd's command socket.

#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>

#include "cli_support.hpp"
#include "service_fixture.hpp"
#include "test_paths.hpp"

namespace qarm::daemon::apps {
namespace {

using nlohmann::json;

// scripts/live_plot.py, headless (matplotlib's Agg backend): frames of a run as it goes.
TEST(LivePlot, TheLivePlotDrawsFramesOfARunHeadless) {
  service::Service s(service::service_config());
  s.status([](const json& st) { return st.value("cycle", 0L) > 10; });
  ASSERT_TRUE(s.ask({{"cmd", "start"}}).value("ok", false));
  const auto frames = test::scratch_directory() / "frames";
  const test::Outcome o =
      test::run_command("/usr/bin/python3 " + test::source_path("scripts/live_plot.py") + " --socket " +
                        s.config.commands.socket_path + " --frames " + frames.string() + " --count 3 --fps 4");
  ASSERT_EQ(o.status, 0) << o.output;
  int count = 0;
  for (const auto& f : std::filesystem::directory_iterator(frames)) {
    EXPECT_GT(std::filesystem::file_size(f.path()), 10000u) << f.path();
    ++count;
  }
  EXPECT_GE(count, 3) << o.output;
  EXPECT_NE(o.output.find("frames in"), std::string::npos) << o.output;
  // It scrolls: no two frames alike.
  std::set<std::string> frames_seen;
  for (const auto& f : std::filesystem::directory_iterator(frames))
    frames_seen.insert(test::read_whole_file(f.path().string()));
  EXPECT_EQ(static_cast<int>(frames_seen.size()), count) << "a frame repeated: the plot stood still";
}
}  // namespace
}  // namespace qarm::daemon::apps
