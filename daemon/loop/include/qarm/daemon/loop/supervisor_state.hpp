#pragma once
// The supervisor's states (docs/daemon.md, "Supervisor"), on their own: what every part that
// reports the loop's state needs, without the checks.

#include <cstdint>
#include <string_view>

namespace qarm::daemon::loop {

enum class SupervisorState : std::uint8_t {
  Initialising,  ///< configuration loaded, hardware opened, no torque
  Ready,         ///< state read and checked, torque off
  Running,       ///< the law drives the arm
  Stopping,      ///< the reference slows to rest along its path and is held, the law still on
  Holding,       ///< the reference slowed to rest along its path and held until told otherwise
  Fault,         ///< latched, torque off
  Reflex,        ///< a collision latched: the run abandoned, the arm held compliantly, torque on
};

std::string_view to_string(SupervisorState state) noexcept;

}  // namespace qarm::daemon::loop
