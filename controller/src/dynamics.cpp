#include "qarm/controller/dynamics.hpp"

#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace qarm::controller {
namespace {

KDL::Chain build_chain(const RobotModel& model, const DynamicsOptions& options) {
  KDL::Chain chain;
  const auto n = model.links.size();
  for (std::size_t i = 0; i < n; ++i) {
    const LinkModel& link = model.links[i];
    const double rotor = options.include_rotor_inertia && i < model.actuators.size()
                             ? options.rotor_inertia_scale * model.actuators[i].reflected_rotor_inertia_kg_m2
                             : 0.0;
    // The joint rotates about z_{i-1}; KDL adds the joint inertia to M's diagonal, which is
    // exactly where a geared motor's reflected rotor inertia belongs.
    const KDL::Joint joint(KDL::Joint::RotZ, 1.0, 0.0, rotor);
    const KDL::Frame tip = KDL::Frame::DH(link.dh_a_m, link.dh_alpha_rad, link.dh_d_m, link.theta_offset_rad);
    // KDL expresses a segment's inertia in its tip frame, which is the DH frame i the
    // published centres of mass and inertias are given in.
    KDL::RigidBodyInertia inertia(link.mass_kg, KDL::Vector(link.com_m[0], link.com_m[1], link.com_m[2]),
                                  KDL::RotationalInertia(link.inertia_diag_kg_m2[0], link.inertia_diag_kg_m2[1],
                                                         link.inertia_diag_kg_m2[2], 0.0, 0.0, 0.0));
    if (i + 1 == n && options.payload_kg > 0.0) {
      inertia =
          inertia + KDL::RigidBodyInertia(options.payload_kg, KDL::Vector::Zero(), KDL::RotationalInertia::Zero());
    }
    chain.addSegment(KDL::Segment("link" + std::to_string(i + 1), joint, tip, inertia));
  }
  return chain;
}

/// The same joints and frames with no mass but 1 kg at the origin of the last DH frame.
KDL::Chain unit_payload_chain(const RobotModel& model) {
  KDL::Chain chain;
  const auto n = model.links.size();
  for (std::size_t i = 0; i < n; ++i) {
    const LinkModel& link = model.links[i];
    const KDL::Frame tip = KDL::Frame::DH(link.dh_a_m, link.dh_alpha_rad, link.dh_d_m, link.theta_offset_rad);
    const KDL::RigidBodyInertia inertia =
        i + 1 == n ? KDL::RigidBodyInertia(1.0, KDL::Vector::Zero(), KDL::RotationalInertia::Zero())
                   : KDL::RigidBodyInertia::Zero();
    chain.addSegment(KDL::Segment("unit" + std::to_string(i + 1), KDL::Joint(KDL::Joint::RotZ), tip, inertia));
  }
  return chain;
}

}  // namespace

struct RigidBodyDynamics::Impl {
  Impl(const RobotModel& model, const DynamicsOptions& options)
      : chain(build_chain(model, options)),
        gravity(model.gravity_m_s2[0], model.gravity_m_s2[1], model.gravity_m_s2[2]),
        dyn_param(chain, gravity),
        fk(chain),
        unit(unit_payload_chain(model)),
        unit_dyn_param(unit, gravity),
        q(chain.getNrOfJoints()),
        dq(chain.getNrOfJoints()),
        torques(chain.getNrOfJoints()),
        unit_torques(chain.getNrOfJoints()),
        mass(static_cast<int>(chain.getNrOfJoints())),
        unit_mass(static_cast<int>(chain.getNrOfJoints())) {
    segment_mass.reserve(chain.getNrOfSegments());
    segment_com.reserve(chain.getNrOfSegments());
    for (unsigned int s = 0; s < chain.getNrOfSegments(); ++s) {
      segment_mass.push_back(chain.getSegment(s).getInertia().getMass());
      segment_com.push_back(chain.getSegment(s).getInertia().getCOG());
    }
  }

  void load(const JointVector& in, KDL::JntArray& out) const noexcept {
    for (Eigen::Index i = 0; i < in.size(); ++i) out(static_cast<unsigned int>(i)) = in[i];
  }

  KDL::Chain chain;
  KDL::Vector gravity;
  KDL::ChainDynParam dyn_param;
  KDL::ChainFkSolverPos_recursive fk;
  KDL::Chain unit;  ///< 1 kg at the last frame's origin: a declared payload's share, per kg
  KDL::ChainDynParam unit_dyn_param;
  KDL::JntArray q;
  KDL::JntArray dq;
  KDL::JntArray torques;
  KDL::JntArray unit_torques;
  KDL::JntSpaceInertiaMatrix mass;
  KDL::JntSpaceInertiaMatrix unit_mass;
  std::vector<double> segment_mass;
  std::vector<KDL::Vector> segment_com;
  KDL::Frame frame;
};

RigidBodyDynamics::RigidBodyDynamics(const RobotModel& model, const DynamicsOptions& options) {
  const int n = model.joint_count();
  if (n < 1 || n > kMaxJoints) {
    throw std::invalid_argument("robot model '" + model.name + "' has " + std::to_string(n) +
                                " joints; supported are 1.." + std::to_string(kMaxJoints));
  }
  impl_ = std::make_unique<Impl>(model, options);
  joint_count_ = n;
}

RigidBodyDynamics::~RigidBodyDynamics() = default;
RigidBodyDynamics::RigidBodyDynamics(RigidBodyDynamics&&) noexcept = default;
RigidBodyDynamics& RigidBodyDynamics::operator=(RigidBodyDynamics&&) noexcept = default;

bool RigidBodyDynamics::mass_matrix(const JointVector& q, JointMatrix& mass) noexcept {
  impl_->load(q, impl_->q);
  if (impl_->dyn_param.JntToMass(impl_->q, impl_->mass) != 0) return false;
  mass = impl_->mass.data;
  if (added_payload_kg_ > 0.0) {
    if (impl_->unit_dyn_param.JntToMass(impl_->q, impl_->unit_mass) != 0) return false;
    mass += added_payload_kg_ * impl_->unit_mass.data;
  }
  return true;
}

bool RigidBodyDynamics::coriolis_torques(const JointVector& q, const JointVector& dq, JointVector& coriolis) noexcept {
  impl_->load(q, impl_->q);
  impl_->load(dq, impl_->dq);
  if (impl_->dyn_param.JntToCoriolis(impl_->q, impl_->dq, impl_->torques) != 0) return false;
  coriolis = impl_->torques.data;
  if (added_payload_kg_ > 0.0) {
    if (impl_->unit_dyn_param.JntToCoriolis(impl_->q, impl_->dq, impl_->unit_torques) != 0) return false;
    coriolis += added_payload_kg_ * impl_->unit_torques.data;
  }
  return true;
}

bool RigidBodyDynamics::gravity_torques(const JointVector& q, JointVector& gravity) noexcept {
  impl_->load(q, impl_->q);
  if (impl_->dyn_param.JntToGravity(impl_->q, impl_->torques) != 0) return false;
  gravity = impl_->torques.data;
  if (added_payload_kg_ > 0.0) {
    if (impl_->unit_dyn_param.JntToGravity(impl_->q, impl_->unit_torques) != 0) return false;
    gravity += added_payload_kg_ * impl_->unit_torques.data;
  }
  return true;
}

bool RigidBodyDynamics::end_effector_position(const JointVector& q, Eigen::Vector3d& position) noexcept {
  impl_->load(q, impl_->q);
  if (impl_->fk.JntToCart(impl_->q, impl_->frame) < 0) return false;
  position = {impl_->frame.p.x(), impl_->frame.p.y(), impl_->frame.p.z()};
  return true;
}

bool RigidBodyDynamics::potential_energy(const JointVector& q, double& energy) noexcept {
  impl_->load(q, impl_->q);
  energy = 0.0;
  const auto segments = static_cast<int>(impl_->segment_mass.size());
  for (int s = 0; s < segments; ++s) {
    // Segment number s + 1 gives the tip frame of segment s, the frame its CoM is given in.
    if (impl_->fk.JntToCart(impl_->q, impl_->frame, s + 1) < 0) return false;
    const KDL::Vector com = impl_->frame * impl_->segment_com[static_cast<std::size_t>(s)];
    energy -= impl_->segment_mass[static_cast<std::size_t>(s)] * KDL::dot(impl_->gravity, com);
  }
  if (added_payload_kg_ > 0.0) {
    if (impl_->fk.JntToCart(impl_->q, impl_->frame) < 0) return false;
    energy -= added_payload_kg_ * KDL::dot(impl_->gravity, impl_->frame.p);
  }
  return true;
}

}  // namespace qarm::controller
