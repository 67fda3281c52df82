#pragma once
// The QFLEX-2-style USB protocol, version 1 (docs/usb_protocol.md): frame layouts and a codec
// of pure functions. Encoders write into a caller's buffer; decoders validate everything and
// report each kind of malformed input as its own error. No I/O, no allocation: real-time safe.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace qarm::hal::qflex {

inline constexpr std::uint16_t kMagic = 0x5146;
inline constexpr std::uint8_t kVersion = 1;
inline constexpr int kMaxJoints = 8;
inline constexpr std::size_t kHeaderSize = 8;
inline constexpr std::size_t kCrcSize = 4;

enum class FrameType : std::uint8_t { Hello = 0x01, HelloReply = 0x81, Command = 0x02, State = 0x82 };
enum class Mode : std::uint8_t { Disabled = 0, Current = 1, Hold = 2 };

namespace command_flag {
inline constexpr std::uint8_t kEnable = 1u << 0;
inline constexpr std::uint8_t kClearFault = 1u << 1;
}  // namespace command_flag

namespace device_status {
inline constexpr std::uint16_t kEStop = 1u << 0;
inline constexpr std::uint16_t kWatchdogTripped = 1u << 1;
inline constexpr std::uint16_t kTorqueEnabled = 1u << 2;
inline constexpr std::uint16_t kFaultLatched = 1u << 3;
}  // namespace device_status

namespace joint_status {
inline constexpr std::uint16_t kOverCurrent = 1u << 0;
inline constexpr std::uint16_t kOverTemperature = 1u << 1;
inline constexpr std::uint16_t kEncoderFault = 1u << 2;
}  // namespace joint_status

inline constexpr std::size_t kHelloPayload = 4;
inline constexpr std::size_t kHelloReplyPayload = 32;
constexpr std::size_t command_payload(int joints) { return 4 + 2 * static_cast<std::size_t>(joints); }
constexpr std::size_t state_payload(int joints) { return 12 + 14 * static_cast<std::size_t>(joints); }
constexpr std::size_t frame_size(std::size_t payload) { return kHeaderSize + payload + kCrcSize; }
inline constexpr std::size_t kMaxFrameSize = frame_size(state_payload(kMaxJoints));
using FrameBuffer = std::array<std::uint8_t, kMaxFrameSize>;

struct Hello {
  std::uint8_t host_version = kVersion;
};

struct HelloReply {
  std::uint8_t device_version = kVersion;
  std::uint8_t joint_count = 0;
  std::uint16_t watchdog_ms = 0;
  std::uint32_t device_id = 0;
  std::array<char, 16> serial{};  ///< ASCII, NUL-padded
  std::uint32_t encoder_counts_per_rev = 0;
  std::uint32_t firmware_version = 0;
};

struct Command {
  Mode mode = Mode::Disabled;
  std::uint8_t flags = 0;
  int joint_count = 0;
  std::array<std::int16_t, kMaxJoints> current_ma{};
};

struct JointReading {
  std::int32_t encoder_counts = 0;
  std::int32_t velocity_mrad_s = 0;
  std::int16_t current_ma = 0;
  std::int16_t temperature_dc = 0;  ///< 0.1 C
  std::uint16_t status = 0;
};

struct State {
  std::uint16_t command_sequence = 0;
  std::uint16_t device_status = 0;
  std::uint32_t timestamp_us = 0;
  Mode mode = Mode::Disabled;
  int joint_count = 0;
  std::array<JointReading, kMaxJoints> joints{};
};

/// Every way a received frame can be refused; each is counted separately by the driver.
enum class DecodeError : std::uint8_t {
  None,
  Short,  ///< fewer bytes than the header, CRC and stated payload need
  Long,   ///< more bytes than the stated payload
  BadMagic,
  BadVersion,
  UnknownType,
  WrongType,  ///< a valid frame, but not the type expected here
  BadLength,  ///< the stated payload length does not fit the type and joint count
  BadCrc,
  UnknownMode,
  BadJointCount,     ///< a HELLO_REPLY with 0 or more than kMaxJoints joints
  RepeatedSequence,  ///< the same sequence number as the frame before
  StaleSequence,     ///< a sequence number behind the frame before
};
inline constexpr int kDecodeErrorCount = 13;

std::string_view to_string(DecodeError error) noexcept;

struct Header {
  FrameType type = FrameType::Hello;
  std::uint16_t sequence = 0;
  std::uint16_t payload_length = 0;
};

/// CRC-32 (IEEE 802.3, reflected 0xEDB88320, init and final XOR 0xFFFFFFFF).
std::uint32_t crc32(std::span<const std::uint8_t> bytes) noexcept;

/// Each writes one whole frame into `out` and returns its size, or 0 if `out` is too small or
/// the joint count is outside 1..kMaxJoints.
std::size_t encode(std::uint16_t sequence, const Hello& hello, std::span<std::uint8_t> out) noexcept;
std::size_t encode(std::uint16_t sequence, const HelloReply& reply, std::span<std::uint8_t> out) noexcept;
std::size_t encode(std::uint16_t sequence, const Command& command, std::span<std::uint8_t> out) noexcept;
std::size_t encode(std::uint16_t sequence, const State& state, std::span<std::uint8_t> out) noexcept;

/// Checks length, magic, version, type and CRC; fills `header`.
DecodeError decode_header(std::span<const std::uint8_t> frame, Header& header) noexcept;
/// Each validates a whole frame of its type (for `joint_count` joints where it matters).
DecodeError decode(std::span<const std::uint8_t> frame, Header& header, Hello& hello) noexcept;
DecodeError decode(std::span<const std::uint8_t> frame, Header& header, HelloReply& reply) noexcept;
DecodeError decode(std::span<const std::uint8_t> frame, int joint_count, Header& header, Command& command) noexcept;
DecodeError decode(std::span<const std::uint8_t> frame, int joint_count, Header& header, State& state) noexcept;

/// `received` after `previous`: None if it is ahead (modulo 2^16, by less than 2^15),
/// RepeatedSequence if equal, StaleSequence if behind.
DecodeError check_sequence(std::uint16_t previous, std::uint16_t received) noexcept;

}  // namespace qarm::hal::qflex
