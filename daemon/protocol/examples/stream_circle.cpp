// Streams a circle in joint space into qarmd and prints the tracking error: the C++ twin of
// stream_circle.py, on the installed header alone (docs/streaming.md).
//
//   g++ -std=c++20 -I/usr/include stream_circle.cpp -o stream_circle
//   qarmctl start --stream && ./stream_circle /run/qarmd/stream.sock 10

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <numbers>
#include <string>

#include "qarm/stream/stream_client.hpp"

int main(int argc, char** argv) {
  const std::string path = argc > 1 ? argv[1] : "/run/qarmd/stream.sock";
  char* end = nullptr;
  const double seconds = argc > 2 ? std::strtod(argv[2], &end) : 10.0;
  if (argc > 2 && (end == argv[2] || *end != '\0' || !(seconds > 0.0 && seconds < 86400.0))) {
    std::fprintf(stderr, "stream_circle: the seconds must be a number > 0\n");
    return 2;
  }
  qarm::stream::Client client(path);
  if (!client.connected()) {
    std::fprintf(stderr, "stream_circle: %s\n", client.error().c_str());
    return 1;
  }
  std::optional<qarm::stream::State> state;
  for (int i = 0; i < 20 && !state; ++i) state = client.receive(100);
  if (!state || state->mode != qarm::stream::StreamMode::Following) {
    std::fprintf(stderr, "stream_circle: qarmd is not streaming: qarmctl start --stream\n");
    return 1;
  }
  const qarm::stream::Joints centre = state->q_ref;
  constexpr double dt = 0.002;  // 500 Hz
  const double w = 2.0 * std::numbers::pi / 5.0;
  const long n = std::lround(seconds / dt);
  qarm::stream::Joints worst{};
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  for (long k = 1; k <= n; ++k) {
    const double t = static_cast<double>(k) * dt;
    // The radius eased in and out over 1 s, so the stream starts and ends at rest.
    const double s = std::clamp(std::min(t, seconds - t), 0.0, 1.0);
    const double r = 0.1 * s * s * (3.0 - 2.0 * s);
    qarm::stream::Setpoint sp;
    sp.sequence = static_cast<std::uint64_t>(k);
    sp.t_s = t;
    sp.q = centre;
    sp.q[1] = centre[1] + r * std::sin(w * t);
    sp.q[2] = centre[2] + r * (1.0 - std::cos(w * t));
    if (!client.send(sp)) {
      std::fprintf(stderr, "stream_circle: %s\n", client.error().c_str());
      return 1;
    }
    if (auto st = client.latest()) {
      for (std::size_t i = 0; i < worst.size(); ++i) worst[i] = std::max(worst[i], std::abs(st->e[i]));
      if (st->mode != qarm::stream::StreamMode::Following) {
        std::fprintf(stderr, "stream_circle: the stream stopped following (state %u)\n", st->state);
        return 1;
      }
      if (k % 500 == 0) {
        std::printf("t %6.2f  |e| %.4f %.4f %.4f %.4f  bound %.4f  rejected %u\n", t, std::abs(st->e[0]),
                    std::abs(st->e[1]), std::abs(st->e[2]), std::abs(st->e[3]), st->bound[1], st->rejected);
      }
    }
    next.tv_nsec += 2'000'000;
    if (next.tv_nsec >= 1'000'000'000) {
      next.tv_nsec -= 1'000'000'000;
      ++next.tv_sec;
    }
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
  std::printf("worst |e| [rad]: %.5f %.5f %.5f %.5f\n", worst[0], worst[1], worst[2], worst[3]);
  return 0;
}
