#pragma once
// The collision reflex's settings (docs/safety.md): qarmd's `safety.collision`, and a scenario
// file's `collision` for qarm-sim and qarm-sweep.

#include <cstdint>
#include <vector>

#include "qarm/controller/enum_names.hpp"

namespace qarm::config {

/// What the loop does once a collision is seen (docs/safety.md).
enum class CollisionReaction : std::uint8_t { Hold, BackOff };
inline constexpr controller::EnumNames<CollisionReaction, 2> kCollisionReactionNames{
    {{CollisionReaction::Hold, "hold"}, {CollisionReaction::BackOff, "back_off"}}};

/// The collision reflex: the momentum observer's external torque against per-joint thresholds
/// (one number, or one per joint), and the compliant hold it hands the arm to.
struct CollisionConfig {
  bool enabled = true;
  std::vector<double> threshold_nm{2.0, 3.0, 1.3, 0.6};
  double preset_time_scale = 2.0;
  double observer_gain_per_s = 50.0;
  int read_delay_cycles = -1;  ///< how old a reading is, in periods; -1: the simulated plant's (0 on usb, hil)
  CollisionReaction reaction = CollisionReaction::Hold;
  std::vector<double> stiffness_nm_per_rad{40.0, 60.0, 40.0, 4.0};
  std::vector<double> damping_nm_s_per_rad{4.0, 6.0, 3.0, 0.1};
  double back_off_rad = 0.02;
  double back_off_s = 0.2;
};

}  // namespace qarm::config
