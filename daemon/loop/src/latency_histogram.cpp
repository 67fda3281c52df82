#include "qarm/daemon/loop/latency_histogram.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace qarm::daemon::loop {

int LatencyHistogram::bucket_of(std::int64_t ns) noexcept {
  if (ns < kSubBuckets) return static_cast<int>(std::max<std::int64_t>(ns, 0));
  const auto v = static_cast<std::uint64_t>(ns);
  const int octave = static_cast<int>(std::bit_width(v)) - 1 - kSubBucketBits;  // >= 0
  if (octave >= kOctaves) return kBuckets - 1;
  const auto sub = static_cast<int>((v >> octave) & (kSubBuckets - 1));
  return kSubBuckets * (octave + 1) + sub;
}

std::int64_t LatencyHistogram::bucket_upper(int bucket) noexcept {
  if (bucket < kSubBuckets) return bucket;
  const int octave = bucket / kSubBuckets - 1;
  const int sub = bucket % kSubBuckets;
  const auto lower = (static_cast<std::int64_t>(kSubBuckets + sub)) << octave;
  return lower + ((std::int64_t{1} << octave) - 1);
}

void LatencyHistogram::add(std::int64_t ns) noexcept {
  ns = std::max<std::int64_t>(ns, 0);
  ++counts_[static_cast<std::size_t>(bucket_of(ns))];
  if (count_ == 0 || ns < min_) min_ = ns;
  max_ = std::max(max_, ns);
  ++count_;
  sum_ += static_cast<long double>(ns);
}

void LatencyHistogram::merge(const LatencyHistogram& other) noexcept {
  for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
  if (other.count_ > 0 && (count_ == 0 || other.min_ < min_)) min_ = other.min_;
  max_ = std::max(max_, other.max_);
  count_ += other.count_;
  sum_ += other.sum_;
}

double LatencyHistogram::mean() const noexcept {
  return count_ == 0 ? 0.0 : static_cast<double>(sum_ / static_cast<long double>(count_));
}

std::int64_t LatencyHistogram::quantile(double q) const noexcept {
  if (count_ == 0) return 0;
  q = std::clamp(q, 0.0, 1.0);
  const auto rank = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_))));
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    seen += counts_[i];
    if (seen >= rank) return std::min(bucket_upper(static_cast<int>(i)), max_);
  }
  return max_;
}

}  // namespace qarm::daemon::loop
