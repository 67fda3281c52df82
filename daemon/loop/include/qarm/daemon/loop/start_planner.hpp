#pragma once
// Each run's envelope start, planned from the state just read (docs/control.md, "Any start"):
// the initial error and the room the velocity bound and the continuous torque leave each joint
// are measured on the nominal model, and the start gets the h_u and T_p that carry it, or is
// refused before any torque with the joint and what it would need. Real-time safe.

#include <array>

#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/envelope_start.hpp"
#include "qarm/daemon/loop/loop_settings.hpp"
#include "qarm/daemon/telemetry/reason.hpp"

namespace qarm::daemon::loop {

class StartPlanner {
 public:
  /// `settings` and `nominal` must outlive the planner.
  StartPlanner(const LoopSettings& settings, controller::RigidBodyDynamics& nominal) noexcept
      : settings_(settings), nominal_(nominal) {}

  /// A start of `trajectory` with the arm at `position`: `reference` gets the trajectory at
  /// t = 0; accepted, `run` is the configured envelope with this run's h_u and T_p and the
  /// finding passes; refused, `run` is the configured envelope and the finding says why.
  telemetry::Finding plan(const Trajectory& trajectory, const controller::JointVector& position,
                          controller::ReferenceSample& reference, controller::PerformanceSpec& run) noexcept;

 private:
  const LoopSettings& settings_;
  controller::RigidBodyDynamics& nominal_;
  std::array<controller::StartJoint, controller::kMaxJoints> joints_{};
};

}  // namespace qarm::daemon::loop
