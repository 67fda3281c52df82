// The setpoint stream (docs/streaming.md): its layout, the loop's checks of each setpoint, and
// a client streaming into qarmd on the virtual clock, one setpoint a cycle, through the socket.

#include <grp.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <numbers>
#include <random>
#include <thread>

#include "cli_support.hpp"
#include "command_client.hpp"
#include "daemon_test_support.hpp"
#include "qarm/daemon/loop/stream_reference.hpp"
#include "qarm/daemon/service/daemon.hpp"
#include "qarm/stream/stream_client.hpp"
#include "test_paths.hpp"
#include "wait_until.hpp"

namespace qarm::daemon::service {
namespace {

using nlohmann::json;

/// Polls `done` every 20 us for up to 20 s: the stepped loop moves in microseconds.
template <class Done>
bool spin_until(const Done& done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(20));
  }
  return true;
}

TEST(StreamLayout, SetpointsAndStatesRoundTripAndOthersAreRefused) {
  stream::Setpoint s;
  s.flags = stream::kHasVelocity;
  s.sequence = 42;
  s.t_s = 1.25;
  s.sent_ns = 7;
  s.q = {0.1, -0.2, 0.3, -0.4};
  s.dq = {1, 2, 3, 4};
  const auto bytes = stream::encode(s);
  ASSERT_EQ(bytes.size(), 128u);
  const auto back = stream::decode_setpoint(bytes.data(), bytes.size());
  ASSERT_TRUE(back);
  EXPECT_EQ(back->sequence, 42u);
  EXPECT_EQ(back->q, s.q);
  EXPECT_EQ(back->dq, s.dq);
  EXPECT_EQ(back->flags, stream::kHasVelocity);
  // The documented offsets: sequence at 8, q[0] at 32.
  std::uint64_t sequence = 0;
  std::memcpy(&sequence, bytes.data() + 8, 8);
  EXPECT_EQ(sequence, 42u);
  double q0 = 0;
  std::memcpy(&q0, bytes.data() + 32, 8);
  EXPECT_EQ(q0, 0.1);
  EXPECT_FALSE(stream::decode_setpoint(bytes.data(), 127));
  auto wrong = bytes;
  wrong[0] = 2;  // version 2
  EXPECT_FALSE(stream::decode_setpoint(wrong.data(), wrong.size()));
  wrong = bytes;
  wrong[2] = 2;  // a state's type
  EXPECT_FALSE(stream::decode_setpoint(wrong.data(), wrong.size()));

  stream::State st;
  st.state = 2;
  st.cycle = 9;
  st.mode = stream::StreamMode::Slowing;
  st.e = {0.01, 0.02, 0.03, 0.04};
  const auto state_bytes = stream::encode(st);
  ASSERT_EQ(state_bytes.size(), 232u);
  const auto state_back = stream::decode_state(state_bytes.data(), state_bytes.size());
  ASSERT_TRUE(state_back);
  EXPECT_EQ(state_back->cycle, 9u);
  EXPECT_EQ(state_back->mode, stream::StreamMode::Slowing);
  EXPECT_EQ(state_back->e, st.e);
  EXPECT_FALSE(stream::decode_state(bytes.data(), bytes.size()));
}

// The Python client writes the bytes the C++ header reads, and reads the bytes it writes.
TEST(StreamLayout, ThePythonClientSpeaksTheSameLayout) {
  const std::string module_dir = test::source_path("daemon/protocol/python");
  const test::Outcome o = test::run_command(
      "PYTHONPATH=" + module_dir +
      " python3 -c 'import qarm_stream,sys; sys.stdout.write(qarm_stream.encode_setpoint(7, 0.5, [0.1, 0.2, 0.3, 0.4],"
      " dq=[1, 2, 3, 4], sent_ns=99).hex())'");
  ASSERT_EQ(o.status, 0) << o.output;
  std::array<std::uint8_t, stream::kSetpointBytes> bytes{};
  ASSERT_EQ(o.output.size(), 2 * bytes.size()) << o.output;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    bytes[i] = static_cast<std::uint8_t>(std::stoi(o.output.substr(2 * i, 2), nullptr, 16));
  }
  const auto s = stream::decode_setpoint(bytes.data(), bytes.size());
  ASSERT_TRUE(s);
  EXPECT_EQ(s->sequence, 7u);
  EXPECT_EQ(s->t_s, 0.5);
  EXPECT_EQ(s->sent_ns, 99u);
  EXPECT_EQ(s->flags, stream::kHasVelocity);
  EXPECT_EQ(s->q[3], 0.4);
  EXPECT_EQ(s->dq[2], 3.0);
  stream::State st;
  st.state = 3;
  st.cycle = 11;
  st.mode = stream::StreamMode::Held;
  st.bound = {0.5, 0.25, 0.125, 1.0};
  std::string hex;
  for (const std::uint8_t b : stream::encode(st)) {
    std::array<char, 3> two{};
    std::snprintf(two.data(), two.size(), "%02x", b);
    hex += two.data();
  }
  const test::Outcome back = test::run_command(
      "PYTHONPATH=" + module_dir + " python3 -c 'import qarm_stream; s = qarm_stream.decode_state(bytes.fromhex(\"" +
      hex + "\")); print(s.state, s.cycle, s.mode, s.bound[1])'");
  ASSERT_EQ(back.status, 0) << back.output;
  EXPECT_EQ(back.output, "holding 11 held 0.25\n");
}

loop::StreamReference::Limits limits() {
  loop::StreamReference::Limits l;
  l.position_min.fill(-1.0);
  l.position_max.fill(1.0);
  l.speed.fill(0.5);
  l.acceleration = 1.0;
  l.period_s = 0.002;
  l.timeout_s = 0.1;
  return l;
}

controller::ReferenceSample at_rest(double q) {
  controller::ReferenceSample r;
  r.set_zero(4);
  r.position.setConstant(q);
  return r;
}

stream::Setpoint setpoint(std::uint64_t sequence, double t_s, double q) {
  stream::Setpoint s;
  s.sequence = sequence;
  s.t_s = t_s;
  s.q.fill(q);
  return s;
}

// Each check, each failing for its own reason; the reference keeps the last good setpoint.
TEST(StreamReference, RefusesEachBadSetpointForItsReasonAndKeepsTheLastGoodOne) {
  loop::StreamReference stream(limits());
  EXPECT_EQ(stream.offer(setpoint(1, 0.0, 0.0), 0.0), loop::StreamVerdict::NotStreaming);
  stream.begin(at_rest(0.2), 0.0);
  // The first: 0.0008 rad from the held 0.2 in one period is 0.4 rad/s, and 200 rad/s^2 from rest.
  EXPECT_EQ(stream.offer(setpoint(1, 10.0, 0.2008), 0.0), loop::StreamVerdict::Acceleration);
  EXPECT_EQ(stream.offer(setpoint(1, 10.0, 0.2), 0.0), loop::StreamVerdict::Accepted);
  EXPECT_EQ(stream.offer(setpoint(1, 10.002, 0.2), 0.002), loop::StreamVerdict::Stale);     // same sequence
  EXPECT_EQ(stream.offer(setpoint(2, 10.0, 0.2), 0.002), loop::StreamVerdict::Stale);       // same time
  EXPECT_EQ(stream.offer(setpoint(2, 10.0005, 0.2), 0.002), loop::StreamVerdict::TooFast);  // 0.5 ms on
  stream::Setpoint nan = setpoint(2, 10.002, 0.2);
  nan.q[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(stream.offer(nan, 0.002), loop::StreamVerdict::NonFinite);
  stream::Setpoint nan_velocity = setpoint(2, 10.002, 0.2);
  nan_velocity.flags = 1;  // a velocity given, one of it NaN: every comparison with it would pass
  nan_velocity.dq[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(stream.offer(nan_velocity, 0.002), loop::StreamVerdict::NonFinite);
  EXPECT_EQ(stream.offer(setpoint(2, 10.002, 1.5), 0.002), loop::StreamVerdict::OutsideLimits);
  EXPECT_EQ(stream.offer(setpoint(2, 10.002, 0.21), 0.002), loop::StreamVerdict::Jump);  // 10 mrad in a period
  stream::Setpoint quick = setpoint(2, 10.002, 0.2);
  quick.flags = 1;  // a velocity given, above the 0.5 rad/s limit
  quick.dq.fill(0.6);
  EXPECT_EQ(stream.offer(quick, 0.002), loop::StreamVerdict::Velocity);
  // A velocity given with the positions standing still: held to the acceleration limit all the same.
  quick.dq.fill(0.4);
  EXPECT_EQ(stream.offer(quick, 0.002), loop::StreamVerdict::Acceleration);
  // The client's clock may not stretch a jump: 0.1 rad 1000 s later by its clock is 0.002 s by the loop's.
  EXPECT_EQ(stream.offer(setpoint(2, 1010.0, 0.3), 0.002), loop::StreamVerdict::Jump);
  stream::Setpoint given = setpoint(2, 10.002, 0.2);
  given.flags = 2;  // an acceleration given
  given.ddq.fill(3.0);
  EXPECT_EQ(stream.offer(given, 0.002), loop::StreamVerdict::Acceleration);
  EXPECT_EQ(stream.rejected(), 12u);
  controller::ReferenceSample r = at_rest(0.0);
  EXPECT_FALSE(stream.evaluate(0.004, r));
  EXPECT_EQ(r.position[0], 0.2) << "the last good setpoint is kept";
  EXPECT_EQ(stream.sequence(), 1u);

  // Near a limit, moving towards it: coasting 0.1 s and braking would pass it.
  loop::StreamReference edge(limits());
  edge.begin(at_rest(0.95), 0.0);
  EXPECT_EQ(edge.offer(setpoint(1, 0.0, 0.95), 0.0), loop::StreamVerdict::Accepted);
  stream::Setpoint fast = setpoint(2, 0.002, 0.95);
  fast.flags = 1;  // a velocity given
  fast.dq.fill(0.0018);
  EXPECT_EQ(edge.offer(fast, 0.002), loop::StreamVerdict::Accepted);
  double v = 0.0018;
  double q = 0.95;
  double t = 0.002;
  std::uint64_t k = 3;
  // Speeding up at 0.9 rad/s^2 until it cannot stop in time.
  loop::StreamVerdict verdict = loop::StreamVerdict::Accepted;
  while (verdict == loop::StreamVerdict::Accepted && k < 1000) {
    t += 0.002;
    v += 0.9 * 0.002;
    q += v * 0.002;
    stream::Setpoint next = setpoint(k++, t, q);
    next.flags = 1;
    next.dq.fill(v);
    verdict = edge.offer(next, t);
  }
  EXPECT_EQ(verdict, loop::StreamVerdict::CannotStop);
  EXPECT_LT(q + v * 0.1 - 1.0, v * v / 2.0) << "refused only once the stop would pass the limit";
}

// 0.0015 rad a period is 0.75 rad/s, 1.5 times the 0.5 rad/s limit, yet inside the two periods'
// jump. Neither a client's clock that runs fast nor a velocity it gives that the positions do not
// keep makes that motion look slower: over loop time t the reference goes no further than the
// speed limit allows over 1.05 t plus one timeout.
TEST(StreamReference, NeitherAFastClockNorAGivenVelocityMakesAMotionLookSlower) {
  struct Case {
    const char* what;
    double clock_step;  ///< the client's time a setpoint [s]
    bool velocity_given;
  };
  for (const Case c : {Case{"a clock 50 times fast", 0.1, false}, Case{"a velocity of 0 given", 0.002, true}}) {
    loop::StreamReference stream(limits());
    stream.begin(at_rest(0.0), 0.0);
    controller::ReferenceSample r = at_rest(0.0);
    for (std::uint64_t k = 0; k < 500; ++k) {
      const double t = 0.002 * static_cast<double>(k);
      stream::Setpoint s = setpoint(k + 1, c.clock_step * static_cast<double>(k), 0.0015 * static_cast<double>(k));
      if (c.velocity_given) s.flags = 1;  // dq all 0
      stream.offer(s, t);
      stream.evaluate(t, r);
      ASSERT_LE(std::abs(r.position[0]), 0.5 * (1.05 * t + 0.1) + 1e-12) << c.what << ", at t = " << t;
    }
    // Refused from the second or third on, until the silence slowed it to rest.
    EXPECT_LE(stream.sequence(), 2u) << c.what;
    EXPECT_EQ(stream.mode(), stream::StreamMode::Held) << c.what;
  }
}

// An honest client at 100 Hz whose setpoints reach the loop up to two periods late, at random, for
// 20 s: its clock runs ahead of the loop's and falls behind again, and every setpoint is taken.
TEST(StreamReference, SetpointsThatArriveWithJitterAreTakenForAsLongAsTheStreamLasts) {
  loop::StreamReference stream(limits());
  stream.begin(at_rest(0.0), 0.0);
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> late(0, 2);
  for (std::uint64_t k = 0; k < 2000; ++k) {
    const double t_client = 0.01 * static_cast<double>(k);
    // From rest: at most 0.4 rad/s and 0.32 rad/s^2.
    const double q = 0.4 * (1.0 - std::cos(0.8 * t_client));
    ASSERT_EQ(stream.offer(setpoint(k + 1, t_client, q), t_client + 0.002 * late(rng)), loop::StreamVerdict::Accepted)
        << "at " << t_client << " s";
  }
  EXPECT_EQ(stream.rejected(), 0u);
}

// A loaded client sends in bursts, and the loop takes the newest of each burst (the rest are
// superseded): consecutive setpoints it takes lie 1 to 12 of the client's periods apart. A smooth
// motion near the acceleration limit is taken whole: the velocities, averages over intervals of
// unequal length, are differenced over the distance between the intervals' middles. Differenced
// over the second interval alone, a short one after a long one looked like up to 6.5 times the
// acceleration, and the loaded examples lost setpoints to `acceleration` refusals.
TEST(StreamReference, SetpointsTakenFromBurstsAreNotRefusedForAnAccelerationThatIsNotThere) {
  loop::StreamReference stream(limits());
  stream.begin(at_rest(0.0), 0.0);
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> gap(1, 12);
  std::uint64_t k = 0;
  double t = 0.0;
  for (int taken = 0; taken < 1500; ++taken) {
    k += taken == 0 ? 1 : static_cast<std::uint64_t>(gap(rng));  // the first one period after rest
    t = 0.002 * static_cast<double>(k);
    // From rest: at most 0.45 rad/s and 0.81 rad/s^2 (the limits are 0.5 and 1).
    const double q = 0.45 / 1.8 * (1.0 - std::cos(1.8 * t));
    ASSERT_EQ(stream.offer(setpoint(k, t, q), t), loop::StreamVerdict::Accepted) << "at " << t << " s";
  }
  EXPECT_EQ(stream.rejected(), 0u);
}

// Silence for the timeout: each joint slows to rest at the acceleration limit, where
// v^2 / 2a from where it was, and stays there.
TEST(StreamReference, ASilentStreamSlowsToRestAtTheAccelerationLimitAndHolds) {
  loop::StreamReference stream(limits());
  stream.begin(at_rest(0.0), 0.0);
  controller::ReferenceSample r = at_rest(0.0);
  EXPECT_FALSE(stream.evaluate(5.0, r)) << "before its first setpoint a stream waits, at rest";
  EXPECT_EQ(stream.mode(), stream::StreamMode::Following);
  // 0.4 rad/s, reached at 1 rad/s^2.
  double t = 0.0;
  double v = 0.0;
  double q = 0.0;
  std::uint64_t k = 1;
  for (; v < 0.4 - 1e-12; ++k) {
    v = std::min(0.4, v + 0.002);
    q += v * 0.002;
    t += 0.002;
    stream::Setpoint s = setpoint(k, t, q);
    s.flags = 1;
    s.dq.fill(v);
    ASSERT_EQ(stream.offer(s, t), loop::StreamVerdict::Accepted) << k;
  }
  const double last = t;
  EXPECT_FALSE(stream.evaluate(last + 0.05, r));
  EXPECT_NEAR(r.position[1], q + 0.4 * 0.05, 1e-12) << "between setpoints it moves on with the last velocity";
  EXPECT_TRUE(stream.evaluate(last + 0.1021, r));
  EXPECT_EQ(stream.mode(), stream::StreamMode::Slowing);
  const double from = q + 0.4 * 0.1021;
  EXPECT_FALSE(stream.evaluate(last + 0.1021 + 0.2, r));
  EXPECT_NEAR(r.velocity[0], 0.4 - 0.2, 1e-12);
  EXPECT_NEAR(r.acceleration[0], -1.0, 1e-12);
  stream.evaluate(last + 2.0, r);
  EXPECT_EQ(stream.mode(), stream::StreamMode::Held);
  EXPECT_NEAR(r.position[3], from + 0.4 * 0.4 / 2.0, 1e-12);
  EXPECT_EQ(r.velocity[3], 0.0);
  EXPECT_EQ(stream.offer(setpoint(k, last + 2.0, r.position[0]), last + 2.0), loop::StreamVerdict::NotStreaming);
}

// Hardware that lets the loop run only as many cycles as the test allows: a client and the
// virtual clock in step, one setpoint a cycle.
class SteppedHardware final : public hal::JointHardware {
 public:
  explicit SteppedHardware(hal::JointHardware& inner) : inner_(inner) {}
  [[nodiscard]] int joint_count() const noexcept override { return inner_.joint_count(); }
  hal::HalStatus read(controller::JointState& state) noexcept override {
    const long r = reads_.load();
    if (r >= allowed_.load()) {
      blocked_at_.store(r);
      waiting_.store(true);
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (r >= allowed_.load() && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::microseconds(20));
      }
      waiting_.store(false);
    }
    const hal::HalStatus status = inner_.read(state);
    reads_.store(r + 1);
    return status;
  }
  hal::HalStatus write(const controller::JointVector& torque) noexcept override { return inner_.write(torque); }
  hal::HalStatus enable() noexcept override { return inner_.enable(); }
  hal::HalStatus disable() noexcept override { return inner_.disable(); }
  [[nodiscard]] bool enabled() const noexcept override { return inner_.enabled(); }
  /// From now on the loop reads only when let; returns once it waits at a read.
  void hold() {
    allowed_.store(reads_.load());
    ASSERT_TRUE(spin_until([&] { return waiting_.load(); }));
  }
  /// Lets the loop run `n` more cycles and waits until it waits at the next read: every cycle
  /// let has run to its end (taken its setpoints, written, published).
  void step(long n = 1) {
    ASSERT_TRUE(spin_until([&] { return waiting_.load(); }));
    const long target = blocked_at_.load() + n;
    allowed_.store(target);
    ASSERT_TRUE(spin_until([&] { return waiting_.load() && blocked_at_.load() == target; }));
  }
  void release() { allowed_.store(std::numeric_limits<long>::max()); }

 private:
  hal::JointHardware& inner_;
  std::atomic<long> reads_{0};
  std::atomic<long> allowed_{std::numeric_limits<long>::max()};
  std::atomic<long> blocked_at_{-1};
  std::atomic<bool> waiting_{false};
};

config::DaemonConfig stream_config() {
  config::DaemonConfig c = test::service_config();
  c.commands.client_idle_timeout_s = 60.0;
  c.commands.stream_socket_path = (test::scratch_directory() / "stream.sock").string();
  return c;
}

/// qarmd in-process on the virtual clock, its loop stepped by the test.
struct StreamService {
  explicit StreamService(config::DaemonConfig c)
      : config(std::move(c)),
        backend(config.scenario, clock),
        hardware(backend),
        daemon(config, hardware, clock, &backend, test::quiet_options(config)) {
    daemon.start();
  }
  ~StreamService() {
    hardware.release();
    daemon.request_stop();
    daemon.join();
  }
  json ask(const json& body) const { return test::request(config.commands.socket_path, body); }
  [[nodiscard]] long received() const { return daemon.stream_counters()->setpoints_received.load(); }
  [[nodiscard]] long verdicts(loop::StreamVerdict v) const {
    return daemon.stream_counters()->verdicts[static_cast<std::size_t>(v)].load();
  }
  /// Sends `s`, waits until the stream thread has handed it to the loop, then runs one cycle.
  void send_and_step(stream::Client& client, const stream::Setpoint& s) {
    const long before = received();
    ASSERT_TRUE(client.send(s)) << client.error();
    ASSERT_TRUE(spin_until([&] { return received() > before; }));
    hardware.step();
  }
  /// With the loop held: one cycle, then the state it made, the newest the client has.
  std::optional<stream::State> step_and_read(stream::Client& client) {
    hardware.step();
    std::optional<stream::State> newest;
    spin_until([&] { return (newest = client.receive(0)).has_value(); });
    // The stream thread passes states on within a millisecond of the cycle; wait a little
    // longer for one still on its way.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (auto later = client.latest()) newest = later;
    return newest;
  }
  /// The newest state the client has, after the stream thread has passed the last cycle's on;
  /// `seen` is the newest one the caller has already taken from the client, if any (the state it
  /// waits for may have come in before).
  std::optional<stream::State> newest(stream::Client& client, std::uint64_t cycle_at_least,
                                      std::optional<stream::State> seen = {}) {
    std::optional<stream::State> last = seen;
    spin_until([&] {
      while (auto s = client.receive(0)) last = s;
      return last && last->cycle >= cycle_at_least;
    });
    return last;
  }

  config::DaemonConfig config;
  loop::VirtualClock clock;
  backends::SimulatedBackend backend;
  SteppedHardware hardware;
  Daemon daemon;
};

/// 200 setpoints from `centre`, Q2 speeding up at 0.2 rad/s^2 from rest to 0.08 rad/s.
void speed_up(StreamService& s, stream::Client& client, const stream::Joints& centre) {
  for (int k = 1; k <= 200; ++k) {
    stream::Setpoint sp;
    sp.sequence = static_cast<std::uint64_t>(k);
    sp.t_s = k * 0.002;
    sp.q = centre;
    sp.q[1] += 0.1 * (k * 0.002) * (k * 0.002);
    s.send_and_step(client, sp);
  }
}

/// Starts a stream from ready and connects a client; the loop is stepped from here on.
stream::Client start_streaming(StreamService& s) {
  test::wait_for_status(s.config.commands.socket_path, [](const json& x) { return x.value("cycle", 0L) > 10; });
  const json started = s.ask({{"cmd", "start"}, {"stream", true}});
  EXPECT_TRUE(started.value("ok", false)) << started.dump();
  test::wait_for_status(s.config.commands.socket_path,
                        [](const json& x) { return x.value("state", std::string()) == "running"; });
  s.hardware.hold();
  stream::Client client(s.config.commands.stream_socket_path);
  EXPECT_TRUE(client.connected()) << client.error();
  return client;
}

// The test: 10 s at 500 Hz of a circle in joint space, every setpoint taken, the error
// inside its bound at every cycle.
TEST(StreamSocket, TenSecondsAt500HzStayInsideTheEnvelope) {
  StreamService s(stream_config());
  stream::Client client = start_streaming(s);
  ASSERT_TRUE(client.connected());
  const std::optional<stream::State> first = s.step_and_read(client);
  ASSERT_TRUE(first);
  ASSERT_EQ(first->mode, stream::StreamMode::Following);
  const stream::Joints centre = first->q_ref;
  constexpr int kSetpoints = 5000;
  constexpr double dt = 0.002;
  const double w = 2.0 * std::numbers::pi / 5.0;
  std::uint64_t checked = 0;
  std::optional<stream::State> seen;
  for (int k = 1; k <= kSetpoints; ++k) {
    const double t = k * dt;
    const double ramp = std::clamp(std::min(t, kSetpoints * dt - t), 0.0, 1.0);
    const double r = 0.1 * ramp * ramp * (3.0 - 2.0 * ramp);
    stream::Setpoint sp;
    sp.sequence = static_cast<std::uint64_t>(k);
    sp.t_s = t;
    sp.q = centre;
    sp.q[1] = centre[1] + r * std::sin(w * t);
    sp.q[2] = centre[2] + r * (1.0 - std::cos(w * t));
    s.send_and_step(client, sp);
    while (auto st = client.receive(0)) {
      seen = st;
      if (st->mode != stream::StreamMode::Following) continue;
      ++checked;
      for (std::size_t i = 0; i < 4; ++i) {
        ASSERT_LT(std::abs(st->e[i]), st->bound[i]) << "cycle " << st->cycle << " joint " << i + 1;
      }
    }
  }
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Accepted), kSetpoints);
  EXPECT_EQ(s.daemon.stream_counters()->timeouts.load(), 0);
  const std::optional<stream::State> last = s.newest(client, first->cycle + kSetpoints, seen);
  ASSERT_TRUE(last);
  EXPECT_EQ(last->sequence, static_cast<std::uint64_t>(kSetpoints));
  EXPECT_EQ(last->mode, stream::StreamMode::Following);
  EXPECT_GT(checked, 4000u) << "the states came back, one a cycle";
  EXPECT_NEAR(last->q_ref[1], centre[1], 1e-9);
}

// Malformed messages, stale, too fast and out-of-limit setpoints: counted, the last good
// reference kept, the run goes on.
TEST(StreamSocket, BadSetpointsCountedLastGoodKept) {
  StreamService s(stream_config());
  stream::Client client = start_streaming(s);
  ASSERT_TRUE(client.connected());
  const std::optional<stream::State> first = s.step_and_read(client);
  ASSERT_TRUE(first);
  ASSERT_EQ(first->mode, stream::StreamMode::Following);
  stream::Setpoint good;
  good.sequence = 1;
  good.t_s = 0.002;
  good.q = first->q_ref;
  s.send_and_step(client, good);
  stream::Setpoint stale = good;  // the same sequence again
  s.send_and_step(client, stale);
  stream::Setpoint fast = good;
  fast.sequence = 2;
  fast.t_s = good.t_s + 0.0004;
  s.send_and_step(client, fast);
  stream::Setpoint outside = good;
  outside.sequence = 3;
  outside.t_s = 0.004;
  outside.q[1] = 5.0;
  s.send_and_step(client, outside);
  stream::Setpoint jump = good;
  jump.sequence = 4;
  jump.t_s = 0.006;
  jump.q[0] += 0.05;  // 25 rad/s
  s.send_and_step(client, jump);
  stream::Setpoint nan = good;
  nan.sequence = 5;
  nan.t_s = 0.008;
  nan.q[3] = std::numeric_limits<double>::infinity();
  s.send_and_step(client, nan);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Accepted), 1);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Stale), 1);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::TooFast), 1);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::OutsideLimits), 1);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Jump), 1);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::NonFinite), 1);
  const std::optional<stream::State> after = s.newest(client, first->cycle + 6);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->rejected, 5u);
  EXPECT_EQ(after->sequence, 1u);
  EXPECT_EQ(after->q_ref, good.q) << "the last good reference, at rest";
  EXPECT_EQ(after->state, 2u) << "running";
  // Two in one cycle: the newest is taken, the other superseded.
  stream::Setpoint one = good;
  one.sequence = 6;
  one.t_s = 0.010;
  stream::Setpoint two = good;
  two.sequence = 7;
  two.t_s = 0.012;
  const long before = s.received();
  ASSERT_TRUE(client.send(one) && client.send(two));
  ASSERT_TRUE(spin_until([&] { return s.received() == before + 2; }));
  s.hardware.step();
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Superseded), 1);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Accepted), 2);
  const std::optional<stream::State> newest = s.newest(client, after->cycle + 1);
  ASSERT_TRUE(newest);
  EXPECT_EQ(newest->sequence, 7u);
}

// A stop with no stop time configured still slows a moving stream to rest before the torque
// goes off: the arm has no brakes.
TEST(StreamSocket, AStopWithNoStopTimeWaitsForTheStreamAtRest) {
  config::DaemonConfig c = stream_config();
  c.safety.stop = {0.0, 0.0};
  StreamService s(c);
  stream::Client client = start_streaming(s);
  ASSERT_TRUE(client.connected());
  const std::optional<stream::State> first = s.step_and_read(client);
  ASSERT_TRUE(first);
  for (int k = 1; k <= 150; ++k) {
    stream::Setpoint sp;
    sp.sequence = static_cast<std::uint64_t>(k);
    sp.t_s = k * 0.002;
    sp.q = first->q_ref;
    sp.q[0] += 0.25 * (k * 0.002) * (k * 0.002);  // 0.5 rad/s^2: 0.15 rad/s at the end
    s.send_and_step(client, sp);
  }
  s.hardware.release();
  const json stopped = s.ask({{"cmd", "stop"}});
  ASSERT_TRUE(stopped.value("ok", false)) << stopped.dump();
  const json ready = test::wait_for_status(s.config.commands.socket_path,
                                           [](const json& x) { return x.value("state", std::string()) == "ready"; });
  EXPECT_EQ(ready.value("stream", std::string()), "held") << "the torque went off with the reference moving";
}

// Messages that are not version 1 setpoints are counted by the stream thread and never reach
// the loop.
TEST(StreamSocket, MalformedMessagesCounted) {
  StreamService s(stream_config());
  test::wait_for_status(s.config.commands.socket_path, [](const json& x) { return x.value("cycle", 0L) > 10; });
  const int fd = ::socket(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  std::strncpy(address.sun_path, s.config.commands.stream_socket_path.c_str(), sizeof address.sun_path - 1);
  ASSERT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address), 0) << std::strerror(errno);
  ASSERT_TRUE(test::wait_until([&] { return s.daemon.stream_counters()->clients.load() == 1; }, 10.0));
  const std::array<std::uint8_t, 5> short_one{1, 0, 1, 0, 0};
  std::array<std::uint8_t, 128> wrong_version = stream::encode(stream::Setpoint{});
  wrong_version[0] = 9;
  std::array<std::uint8_t, 4096> huge{};
  ASSERT_EQ(::send(fd, short_one.data(), short_one.size(), 0), 5);
  ASSERT_EQ(::send(fd, wrong_version.data(), wrong_version.size(), 0), 128);
  ASSERT_EQ(::send(fd, huge.data(), huge.size(), 0), 4096);
  EXPECT_TRUE(test::wait_until([&] { return s.daemon.stream_counters()->malformed.load() == 3; }, 10.0));
  EXPECT_EQ(s.received(), 0);
  ::close(fd);
}

// A client that vanishes mid-stream: after the timeout the reference slows to rest and holds;
// the state says so; `start` alone does not resume it, `start --stream` streams again.
TEST(StreamSocket, AVanishedClientLeavesTheArmHeld) {
  StreamService s(stream_config());
  stream::Joints centre{};
  {
    stream::Client client = start_streaming(s);
    ASSERT_TRUE(client.connected());
    const std::optional<stream::State> first = s.step_and_read(client);
    ASSERT_TRUE(first);
    ASSERT_EQ(first->mode, stream::StreamMode::Following);
    centre = first->q_ref;
    speed_up(s, client, centre);
  }  // gone, mid-stream, moving at 0.08 rad/s
  s.hardware.release();
  const json held = test::wait_for_status(s.config.commands.socket_path, [](const json& x) {
    return x.value("state", std::string()) == "holding" && x.value("stream", std::string()) == "held";
  });
  EXPECT_EQ(held.value("state", std::string()), "holding");
  EXPECT_EQ(s.daemon.stream_counters()->timeouts.load(), 1);
  // Where it stopped: 0.1 s coasting at 0.08 rad/s, then 0.08^2 / 2a of braking, past the last setpoint.
  const double last = centre[1] + 0.1 * 0.4 * 0.4;
  const double a = s.config.motion.acceleration_max_rad_s2;
  EXPECT_NEAR(held["joints"][1]["q_ref"].get<double>(), last + 0.08 * 0.1 + 0.08 * 0.08 / (2 * a), 2e-3);
  for (const json& j : held["joints"]) EXPECT_LT(std::abs(j["e"].get<double>()), j["bound"].get<double>());
  const json resume = s.ask({{"cmd", "start"}});
  EXPECT_FALSE(resume.value("ok", true));
  EXPECT_EQ(resume.value("reason", std::string()), "stream_ended") << resume.dump();
  const json again = s.ask({{"cmd", "start"}, {"stream", true}});
  EXPECT_TRUE(again.value("ok", false)) << again.dump();
  EXPECT_EQ(again.value("result", std::string()), "streaming");
}

// Probe 9c of docs/security.md: a stream driving Q3 at 0.78 rad/s toward its upper limit
// (1.309 rad) had every setpoint taken up to a predicted stop of 1.30805 rad; the reference then
// coasted a period longer than the check assumed and reached 1.30923 rad, the arm 1.31002 rad:
// position_limit. Setpoints, and where each would come to rest, now stay in the goal range (the
// limit less lambda_inf and the overshoot margin); the arm stops inside its limit and holds.
TEST(StreamSocket, AStreamDrivingAJointToItsLimitStopsTheArmInsideIt) {
  StreamService s(stream_config());
  stream::Client client = start_streaming(s);
  ASSERT_TRUE(client.connected());
  const std::optional<stream::State> first = s.step_and_read(client);
  ASSERT_TRUE(first);
  const stream::Joints centre = first->q_ref;
  const double limit = s.config.scenario.robot.limits[2].position_max_rad;
  const double top = config::goal_range(s.config, 2).max_rad;
  double max_ref = -1e9, max_q = -1e9;
  bool faulted = false;
  std::uint64_t last_cycle = 0;
  const auto scan = [&] {
    while (auto st = client.receive(0)) {
      max_ref = std::max(max_ref, st->q_ref[2]);
      max_q = std::max(max_q, st->q[2]);
      faulted = faulted || st->state == 5;
      last_cycle = std::max(last_cycle, st->cycle);
    }
  };
  // Up to 0.78 rad/s at 1 rad/s^2, then on at that speed until 0.05 rad past the limit.
  double q = centre[2], v = 0.0;
  std::uint64_t steps = 0;
  for (int k = 1; q < limit + 0.05; ++k, ++steps) {
    v = std::min(0.78, v + 1.0 * 0.002);
    q += v * 0.002;
    stream::Setpoint sp;
    sp.sequence = static_cast<std::uint64_t>(k);
    sp.t_s = k * 0.002;
    sp.q = centre;
    sp.q[2] = q;
    s.send_and_step(client, sp);
    scan();
  }
  for (int k = 0; k < 500; ++k, ++steps) {  // 1 s more: slowed to rest and held
    s.hardware.step();
    scan();
  }
  // The states of the last cycles may still be on their way from the stream thread.
  const std::uint64_t through = first->cycle + steps;
  spin_until([&] {
    scan();
    return last_cycle >= through;
  });
  EXPECT_GT(s.verdicts(loop::StreamVerdict::CannotStop), 0) << "the setpoints that could not stop were refused";
  EXPECT_FALSE(faulted);
  EXPECT_LE(max_ref, top + 1e-9) << "the reference stayed in the goal range";
  EXPECT_LT(max_q, limit) << "the arm stayed inside its limit";
  s.hardware.release();
  const json held = test::wait_for_status(s.config.commands.socket_path, [](const json& x) {
    return x.value("state", std::string()) == "holding" && x.value("stream", std::string()) == "held";
  });
  EXPECT_TRUE(held["fault"].is_null()) << held.dump();
}

// A client that floods while the loop is between cycles: the queue to the loop holds what it
// can, the rest is dropped and counted, and the next cycle takes the newest queued, one setpoint.
TEST(StreamSocket, AFloodFillsTheQueueTheRestIsDroppedAndOneCycleTakesOne) {
  StreamService s(stream_config());
  stream::Client client = start_streaming(s);
  ASSERT_TRUE(client.connected());
  const std::optional<stream::State> first = s.step_and_read(client);
  ASSERT_TRUE(first);
  stream::Setpoint sp;
  sp.q = first->q_ref;
  constexpr long kSent = 500;
  for (long k = 1; k <= kSent; ++k) {
    sp.sequence = static_cast<std::uint64_t>(k);
    sp.t_s = 0.002 * static_cast<double>(k);
    ASSERT_TRUE(client.send(sp)) << client.error();
  }
  const loop::StreamCounters& c = *s.daemon.stream_counters();
  ASSERT_TRUE(spin_until([&] { return c.setpoints_received.load() + c.setpoints_dropped.load() == kSent; }));
  const long queued = c.setpoints_received.load();
  EXPECT_LE(queued, static_cast<long>(loop::StreamChannel::kSetpointCapacity));
  EXPECT_GE(queued, static_cast<long>(loop::StreamChannel::kSetpointCapacity) - 1);
  EXPECT_EQ(c.setpoints_dropped.load(), kSent - queued);
  const std::optional<stream::State> after = s.step_and_read(client);
  ASSERT_TRUE(after);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Accepted), 1);
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Superseded), queued - 1);
  EXPECT_EQ(after->sequence, static_cast<std::uint64_t>(queued)) << "the newest that was queued";
  EXPECT_EQ(after->state, 2u);
}

// The most a setpoint may move the reference off its path in one cycle is two periods' motion at
// the speed limit (the jump check), whatever its clock says. Where the envelope is at its
// narrowest, a step of all of that on every joint at once stays inside the envelope.
TEST(StreamSocket, TheLargestStepASetpointMayMakeStaysInsideTheEnvelope) {
  StreamService s(stream_config());
  stream::Client client = start_streaming(s);
  ASSERT_TRUE(client.connected());
  const std::optional<stream::State> first = s.step_and_read(client);
  ASSERT_TRUE(first);
  stream::Setpoint sp;
  sp.q = first->q_ref;
  std::uint64_t k = 1;
  const auto hold_for = [&](int cycles) {
    for (int n = 0; n < cycles; ++n, ++k) {
      sp.sequence = k;
      sp.t_s = sp.t_s + 0.002;
      s.send_and_step(client, sp);
    }
  };
  // Until every joint's envelope is within 2 % of its narrowest, lambda_inf (T_p is planned from
  // the start, so the time that takes is not known beforehand).
  const auto& joints = s.config.scenario.controller.ppc.performance.joints;
  bool narrow = false;
  while (!narrow && k < 20000) {
    hold_for(50);
    const std::optional<stream::State> st = client.latest();
    narrow = st.has_value();
    for (std::size_t i = 0; i < 4 && narrow; ++i) narrow = st->bound[i] <= 1.02 * joints[i].envelope.lambda_inf;
  }
  ASSERT_TRUE(narrow);
  while (client.receive(0)) {
  }
  const controller::MoveLimits limits = config::move_limits(s.config);
  for (std::size_t i = 0; i < 4; ++i) sp.q[i] += 0.98 * 2.0 * limits.speed_rad_s[i] * 0.002;
  // Its clock leaps 0.1 s, so the step looks slow enough to the velocity check, and it gives a
  // velocity of 0, so the reference stands at the step's end (the next ones there are taken).
  sp.sequence = k++;
  sp.t_s += 0.1;
  sp.flags = 1;
  s.send_and_step(client, sp);
  sp.flags = 0;
  EXPECT_EQ(s.verdicts(loop::StreamVerdict::Accepted), static_cast<long>(k) - 1) << "every setpoint and the step taken";
  std::array<double, 4> worst{};
  for (int n = 0; n < 100; ++n, ++k) {
    sp.sequence = k;
    sp.t_s += 0.002;
    s.send_and_step(client, sp);
    while (auto st = client.receive(0)) {
      ASSERT_EQ(st->state, 2u) << "running, no fault, at cycle " << st->cycle;
      ASSERT_EQ(st->rejected, 0u);
      for (std::size_t i = 0; i < 4; ++i) worst[i] = std::max(worst[i], std::abs(st->e[i]) / st->bound[i]);
    }
  }
  for (std::size_t i = 0; i < 4; ++i) {
    // About 0.6 of the envelope, give or take the 1.5 mrad an encoder count makes of the error.
    EXPECT_LT(worst[i], 1.0) << "joint " << i + 1;
    EXPECT_GT(worst[i], 0.2) << "joint " << i + 1 << ": the step was seen";
  }
}

// A client that stays but sends nothing more is told, state by state: following for the timeout,
// then slowing, then held, with qarmd holding.
TEST(StreamSocket, ASilentClientIsToldTheArmSlowsToRestAndHolds) {
  StreamService s(stream_config());
  stream::Client client = start_streaming(s);
  ASSERT_TRUE(client.connected());
  const std::optional<stream::State> first = s.step_and_read(client);
  ASSERT_TRUE(first);
  speed_up(s, client, first->q_ref);
  const std::uint64_t last_setpoint = first->cycle + 200;
  std::uint64_t slowing_from = 0;
  std::uint64_t held_from = 0;
  stream::StreamMode mode = stream::StreamMode::Following;
  for (int k = 0; k < 300 && held_from == 0; ++k) {
    s.hardware.step();
    while (auto st = client.receive(0)) {
      ASSERT_GE(static_cast<int>(st->mode), static_cast<int>(mode)) << "cycle " << st->cycle << ": never back";
      if (st->mode == stream::StreamMode::Slowing && slowing_from == 0) slowing_from = st->cycle;
      if (st->mode == stream::StreamMode::Held && held_from == 0) held_from = st->cycle;
      if (st->mode == stream::StreamMode::Held) {
        EXPECT_EQ(st->state, 3u) << "holding";
      }
      mode = st->mode;
    }
  }
  const std::optional<stream::State> last = s.step_and_read(client);
  ASSERT_TRUE(last);
  EXPECT_EQ(last->mode, stream::StreamMode::Held);
  EXPECT_EQ(last->state, 3u);
  // 0.1 s of silence is 50 cycles; 0.08 rad/s at the acceleration limit stops in 0.08 / a.
  ASSERT_GT(slowing_from, 0u);
  ASSERT_GT(held_from, slowing_from);
  EXPECT_NEAR(static_cast<double>(slowing_from - last_setpoint), 50.0, 2.0);
  const double stop_cycles = 0.08 / s.config.motion.acceleration_max_rad_s2 / 0.002;
  EXPECT_NEAR(static_cast<double>(held_from - slowing_from), stop_cycles, 2.0);
  EXPECT_EQ(s.daemon.stream_counters()->timeouts.load(), 1);
}

// The command socket's peer rules, on the stream socket: its mode and group; a user outside the
// group refused; a group member in; a second client refused while it streams; root takes the slot.
TEST(StreamSocket, OnlyRootAndTheGroupGetInOneAtATimeAndRootTakesTheSlot) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as other users";
  group* nogroup = ::getgrnam("nogroup");
  if (nogroup == nullptr) GTEST_SKIP() << "no group 'nogroup' here";
  const gid_t allowed = nogroup->gr_gid;
  config::DaemonConfig c = stream_config();
  c.commands.socket_group = "nogroup";
  std::filesystem::permissions(test::scratch_directory(), std::filesystem::perms(0755));
  StreamService s(c);
  const std::string& path = c.commands.stream_socket_path;
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777U, 0660U);
  EXPECT_EQ(st.st_gid, allowed);
  // Let the file system pass everyone, so the refusal seen is qarmd's own SO_PEERCRED check.
  ::chmod(path.c_str(), 0666);
  // A client as uid 65534: exit 0 once it has a state (then, with `stay`, 4 when qarmd closes it
  // later), 3 when qarmd closes it before any state.
  const auto as_user = [&](gid_t gid, bool stay, int ready_fd) {
    const pid_t child = ::fork();
    if (child == 0) {
      if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(65534) != 0) _exit(2);
      stream::Client client(path);
      std::optional<stream::State> state;
      for (int k = 0; k < 100 && !state && client.connected(); ++k) state = client.receive(100);
      if (!state) _exit(client.connected() ? 5 : 3);
      if (!stay) _exit(0);
      [[maybe_unused]] const auto n = ::write(ready_fd, "r", 1);
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (client.connected() && std::chrono::steady_clock::now() < until) client.receive(100);
      _exit(client.connected() ? 5 : 4);
    }
    return child;
  };
  const auto exit_status = [](pid_t child) {
    int status = 0;
    ::waitpid(child, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  EXPECT_EQ(exit_status(as_user(1, false, -1)), 3) << "outside the group: refused";
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t member = as_user(allowed, true, ready[1]);
  char byte = 0;
  ASSERT_EQ(::read(ready[0], &byte, 1), 1) << "the group member has its states";
  EXPECT_EQ(exit_status(as_user(allowed, false, -1)), 3) << "a second member while one streams: refused";
  stream::Client root(path);
  ASSERT_TRUE(root.connected()) << root.error();
  EXPECT_TRUE(s.newest(root, 0)) << "root has the slot and its states";
  EXPECT_EQ(exit_status(member), 4) << "the member's stream closed for root";
  ::close(ready[0]);
  ::close(ready[1]);
  EXPECT_EQ(s.daemon.stream_counters()->clients.load(), 2);
  EXPECT_EQ(s.daemon.stream_counters()->clients_refused.load(), 2);
}

}  // namespace
}  // namespace qarm::daemon::service
