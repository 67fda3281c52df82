#pragma once
// The fake's error numbers (those of quanser_errors.h it returns) and their text, as
// msg_get_error_message gives it.

#include <cstddef>

#include "qarm/hal/hil_api.hpp"

namespace qarm::fake_hil::errors {

using hal::hil::t_error;

// quanser_errors.h numbers beyond those hil_api.hpp names; a call returns the negative.
inline constexpr t_error kOutOfMemory = 1;                     ///< QERR_OUT_OF_MEMORY
inline constexpr t_error kInvalidArgument = 4;                 ///< QERR_INVALID_ARGUMENT
inline constexpr t_error kStringTooSmall = 17;                 ///< QERR_STRING_TOO_SMALL
inline constexpr t_error kInvalidState = 63;                   ///< QERR_INVALID_STATE
inline constexpr t_error kCardArgumentIsNull = 92;             ///< QERR_CARD_ARGUMENT_IS_NULL
inline constexpr t_error kCardTypeArgumentIsNull = 93;         ///< QERR_CARD_TYPE_ARGUMENT_IS_NULL
inline constexpr t_error kMissingAnalogInputs = 95;            ///< QERR_MISSING_ANALOG_INPUTS
inline constexpr t_error kMissingOtherInputs = 101;            ///< QERR_MISSING_OTHER_INPUTS
inline constexpr t_error kMissingOtherOutputs = 102;           ///< QERR_MISSING_OTHER_OUTPUTS
inline constexpr t_error kBoardInUse = 109;                    ///< QERR_BOARD_IN_USE
inline constexpr t_error kInvalidAnalogInputChannel = 121;     ///< QERR_INVALID_ANALOG_INPUT_CHANNEL
inline constexpr t_error kInvalidEncoderInputChannel = 124;    ///< QERR_INVALID_ENCODER_INPUT_CHANNEL
inline constexpr t_error kInvalidDigitalInputChannel = 127;    ///< QERR_INVALID_DIGITAL_INPUT_CHANNEL
inline constexpr t_error kInvalidOtherInputChannel = 130;      ///< QERR_INVALID_OTHER_INPUT_CHANNEL
inline constexpr t_error kInvalidOtherOutputChannel = 142;     ///< QERR_INVALID_OTHER_OUTPUT_CHANNEL
inline constexpr t_error kMissingAnalogInputBuffer = 160;      ///< QERR_MISSING_ANALOG_INPUT_BUFFER
inline constexpr t_error kMissingOtherInputBuffer = 163;       ///< QERR_MISSING_OTHER_INPUT_BUFFER
inline constexpr t_error kMissingOtherOutputBuffer = 167;      ///< QERR_MISSING_OTHER_OUTPUT_BUFFER
inline constexpr t_error kUnrecognizedBoardType = 179;         ///< QERR_UNRECOGNIZED_BOARD_TYPE
inline constexpr t_error kCardIdentifierArgumentIsNull = 399;  ///< QERR_CARD_IDENTIFIER_ARGUMENT_IS_NULL
inline constexpr t_error kOptionNotRecognized = 573;           ///< QERR_CARD_SPECIFIC_OPTION_NOT_RECOGNIZED
inline constexpr t_error kOptionValueNotRecognized = 574;      ///< QERR_CARD_SPECIFIC_OPTION_VALUE_NOT_RECOGNIZED

/// Writes "fake HIL: <text> (<QERR name>)" for `error` (either sign) into `buffer`, NUL-terminated
/// and never past `size`; `reason`, if not null, replaces the generic text. 0, or
/// -kStringTooSmall (the text truncated) if it does not fit. Real-time safe.
t_error write_message(t_error error, const char* reason, char* buffer, std::size_t size) noexcept;

}  // namespace qarm::fake_hil::errors
