#pragma once
// A robot or gain file parsed once and kept while the configuration that names it is checked, so
// a rule checked later (the real arm's, hardware_rules.hpp) names the line of the very value it
// refuses, from the tree that value was read from, and the file is never read a second time.

#include <initializer_list>
#include <string>
#include <string_view>

#include "qarm/config/gains_loader.hpp"
#include "qarm/controller/robot_model.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {

struct ParsedFile {
  std::string path;
  YAML::Node root;
};

/// `path` parsed with load_yaml_file's rules.
inline ParsedFile parse_file(const std::string& path) { return {path, load_yaml_file(path)}; }

/// The node at `keys` under `root` ("#3": the fourth item of a sequence), without inserting
/// anything into the tree; undefined where a key is missing.
YAML::Node node_at(const YAML::Node& root, std::initializer_list<std::string_view> keys);

/// The robot model in `file` (robot_loader.cpp).
controller::RobotModel read_robot_model(const ParsedFile& file);
/// The gains in `file`, for `joint_count` joints (gains_loader.cpp).
ControllerConfig read_gains(const ParsedFile& file, int joint_count);

}  // namespace qarm::config
