#pragma once
// A reload's blend (docs/commands.md, "Hot reload"): over its duration both the law a reload
// replaced and the new one step every cycle on the same state and reference, and the torque
// written moves linearly from the old law's to the new one's; then the old law goes back to be
// freed off the loop. Everything here is real-time safe.

#include <memory>

#include "qarm/controller/joint_controller.hpp"
#include "qarm/controller/types.hpp"
#include "qarm/daemon/loop/command_channel.hpp"

namespace qarm::daemon::loop {

class LawBlend {
 public:
  /// `retire_to` (may be null: the law is then freed here, as no loop without a channel
  /// reloads) takes the old law back at the end.
  LawBlend(int joint_count, CommandChannel* retire_to) noexcept;

  /// From run time `t_s` on, over `duration_s`, from `old_law` to the law in use.
  void begin(std::unique_ptr<controller::JointController> old_law, double t_s, double duration_s) noexcept;
  [[nodiscard]] bool active() const noexcept { return old_ != nullptr; }
  /// `law` steps at `t_s` into `torque`; while blending, the old law steps too and `torque` is
  /// the blend of the two, the weight a period ahead (`period_s`), so the first blended cycle
  /// already moves. The blend ends at its weight 1, or on either law's fault. `law`'s result.
  controller::StepResult step(controller::JointController& law, double t_s, double period_s,
                              const controller::JointState& state, const controller::ReferenceSample& reference,
                              controller::JointVector& torque) noexcept;
  /// Ends it at once (a fault): the old law goes back.
  void end() noexcept;

 private:
  CommandChannel* retire_to_;
  std::unique_ptr<controller::JointController> old_;
  double start_s_ = 0.0;
  double duration_s_ = 0.0;
  controller::JointVector old_torque_;
};

}  // namespace qarm::daemon::loop
