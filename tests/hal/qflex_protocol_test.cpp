// The frame codec: round trips, seeded random properties, and every malformed-input class.

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "qarm/hal/qflex_protocol.hpp"
#include "randomizer.hpp"

namespace qarm::hal::qflex {
namespace {

std::span<const std::uint8_t> view(const FrameBuffer& b, std::size_t n) { return {b.data(), n}; }

// Recomputes the CRC after a deliberate change, so the check under test is the one reached.
void fix_crc(FrameBuffer& b, std::size_t n) {
  const std::uint32_t c = crc32({b.data(), n - kCrcSize});
  for (int i = 0; i < 4; ++i) b[n - kCrcSize + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(c >> (8 * i));
}

Command sample_command(int n) {
  Command c;
  c.mode = Mode::Current;
  c.flags = command_flag::kEnable;
  c.joint_count = n;
  for (int i = 0; i < n; ++i) c.current_ma[static_cast<std::size_t>(i)] = static_cast<std::int16_t>(100 * i - 250);
  return c;
}

State sample_state(int n) {
  State s;
  s.command_sequence = 41;
  s.device_status = device_status::kTorqueEnabled;
  s.timestamp_us = 123456789;
  s.mode = Mode::Current;
  s.joint_count = n;
  for (int i = 0; i < n; ++i) {
    s.joints[static_cast<std::size_t>(i)] = {-2048 + 1000 * i, -1500 + 700 * i, static_cast<std::int16_t>(-300 + i),
                                             static_cast<std::int16_t>(315 + i), static_cast<std::uint16_t>(i % 2)};
  }
  return s;
}

TEST(QflexProtocol, Crc32IsTheIeeeOne) {
  const char* check = "123456789";
  EXPECT_EQ(crc32({reinterpret_cast<const std::uint8_t*>(check), 9}), 0xCBF43926u);
}

TEST(QflexProtocol, FramesHaveTheSpecifiedSizesAndLayout) {
  FrameBuffer b{};
  EXPECT_EQ(encode(7, Hello{}, b), 16u);
  EXPECT_EQ(encode(7, HelloReply{1, 4, 50, 0, {}, 4096, 1}, b), 44u);
  EXPECT_EQ(encode(7, sample_command(4), b), 24u);
  const std::size_t n = encode(0x1234, sample_state(4), b);
  EXPECT_EQ(n, 80u);
  EXPECT_EQ(kMaxFrameSize, 136u);
  // Little-endian header: magic 0x5146, version 1, type, sequence, payload length.
  EXPECT_EQ(b[0], 0x46);
  EXPECT_EQ(b[1], 0x51);
  EXPECT_EQ(b[2], 1);
  EXPECT_EQ(b[3], 0x82);
  EXPECT_EQ(b[4], 0x34);
  EXPECT_EQ(b[5], 0x12);
  EXPECT_EQ(b[6], 68);
  EXPECT_EQ(b[7], 0);
  // Joint 0's encoder counts (-2048) at payload offset 12.
  std::int32_t counts = 0;
  std::memcpy(&counts, b.data() + 8 + 12, 4);
  EXPECT_EQ(counts, -2048);
}

TEST(QflexProtocol, EveryFrameTypeRoundTrips) {
  FrameBuffer b{};
  Header h;
  HelloReply reply{1, 4, 50, 0xC0FFEE, {}, 4096, 0x010203};
  std::memcpy(reply.serial.data(), "QARM-0001", 9);
  std::size_t n = encode(3, reply, b);
  HelloReply r2;
  ASSERT_EQ(decode(view(b, n), h, r2), DecodeError::None);
  EXPECT_EQ(h.sequence, 3);
  EXPECT_EQ(r2.device_id, 0xC0FFEEu);
  EXPECT_EQ(r2.serial, reply.serial);
  EXPECT_EQ(r2.encoder_counts_per_rev, 4096u);
  EXPECT_EQ(r2.watchdog_ms, 50);

  n = encode(9, Hello{1}, b);
  Hello hello;
  ASSERT_EQ(decode(view(b, n), h, hello), DecodeError::None);
  EXPECT_EQ(h.type, FrameType::Hello);
}

TEST(QflexProtocol, SeededRandomCommandsAndStatesRoundTrip) {
  test::Randomizer random(20261214, 5000);
  std::mt19937_64& rng = random.engine();
  std::uniform_int_distribution<int> joints(1, kMaxJoints), i16(-32768, 32767), mode(0, 2), byte(0, 255);
  std::uniform_int_distribution<std::int32_t> i32(INT32_MIN, INT32_MAX);
  std::uniform_int_distribution<std::uint32_t> u32;
  FrameBuffer b{};
  for (long trial = 0; trial < random.count(); ++trial) {
    const int n = joints(rng);
    const auto seq = static_cast<std::uint16_t>(u32(rng));
    Command c;
    c.mode = static_cast<Mode>(mode(rng));
    c.flags = static_cast<std::uint8_t>(byte(rng));
    c.joint_count = n;
    for (int i = 0; i < n; ++i) c.current_ma[static_cast<std::size_t>(i)] = static_cast<std::int16_t>(i16(rng));
    std::size_t len = encode(seq, c, b);
    ASSERT_EQ(len, frame_size(command_payload(n)));
    Header h;
    Command c2;
    ASSERT_EQ(decode(view(b, len), n, h, c2), DecodeError::None);
    EXPECT_EQ(h.sequence, seq);
    EXPECT_EQ(c2.mode, c.mode);
    EXPECT_EQ(c2.flags, c.flags);
    for (int i = 0; i < n; ++i)
      ASSERT_EQ(c2.current_ma[static_cast<std::size_t>(i)], c.current_ma[static_cast<std::size_t>(i)]);

    State s;
    s.command_sequence = static_cast<std::uint16_t>(u32(rng));
    s.device_status = static_cast<std::uint16_t>(u32(rng));
    s.timestamp_us = u32(rng);
    s.mode = static_cast<Mode>(mode(rng));
    s.joint_count = n;
    for (int i = 0; i < n; ++i) {
      s.joints[static_cast<std::size_t>(i)] = {i32(rng), i32(rng), static_cast<std::int16_t>(i16(rng)),
                                               static_cast<std::int16_t>(i16(rng)),
                                               static_cast<std::uint16_t>(u32(rng))};
    }
    len = encode(seq, s, b);
    State s2;
    ASSERT_EQ(decode(view(b, len), n, h, s2), DecodeError::None);
    EXPECT_EQ(s2.command_sequence, s.command_sequence);
    EXPECT_EQ(s2.device_status, s.device_status);
    EXPECT_EQ(s2.timestamp_us, s.timestamp_us);
    for (int i = 0; i < n; ++i) {
      const auto& a = s.joints[static_cast<std::size_t>(i)];
      const auto& z = s2.joints[static_cast<std::size_t>(i)];
      ASSERT_EQ(a.encoder_counts, z.encoder_counts);
      ASSERT_EQ(a.velocity_mrad_s, z.velocity_mrad_s);
      ASSERT_EQ(a.current_ma, z.current_ma);
      ASSERT_EQ(a.temperature_dc, z.temperature_dc);
      ASSERT_EQ(a.status, z.status);
    }
  }
}

TEST(QflexProtocol, EverySingleBitFlipIsRefused) {
  FrameBuffer b{};
  const std::size_t n = encode(5, sample_state(4), b);
  for (std::size_t byte = 0; byte < n; ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      FrameBuffer c = b;
      c[byte] ^= static_cast<std::uint8_t>(1u << bit);
      Header h;
      State s;
      ASSERT_NE(decode(view(c, n), 4, h, s), DecodeError::None) << byte << ":" << bit;
    }
  }
}

TEST(QflexProtocol, EachMalformedInputIsItsOwnError) {
  FrameBuffer good{};
  const std::size_t n = encode(5, sample_state(4), good);
  Header h;
  State s;
  const auto decode_state = [&](const FrameBuffer& f, std::size_t len, int joints = 4) {
    return decode(view(f, len), joints, h, s);
  };
  for (std::size_t len = 0; len < n; ++len) EXPECT_EQ(decode_state(good, len), DecodeError::Short) << len;
  FrameBuffer longer = good;
  EXPECT_EQ(decode_state(longer, n + 1), DecodeError::Long);

  FrameBuffer f = good;
  f[0] = 0x00;
  EXPECT_EQ(decode_state(f, n), DecodeError::BadMagic);
  f = good;
  f[2] = 2;
  EXPECT_EQ(decode_state(f, n), DecodeError::BadVersion);
  f = good;
  f[3] = 0x03;
  fix_crc(f, n);
  EXPECT_EQ(decode_state(f, n), DecodeError::UnknownType);
  f = good;
  f[8 + 20] ^= 0x10;  // a payload bit, CRC left as it was
  EXPECT_EQ(decode_state(f, n), DecodeError::BadCrc);
  EXPECT_EQ(decode_state(good, n, 3), DecodeError::BadLength);  // a 4-joint frame read as 3 joints
  f = good;
  f[8 + 8] = 9;  // the mode byte
  fix_crc(f, n);
  EXPECT_EQ(decode_state(f, n), DecodeError::UnknownMode);

  FrameBuffer cmd{};
  const std::size_t cn = encode(5, sample_command(4), cmd);
  EXPECT_EQ(decode_state(cmd, cn), DecodeError::WrongType);
  Command c;
  cmd[8] = 3;
  fix_crc(cmd, cn);
  EXPECT_EQ(decode(view(cmd, cn), 4, h, c), DecodeError::UnknownMode);

  FrameBuffer reply{};
  const std::size_t rn = encode(1, HelloReply{1, 0, 50, 0, {}, 4096, 1}, reply);
  HelloReply r;
  EXPECT_EQ(decode(view(reply, rn), h, r), DecodeError::BadJointCount);
}

TEST(QflexProtocol, SequencesMoveForwardAcrossTheWrap) {
  EXPECT_EQ(check_sequence(10, 11), DecodeError::None);
  EXPECT_EQ(check_sequence(10, 10), DecodeError::RepeatedSequence);
  EXPECT_EQ(check_sequence(10, 9), DecodeError::StaleSequence);
  EXPECT_EQ(check_sequence(65535, 0), DecodeError::None);
  EXPECT_EQ(check_sequence(0, 65535), DecodeError::StaleSequence);
  EXPECT_EQ(check_sequence(100, 100 + 0x7FFF), DecodeError::None);
}

TEST(QflexProtocol, EncodersRefuseSmallBuffersAndBadJointCounts) {
  std::array<std::uint8_t, 10> tiny{};
  EXPECT_EQ(encode(1, Hello{}, tiny), 0u);
  FrameBuffer b{};
  EXPECT_EQ(encode(1, sample_command(0), b), 0u);
  Command nine = sample_command(4);
  nine.joint_count = 9;
  EXPECT_EQ(encode(1, nine, b), 0u);
}

}  // namespace
}  // namespace qarm::hal::qflex
