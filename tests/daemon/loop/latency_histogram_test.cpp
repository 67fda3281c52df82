// The latency histogram: exact small values, bounded relative error, quantiles by rank.

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "qarm/daemon/loop/latency_histogram.hpp"
#include "randomizer.hpp"

namespace qarm::daemon::loop {
namespace {

TEST(LatencyHistogram, IsExactBelowSixtyFourNanoseconds) {
  for (std::int64_t v = 0; v < 64; ++v) {
    EXPECT_EQ(LatencyHistogram::bucket_of(v), v);
    EXPECT_EQ(LatencyHistogram::bucket_upper(static_cast<int>(v)), v);
  }
}

TEST(LatencyHistogram, BucketsHoldTheirValuesWithinOnePointSixPercent) {
  test::Randomizer random(7, 100000);
  for (long k = 0; k < random.count(); ++k) {
    const auto v = random.integer<std::int64_t>(64, 10'000'000'000);
    const int b = LatencyHistogram::bucket_of(v);
    const std::int64_t upper = LatencyHistogram::bucket_upper(b);
    ASSERT_GE(upper, v);
    ASSERT_LT(b == 0 ? -1 : LatencyHistogram::bucket_upper(b - 1), v);
    ASSERT_LE(static_cast<double>(upper - v), 0.016 * static_cast<double>(v));
  }
}

TEST(LatencyHistogram, QuantilesFollowTheRanks) {
  LatencyHistogram h;
  std::vector<std::int64_t> all;
  test::Randomizer random(3, 50000);
  std::lognormal_distribution<double> latency(10.0, 0.5);  // around 22 us
  for (long k = 0; k < random.count(); ++k) {
    const auto v = static_cast<std::int64_t>(latency(random.engine()));
    all.push_back(v);
    h.add(v);
  }
  std::sort(all.begin(), all.end());
  for (const double q : {0.5, 0.99, 0.999}) {
    const std::int64_t exact = all[static_cast<std::size_t>(std::ceil(q * static_cast<double>(all.size()))) - 1];
    EXPECT_GE(h.quantile(q), exact) << q;
    EXPECT_LE(static_cast<double>(h.quantile(q)), 1.016 * static_cast<double>(exact)) << q;
  }
  EXPECT_EQ(h.quantile(1.0), all.back());
  EXPECT_EQ(h.max(), all.back());
  EXPECT_EQ(h.min(), all.front());
  EXPECT_EQ(h.count(), 50000u);
}

TEST(LatencyHistogram, EmptyReportsZeroAndNegativeCountsAsZero) {
  LatencyHistogram h;
  EXPECT_EQ(h.quantile(0.99), 0);
  h.add(-5);
  EXPECT_EQ(h.max(), 0);
  EXPECT_EQ(h.quantile(0.5), 0);
}

TEST(LatencyHistogram, MergeAddsCounts) {
  LatencyHistogram a, b;
  a.add(100);
  b.add(1'000'000);
  a.merge(b);
  EXPECT_EQ(a.count(), 2u);
  EXPECT_EQ(a.max(), 1'000'000);
  EXPECT_EQ(a.min(), 100);
}

}  // namespace
}  // namespace qarm::daemon::loop
