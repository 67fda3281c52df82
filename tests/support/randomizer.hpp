#pragma once
// The one seeded randomiser of the property tests (as ruckig's tests have it): each test names
// its own seed and number of cases; QARM_TEST_SEED and QARM_TEST_COUNT in the environment
// override both, and every failure inside the randomiser's scope prints them, so a failing
// draw can be repeated exactly:
//   QARM_TEST_SEED=7 QARM_TEST_COUNT=100000 build/release/tests/controller_tests --gtest_filter=...

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <random>
#include <string>

namespace qarm::test {

class Randomizer {
 public:
  /// The test's own `seed` and `count` of cases, unless the environment says otherwise.
  Randomizer(std::uint64_t seed, long count)
      : seed_(from_environment("QARM_TEST_SEED", seed)),
        count_(static_cast<long>(from_environment("QARM_TEST_COUNT", static_cast<std::uint64_t>(count)))),
        engine_(seed_),
        trace_(__FILE__, __LINE__,
               "random cases: QARM_TEST_SEED=" + std::to_string(seed_) + " QARM_TEST_COUNT=" + std::to_string(count_)) {
  }

  /// How many cases to draw.
  [[nodiscard]] long count() const noexcept { return count_; }
  [[nodiscard]] std::uint64_t seed() const noexcept { return seed_; }
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(engine_); }
  /// Uniform in [lo, hi].
  template <class I>
  I integer(I lo, I hi) {
    return std::uniform_int_distribution<I>(lo, hi)(engine_);
  }
  /// For the standard distributions and algorithms.
  std::mt19937_64& engine() noexcept { return engine_; }

 private:
  static std::uint64_t from_environment(const char* name, std::uint64_t fallback) {
    const char* text = std::getenv(name);
    return text != nullptr && *text != '\0' ? std::strtoull(text, nullptr, 10) : fallback;
  }

  std::uint64_t seed_;
  long count_;
  std::mt19937_64 engine_;
  ::testing::ScopedTrace trace_;
};

}  // namespace qarm::test
