#pragma once
// The part of Quanser's HIL SDK C API that the `hil` backend calls, declared from the SDK's
// public documentation (hil.h, quanser_types.h, quanser_messages.h, quanser_errors.h): the
// types, the signature of each function as a function-pointer type, and the error numbers the
// backend tells apart. The SDK is never needed to build: HilLibrary (hil_library.hpp) loads it
// with dlopen and resolves these names with dlsym. The test library (tests/fake_hil) defines
// the same functions with these exact types.

#include <cstddef>
#include <cstdint>

namespace qarm::hal::hil {

// quanser_types.h on Linux (x86-64, aarch64).
using t_boolean = char;
using t_int = std::int32_t;
using t_int32 = std::int32_t;
using t_uint32 = std::uint32_t;
using t_double = double;
using t_error = t_int;  ///< 0 on success, a negative error number otherwise
using t_card = struct tag_card*;

extern "C" {
/// hil_open(card_type, card_identifier, &card)
using OpenFn = t_error (*)(const char* card_type, const char* card_identifier, t_card* card);
/// hil_close(card)
using CloseFn = t_error (*)(t_card card);
/// hil_set_card_specific_options(card, options, options_size): "key=value;..." of the board.
using SetCardSpecificOptionsFn = t_error (*)(t_card card, const char* options, std::size_t options_size);
/// hil_read(card, analog channels, n, encoder channels, n, digital channels, n, other channels, n,
///          analog values, encoder counts, digital states, other values): one immediate read.
using ReadFn = t_error (*)(t_card card, const t_uint32* analog_channels, t_uint32 num_analog_channels,
                           const t_uint32* encoder_channels, t_uint32 num_encoder_channels,
                           const t_uint32* digital_channels, t_uint32 num_digital_channels,
                           const t_uint32* other_channels, t_uint32 num_other_channels, t_double* analog_buffer,
                           t_int32* encoder_buffer, t_boolean* digital_buffer, t_double* other_buffer);
/// hil_write_other(card, other channels, n, values): one immediate write.
using WriteOtherFn = t_error (*)(t_card card, const t_uint32* other_channels, t_uint32 num_other_channels,
                                 const t_double* other_buffer);
/// msg_get_error_message(locale, error, buffer, buffer_size): the SDK's text of an error
/// (locale null: the default); negative on failure.
using GetErrorMessageFn = t_error (*)(const char* locale, t_error error_code, char* buffer, std::size_t buffer_size);
}

/// The names the backend resolves, in the order HilLibrary resolves them.
inline constexpr const char* kOpenName = "hil_open";
inline constexpr const char* kCloseName = "hil_close";
inline constexpr const char* kSetCardSpecificOptionsName = "hil_set_card_specific_options";
inline constexpr const char* kReadName = "hil_read";
inline constexpr const char* kWriteOtherName = "hil_write_other";
inline constexpr const char* kGetErrorMessageName = "msg_get_error_message";

// Error numbers of quanser_errors.h (a call returns their negative).
inline constexpr t_error kErrorTimedOut = 14;             ///< QERR_TIMED_OUT
inline constexpr t_error kErrorConnectionShutdown = 44;   ///< QERR_CONNECTION_SHUTDOWN
inline constexpr t_error kErrorBoardNotFound = 108;       ///< QERR_BOARD_NOT_FOUND
inline constexpr t_error kErrorInvalidBoardHandle = 113;  ///< QERR_INVALID_BOARD_HANDLE
inline constexpr t_error kErrorConnectionReset = 176;     ///< QERR_CONNECTION_RESET
inline constexpr t_error kErrorStreamNotConnected = 557;  ///< QERR_STREAM_NOT_CONNECTED
inline constexpr t_error kErrorConnectionAborted = 615;   ///< QERR_CONNECTION_ABORTED
inline constexpr t_error kErrorNoSuchDevice = 670;        ///< QERR_NO_SUCH_DEVICE

}  // namespace qarm::hal::hil
