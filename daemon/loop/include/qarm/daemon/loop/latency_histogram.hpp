#pragma once
// A fixed-size log-linear histogram of durations [ns]: exact below 64 ns, then 64 buckets per
// power of two (resolution under 1.6 %), up to about 18 minutes. add() is O(1), real-time safe.

#include <array>
#include <cstdint>

namespace qarm::daemon::loop {

class LatencyHistogram {
 public:
  static constexpr int kSubBucketBits = 6;
  static constexpr int kSubBuckets = 1 << kSubBucketBits;
  static constexpr int kOctaves = 35;
  static constexpr int kBuckets = kSubBuckets * (kOctaves + 1);

  /// Records one duration [ns]; negative values count as 0. Real-time safe.
  void add(std::int64_t ns) noexcept;
  /// Adds every count of `other`.
  void merge(const LatencyHistogram& other) noexcept;

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::int64_t max() const noexcept { return max_; }
  [[nodiscard]] std::int64_t min() const noexcept { return count_ == 0 ? 0 : min_; }
  [[nodiscard]] double mean() const noexcept;
  /// The smallest recorded-bucket upper edge at or below which a fraction `q` (0..1) of the
  /// values lie, never above max() [ns]; 0 when empty.
  [[nodiscard]] std::int64_t quantile(double q) const noexcept;

  /// Index of the bucket holding `ns`, and that bucket's largest value.
  static int bucket_of(std::int64_t ns) noexcept;
  static std::int64_t bucket_upper(int bucket) noexcept;

 private:
  std::array<std::uint64_t, kBuckets> counts_{};
  std::uint64_t count_ = 0;
  std::int64_t max_ = 0;
  std::int64_t min_ = 0;
  long double sum_ = 0.0L;
};

}  // namespace qarm::daemon::loop
