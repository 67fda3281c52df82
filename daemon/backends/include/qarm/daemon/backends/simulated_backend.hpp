#pragma once
// The simulated plant as qarmd's hardware: each read first moves the plant on to the loop
// clock's time in whole control periods, with the torque held since the last write. On the
// virtual clock that is one period a cycle, exactly as qarm-sim steps it.

#include <cstdint>

#include "qarm/config/scenario.hpp"
#include "qarm/daemon/loop/ground_truth.hpp"
#include "qarm/daemon/loop/loop_clock.hpp"
#include "qarm/hal/joint_hardware.hpp"
#include "qarm/sim_backend/simulated_hardware.hpp"

namespace qarm::daemon::backends {

class SimulatedBackend final : public hal::JointHardware, public loop::GroundTruth {
 public:
  /// The plant of `scenario` (its options, initial state, control period); `clock` must outlive it.
  SimulatedBackend(const config::Scenario& scenario, loop::LoopClock& clock);

  [[nodiscard]] int joint_count() const noexcept override { return hardware_.joint_count(); }
  /// The first read fixes the plant's time origin; later reads integrate up to now in whole
  /// periods, at least one for a read later than the last (while the torque is off the arm
  /// rests, see SimulatedPlant::rest). Real-time safe.
  hal::HalStatus read(controller::JointState& state) noexcept override;
  hal::HalStatus write(const controller::JointVector& torque) noexcept override;
  hal::HalStatus enable() noexcept override { return hardware_.enable(); }
  hal::HalStatus disable() noexcept override { return hardware_.disable(); }
  [[nodiscard]] bool enabled() const noexcept override { return hardware_.enabled(); }

  void fill(telemetry::TelemetrySample& sample) noexcept override;

  [[nodiscard]] sim::SimulatedPlant& plant() noexcept { return plant_; }
  /// Control periods the plant has been integrated over.
  [[nodiscard]] std::int64_t periods() const noexcept { return periods_; }

 private:
  sim::SimulatedPlant plant_;
  sim::SimulatedJointHardware hardware_;
  loop::LoopClock& clock_;
  double period_s_;
  std::int64_t period_ns_;
  std::int64_t origin_ns_ = 0;
  std::int64_t last_read_ns_ = 0;
  std::int64_t periods_ = 0;
  bool started_ = false;
  bool integration_failed_ = false;
};

}  // namespace qarm::daemon::backends
