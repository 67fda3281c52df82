#include "qarm/daemon/backends/hardware_check.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <ctime>

namespace qarm::daemon::backends {
namespace {

void sleep_s(double s) {
  timespec t{static_cast<time_t>(s), static_cast<long>((s - std::floor(s)) * 1e9)};
  while (clock_nanosleep(CLOCK_MONOTONIC, 0, &t, &t) != 0) {
  }
}

__attribute__((format(printf, 1, 2))) std::string format(const char* fmt, ...) {
  char line[256];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(line, sizeof line, fmt, args);
  va_end(args);
  return line;
}

}  // namespace

HardwareCheck check_hardware(hal::JointHardware& hardware, const std::string& name, const config::DaemonConfig& config,
                             int reads, double interval_s) {
  HardwareCheck check;
  const auto& robot = config.scenario.robot;
  const int n = robot.joint_count();
  check.report = "device: " + name + "\n";
  if (const std::string who = hardware.identity(); !who.empty()) check.report += "identity: " + who + "\n";
  if (hardware.joint_count() != n) {
    check.report += format("the device has %d joints, the robot file %d\n", hardware.joint_count(), n);
    return check;
  }
  controller::JointState state;
  state.set_zero(n);
  hal::ActuatorReadings actuators;
  bool have_actuators = false;
  for (int r = 0; r < reads; ++r) {
    if (r > 0) sleep_s(interval_s);
    const hal::HalStatus status = hardware.read(state);
    if (status != hal::HalStatus::Ok) {
      const std::string said = hardware.describe_last_error();
      check.report += format("read %d of %d failed: %s", r + 1, reads, std::string(hal::to_string(status)).c_str()) +
                      (said.empty() ? "" : " (" + said + ")") + "\n";
      return check;
    }
    have_actuators = hardware.read_actuators(actuators);
  }
  check.device_ok = true;
  check.readings_ok = true;
  check.report += format("%d reads, the torque never enabled; the last one:\n", reads);
  check.report += "joint          position_rad  speed_rad_s   current_A  temperature_C  limits\n";
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const auto& lim = robot.limits[k];
    const double q = state.position[i];
    const double dq = state.velocity[i];
    std::string verdict = "ok";
    if (!std::isfinite(q) || !std::isfinite(dq)) {
      verdict = "not finite";
    } else if (q < lim.position_min_rad || q > lim.position_max_rad) {
      verdict = format("outside [%.4f, %.4f] rad", lim.position_min_rad, lim.position_max_rad);
    } else if (std::abs(dq) > lim.velocity_max_rad_s) {
      verdict = format("faster than the rated %.4f rad/s", lim.velocity_max_rad_s);
    }
    std::string current = "           -";
    std::string temperature = "              -";
    if (have_actuators) {
      const double i_a = actuators.current_a[i];
      const double t_c = actuators.temperature_c[i];
      current = format("%12.3f", i_a);
      temperature = format("%15.1f", t_c);
      const double rating = robot.current_instantaneous_a(i);
      if (verdict == "ok" && !(t_c <= config.safety.motor_temperature_max_c)) {
        verdict = format("hotter than %.1f C", config.safety.motor_temperature_max_c);
      } else if (verdict == "ok" && !(std::abs(i_a) <= rating)) {
        verdict = format("current above the instantaneous rating %.2f A", rating);
      }
    }
    if (verdict != "ok") check.readings_ok = false;
    check.report.append(format("Q%-11d %14.4f %12.4f", i + 1, q, dq))
        .append(current)
        .append(temperature)
        .append("  ")
        .append(verdict)
        .append("\n");
  }
  if (!have_actuators) check.report += "(this device reports no currents or temperatures)\n";
  check.report += check.readings_ok ? "every reading is inside the robot file's limits\n"
                                    : "a reading is outside the robot file's limits (above)\n";
  return check;
}

}  // namespace qarm::daemon::backends
