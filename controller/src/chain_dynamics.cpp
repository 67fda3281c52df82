#include "qarm/controller/chain_dynamics.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include <string>

namespace qarm::controller {
namespace {

/// |v|^2 E - v v^T: what a point mass at v adds to an inertia, per kilogram.
Eigen::Matrix3d point_inertia(const Eigen::Vector3d& v) {
  return v.squaredNorm() * Eigen::Matrix3d::Identity() - v * v.transpose();
}

}  // namespace

ChainDynamics::ChainDynamics(const RobotModel& model, const DynamicsOptions& options) {
  const int n = model.joint_count();
  if (n < 1 || n > kMaxJoints) {
    throw std::invalid_argument("robot model '" + model.name + "' has " + std::to_string(n) +
                                " joints; supported are 1.." + std::to_string(kMaxJoints));
  }
  n_ = n;
  minus_gravity_ = -Eigen::Vector3d(model.gravity_m_s2[0], model.gravity_m_s2[1], model.gravity_m_s2[2]);
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const LinkModel& m = model.links[k];
    Link& l = links_[k];
    l.cos_alpha = std::cos(m.dh_alpha_rad);
    l.sin_alpha = std::sin(m.dh_alpha_rad);
    l.theta_offset = m.theta_offset_rad;
    // The DH frame i is Rot_z(theta) Trans_z(d) Trans_x(a) Rot_x(alpha) in frame i - 1, so the
    // joint's axis and the link's origin are fixed in frame i: Rot_x(alpha)^T (0, 0, 1) and
    // Rot_x(alpha)^T (a, 0, d).
    l.axis = {0.0, l.sin_alpha, l.cos_alpha};
    l.origin = {m.dh_a_m, l.sin_alpha * m.dh_d_m, l.cos_alpha * m.dh_d_m};
    Eigen::Vector3d c(m.com_m[0], m.com_m[1], m.com_m[2]);
    Eigen::Matrix3d inertia =
        Eigen::Vector3d(m.inertia_diag_kg_m2[0], m.inertia_diag_kg_m2[1], m.inertia_diag_kg_m2[2]).asDiagonal();
    double mass = m.mass_kg;
    if (i + 1 == n && options.payload_kg > 0.0) {
      // A point mass at the last frame's origin, merged into the link about their common centre.
      const double total = mass + options.payload_kg;
      const Eigen::Vector3d common = (mass / total) * c;
      inertia += mass * point_inertia(c - common) + options.payload_kg * point_inertia(common);
      c = common;
      mass = total;
    }
    l.com = l.origin + c;
    l.inertia = inertia;
    l.mass = mass;
    l.rotor = options.include_rotor_inertia && k < model.actuators.size()
                  ? options.rotor_inertia_scale * model.actuators[k].reflected_rotor_inertia_kg_m2
                  : 0.0;
  }
}

void ChainDynamics::velocity_pass(const double* dq, double* torque) noexcept {
  // Outward: each link's angular velocity and acceleration, and its joint's linear
  // acceleration, in the link's own frame (the previous link's, for the joint), with no joint
  // acceleration and no gravity; then the force and the moment about the joint that the
  // link's own motion needs.
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  Eigen::Vector3d dw = Eigen::Vector3d::Zero();
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Link& l = links_[k];
    dw += w.cross(Eigen::Vector3d(0.0, 0.0, dq[i]));
    w.z() += dq[i];
    const Eigen::Matrix3d& r = rotation_[k];
    w = r.transpose() * w;
    dw = r.transpose() * dw;
    a = r.transpose() * a;
    const Eigen::Vector3d iw = l.inertia * w;
    force_[k] = l.mass * (a + dw.cross(l.com) + w.cross(w.cross(l.com)));
    moment_[k] = l.inertia * dw + w.cross(iw) + l.com.cross(force_[k]);
    a += dw.cross(l.origin) + w.cross(w.cross(l.origin));
  }
  // Inward: each joint carries its link and everything beyond it.
  for (int i = n_ - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const Link& l = links_[k];
    if (i + 1 < n_) {
      const Eigen::Matrix3d& r = rotation_[k + 1];
      const Eigen::Vector3d child_force = r * force_[k + 1];
      force_[k] += child_force;
      moment_[k] += r * moment_[k + 1] + l.origin.cross(child_force);
    }
    torque[i] = moment_[k].dot(l.axis);
  }
}

bool ChainDynamics::evaluate(const JointVector& q, const JointVector& dq, JointMatrix& mass, JointVector& coriolis,
                             JointVector& gravity) noexcept {
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Link& l = links_[k];
    const double theta = q[i] + l.theta_offset;
    const double c = std::cos(theta);
    const double s = std::sin(theta);
    rotation_[k] << c, -s * l.cos_alpha, s * l.sin_alpha,  //
        s, c * l.cos_alpha, -c * l.sin_alpha,              //
        0.0, l.sin_alpha, l.cos_alpha;
  }
  mass.resize(n_, n_);
  coriolis.resize(n_);
  gravity.resize(n_);
  std::array<double, kMaxJoints> torque{};
  velocity_pass(dq.data(), torque.data());
  for (int i = 0; i < n_; ++i) coriolis[i] = torque[static_cast<std::size_t>(i)];

  // Composite bodies, inward: links i..n-1 as one rigid body, its mass, its first moment and
  // its inertia about joint i's point, in link i's frame. A child's body, about joint i+1's
  // point, moves to joint i's point by d = r_i: I_P = I_Q + m (|d|^2 E - d d^T) + 2 (d.h) E
  // - h d^T - d h^T, h_P = h_Q + m d.
  for (int i = n_ - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const Link& l = links_[k];
    Eigen::Matrix3d inertia = l.inertia + l.mass * point_inertia(l.com);
    Eigen::Vector3d first = l.mass * l.com;
    double m = l.mass;
    if (i + 1 < n_) {
      const Eigen::Matrix3d& r = rotation_[k + 1];
      const Eigen::Vector3d h = r * composite_first_[k + 1];
      const Eigen::Vector3d& d = l.origin;
      const double mc = composite_mass_[k + 1];
      inertia += r * composite_inertia_[k + 1] * r.transpose() + mc * point_inertia(d) +
                 2.0 * d.dot(h) * Eigen::Matrix3d::Identity() - h * d.transpose() - d * h.transpose();
      first += h + mc * d;
      m += mc;
    }
    composite_inertia_[k] = inertia;
    composite_first_[k] = first;
    composite_mass_[k] = m;
  }
  // Column i of M: the torques a unit acceleration of joint i needs, the bodies at rest. The
  // composite body beyond joint i turns about its axis z: force z x h, moment about the joint
  // I z; each joint further in carries them, the moment shifted to its own point.
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Eigen::Vector3d& z = links_[k].axis;
    Eigen::Vector3d force = z.cross(composite_first_[k]);
    Eigen::Vector3d moment = composite_inertia_[k] * z;
    mass(i, i) = z.dot(moment) + links_[k].rotor;
    for (int j = i - 1; j >= 0; --j) {
      const auto kj = static_cast<std::size_t>(j);
      const Eigen::Matrix3d& r = rotation_[kj + 1];
      force = r * force;
      moment = r * moment + links_[kj].origin.cross(force);
      mass(j, i) = mass(i, j) = links_[kj].axis.dot(moment);
    }
  }
  // G: holding each composite body against gravity, its first moment crossed with -g in its
  // joint's frame.
  Eigen::Vector3d up = minus_gravity_;
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    up = rotation_[k].transpose() * up;
    gravity[i] = links_[k].axis.dot(composite_first_[k].cross(up));
  }
  return mass.allFinite() && coriolis.allFinite() && gravity.allFinite();
}

}  // namespace qarm::controller
