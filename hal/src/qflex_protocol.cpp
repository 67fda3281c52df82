#include "qarm/hal/qflex_protocol.hpp"

namespace qarm::hal::qflex {
namespace {

// Little-endian field access on byte spans; the layout never depends on the host.
void put16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
std::uint16_t get16(const std::uint8_t* p) noexcept { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t get32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr auto kCrcTable = make_crc_table();

bool valid_joint_count(int n) noexcept { return n >= 1 && n <= kMaxJoints; }

// Header and CRC around a payload the caller has already written at out[kHeaderSize...].
std::size_t finish(FrameType type, std::uint16_t sequence, std::size_t payload, std::span<std::uint8_t> out) noexcept {
  std::uint8_t* p = out.data();
  put16(p, kMagic);
  p[2] = kVersion;
  p[3] = static_cast<std::uint8_t>(type);
  put16(p + 4, sequence);
  put16(p + 6, static_cast<std::uint16_t>(payload));
  const std::size_t body = kHeaderSize + payload;
  put32(p + body, crc32(out.first(body)));
  return body + kCrcSize;
}

bool fits(std::span<std::uint8_t> out, std::size_t payload) noexcept { return out.size() >= frame_size(payload); }

DecodeError decode_typed(std::span<const std::uint8_t> frame, FrameType type, std::size_t payload,
                         Header& header) noexcept {
  const DecodeError e = decode_header(frame, header);
  if (e != DecodeError::None) return e;
  if (header.type != type) return DecodeError::WrongType;
  if (header.payload_length != payload) return DecodeError::BadLength;
  return DecodeError::None;
}

}  // namespace

std::string_view to_string(DecodeError error) noexcept {
  switch (error) {
    case DecodeError::None: return "none";
    case DecodeError::Short: return "short";
    case DecodeError::Long: return "long";
    case DecodeError::BadMagic: return "bad_magic";
    case DecodeError::BadVersion: return "bad_version";
    case DecodeError::UnknownType: return "unknown_type";
    case DecodeError::WrongType: return "wrong_type";
    case DecodeError::BadLength: return "bad_length";
    case DecodeError::BadCrc: return "bad_crc";
    case DecodeError::UnknownMode: return "unknown_mode";
    case DecodeError::BadJointCount: return "bad_joint_count";
    case DecodeError::RepeatedSequence: return "repeated_sequence";
    case DecodeError::StaleSequence: return "stale_sequence";
  }
  return "unknown";
}

std::uint32_t crc32(std::span<const std::uint8_t> bytes) noexcept {
  std::uint32_t c = 0xFFFFFFFFu;
  for (const std::uint8_t b : bytes) c = kCrcTable[(c ^ b) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::size_t encode(std::uint16_t sequence, const Hello& hello, std::span<std::uint8_t> out) noexcept {
  if (!fits(out, kHelloPayload)) return 0;
  std::uint8_t* p = out.data() + kHeaderSize;
  p[0] = hello.host_version;
  p[1] = p[2] = p[3] = 0;
  return finish(FrameType::Hello, sequence, kHelloPayload, out);
}

std::size_t encode(std::uint16_t sequence, const HelloReply& r, std::span<std::uint8_t> out) noexcept {
  if (!fits(out, kHelloReplyPayload)) return 0;
  std::uint8_t* p = out.data() + kHeaderSize;
  p[0] = r.device_version;
  p[1] = r.joint_count;
  put16(p + 2, r.watchdog_ms);
  put32(p + 4, r.device_id);
  for (std::size_t i = 0; i < r.serial.size(); ++i) p[8 + i] = static_cast<std::uint8_t>(r.serial[i]);
  put32(p + 24, r.encoder_counts_per_rev);
  put32(p + 28, r.firmware_version);
  return finish(FrameType::HelloReply, sequence, kHelloReplyPayload, out);
}

std::size_t encode(std::uint16_t sequence, const Command& c, std::span<std::uint8_t> out) noexcept {
  if (!valid_joint_count(c.joint_count) || !fits(out, command_payload(c.joint_count))) return 0;
  std::uint8_t* p = out.data() + kHeaderSize;
  p[0] = static_cast<std::uint8_t>(c.mode);
  p[1] = c.flags;
  p[2] = p[3] = 0;
  for (int i = 0; i < c.joint_count; ++i) {
    put16(p + 4 + 2 * i, static_cast<std::uint16_t>(c.current_ma[static_cast<std::size_t>(i)]));
  }
  return finish(FrameType::Command, sequence, command_payload(c.joint_count), out);
}

std::size_t encode(std::uint16_t sequence, const State& s, std::span<std::uint8_t> out) noexcept {
  if (!valid_joint_count(s.joint_count) || !fits(out, state_payload(s.joint_count))) return 0;
  std::uint8_t* p = out.data() + kHeaderSize;
  put16(p, s.command_sequence);
  put16(p + 2, s.device_status);
  put32(p + 4, s.timestamp_us);
  p[8] = static_cast<std::uint8_t>(s.mode);
  p[9] = p[10] = p[11] = 0;
  for (int i = 0; i < s.joint_count; ++i) {
    const JointReading& j = s.joints[static_cast<std::size_t>(i)];
    std::uint8_t* q = p + 12 + 14 * i;
    put32(q, static_cast<std::uint32_t>(j.encoder_counts));
    put32(q + 4, static_cast<std::uint32_t>(j.velocity_mrad_s));
    put16(q + 8, static_cast<std::uint16_t>(j.current_ma));
    put16(q + 10, static_cast<std::uint16_t>(j.temperature_dc));
    put16(q + 12, j.status);
  }
  return finish(FrameType::State, sequence, state_payload(s.joint_count), out);
}

DecodeError decode_header(std::span<const std::uint8_t> frame, Header& header) noexcept {
  if (frame.size() < kHeaderSize + kCrcSize) return DecodeError::Short;
  const std::uint8_t* p = frame.data();
  if (get16(p) != kMagic) return DecodeError::BadMagic;
  if (p[2] != kVersion) return DecodeError::BadVersion;
  const std::uint8_t type = p[3];
  if (type != 0x01 && type != 0x81 && type != 0x02 && type != 0x82) return DecodeError::UnknownType;
  const std::uint16_t payload = get16(p + 6);
  if (frame.size() < frame_size(payload)) return DecodeError::Short;
  if (frame.size() > frame_size(payload)) return DecodeError::Long;
  const std::size_t body = kHeaderSize + payload;
  if (get32(p + body) != crc32(frame.first(body))) return DecodeError::BadCrc;
  header.type = static_cast<FrameType>(type);
  header.sequence = get16(p + 4);
  header.payload_length = payload;
  return DecodeError::None;
}

DecodeError decode(std::span<const std::uint8_t> frame, Header& header, Hello& hello) noexcept {
  const DecodeError e = decode_typed(frame, FrameType::Hello, kHelloPayload, header);
  if (e != DecodeError::None) return e;
  hello.host_version = frame[kHeaderSize];
  return DecodeError::None;
}

DecodeError decode(std::span<const std::uint8_t> frame, Header& header, HelloReply& r) noexcept {
  const DecodeError e = decode_typed(frame, FrameType::HelloReply, kHelloReplyPayload, header);
  if (e != DecodeError::None) return e;
  const std::uint8_t* p = frame.data() + kHeaderSize;
  if (!valid_joint_count(p[1])) return DecodeError::BadJointCount;
  r.device_version = p[0];
  r.joint_count = p[1];
  r.watchdog_ms = get16(p + 2);
  r.device_id = get32(p + 4);
  for (std::size_t i = 0; i < r.serial.size(); ++i) r.serial[i] = static_cast<char>(p[8 + i]);
  r.encoder_counts_per_rev = get32(p + 24);
  r.firmware_version = get32(p + 28);
  return DecodeError::None;
}

DecodeError decode(std::span<const std::uint8_t> frame, int joint_count, Header& header, Command& c) noexcept {
  if (!valid_joint_count(joint_count)) return DecodeError::BadJointCount;
  const DecodeError e = decode_typed(frame, FrameType::Command, command_payload(joint_count), header);
  if (e != DecodeError::None) return e;
  const std::uint8_t* p = frame.data() + kHeaderSize;
  if (p[0] > static_cast<std::uint8_t>(Mode::Hold)) return DecodeError::UnknownMode;
  c.mode = static_cast<Mode>(p[0]);
  c.flags = p[1];
  c.joint_count = joint_count;
  for (int i = 0; i < joint_count; ++i) {
    c.current_ma[static_cast<std::size_t>(i)] = static_cast<std::int16_t>(get16(p + 4 + 2 * i));
  }
  return DecodeError::None;
}

DecodeError decode(std::span<const std::uint8_t> frame, int joint_count, Header& header, State& s) noexcept {
  if (!valid_joint_count(joint_count)) return DecodeError::BadJointCount;
  const DecodeError e = decode_typed(frame, FrameType::State, state_payload(joint_count), header);
  if (e != DecodeError::None) return e;
  const std::uint8_t* p = frame.data() + kHeaderSize;
  if (p[8] > static_cast<std::uint8_t>(Mode::Hold)) return DecodeError::UnknownMode;
  s.command_sequence = get16(p);
  s.device_status = get16(p + 2);
  s.timestamp_us = get32(p + 4);
  s.mode = static_cast<Mode>(p[8]);
  s.joint_count = joint_count;
  for (int i = 0; i < joint_count; ++i) {
    const std::uint8_t* q = p + 12 + 14 * i;
    JointReading& j = s.joints[static_cast<std::size_t>(i)];
    j.encoder_counts = static_cast<std::int32_t>(get32(q));
    j.velocity_mrad_s = static_cast<std::int32_t>(get32(q + 4));
    j.current_ma = static_cast<std::int16_t>(get16(q + 8));
    j.temperature_dc = static_cast<std::int16_t>(get16(q + 10));
    j.status = get16(q + 12);
  }
  return DecodeError::None;
}

DecodeError check_sequence(std::uint16_t previous, std::uint16_t received) noexcept {
  if (received == previous) return DecodeError::RepeatedSequence;
  const auto ahead = static_cast<std::uint16_t>(received - previous);
  return ahead < 0x8000u ? DecodeError::None : DecodeError::StaleSequence;
}

}  // namespace qarm::hal::qflex
