#pragma once
// The collision reflex's keys, read in qarmd.yaml's `safety.collision` and a scenario's `collision`.

#include <string_view>
#include <vector>

#include "qarm/config/collision_config.hpp"
#include "qarm/config/config_schema.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {

/// `parent`'s `collision` map (absent: the defaults) into `out`, each per-joint list made one a
/// joint of `joint_count`; throws ConfigError.
void read_collision(MapReader& parent, CollisionConfig& out, int joint_count);
/// Its keys' documentation under `prefix` ("safety.collision.").
void document_collision_keys(std::string_view prefix, std::vector<DocumentedKey>& out);

}  // namespace qarm::config
