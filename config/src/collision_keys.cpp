#include "collision_keys.hpp"

#include <string>
#include <utility>

#include "key_table.hpp"

namespace qarm::config {
namespace {

using namespace keys;  // NOLINT(google-build-using-namespace): the table's vocabulary

const KeyTable<CollisionConfig> kCollisionKeys{
    flag("enabled", &CollisionConfig::enabled,
         "the collision reflex: every cycle with the torque on, the momentum observer's estimate of the external "
         "torque against the thresholds"),
    per_joint("threshold_nm", &CollisionConfig::threshold_nm, positive(), "number, N m",
              "an estimated external torque above this on a joint: `collision` (identified from runs without "
              "contact, docs/safety.md)"),
    number("preset_time_scale", &CollisionConfig::preset_time_scale, in_range(1.0, 10.0), "number",
           "until the envelope's T_p the thresholds are this many times higher (the start's transient)"),
    number("observer_gain_per_s", &CollisionConfig::observer_gain_per_s, in_range(1.0, 200.0), "number, 1/s",
           "the observer's bandwidth K: the estimate reaches 63 % of a step of external torque in 1 / K"),
    integer(
        "read_delay_cycles", &CollisionConfig::read_delay_cycles, in_range(-1, 10), "integer",
        "how many periods old a reading is: the observer weighs each against the torque written that many "
        "periods earlier; -1: the simulated plant's `read_delay_cycles` on the simulated backend, 0 on usb and hil"),
    choice("reaction", &CollisionConfig::reaction, kCollisionReactionNames,
           "on a collision the run is abandoned and the arm held by gravity compensation, a spring to where it "
           "stood and damping: `hold` there, or `back_off` first, along the reverse of the motion"),
    per_joint("stiffness_nm_per_rad", &CollisionConfig::stiffness_nm_per_rad, non_negative(), "number, N m/rad",
              "the hold's spring to where the arm stood at the collision (or backed off to)"),
    per_joint("damping_nm_s_per_rad", &CollisionConfig::damping_nm_s_per_rad, non_negative(), "number, N m s/rad",
              "the hold's damping"),
    number("back_off_rad", &CollisionConfig::back_off_rad, in_range(0.0, 0.2), "number, rad",
           "`back_off`: how far the hold's spring moves back (joint-space length) against the motion"),
    number("back_off_s", &CollisionConfig::back_off_s, in_range(0.01, 5.0), "number, s",
           "`back_off`: over this long, minimum jerk"),
};

}  // namespace

void read_collision(MapReader& parent, CollisionConfig& out, int joint_count) {
  MapReader collision = parent.map_or_empty("collision");
  read_keys(collision, kCollisionKeys, out);
  const auto n = static_cast<std::size_t>(joint_count);
  for (auto [name, values] :
       {std::pair{"threshold_nm", &out.threshold_nm}, std::pair{"stiffness_nm_per_rad", &out.stiffness_nm_per_rad},
        std::pair{"damping_nm_s_per_rad", &out.damping_nm_s_per_rad}}) {
    // One number is every joint's; an absent key keeps the QArm's defaults, one a joint.
    if (values->size() == 1 || !collision.has(name)) values->resize(n, values->back());
    if (values->size() != n) collision.fail(name, "needs one number, or one per joint (" + std::to_string(n) + ")");
  }
  collision.finish();
}

void document_collision_keys(std::string_view prefix, std::vector<DocumentedKey>& out) {
  document_keys(kCollisionKeys, prefix, out);
}

}  // namespace qarm::config
