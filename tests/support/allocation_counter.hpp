#pragma once
// Counts heap allocations made by this process while counting is on. malloc and friends are
// interposed (so Eigen's and KDL's allocations are seen too, not only operator new).

namespace qarm::test {

/// Turns counting on and zeroes the count.
void start_counting_allocations();
/// Turns counting off and returns the allocations made since start.
long stop_counting_allocations();

/// As above, but counts only the allocations the calling thread makes (the loop thread's,
/// while other threads write files and logs).
void start_counting_allocations_on_this_thread();
long stop_counting_allocations_on_this_thread();

}  // namespace qarm::test
