#pragma once
// The newest of a value one thread writes and another reads, without a lock (a triple buffer):
// each of the three slots belongs to the writer, the reader or neither at any time, and one
// atomic exchange hands a slot over. The writer never waits and never allocates; the reader sees
// the latest value published, never a torn one; values published in between are skipped. One
// writer thread, one reader thread.

#include <array>
#include <atomic>
#include <cstdint>

namespace qarm::daemon::loop {

template <class T>
class LatestValue {
 public:
  /// The writer's slot, to fill before publish(). Writer only; real-time safe.
  T& back() noexcept { return slots_[back_]; }
  /// Hands the writer's slot over as the latest value, and takes the one it replaces to fill
  /// next. Writer only; real-time safe.
  void publish() noexcept {
    back_ = static_cast<std::uint8_t>(
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel) & kIndex);
  }
  /// Takes the latest value published, if one came since the last take(): then front() is it.
  /// Reader only.
  bool take() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    front_ = static_cast<std::uint8_t>(middle_.exchange(front_, std::memory_order_acq_rel) & kIndex);
    return true;
  }
  /// The value taken last. Reader only.
  [[nodiscard]] const T& front() const noexcept { return slots_[front_]; }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;                ///< the writer's
  std::atomic<std::uint8_t> middle_{1};  ///< neither's, with kFresh when it holds a value not taken
  std::uint8_t front_ = 2;               ///< the reader's
};

}  // namespace qarm::daemon::loop
