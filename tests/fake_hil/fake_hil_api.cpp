// The C functions libqarm_fake_hil.so exports: the HIL SDK's that qarm/hal/hil_api.hpp declares,
// with exactly its types, and the fake_hil_* control functions of fake_hil_control.hpp. Only
// these have default visibility (the rest is hidden, and fake_hil.map exports nothing else), so
// the qarm libraries linked in here never interpose on a process's own copies. One mutex
// serialises every call: a test's thread may call the control functions while another reads.

#include <mutex>
#include <new>
#include <type_traits>

#include "error_messages.hpp"
#include "fake_board.hpp"
#include "fake_hil_control.hpp"

namespace {

using qarm::fake_hil::FakeBoard;
using qarm::fake_hil::ReadRequest;

std::mutex board_mutex;
FakeBoard board;

/// The result of `call` on the board under the mutex; an exception escaping it as out of memory
/// (the only one the board lets through is std::bad_alloc).
template <typename Call>
auto guarded(Call&& call) noexcept {
  try {
    const std::lock_guard lock(board_mutex);
    return call(board);
  } catch (...) {
    return decltype(call(board))(-qarm::fake_hil::errors::kOutOfMemory);
  }
}

}  // namespace

using qarm::hal::hil::t_boolean;
using qarm::hal::hil::t_card;
using qarm::hal::hil::t_double;
using qarm::hal::hil::t_error;
using qarm::hal::hil::t_int32;
using qarm::hal::hil::t_uint32;

extern "C" {

[[gnu::visibility("default")]] t_error hil_open(const char* card_type, const char* card_identifier, t_card* card) {
  return guarded([&](FakeBoard& b) { return b.open(card_type, card_identifier, card); });
}

[[gnu::visibility("default")]] t_error hil_close(t_card card) {
  return guarded([&](FakeBoard& b) { return b.close(card); });
}

[[gnu::visibility("default")]] t_error hil_set_card_specific_options(t_card card, const char* options,
                                                                     std::size_t options_size) {
  return guarded([&](FakeBoard& b) { return b.set_card_specific_options(card, options, options_size); });
}

[[gnu::visibility("default")]] t_error hil_read(t_card card, const t_uint32* analog_channels,
                                                t_uint32 num_analog_channels, const t_uint32* encoder_channels,
                                                t_uint32 num_encoder_channels, const t_uint32* digital_channels,
                                                t_uint32 num_digital_channels, const t_uint32* other_channels,
                                                t_uint32 num_other_channels, t_double* analog_buffer,
                                                t_int32* encoder_buffer, t_boolean* digital_buffer,
                                                t_double* other_buffer) {
  const ReadRequest request{card,
                            analog_channels,
                            num_analog_channels,
                            encoder_channels,
                            num_encoder_channels,
                            digital_channels,
                            num_digital_channels,
                            other_channels,
                            num_other_channels,
                            analog_buffer,
                            encoder_buffer,
                            digital_buffer,
                            other_buffer};
  return guarded([&](FakeBoard& b) { return b.read(request); });
}

[[gnu::visibility("default")]] t_error hil_write_other(t_card card, const t_uint32* other_channels,
                                                       t_uint32 num_other_channels, const t_double* other_buffer) {
  return guarded([&](FakeBoard& b) { return b.write_other(card, other_channels, num_other_channels, other_buffer); });
}

[[gnu::visibility("default")]] t_error msg_get_error_message(const char* /*locale*/, t_error error_code, char* buffer,
                                                             std::size_t buffer_size) {
  return guarded([&](FakeBoard& b) { return b.error_message(error_code, buffer, buffer_size); });
}

[[gnu::visibility("default")]] int fake_hil_inject(const char* spec) {
  return guarded([&](FakeBoard& b) { return b.inject(spec); });
}

[[gnu::visibility("default")]] double fake_hil_time_s() {
  return guarded([](FakeBoard& b) { return b.time_s(); });
}

[[gnu::visibility("default")]] double fake_hil_true_position(int joint) {
  return guarded([&](FakeBoard& b) { return b.true_position(joint); });
}

[[gnu::visibility("default")]] double fake_hil_true_velocity(int joint) {
  return guarded([&](FakeBoard& b) { return b.true_velocity(joint); });
}

[[gnu::visibility("default")]] double fake_hil_current_a(int joint) {
  return guarded([&](FakeBoard& b) { return b.current_a(joint); });
}

[[gnu::visibility("default")]] int fake_hil_mode(int joint) {
  return guarded([&](FakeBoard& b) { return b.mode(joint); });
}

[[gnu::visibility("default")]] long fake_hil_reads() {
  return guarded([](FakeBoard& b) { return b.reads(); });
}

[[gnu::visibility("default")]] long fake_hil_writes() {
  return guarded([](FakeBoard& b) { return b.writes(); });
}

[[gnu::visibility("default")]] void fake_hil_reset() {
  guarded([](FakeBoard& b) {
    b.reset();
    return 0;
  });
}

}  // extern "C"

// The definitions have exactly the types the backend and the tests resolve them as.
namespace hil = qarm::hal::hil;
namespace control = qarm::fake_hil;
static_assert(std::is_same_v<decltype(&hil_open), hil::OpenFn>);
static_assert(std::is_same_v<decltype(&hil_close), hil::CloseFn>);
static_assert(std::is_same_v<decltype(&hil_set_card_specific_options), hil::SetCardSpecificOptionsFn>);
static_assert(std::is_same_v<decltype(&hil_read), hil::ReadFn>);
static_assert(std::is_same_v<decltype(&hil_write_other), hil::WriteOtherFn>);
static_assert(std::is_same_v<decltype(&msg_get_error_message), hil::GetErrorMessageFn>);
static_assert(std::is_same_v<decltype(&fake_hil_inject), control::InjectFn>);
static_assert(std::is_same_v<decltype(&fake_hil_time_s), control::TimeFn>);
static_assert(std::is_same_v<decltype(&fake_hil_true_position), control::JointValueFn>);
static_assert(std::is_same_v<decltype(&fake_hil_true_velocity), control::JointValueFn>);
static_assert(std::is_same_v<decltype(&fake_hil_current_a), control::JointValueFn>);
static_assert(std::is_same_v<decltype(&fake_hil_mode), control::ModeFn>);
static_assert(std::is_same_v<decltype(&fake_hil_reads), control::CountFn>);
static_assert(std::is_same_v<decltype(&fake_hil_writes), control::CountFn>);
static_assert(std::is_same_v<decltype(&fake_hil_reset), control::ResetFn>);
