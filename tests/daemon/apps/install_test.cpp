// Installation: cmake --install into a staging root lays out what the robot PC needs, and
// cpack builds a .deb with the configuration as conffiles.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "cli_support.hpp"
#include "test_paths.hpp"

namespace {

using qarm::test::Outcome;
using qarm::test::run_command;

const char* kLayout[] = {
    "usr/bin/qarmd",
    "usr/bin/qarmctl",
    "usr/bin/qarm-sim",
    "usr/bin/qarm-sweep",
    "usr/bin/qarm-model",
    "etc/qarmd/qarmd.yaml",
    "etc/qarmd/qarmd_hil.yaml",
    "etc/qarmd/robots/qarm.yaml",
    "etc/qarmd/gains/qarm_hw.yaml",
    "etc/qarmd/trajectories/home.yaml",
    "usr/share/doc/qarmd/commands.md",
    "usr/lib/systemd/system/qarmd.service",
    "usr/lib/udev/rules.d/70-qarm.rules",
    "usr/lib/sysusers.d/qarmd.conf",
    "usr/lib/tmpfiles.d/qarmd.conf",
    "usr/share/doc/qarmd/daemon.md",
    "usr/share/doc/qarmd/hardware.md",
    "usr/share/doc/qarmd/streaming.md",
    "usr/share/doc/qarmd/operation.md",
    "usr/share/doc/qarmd/security.md",
    "usr/include/qarm/stream/stream_layout.hpp",
    "usr/include/qarm/stream/stream_client.hpp",
    "usr/lib/python3/dist-packages/qarm_stream.py",
    "usr/share/doc/qarmd/examples/stream_circle.py",
    "usr/share/doc/qarmd/examples/stream_circle.cpp",
};

TEST(Install, LaysOutTheRobotPcFilesInAStagingRoot) {
  const auto stage = qarm::test::scratch_directory() / "stage";
  const Outcome o =
      run_command("DESTDIR=" + stage.string() + " cmake --install " + qarm::test::binary_path("") + " --prefix /usr");
  ASSERT_EQ(o.status, 0) << o.output;
  for (const char* f : kLayout) EXPECT_TRUE(std::filesystem::is_regular_file(stage / f)) << f;
  // The installed configuration is valid where it lies, with the files it names beside it.
  const Outcome check = run_command((stage / "usr/bin/qarmd").string() + " --check-config --config " +
                                    (stage / "etc/qarmd/qarmd.yaml").string() + " >/dev/null");
  EXPECT_EQ(check.status, 0) << check.output;
  const Outcome hil = run_command((stage / "usr/bin/qarmd").string() + " --check-config --config " +
                                  (stage / "etc/qarmd/qarmd_hil.yaml").string() + " >/dev/null");
  EXPECT_EQ(hil.status, 0) << hil.output;
}

TEST(Package, BuildsADebWhoseConfigurationIsConffiles) {
  const auto out = qarm::test::scratch_directory() / "deb";
  const Outcome o = run_command("cd " + qarm::test::binary_path("") + " && cpack -G DEB -B " + out.string());
  ASSERT_EQ(o.status, 0) << o.output;
  std::string deb;
  for (const auto& e : std::filesystem::directory_iterator(out)) {
    if (e.path().extension() == ".deb") deb = e.path().string();
  }
  ASSERT_FALSE(deb.empty()) << o.output;
  const Outcome contents = run_command("dpkg-deb -c " + deb);
  ASSERT_EQ(contents.status, 0) << contents.output;
  for (const char* f : kLayout) EXPECT_NE(contents.output.find(std::string("./") + f), std::string::npos) << f;
  const Outcome conffiles = run_command("dpkg-deb --ctrl-tarfile " + deb + " | tar -xO ./conffiles");
  EXPECT_NE(conffiles.output.find("/etc/qarmd/qarmd.yaml\n"), std::string::npos) << conffiles.output;
  EXPECT_NE(conffiles.output.find("/etc/qarmd/robots/qarm.yaml\n"), std::string::npos) << conffiles.output;
  const Outcome info = run_command("dpkg-deb -I " + deb);
  EXPECT_NE(info.output.find("Package: qarmd"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("libusb-1.0-0"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("postinst"), std::string::npos) << info.output;
}

}  // namespace
