// libFuzzer target for the YAML loaders: any bytes as a robot file, a gain file, a trajectory
// file, a scenario or qarmd.yaml (the first byte picks which; the shipped robot and gain files
// lie beside it, so references resolve). A loader either returns or throws ConfigError naming
// the input file; nothing else may escape, crash or trip the sanitizers.
//   scripts/test/fuzz.sh 60 config_loader

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "qarm/config/config_error.hpp"
#include "qarm/config/daemon_config.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/config/scenario.hpp"

namespace fs = std::filesystem;

namespace {

fs::path input_path;

}  // namespace

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  char pattern[] = "/tmp/qarm-config-fuzz-XXXXXX";
  const char* dir = ::mkdtemp(pattern);
  if (dir == nullptr) std::abort();
  for (const char* sub : {"robots", "gains", "trajectories"}) {
    fs::copy(fs::path(QARM_SOURCE_DIR) / "config" / sub, fs::path(dir) / sub, fs::copy_options::recursive);
  }
  input_path = fs::path(dir) / "input.yaml";
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  {
    std::ofstream out(input_path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  const std::string path = input_path.string();
  try {
    switch (data[0] % 5) {
      case 0: (void)qarm::config::load_robot_model(path); break;
      case 1: (void)qarm::config::load_gains(path, 4); break;
      case 2: (void)qarm::config::load_trajectory_file(path, 4); break;
      case 3: (void)qarm::config::load_scenario(path); break;
      default: (void)qarm::config::load_daemon_config(path); break;
    }
  } catch (const qarm::config::ConfigError& e) {
    // The error names a file: this one, or one it refers to (a shipped file, or a missing one).
    if (e.file().empty() || std::string(e.what()).empty()) std::abort();
  }
  return 0;
}
