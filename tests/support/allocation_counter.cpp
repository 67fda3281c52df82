#include "allocation_counter.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
}

namespace {

std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
thread_local bool counting_this_thread = false;
thread_local long allocations_this_thread = 0;

void note() noexcept {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
  if (counting_this_thread) ++allocations_this_thread;
}

}  // namespace

namespace qarm::test {

void start_counting_allocations() {
  allocations.store(0);
  counting.store(true);
}

long stop_counting_allocations() {
  counting.store(false);
  return allocations.load();
}

void start_counting_allocations_on_this_thread() {
  allocations_this_thread = 0;
  counting_this_thread = true;
}

long stop_counting_allocations_on_this_thread() {
  counting_this_thread = false;
  return allocations_this_thread;
}

}  // namespace qarm::test

// Interposed for the whole process: every shared library's malloc resolves here first.
extern "C" {

void* malloc(std::size_t size) {
  note();
  return __libc_malloc(size);
}

void* calloc(std::size_t count, std::size_t size) {
  note();
  return __libc_calloc(count, size);
}

void* realloc(void* ptr, std::size_t size) {
  note();
  return __libc_realloc(ptr, size);
}

void* memalign(std::size_t alignment, std::size_t size) {
  note();
  return __libc_memalign(alignment, size);
}

void* aligned_alloc(std::size_t alignment, std::size_t size) {
  note();
  return __libc_memalign(alignment, size);
}

int posix_memalign(void** out, std::size_t alignment, std::size_t size) {
  note();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}

}  // extern "C"
