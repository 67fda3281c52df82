#pragma once
// The qarm_usb board the fake presents, behind the C functions of fake_hil_api.cpp. The simulated
// arm is created by the first hil_open after load or reset(), from the environment as it is then;
// it lives on across hil_close and later opens (which read no environment), so an unplug and a
// replug reconnect to the same arm. Plant time advances one period per hil_read that reaches the
// board, failed ones included (the arm moves on while the link is down), and per hil_open refused
// while unplugged (so a reopening loop reaches a scheduled replug); nothing else moves it.
// Not thread-safe: the C layer serialises the calls.

#include <array>
#include <cstddef>
#include <memory>
#include <string>

#include "fake_settings.hpp"
#include "fault_schedule.hpp"
#include "qarm/hal/hil_api.hpp"
#include "servo_arm.hpp"

namespace qarm::hal::hil {
/// The handle hil_open gives: the fake's definition of the SDK's opaque type.
struct tag_card {
  int slot = 0;
};
}  // namespace qarm::hal::hil

namespace qarm::fake_hil {

using hal::hil::t_boolean;
using hal::hil::t_card;
using hal::hil::t_double;
using hal::hil::t_error;
using hal::hil::t_int32;
using hal::hil::t_uint32;

/// hil_read's arguments.
struct ReadRequest {
  t_card card = nullptr;
  const t_uint32* analog_channels = nullptr;
  t_uint32 analog_count = 0;
  const t_uint32* encoder_channels = nullptr;
  t_uint32 encoder_count = 0;
  const t_uint32* digital_channels = nullptr;
  t_uint32 digital_count = 0;
  const t_uint32* other_channels = nullptr;
  t_uint32 other_count = 0;
  t_double* analog_values = nullptr;
  t_int32* encoder_values = nullptr;
  t_boolean* digital_values = nullptr;
  t_double* other_values = nullptr;
};

class FakeBoard {
 public:
  FakeBoard();
  ~FakeBoard();
  FakeBoard(const FakeBoard&) = delete;
  FakeBoard& operator=(const FakeBoard&) = delete;

  /// hil_open: creates the arm if there is none; 0 or a negative error. Not real-time safe.
  t_error open(const char* card_type, const char* identifier, t_card* card);
  /// hil_close: releases the card (even unplugged, when it returns the unplug's error); every
  /// joint back to position mode holding where it is. Real-time safe.
  t_error close(t_card card) noexcept;
  /// hil_set_card_specific_options: "key=value;..." checked whole, then applied. Not real-time safe.
  t_error set_card_specific_options(t_card card, const char* options, std::size_t size);
  /// hil_read: one period, then the sample taken at the previous read. Real-time safe.
  t_error read(const ReadRequest& request) noexcept;
  /// hil_write_other: the drive held until the next write. Real-time safe.
  t_error write_other(t_card card, const t_uint32* channels, t_uint32 count, const t_double* values) noexcept;
  /// msg_get_error_message: the text of `error`; that of the last refused open, options or
  /// injection if it returned `error`. Real-time safe.
  t_error error_message(t_error error, char* buffer, std::size_t size) const noexcept;

  /// fake_hil_inject. Not real-time safe.
  t_error inject(const char* spec);
  /// fake_hil_reset: no arm, no card, no fault, no count.
  void reset() noexcept;

  [[nodiscard]] double time_s() const noexcept;
  [[nodiscard]] double true_position(int joint) const noexcept;
  [[nodiscard]] double true_velocity(int joint) const noexcept;
  [[nodiscard]] double current_a(int joint) const noexcept;
  [[nodiscard]] int mode(int joint) const noexcept;
  [[nodiscard]] long reads() const noexcept { return reads_; }
  [[nodiscard]] long writes() const noexcept { return writes_; }

 private:
  void create_arm();
  t_error refuse(t_error number, std::string reason);
  t_error apply_options(std::string_view options);
  [[nodiscard]] bool is_open_card(t_card card) const noexcept;
  [[nodiscard]] bool has_joint(int joint) const noexcept { return arm_ != nullptr && joint >= 0 && joint < kJoints; }
  [[nodiscard]] t_error check(const ReadRequest& request) const noexcept;
  void fill(const ReadRequest& request, double now_s) const noexcept;
  bool pass_period() noexcept;

  FakeSettings settings_;
  std::unique_ptr<ServoArm> arm_;
  FaultSchedule faults_;
  ServoSample held_{};                         ///< the sample taken at the previous read
  std::array<hal::hil::tag_card, 2> cards_{};  ///< alternate, so a closed card's handle stays invalid
  int open_slot_ = -1;
  int next_slot_ = 0;
  long ticks_ = 0;  ///< periods of plant time
  long reads_ = 0;
  long writes_ = 0;
  t_error reason_number_ = 0;  ///< of the last refusal with a reason
  std::string reason_;
};

}  // namespace qarm::fake_hil
