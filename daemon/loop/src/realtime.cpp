#include "qarm/daemon/loop/realtime.hpp"

#include <malloc.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace qarm::daemon::loop {
namespace {

std::string errno_text(int error) { return std::strerror(error); }

// Not inlined, so the touched frame is really this big.
[[gnu::noinline]] void touch_stack(std::size_t bytes) {
  constexpr std::size_t kChunk = 64 * 1024;
  volatile unsigned char frame[kChunk];
  for (std::size_t i = 0; i < kChunk; i += 4096) frame[i] = 0;
  asm volatile("" : : "r"(frame) : "memory");  // the frame is used: keep it
  if (bytes > kChunk) touch_stack(bytes - kChunk);
}

}  // namespace

void lock_and_prefault_memory(std::size_t heap_bytes, RealtimeReport& report) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    report.memory_locked = true;
  } else {
    report.problems.push_back("mlockall failed (" + errno_text(errno) +
                              "): pages may be swapped out or faulted in during cycles; "
                              "raise LimitMEMLOCK / ulimit -l");
  }
  // Freed memory stays in the process, so later allocations do not fault new pages in.
  mallopt(M_TRIM_THRESHOLD, -1);
  mallopt(M_MMAP_MAX, 0);
  if (heap_bytes > 0) {
    auto* block = static_cast<unsigned char*>(std::malloc(heap_bytes));
    if (block != nullptr) {
      for (std::size_t i = 0; i < heap_bytes; i += 4096) block[i] = 0;
      std::free(block);
    }
  }
}

void make_this_thread_realtime(int priority, int cpu, std::size_t stack_bytes, RealtimeReport& report) {
  report.priority = priority;
  report.cpu = cpu;
  sched_param param{};
  param.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (rc == 0) {
    report.sched_fifo = true;
  } else {
    report.problems.push_back("SCHED_FIFO at priority " + std::to_string(priority) + " refused (" + errno_text(rc) +
                              "): grant LimitRTPRIO / CAP_SYS_NICE");
  }
  if (cpu >= 0) {
    const long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    if (cpu >= cpus) {
      report.problems.push_back("CPU " + std::to_string(cpu) + " does not exist (this machine has " +
                                std::to_string(cpus) + ")");
    } else {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<std::size_t>(cpu), &set);
      const int arc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
      if (arc == 0) {
        report.pinned = true;
      } else {
        report.problems.push_back("pinning to CPU " + std::to_string(cpu) + " refused (" + errno_text(arc) + ")");
      }
    }
  }
  touch_stack(stack_bytes);
}

}  // namespace qarm::daemon::loop
