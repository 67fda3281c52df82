#pragma once
// The loop's translation of what the law and the hardware report into the one vocabulary of
// reasons (qarm/daemon/telemetry/reason.hpp); real-time safe.

#include "qarm/controller/envelope_start.hpp"
#include "qarm/controller/joint_controller.hpp"
#include "qarm/daemon/telemetry/reason.hpp"
#include "qarm/hal/joint_hardware.hpp"

namespace qarm::daemon::loop {

constexpr telemetry::Reason reason_of(hal::HalStatus status) noexcept {
  switch (status) {
    case hal::HalStatus::Ok: return telemetry::Reason::None;
    case hal::HalStatus::Timeout: return telemetry::Reason::HalTimeout;
    case hal::HalStatus::Disconnected: return telemetry::Reason::HalDisconnected;
    case hal::HalStatus::DeviceFault: return telemetry::Reason::HalDeviceFault;
    case hal::HalStatus::BadFrame: return telemetry::Reason::HalBadFrame;
  }
  return telemetry::Reason::HalDeviceFault;
}

constexpr telemetry::Reason reason_of(controller::FaultReason reason) noexcept {
  switch (reason) {
    case controller::FaultReason::None: return telemetry::Reason::None;
    case controller::FaultReason::NonFiniteState: return telemetry::Reason::NonFiniteState;
    case controller::FaultReason::NonFiniteReference: return telemetry::Reason::NonFiniteReference;
    case controller::FaultReason::PositionBarrier: return telemetry::Reason::PositionBarrier;
    case controller::FaultReason::VelocityBarrier: return telemetry::Reason::VelocityBarrier;
    case controller::FaultReason::SingularPrediction: return telemetry::Reason::SingularPrediction;
    case controller::FaultReason::DynamicsFailure: return telemetry::Reason::DynamicsFailure;
    case controller::FaultReason::NonFiniteCommand: return telemetry::Reason::NonFiniteCommand;
  }
  return telemetry::Reason::DynamicsFailure;
}

constexpr telemetry::Reason reason_of(controller::StartVerdict verdict) noexcept {
  switch (verdict) {
    case controller::StartVerdict::Accepted: return telemetry::Reason::None;
    case controller::StartVerdict::NeedsWiderEnvelope: return telemetry::Reason::StartNeedsWiderEnvelope;
    case controller::StartVerdict::NeedsLongerPresetTime: return telemetry::Reason::StartNeedsLongerPresetTime;
    case controller::StartVerdict::NoVelocityRoom: return telemetry::Reason::StartNoVelocityRoom;
    case controller::StartVerdict::NoAccelerationRoom: return telemetry::Reason::StartNoAccelerationRoom;
    case controller::StartVerdict::OutsideEnvelope: return telemetry::Reason::StartOutsideEnvelope;
  }
  return telemetry::Reason::StartOutsideEnvelope;
}

/// A failed hardware call as a finding (None when it succeeded).
constexpr telemetry::Finding finding_of(hal::HalStatus status) noexcept {
  return telemetry::Finding::of(reason_of(status));
}

/// A law's step as a finding (None when it succeeded).
constexpr telemetry::Finding finding_of(const controller::StepResult& result) noexcept {
  return telemetry::Finding::of(reason_of(result.reason), result.joint);
}

}  // namespace qarm::daemon::loop
