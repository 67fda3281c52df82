#include "qarm/controller/joint_controller.hpp"

namespace qarm::controller {

std::string_view to_string(FaultReason reason) noexcept {
  switch (reason) {
    case FaultReason::None: return "none";
    case FaultReason::NonFiniteState: return "non_finite_state";
    case FaultReason::NonFiniteReference: return "non_finite_reference";
    case FaultReason::PositionBarrier: return "position_barrier";
    case FaultReason::VelocityBarrier: return "velocity_barrier";
    case FaultReason::SingularPrediction: return "singular_prediction";
    case FaultReason::DynamicsFailure: return "dynamics_failure";
    case FaultReason::NonFiniteCommand: return "non_finite_command";
  }
  return "unknown";
}

}  // namespace qarm::controller
