// qarm-model: M(q), C(q, dq) dq, G(q) and the end-effector position of a robot file at a state.

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>

#include "qarm/config/config_error.hpp"
#include "qarm/config/robot_loader.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/daemon/apps/finite_number.hpp"
#include "qarm/daemon/apps/guarded_main.hpp"

namespace {

int run(int argc, char** argv) {
  CLI::App app{"Print the QArm's dynamics terms at a joint state (encoder coordinates)."};
  std::string robot_path;
  std::vector<double> q;
  std::vector<double> dq;
  bool json = false;
  bool rotor = false;
  double payload = 0.0;
  app.add_option("--robot", robot_path, "Robot model file")->required();
  app.add_option("--q", q, "Joint angles [rad], comma separated, one per joint")
      ->required()
      ->delimiter(',')
      ->check(qarm::daemon::apps::finite_number());
  app.add_option("--dq", dq, "Joint velocities [rad/s], comma separated (default 0)")
      ->delimiter(',')
      ->check(qarm::daemon::apps::finite_number());
  app.add_flag("--json", json, "Print JSON");
  app.add_flag("--rotor-inertia", rotor, "Include the reflected rotor inertia in M");
  app.add_option("--payload", payload, "Payload [kg] at the last frame")
      ->check(qarm::daemon::apps::finite_number())
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);

  qarm::controller::RobotModel model;
  try {
    model = qarm::config::load_robot_model(robot_path);
  } catch (const qarm::config::ConfigError& e) {
    std::fprintf(stderr, "qarm-model: configuration error: %s\n", e.what());
    return 2;
  }
  const int n = model.joint_count();
  if (dq.empty()) dq.assign(static_cast<std::size_t>(n), 0.0);
  if (static_cast<int>(q.size()) != n || static_cast<int>(dq.size()) != n) {
    std::fprintf(stderr, "qarm-model: --q and --dq need %d values each (got %zu and %zu)\n", n, q.size(), dq.size());
    return 2;
  }

  qarm::controller::RigidBodyDynamics dynamics(model, {rotor, payload});
  qarm::controller::JointVector qv = Eigen::Map<const Eigen::VectorXd>(q.data(), n);
  qarm::controller::JointVector dqv = Eigen::Map<const Eigen::VectorXd>(dq.data(), n);
  qarm::controller::JointMatrix mass;
  qarm::controller::JointVector coriolis;
  qarm::controller::JointVector gravity;
  Eigen::Vector3d tip;
  if (!dynamics.mass_matrix(qv, mass) || !dynamics.coriolis_torques(qv, dqv, coriolis) ||
      !dynamics.gravity_torques(qv, gravity) || !dynamics.end_effector_position(qv, tip)) {
    std::fprintf(stderr, "qarm-model: the dynamics solver refused this state\n");
    return 1;
  }

  if (json) {
    nlohmann::json out;
    out["robot"] = model.name;
    out["q_rad"] = q;
    out["dq_rad_s"] = dq;
    nlohmann::json m = nlohmann::json::array();
    for (int r = 0; r < n; ++r) {
      std::vector<double> row;
      row.reserve(static_cast<std::size_t>(n));
      for (int c = 0; c < n; ++c) row.push_back(mass(r, c));
      m.push_back(row);
    }
    out["mass_matrix_kg_m2"] = m;
    out["coriolis_torque_nm"] = std::vector<double>(coriolis.data(), coriolis.data() + n);
    out["gravity_torque_nm"] = std::vector<double>(gravity.data(), gravity.data() + n);
    out["end_effector_position_m"] = {tip.x(), tip.y(), tip.z()};
    std::cout << out.dump(2) << "\n";
    return 0;
  }
  const Eigen::IOFormat fmt(6, 0, "  ", "\n", "  [", "]");
  std::cout << "M(q) [kg m^2]:\n" << mass.format(fmt) << "\n";
  std::cout << "C(q, dq) dq [N m]:\n" << coriolis.transpose().format(fmt) << "\n";
  std::cout << "G(q) [N m]:\n" << gravity.transpose().format(fmt) << "\n";
  std::cout << "end effector [m]:\n" << tip.transpose().format(fmt) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return qarm::daemon::apps::guarded_main("qarm-model", 1, [&] { return run(argc, argv); });
}
