#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon::telemetry {

void TelemetrySample::resize(int n) {
  for (JointVector* v :
       {&xd, &q, &e, &bound, &dq, &dq_bound, &tau, &dhat, &d, &heat, &external, &contact, &q_true, &dq_true}) {
    v->setZero(n);
  }
}

void TelemetrySample::prepare(const controller::PerformanceSpec& performance) {
  resize(static_cast<int>(performance.joints.size()));
  for (std::size_t i = 0; i < performance.joints.size(); ++i) {
    dq_bound[static_cast<Eigen::Index>(i)] = performance.joints[i].velocity_bound_rad_s;
  }
}

void TelemetrySample::record(double t, const controller::ReferenceSample& reference,
                             const controller::JointState& state, const controller::JointVector& torque,
                             const controller::PerformanceSpec& performance) noexcept {
  t_s = t;
  xd = reference.position;
  q = state.position;
  e = reference.position - state.position;
  dq = state.velocity;
  tau = torque;
  for (int i = 0; i < static_cast<int>(bound.size()); ++i) bound[i] = performance.error_bound(i, t);
}

}  // namespace qarm::daemon::telemetry
