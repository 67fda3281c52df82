#include "qarm/config/robot_loader.hpp"

#include "parsed_file.hpp"
#include "qarm/controller/types.hpp"
#include "yaml_reader.hpp"

namespace qarm::config {
namespace {

controller::LinkModel read_link(MapReader& joint) {
  controller::LinkModel link;
  MapReader dh = joint.map("dh");
  link.dh_a_m = dh.number("a_m", finite());
  link.dh_alpha_rad = dh.number("alpha_rad", finite());
  link.dh_d_m = dh.number("d_m", finite());
  link.theta_offset_rad = dh.number("theta_offset_rad", finite());
  dh.finish();

  MapReader body = joint.map("link");
  link.mass_kg = body.number("mass_kg", positive());
  link.com_m = body.vector3("com_m", finite());
  link.inertia_diag_kg_m2 = body.vector3("inertia_kg_m2", non_negative());
  const auto& I = link.inertia_diag_kg_m2;
  // A rigid body's principal moments obey the triangle inequality.
  if (I[0] + I[1] < I[2] || I[1] + I[2] < I[0] || I[0] + I[2] < I[1]) {
    body.fail("inertia_kg_m2",
              "must satisfy the triangle inequality Ixx + Iyy >= Izz (and "
              "cyclic) of a physical rigid body");
  }
  body.finish();
  return link;
}

controller::JointLimits read_limits(MapReader& joint) {
  controller::JointLimits l;
  MapReader limits = joint.map("limits");
  l.position_min_rad = limits.number("position_min_rad", finite());
  l.position_max_rad = limits.number("position_max_rad", finite());
  if (!(l.position_min_rad < l.position_max_rad)) {
    limits.fail("position_max_rad", "must be greater than position_min_rad");
  }
  l.velocity_max_rad_s = limits.number("velocity_max_rad_s", positive());
  l.torque_instantaneous_nm = limits.number("torque_instantaneous_nm", positive());
  l.torque_continuous_nm = limits.number("torque_continuous_nm", positive());
  if (l.torque_continuous_nm > l.torque_instantaneous_nm) {
    limits.fail("torque_continuous_nm", "must not exceed torque_instantaneous_nm");
  }
  limits.finish();
  return l;
}

}  // namespace

controller::RobotModel load_robot_model(const std::string& path) { return read_robot_model(parse_file(path)); }

controller::RobotModel read_robot_model(const ParsedFile& file) {
  MapReader top(file.root, file.path, "");
  controller::RobotModel model;
  model.source_file = file.path;
  model.name = top.text("name");
  model.gravity_m_s2 = top.vector3("gravity_m_s2", finite());
  model.payload_max_kg = top.number_or("payload_max_kg", 0.0, non_negative());
  for (MapReader& joint : top.map_sequence("joints", 1, controller::kMaxJoints)) {
    joint.text_or("name", "");
    model.links.push_back(read_link(joint));
    model.limits.push_back(read_limits(joint));

    MapReader friction = joint.map_or_empty("friction");
    model.friction.push_back({friction.number_or("viscous_nm_s_per_rad", 0.0, non_negative()),
                              friction.number_or("coulomb_nm", 0.0, non_negative())});
    friction.finish();

    MapReader actuator = joint.map("actuator");
    controller::JointActuator a;
    a.torque_per_current_nm_per_a = actuator.number("torque_per_current_nm_per_a", positive());
    a.reflected_rotor_inertia_kg_m2 = actuator.number_or("reflected_rotor_inertia_kg_m2", 0.0, non_negative());
    a.encoder_counts_per_rev = static_cast<int>(actuator.integer("encoder_counts_per_rev", in_range(2, 1 << 30)));
    a.armature_resistance_ohm = actuator.number_or("armature_resistance_ohm", 0.0, non_negative());
    a.back_emf_v_s_per_rad = actuator.number_or("back_emf_v_s_per_rad", 0.0, non_negative());
    a.thermal_time_constant_s = actuator.number_or("thermal_time_constant_s", 30.0, in_range(1.0, 3600.0));
    a.cooling_time_constant_s = actuator.number_or("cooling_time_constant_s", 600.0, in_range(1.0, 36000.0));
    actuator.finish();
    model.actuators.push_back(a);
    joint.finish();
  }
  top.finish();
  return model;
}

}  // namespace qarm::config
