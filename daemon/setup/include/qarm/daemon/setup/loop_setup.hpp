#pragma once
// From a validated configuration to what the loop takes: its settings, the nominal model the
// law runs on, and the first law. config/ stays below daemon/ (the dependencies point one way),
// so this is the one place that reads config's structs and fills the loop's: the loop never
// sees the YAML schema. Not real-time: set-up only.

#include <memory>

#include "qarm/config/daemon_config.hpp"
#include "qarm/config/gains_loader.hpp"
#include "qarm/controller/dynamics.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/daemon/loop/control_loop.hpp"
#include "qarm/daemon/loop/loop_settings.hpp"

namespace qarm::daemon::setup {

/// The loop's settings for `config`: its period, mode, duration, telemetry decimation, overrun
/// policy, the supervisor's limits, the stream's limits (the goal ranges, the move speeds, the
/// acceleration limit, the timeout), the robot, the law's parameters, the trajectory and the
/// velocity estimator.
loop::LoopSettings loop_settings(const config::DaemonConfig& config);

/// The law `law` names, run at the loop's period, on `nominal` (which must outlive it): the first
/// one and every reload's. Throws std::invalid_argument.
std::unique_ptr<controller::JointController> make_law(config::ControllerConfig law, const loop::LoopSettings& settings,
                                                      controller::RigidBodyDynamics& nominal);

/// What a loop is built from: its settings, the nominal model (owned by the loop; every law of
/// the run is built on it) and the first law.
struct LoopParts {
  loop::LoopSettings settings;
  std::unique_ptr<controller::RigidBodyDynamics> nominal;
  std::unique_ptr<controller::JointController> law;
};

/// The parts for `config`; throws std::invalid_argument on a model the dynamics refuse.
LoopParts loop_parts(const config::DaemonConfig& config);

/// A loop built from loop_parts(config), on the rest of ControlLoop's arguments.
std::unique_ptr<loop::ControlLoop> make_loop(const config::DaemonConfig& config, hal::JointHardware& hardware,
                                             loop::LoopClock& clock, loop::TelemetrySink& telemetry,
                                             loop::GroundTruth* truth, loop::CommandChannel* commands = nullptr,
                                             loop::LoopOptions options = {});

}  // namespace qarm::daemon::setup
