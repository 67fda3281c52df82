#include "fault_schedule.hpp"

#include <stdexcept>
#include <string>
#include <vector>

#include "fake_hil_control.hpp"
#include "text.hpp"

namespace qarm::fake_hil {
namespace {

// Plant time is a sum of periods: a fault "at 0.1" is due at the read whose time rounds to it.
constexpr double kTimeTolerance = 1e-9;

bool due(double start_s, double now_s) { return now_s >= start_s - kTimeTolerance; }
bool within(const Fault& f, double now_s) {
  return due(f.start_s, now_s) && now_s < f.start_s + f.duration_s - kTimeTolerance;
}

[[noreturn]] void refuse(std::string_view item, const std::string& rule) {
  throw std::runtime_error("fault '" + std::string(item) + "': " + rule);
}

double time_of(std::string_view item, std::string_view text, double now_s) {
  double t = 0.0;
  if (text == "now") return now_s;
  if (!parse_number(text, t) || t < 0.0)
    refuse(item, "the time '" + std::string(text) + "' is not `now` or seconds >= 0");
  return t;
}

/// One item: kind[:argument]@time[+duration].
Fault parse_item(std::string_view item, double now_s) {
  const auto at = item.find('@');
  if (at == std::string_view::npos)
    refuse(item, "needs @<time> (error:<code>, timeout, unplug, replug, stale, overtemp:<joint>, nan:<joint>)");
  const std::string_view head = trim(item.substr(0, at));
  const std::string_view when = trim(item.substr(at + 1));
  const auto colon = head.find(':');
  const std::string_view kind = trim(head.substr(0, colon));
  const bool has_argument = colon != std::string_view::npos;
  const std::string_view argument = has_argument ? trim(head.substr(colon + 1)) : std::string_view{};
  const auto plus = when.find('+');
  const bool has_duration = plus != std::string_view::npos;
  Fault f;
  f.start_s = time_of(item, trim(when.substr(0, plus)), now_s);
  if (has_duration) {
    const std::string_view text = trim(when.substr(plus + 1));
    if (!parse_number(text, f.duration_s) || f.duration_s <= 0.0) {
      refuse(item, "the duration '" + std::string(text) + "' is not seconds > 0");
    }
  }
  const bool wants_argument = kind == "error" || kind == "overtemp" || kind == "nan";
  if (has_argument != wants_argument) {
    refuse(item, wants_argument ? "needs :<" + std::string(kind == "error" ? "code" : "joint") + ">"
                                : "takes no ':' argument");
  }
  long number = 0;
  if (wants_argument && !parse_integer(argument, number)) refuse(item, quoted(argument) + " is not an integer");
  if (kind == "error" || kind == "timeout") {
    f.kind = FaultKind::Error;
    if (kind == "error" && (number <= 0 || number > 100000)) refuse(item, "the code must be a positive error number");
    f.code = kind == "error" ? -static_cast<hal::hil::t_error>(number) : -hal::hil::kErrorTimedOut;
  } else if (kind == "unplug" || kind == "replug" || kind == "overtemp") {
    if (has_duration) refuse(item, "takes no +<duration>");
    f.kind = kind == "unplug" ? FaultKind::Unplug : kind == "replug" ? FaultKind::Replug : FaultKind::Overtemp;
    if (kind == "overtemp" && (number < 0 || number >= kJoints)) refuse(item, "the joint must be 0 to 3");
    f.joint = static_cast<int>(number);
  } else if (kind == "nan") {
    if (number < 0 || number >= kJoints) refuse(item, "the joint must be 0 to 3");
    f.kind = FaultKind::NotANumber;
    f.joint = static_cast<int>(number);
  } else if (kind == "stale") {
    if (!has_duration) refuse(item, "needs +<duration>");
    f.kind = FaultKind::Stale;
  } else {
    refuse(item, quoted(kind) + " is not error, timeout, unplug, replug, stale, overtemp or nan");
  }
  return f;
}

}  // namespace

void FaultSchedule::add(std::string_view spec, double now_s) {
  if (trim(spec).empty()) return;
  std::vector<Fault> parsed;
  for (const std::string_view item : split(spec, ',')) {
    if (item.empty()) throw std::runtime_error("fault specification '" + std::string(spec) + "' has an empty item");
    parsed.push_back(parse_item(item, now_s));
  }
  if (count_ + parsed.size() > kCapacity) {
    throw std::runtime_error("more than " + std::to_string(kCapacity) + " faults scheduled");
  }
  for (const Fault& f : parsed) faults_[count_++] = f;
}

hal::hil::t_error FaultSchedule::link_error(double now_s) noexcept {
  for (std::size_t k = 0; k < count_; ++k) {
    Fault& f = faults_[k];
    if (f.kind != FaultKind::Error) continue;
    if (f.duration_s > 0.0) {
      if (within(f, now_s)) return f.code;
    } else if (!f.spent && due(f.start_s, now_s)) {
      f.spent = true;
      return f.code;
    }
  }
  return 0;
}

bool FaultSchedule::unplugged(double now_s) const noexcept {
  const Fault* latest = nullptr;
  for (std::size_t k = 0; k < count_; ++k) {
    const Fault& f = faults_[k];
    if ((f.kind == FaultKind::Unplug || f.kind == FaultKind::Replug) && due(f.start_s, now_s) &&
        (latest == nullptr || f.start_s >= latest->start_s)) {
      latest = &f;
    }
  }
  return latest != nullptr && latest->kind == FaultKind::Unplug;
}

bool FaultSchedule::stale(double now_s) const noexcept {
  for (std::size_t k = 0; k < count_; ++k) {
    if (faults_[k].kind == FaultKind::Stale && within(faults_[k], now_s)) return true;
  }
  return false;
}

bool FaultSchedule::overtemperature(int joint, double now_s) const noexcept {
  for (std::size_t k = 0; k < count_; ++k) {
    const Fault& f = faults_[k];
    if (f.kind == FaultKind::Overtemp && f.joint == joint && due(f.start_s, now_s)) return true;
  }
  return false;
}

bool FaultSchedule::not_a_number(int joint, double now_s) const noexcept {
  for (std::size_t k = 0; k < count_; ++k) {
    const Fault& f = faults_[k];
    if (f.kind != FaultKind::NotANumber || f.joint != joint) continue;
    if (f.duration_s > 0.0 ? within(f, now_s) : due(f.start_s, now_s)) return true;
  }
  return false;
}

}  // namespace qarm::fake_hil
