#include "qarm/daemon/loop/law_blend.hpp"

#include <algorithm>

namespace qarm::daemon::loop {

LawBlend::LawBlend(int joint_count, CommandChannel* retire_to) noexcept : retire_to_(retire_to) {
  old_torque_.setZero(joint_count);
}

void LawBlend::begin(std::unique_ptr<controller::JointController> old_law, double t_s, double duration_s) noexcept {
  end();
  old_ = std::move(old_law);
  start_s_ = t_s;
  duration_s_ = duration_s;
}

controller::StepResult LawBlend::step(controller::JointController& law, double t_s, double period_s,
                                      const controller::JointState& state, const controller::ReferenceSample& reference,
                                      controller::JointVector& torque) noexcept {
  const controller::StepResult result = law.step(t_s, state, reference, torque);
  if (!old_) return result;
  const controller::StepResult old_result = old_->step(t_s, state, reference, old_torque_);
  const double w = std::clamp((t_s - start_s_ + period_s) / duration_s_, 0.0, 1.0);
  if (result.is_ok() && old_result.is_ok() && w < 1.0) {
    torque = w * torque + (1.0 - w) * old_torque_;
    law.torque_applied(torque);
    old_->torque_applied(torque);
  }
  if (!result.is_ok() || !old_result.is_ok() || w >= 1.0) end();
  return result;
}

void LawBlend::end() noexcept {
  retire_through(retire_to_, std::move(old_));
  old_.reset();
}

}  // namespace qarm::daemon::loop
