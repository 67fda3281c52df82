#pragma once
// The safety supervisor's checks: the first reading before any torque, every reading before
// the law runs, and every command before it is written. Each check returns a Finding (None:
// passed); the loop acts on it within the same cycle.

#include <algorithm>
#include <cstdint>
#include <string_view>

#include "qarm/controller/ppc_controller.hpp"
#include "qarm/controller/robot_model.hpp"
#include "qarm/controller/types.hpp"
#include "qarm/daemon/loop/loop_settings.hpp"
#include "qarm/daemon/loop/supervisor_state.hpp"
#include "qarm/daemon/telemetry/reason.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace qarm::daemon::loop {

class Supervisor {
 public:
  /// Limits from the robot file, the law's performance specification and the daemon's
  /// safety section; `period_s` is the control period.
  Supervisor(const SafetySettings& safety, const controller::RobotModel& robot,
             const controller::PerformanceSpec& performance, double period_s);

  /// The first reading, before any torque: finite, inside the position limits, below c2
  /// (Theorem 1 needs |x2(0)| < c2). Remembers it for the per-cycle checks. Real-time safe.
  telemetry::Finding check_start(const controller::JointState& state) noexcept;

  /// A reading as the hardware gave it, against the reference at t [s]: finite, no encoder
  /// jump, inside the position limits, below the hard velocity limit, not frozen, inside the
  /// envelope after T_p. Real-time safe.
  /// `envelope` false leaves the envelope out (the reflex follows no reference).
  telemetry::Finding check_reading(double t_s, const controller::JointState& state,
                                   const controller::ReferenceSample& reference, bool envelope = true) noexcept;

  /// Velocities [rad/s] below the hard limit (for an estimated velocity); real-time safe.
  telemetry::Finding check_velocity(const controller::JointState& state) const noexcept;

  /// The law's torque [N m]: finite, then clamped to the instantaneous ratings; asked above them
  /// for longer than the overload allowance, a fault. Real-time safe.
  telemetry::Finding check_command(controller::JointVector& torque) noexcept;

  /// What the motors report (usb, hil): no motor above the temperature limit, no current
  /// above the instantaneous rating (torque_instantaneous / torque_per_current) for longer
  /// than the overload allowance. Real-time safe.
  telemetry::Finding check_actuators(const hal::ActuatorReadings& readings) noexcept;

  [[nodiscard]] double hard_velocity_limit(int joint) const noexcept;

  /// The run's planned envelope start (T_p, h_u) for the envelope check; real-time safe.
  void use_envelope_start(const controller::PerformanceSpec& run) noexcept { performance_.take_envelope_start(run); }

  /// For `qarmctl recover`: a joint outside its position limits by at most `max_outside_rad`
  /// may be out while it comes back. Its outer bound starts safety.overshoot_margin_rad beyond
  /// where it stands and only ever moves inward, with it: every other check stays armed, and
  /// no joint may go further out. A RecoverTooFar finding for a joint further out (nothing
  /// changes then). recovering() says whether any joint was out. Real-time safe.
  telemetry::Finding begin_recovery(const controller::JointState& state, double max_outside_rad) noexcept;
  /// Back to the plain limits; real-time safe.
  void end_recovery() noexcept { recovering_ = false; }
  [[nodiscard]] bool recovering() const noexcept { return recovering_; }

 private:
  SafetySettings safety_;
  controller::PerformanceSpec performance_;
  double period_s_;
  int n_;
  controller::JointVector position_min_, position_max_, velocity_limit_, start_velocity_limit_;
  controller::JointVector torque_instantaneous_;
  controller::JointVector current_instantaneous_a_;
  controller::JointVector previous_position_, frozen_motion_, overload_s_, current_overload_s_;
  bool first_reading_ = true;  ///< the first cycle may return the start-up frame itself
  bool recovering_ = false;
  controller::JointVector recovery_min_, recovery_max_;  ///< the outer bounds while recovering

  [[nodiscard]] double lower(int i) const noexcept {
    return recovering_ ? std::min(position_min_[i], recovery_min_[i]) : position_min_[i];
  }
  [[nodiscard]] double upper(int i) const noexcept {
    return recovering_ ? std::max(position_max_[i], recovery_max_[i]) : position_max_[i];
  }
};

}  // namespace qarm::daemon::loop
