#pragma once
// The faults the fake plays, from QARM_FAKE_HIL_FAULTS or fake_hil_inject: comma-separated items,
// times in plant seconds (a number, or `now`):
//   error:<code>@<t>[+<dur>]  every read and write returns -code from t for dur (no dur: the one
//                             next call at or after t)
//   timeout@<t>[+<dur>]       the same with -14, QERR_TIMED_OUT
//   unplug@<t>                every call returns -670 QERR_NO_SUCH_DEVICE from t, hil_open -108
//   replug@<t>                ... until t
//   stale@<t>+<dur>           reads succeed but repeat the last sample taken before t
//   overtemp:<joint>@<t>      joint 0..3's temperature reads 55 C from t
//   nan:<joint>@<t>[+<dur>]   joint 0..3's position reads NaN from t (no dur: from then on)
// Storage is fixed: the queries neither allocate nor throw.

#include <array>
#include <cstddef>
#include <string_view>

#include "qarm/hal/hil_api.hpp"

namespace qarm::fake_hil {

enum class FaultKind { Error, Unplug, Replug, Stale, Overtemp, NotANumber };

struct Fault {
  FaultKind kind = FaultKind::Error;
  hal::hil::t_error code = 0;  ///< Error: what the call returns (negative)
  int joint = 0;               ///< Overtemp, NotANumber
  double start_s = 0.0;
  double duration_s = 0.0;  ///< Error without a duration: 0, one call
  bool spent = false;       ///< a one-call error already returned
};

class FaultSchedule {
 public:
  static constexpr std::size_t kCapacity = 64;

  /// Adds every item of `spec` (`now` read as `now_s`), or none: throws std::runtime_error
  /// naming the item and the rule. Not real-time safe.
  void add(std::string_view spec, double now_s);
  void clear() noexcept { count_ = 0; }

  /// The error a read or write at `now_s` returns, 0 if none; spends a one-call error. Real-time safe.
  hal::hil::t_error link_error(double now_s) noexcept;
  /// Whether the board is unplugged at `now_s`: the latest unplug or replug due says. Real-time safe.
  [[nodiscard]] bool unplugged(double now_s) const noexcept;
  /// Whether reads at `now_s` repeat the held sample. Real-time safe.
  [[nodiscard]] bool stale(double now_s) const noexcept;
  /// Whether `joint`'s temperature reads kOvertemperatureC at `now_s`. Real-time safe.
  [[nodiscard]] bool overtemperature(int joint, double now_s) const noexcept;
  /// Whether `joint`'s position reads NaN at `now_s`. Real-time safe.
  [[nodiscard]] bool not_a_number(int joint, double now_s) const noexcept;

  static constexpr double kOvertemperatureC = 55.0;

 private:
  std::array<Fault, kCapacity> faults_{};
  std::size_t count_ = 0;
};

}  // namespace qarm::fake_hil
