#pragma once
// The setpoint stream's messages, version 1 (docs/streaming.md): fixed size, little-endian,
// each field at a fixed offset. A setpoint goes from a user's program to qarmd; a state comes
// back every control period. Header-only and standard C++ only: installed with qarmd for user
// programs, and what qarmd itself reads and writes.

#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>

namespace qarm::stream {

static_assert(std::endian::native == std::endian::little, "the stream's layout is little-endian");

inline constexpr std::uint16_t kVersion = 1;
inline constexpr std::uint16_t kSetpointType = 1;
inline constexpr std::uint16_t kStateType = 2;
inline constexpr int kJoints = 4;
inline constexpr std::size_t kSetpointBytes = 128;
inline constexpr std::size_t kStateBytes = 232;

/// Setpoint flags: which of the optional fields hold values.
inline constexpr std::uint32_t kHasVelocity = 1U << 0U;
inline constexpr std::uint32_t kHasAcceleration = 1U << 1U;

using Joints = std::array<double, kJoints>;

/// One joint-space setpoint. `t_s` is the setpoint's time on the sender's own clock (any
/// monotonic clock; qarmd takes velocities and accelerations from its differences); `sent_ns`
/// is CLOCK_MONOTONIC when it was sent (for the latency qarmd reports; 0: not measured).
struct Setpoint {
  std::uint32_t flags = 0;
  std::uint64_t sequence = 0;  ///< strictly increasing within a stream
  double t_s = 0.0;
  std::uint64_t sent_ns = 0;
  Joints q{};    ///< [rad]
  Joints dq{};   ///< [rad/s], with kHasVelocity
  Joints ddq{};  ///< [rad/s^2], with kHasAcceleration
};

/// What a stream is doing, in a State.
enum class StreamMode : std::uint32_t {
  Off = 0,        ///< the reference is not the stream's (no `qarmctl start --stream`)
  Following = 1,  ///< the reference follows the setpoints
  Slowing = 2,    ///< no setpoint for commands.stream_timeout_s, or hold or stop: slowing to rest
  Held = 3,       ///< at rest where it slowed to; a new stream needs `qarmctl start --stream`
};

/// qarmd's state at one control period.
struct State {
  std::uint32_t state = 0;  ///< 0 initialising, 1 ready, 2 running, 3 holding, 4 stopping, 5 fault, 6 reflex
  std::uint64_t cycle = 0;
  std::uint64_t sequence = 0;  ///< the newest setpoint taken (0: none)
  double t_s = 0.0;            ///< run time
  StreamMode mode = StreamMode::Off;
  std::uint32_t rejected = 0;  ///< setpoints refused in this stream
  Joints q{}, dq{}, q_ref{}, e{}, bound{}, tau{};
};

namespace detail {

template <class T>
void put(std::uint8_t* out, std::size_t at, const T& v) {
  std::memcpy(out + at, &v, sizeof v);
}
template <class T>
T get(const std::uint8_t* in, std::size_t at) {
  T v{};
  std::memcpy(&v, in + at, sizeof v);
  return v;
}
inline void put_joints(std::uint8_t* out, std::size_t at, const Joints& j) {
  for (int i = 0; i < kJoints; ++i) put(out, at + 8 * static_cast<std::size_t>(i), j[static_cast<std::size_t>(i)]);
}
inline Joints get_joints(const std::uint8_t* in, std::size_t at) {
  Joints j{};
  for (int i = 0; i < kJoints; ++i)
    j[static_cast<std::size_t>(i)] = get<double>(in, at + 8 * static_cast<std::size_t>(i));
  return j;
}
inline void put_header(std::uint8_t* out, std::uint16_t type) {
  put(out, 0, kVersion);
  put(out, 2, type);
}

}  // namespace detail

// Setpoint: 0 u16 version, 2 u16 type (1), 4 u32 flags, 8 u64 sequence, 16 f64 t_s,
// 24 u64 sent_ns, 32 f64 q[4], 64 f64 dq[4], 96 f64 ddq[4]; 128 bytes.
inline std::array<std::uint8_t, kSetpointBytes> encode(const Setpoint& s) {
  std::array<std::uint8_t, kSetpointBytes> out{};
  detail::put_header(out.data(), kSetpointType);
  detail::put(out.data(), 4, s.flags);
  detail::put(out.data(), 8, s.sequence);
  detail::put(out.data(), 16, s.t_s);
  detail::put(out.data(), 24, s.sent_ns);
  detail::put_joints(out.data(), 32, s.q);
  detail::put_joints(out.data(), 64, s.dq);
  detail::put_joints(out.data(), 96, s.ddq);
  return out;
}

/// A setpoint from `size` bytes: none unless the size, version and type are version 1's.
inline std::optional<Setpoint> decode_setpoint(const std::uint8_t* in, std::size_t size) {
  if (size != kSetpointBytes || detail::get<std::uint16_t>(in, 0) != kVersion ||
      detail::get<std::uint16_t>(in, 2) != kSetpointType) {
    return std::nullopt;
  }
  Setpoint s;
  s.flags = detail::get<std::uint32_t>(in, 4);
  s.sequence = detail::get<std::uint64_t>(in, 8);
  s.t_s = detail::get<double>(in, 16);
  s.sent_ns = detail::get<std::uint64_t>(in, 24);
  s.q = detail::get_joints(in, 32);
  s.dq = detail::get_joints(in, 64);
  s.ddq = detail::get_joints(in, 96);
  return s;
}

// State: 0 u16 version, 2 u16 type (2), 4 u32 state, 8 u64 cycle, 16 u64 sequence, 24 f64 t_s,
// 32 u32 mode, 36 u32 rejected, 40 q[4], 72 dq[4], 104 q_ref[4], 136 e[4], 168 bound[4],
// 200 tau[4] (f64 each); 232 bytes.
inline std::array<std::uint8_t, kStateBytes> encode(const State& s) {
  std::array<std::uint8_t, kStateBytes> out{};
  detail::put_header(out.data(), kStateType);
  detail::put(out.data(), 4, s.state);
  detail::put(out.data(), 8, s.cycle);
  detail::put(out.data(), 16, s.sequence);
  detail::put(out.data(), 24, s.t_s);
  detail::put(out.data(), 32, static_cast<std::uint32_t>(s.mode));
  detail::put(out.data(), 36, s.rejected);
  std::size_t at = 40;
  for (const Joints* j : {&s.q, &s.dq, &s.q_ref, &s.e, &s.bound, &s.tau}) {
    detail::put_joints(out.data(), at, *j);
    at += 32;
  }
  return out;
}

inline std::optional<State> decode_state(const std::uint8_t* in, std::size_t size) {
  if (size != kStateBytes || detail::get<std::uint16_t>(in, 0) != kVersion ||
      detail::get<std::uint16_t>(in, 2) != kStateType) {
    return std::nullopt;
  }
  State s;
  s.state = detail::get<std::uint32_t>(in, 4);
  s.cycle = detail::get<std::uint64_t>(in, 8);
  s.sequence = detail::get<std::uint64_t>(in, 16);
  s.t_s = detail::get<double>(in, 24);
  s.mode = static_cast<StreamMode>(detail::get<std::uint32_t>(in, 32));
  s.rejected = detail::get<std::uint32_t>(in, 36);
  std::size_t at = 40;
  for (Joints* j : {&s.q, &s.dq, &s.q_ref, &s.e, &s.bound, &s.tau}) {
    *j = detail::get_joints(in, at);
    at += 32;
  }
  return s;
}

}  // namespace qarm::stream
