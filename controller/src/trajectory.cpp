#include "qarm/controller/trajectory.hpp"

#include <cmath>
#include <numbers>

namespace qarm::controller {

JointTrajectory JointTrajectory::paper_experiment() {
  JointTrajectory t;
  t.kind = TrajectoryKind::PaperExperiment;
  t.amplitude_rad = 0.5;
  t.period_s = 15.0;
  t.offset_rad = -0.25;
  t.slope_rad_s = 0.25 / 30.0;
  return t;
}

void evaluate_trajectory(const std::vector<JointTrajectory>& joints, double t_s, ReferenceSample& out) noexcept {
  const auto n = static_cast<Eigen::Index>(joints.size());
  out.position.resize(n);
  out.velocity.resize(n);
  out.acceleration.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const JointTrajectory& j = joints[static_cast<std::size_t>(i)];
    if (j.kind == TrajectoryKind::Constant) {
      out.position[i] = j.offset_rad;
      out.velocity[i] = 0.0;
      out.acceleration[i] = 0.0;
      continue;
    }
    const double w = 2.0 * std::numbers::pi / j.period_s;
    const double angle = w * t_s + j.phase_rad;
    const double s = std::sin(angle);
    const double c = std::cos(angle);
    out.position[i] = j.offset_rad + j.slope_rad_s * t_s + j.amplitude_rad * s;
    out.velocity[i] = j.slope_rad_s + j.amplitude_rad * w * c;
    out.acceleration[i] = -j.amplitude_rad * w * w * s;
  }
}

double peak_velocity(const JointTrajectory& joint) noexcept {
  if (joint.kind == TrajectoryKind::Constant) return 0.0;
  return std::abs(joint.slope_rad_s) + std::abs(joint.amplitude_rad) * 2.0 * std::numbers::pi / joint.period_s;
}

}  // namespace qarm::controller
