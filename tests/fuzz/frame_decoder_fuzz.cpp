// libFuzzer target for the USB frame decoder: any bytes, every decoder, every joint count.
// Whatever decodes must encode back to the very same bytes; nothing may crash, overrun or
// trip the sanitizers.
//   scripts/test/fuzz.sh 60      # build with clang and run for 60 s on the kept corpus

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "qarm/hal/qflex_protocol.hpp"

namespace q = qarm::hal::qflex;

namespace {

template <typename Frame>
void expect_round_trip(std::span<const std::uint8_t> in, std::uint16_t sequence, const Frame& frame) {
  q::FrameBuffer out{};
  const std::size_t n = q::encode(sequence, frame, out);
  if (n != in.size() || std::memcmp(out.data(), in.data(), n) != 0) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::span<const std::uint8_t> in(data, size);
  q::Header header;
  (void)q::decode_header(in, header);
  // Reserved bytes are not kept by a decode, so only frames with them zero must round-trip.
  q::Hello hello;
  if (q::decode(in, header, hello) == q::DecodeError::None && in[q::kHeaderSize + 1] == 0 &&
      in[q::kHeaderSize + 2] == 0 && in[q::kHeaderSize + 3] == 0) {
    expect_round_trip(in, header.sequence, hello);
  }
  q::HelloReply reply;
  if (q::decode(in, header, reply) == q::DecodeError::None) expect_round_trip(in, header.sequence, reply);
  for (int joints = 0; joints <= q::kMaxJoints + 1; ++joints) {
    q::Command command;
    if (q::decode(in, joints, header, command) == q::DecodeError::None && in[q::kHeaderSize + 2] == 0 &&
        in[q::kHeaderSize + 3] == 0) {
      expect_round_trip(in, header.sequence, command);
    }
    q::State state;
    if (q::decode(in, joints, header, state) == q::DecodeError::None && in[q::kHeaderSize + 9] == 0 &&
        in[q::kHeaderSize + 10] == 0 && in[q::kHeaderSize + 11] == 0) {
      expect_round_trip(in, header.sequence, state);
    }
  }
  if (size >= 4) {
    std::uint16_t a = 0, b = 0;
    std::memcpy(&a, data, 2);
    std::memcpy(&b, data + 2, 2);
    (void)q::check_sequence(a, b);
  }
  return 0;
}
