#include "qarm/daemon/loop/motor_heat.hpp"

#include <algorithm>
#include <cmath>

namespace qarm::daemon::loop {
namespace {

/// A warning is given again only after the motor has cooled this far below its level.
constexpr double kWarningRearm = 0.05;

}  // namespace

MotorHeat::MotorHeat(const HeatSettings& settings, const controller::RobotModel& robot, double period_s)
    : settings_(settings), n_(robot.joint_count()) {
  for (controller::JointVector* v :
       {&theta_, &current_continuous_a_, &torque_per_current_, &heat_rate_, &cool_rate_, &scratch_, &warned_}) {
    v->setZero(n_);
  }
  for (int i = 0; i < n_; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const controller::JointActuator& a = robot.actuators[k];
    torque_per_current_[i] = a.torque_per_current_nm_per_a;
    current_continuous_a_[i] = robot.limits[k].torque_continuous_nm / a.torque_per_current_nm_per_a;
    // The exact discretisation of the first-order model over one period.
    heat_rate_[i] = 1.0 - std::exp(-period_s / a.thermal_time_constant_s);
    cool_rate_[i] = 1.0 - std::exp(-period_s / a.cooling_time_constant_s);
  }
  start(nullptr);
}

void MotorHeat::start(const hal::ActuatorReadings* measured) noexcept {
  const double span = settings_.limit_c - settings_.ambient_c;
  for (int i = 0; i < n_; ++i) {
    double theta = settings_.initial;
    if (measured != nullptr && i < measured->temperature_c.size() && std::isfinite(measured->temperature_c[i]) &&
        span > 0.0) {
      theta = std::max(theta, (measured->temperature_c[i] - settings_.ambient_c) / span);
    }
    theta_[i] = theta;
    warned_[i] = theta >= settings_.warning ? 1.0 : 0.0;
  }
}

MotorHeat::Crossing MotorHeat::step(const controller::JointVector& current_a) noexcept {
  Crossing found;
  for (int i = 0; i < n_; ++i) {
    const double before = theta_[i];
    const double ratio = std::isfinite(current_a[i]) ? current_a[i] / current_continuous_a_[i] : 0.0;
    const double drive = ratio * ratio;
    theta_[i] += (drive > before ? heat_rate_[i] : cool_rate_[i]) * (drive - before);
    const double now = theta_[i];
    const auto crossed = [&](double level) { return before < level && now >= level; };
    Crossing here;
    if (crossed(settings_.fault)) {
      here = {Level::Fault, i, now, settings_.fault};
    } else if (crossed(1.0)) {
      here = {Level::Limit, i, now, 1.0};
    } else if (warned_[i] == 0.0 && now >= settings_.warning) {
      warned_[i] = 1.0;
      here = {Level::Warning, i, now, settings_.warning};
    }
    if (now < settings_.warning - kWarningRearm) warned_[i] = 0.0;
    if (here.level > found.level) found = here;
  }
  return found;
}

MotorHeat::Crossing MotorHeat::step_torque(const controller::JointVector& torque_nm) noexcept {
  for (int i = 0; i < n_; ++i) scratch_[i] = torque_nm[i] / torque_per_current_[i];
  return step(scratch_);
}

double MotorHeat::temperature_c(int joint) const noexcept {
  return settings_.ambient_c + theta_[joint] * (settings_.limit_c - settings_.ambient_c);
}

int MotorHeat::hottest() const noexcept {
  int hottest = -1;
  for (int i = 0; i < n_; ++i) {
    if (hottest < 0 || theta_[i] > theta_[hottest]) hottest = i;
  }
  return hottest;
}

}  // namespace qarm::daemon::loop
