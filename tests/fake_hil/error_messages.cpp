#include "error_messages.hpp"

#include <array>
#include <cstdio>

namespace qarm::fake_hil::errors {
namespace {

struct ErrorText {
  t_error number;
  const char* name;
  const char* text;
};

// One table: every number the fake returns by itself, and those hil_api.hpp names (which an
// injected error:<code> may return).
constexpr auto kTable = std::to_array<ErrorText>({
    {0, "no error", "the operation succeeded"},
    {kOutOfMemory, "QERR_OUT_OF_MEMORY", "out of memory"},
    {kInvalidArgument, "QERR_INVALID_ARGUMENT",
     "an argument is invalid (a null pointer, a value that is not finite, a malformed fault specification)"},
    {hal::hil::kErrorTimedOut, "QERR_TIMED_OUT", "the operation timed out"},
    {kStringTooSmall, "QERR_STRING_TOO_SMALL", "the buffer is too small for the text"},
    {kInvalidState, "QERR_INVALID_STATE", "the simulated arm could not be integrated"},
    {hal::hil::kErrorConnectionShutdown, "QERR_CONNECTION_SHUTDOWN", "the connection was shut down"},
    {kCardArgumentIsNull, "QERR_CARD_ARGUMENT_IS_NULL", "the card argument is null"},
    {kCardTypeArgumentIsNull, "QERR_CARD_TYPE_ARGUMENT_IS_NULL", "the card type argument is null"},
    {kMissingAnalogInputs, "QERR_MISSING_ANALOG_INPUTS", "analog input channels are counted but not given"},
    {kMissingOtherInputs, "QERR_MISSING_OTHER_INPUTS", "other input channels are counted but not given"},
    {kMissingOtherOutputs, "QERR_MISSING_OTHER_OUTPUTS", "other output channels are counted but not given"},
    {hal::hil::kErrorBoardNotFound, "QERR_BOARD_NOT_FOUND", "the board was not found"},
    {kBoardInUse, "QERR_BOARD_IN_USE", "the board is already open"},
    {hal::hil::kErrorInvalidBoardHandle, "QERR_INVALID_BOARD_HANDLE", "the board handle is not an open board's"},
    {kInvalidAnalogInputChannel, "QERR_INVALID_ANALOG_INPUT_CHANNEL", "an analog input channel is not the board's"},
    {kInvalidEncoderInputChannel, "QERR_INVALID_ENCODER_INPUT_CHANNEL", "the board has no encoder inputs"},
    {kInvalidDigitalInputChannel, "QERR_INVALID_DIGITAL_INPUT_CHANNEL", "the board has no digital inputs"},
    {kInvalidOtherInputChannel, "QERR_INVALID_OTHER_INPUT_CHANNEL", "an other input channel is not the board's"},
    {kInvalidOtherOutputChannel, "QERR_INVALID_OTHER_OUTPUT_CHANNEL", "an other output channel is not the board's"},
    {kMissingAnalogInputBuffer, "QERR_MISSING_ANALOG_INPUT_BUFFER", "the analog input buffer is null"},
    {kMissingOtherInputBuffer, "QERR_MISSING_OTHER_INPUT_BUFFER", "the other input buffer is null"},
    {kMissingOtherOutputBuffer, "QERR_MISSING_OTHER_OUTPUT_BUFFER", "the other output buffer is null"},
    {hal::hil::kErrorConnectionReset, "QERR_CONNECTION_RESET", "the connection was reset"},
    {kUnrecognizedBoardType, "QERR_UNRECOGNIZED_BOARD_TYPE", "the board type is not recognised (the fake is qarm_usb)"},
    {kCardIdentifierArgumentIsNull, "QERR_CARD_IDENTIFIER_ARGUMENT_IS_NULL", "the card identifier argument is null"},
    {hal::hil::kErrorStreamNotConnected, "QERR_STREAM_NOT_CONNECTED", "the stream is not connected"},
    {kOptionNotRecognized, "QERR_CARD_SPECIFIC_OPTION_NOT_RECOGNIZED", "a card-specific option is not recognised"},
    {kOptionValueNotRecognized, "QERR_CARD_SPECIFIC_OPTION_VALUE_NOT_RECOGNIZED",
     "a card-specific option's value is not recognised"},
    {hal::hil::kErrorConnectionAborted, "QERR_CONNECTION_ABORTED", "the connection was aborted"},
    {hal::hil::kErrorNoSuchDevice, "QERR_NO_SUCH_DEVICE", "the device is gone (unplugged)"},
});

const ErrorText* find(t_error number) noexcept {
  for (const ErrorText& e : kTable) {
    if (e.number == number) return &e;
  }
  return nullptr;
}

}  // namespace

t_error write_message(t_error error, const char* reason, char* buffer, std::size_t size) noexcept {
  if (buffer == nullptr || size == 0) return -kStringTooSmall;
  const t_error number = error < 0 ? -error : error;
  const ErrorText* known = find(number);
  int needed = 0;
  if (known != nullptr) {
    needed = std::snprintf(buffer, size, "fake HIL: %s (%s)", reason != nullptr ? reason : known->text, known->name);
  } else {
    needed = std::snprintf(buffer, size, "fake HIL: %s (error %d, injected: the fake has no name for it)",
                           reason != nullptr ? reason : "error", -number);
  }
  if (needed < 0) {
    buffer[0] = '\0';
    return -kInvalidArgument;
  }
  return static_cast<std::size_t>(needed) < size ? 0 : -kStringTooSmall;
}

}  // namespace qarm::fake_hil::errors
