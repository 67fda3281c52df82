#pragma once
// What only a simulation knows, for telemetry: the plant's true state and lumped uncertainty.
// The loop asks for it each cycle it records; a real arm has none.

#include "qarm/daemon/telemetry/sample.hpp"

namespace qarm::daemon::loop {

class GroundTruth {
 public:
  GroundTruth() = default;
  virtual ~GroundTruth() = default;
  GroundTruth(const GroundTruth&) = delete;
  GroundTruth& operator=(const GroundTruth&) = delete;
  /// Fills has_true_state, q_true, dq_true and d; real-time safe.
  virtual void fill(telemetry::TelemetrySample& sample) noexcept = 0;
};

}  // namespace qarm::daemon::loop
