#pragma once
// The loop's translation of what the law and the hardware report into the one vocabulary of
// reasons (qarm/daemon/telemetry/reason.hpp); real-time safe.

#include "qarm/controller/envelope_start.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/daemon/telemetry/reason.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace qarm::daemon {

constexpr Reason reason_of(hal::HalStatus status) noexcept {
  switch (status) {
    case hal::HalStatus::Ok: return Reason::None;
    case hal::HalStatus::Timeout: return Reason::HalTimeout;
    case hal::HalStatus::Disconnected: return Reason::HalDisconnected;
    case hal::HalStatus::DeviceFault: return Reason::HalDeviceFault;
    case hal::HalStatus::BadFrame: return Reason::HalBadFrame;
  }
  return Reason::HalDeviceFault;
}

constexpr Reason reason_of(controller::FaultReason reason) noexcept {
  switch (reason) {
    case controller::FaultReason::None: return Reason::None;
    case controller::FaultReason::NonFiniteState: return Reason::NonFiniteState;
    case controller::FaultReason::NonFiniteReference: return Reason::NonFiniteReference;
    case controller::FaultReason::PositionBarrier: return Reason::PositionBarrier;
    case controller::FaultReason::VelocityBarrier: return Reason::VelocityBarrier;
    case controller::FaultReason::SingularPrediction: return Reason::SingularPrediction;
    case controller::FaultReason::DynamicsFailure: return Reason::DynamicsFailure;
    case controller::FaultReason::NonFiniteCommand: return Reason::NonFiniteCommand;
  }
  return Reason::DynamicsFailure;
}

constexpr Reason reason_of(controller::StartVerdict verdict) noexcept {
  switch (verdict) {
    case controller::StartVerdict::Accepted: return Reason::None;
    case controller::StartVerdict::NeedsWiderEnvelope: return Reason::StartNeedsWiderEnvelope;
    case controller::StartVerdict::NeedsLongerPresetTime: return Reason::StartNeedsLongerPresetTime;
    case controller::StartVerdict::NoVelocityRoom: return Reason::StartNoVelocityRoom;
    case controller::StartVerdict::NoAccelerationRoom: return Reason::StartNoAccelerationRoom;
    case controller::StartVerdict::OutsideEnvelope: return Reason::StartOutsideEnvelope;
  }
  return Reason::StartOutsideEnvelope;
}

/// A failed hardware call as a finding (None when it succeeded).
constexpr Finding finding_of(hal::HalStatus status) noexcept { return Finding::of(reason_of(status)); }

/// A law's step as a finding (None when it succeeded).
constexpr Finding finding_of(const controller::StepResult& result) noexcept {
  return Finding::of(reason_of(result.reason), result.joint);
}

}  // namespace qarm::daemon
