#include "qarm/daemon/loop/start_planner.hpp"

#include "findings.hpp"

namespace qarm::daemon::loop {

telemetry::Finding StartPlanner::plan(const Trajectory& trajectory, const controller::JointVector& position,
                                      controller::ReferenceSample& reference,
                                      controller::PerformanceSpec& run) noexcept {
  const controller::PerformanceSpec& configured = settings_.law.performance;
  controller::evaluate_trajectory(trajectory, 0.0, reference);
  telemetry::Finding refused = telemetry::Finding::pass();
  if (!controller::measure_start(nominal_, settings_.law, settings_.robot, trajectory, position, reference,
                                 joints_.data())) {
    refused = telemetry::Finding::of(telemetry::Reason::DynamicsFailure);
  } else {
    const controller::StartPlan plan =
        controller::plan_envelope_start(configured, joints_.data(), static_cast<int>(position.size()), run);
    if (!plan.accepted())
      refused = telemetry::Finding::of(reason_of(plan.verdict), plan.joint, plan.error, plan.needed);
  }
  if (!refused.ok()) run.take_envelope_start(configured);
  return refused;
}

}  // namespace qarm::daemon::loop
