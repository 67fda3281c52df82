#include "file_loader.hpp"

#include <unistd.h>

#include <cstdint>

namespace qarm::daemon::service {

FileLoader::FileLoader(int wake_fd) : wake_fd_(wake_fd) {
  thread_ = std::jthread([this](const std::stop_token& stop) { serve(stop); });
}

FileLoader::~FileLoader() {
  {
    const std::lock_guard lock(mutex_);
    cancel_.request_stop();
  }
  thread_.request_stop();
  wake_.notify_all();
  thread_.join();
}

void FileLoader::set_wake_fd(int wake_fd) noexcept {
  const std::lock_guard lock(mutex_);
  wake_fd_ = wake_fd;
}

void FileLoader::run(Work work) {
  {
    const std::lock_guard lock(mutex_);
    if (busy_) return;
    cancel_ = std::stop_source();
    work_ = std::move(work);
    busy_ = true;
    finished_ = false;
  }
  wake_.notify_all();
}

bool FileLoader::idle() const noexcept {
  const std::lock_guard lock(mutex_);
  return !busy_;
}

bool FileLoader::collect() {
  const std::lock_guard lock(mutex_);
  if (!busy_ || !finished_) return false;
  busy_ = false;
  finished_ = false;
  return true;
}

void FileLoader::cancel() {
  const std::lock_guard lock(mutex_);
  cancel_.request_stop();
}

void FileLoader::serve(const std::stop_token& stop) {
  std::unique_lock lock(mutex_);
  for (;;) {
    if (!wake_.wait(lock, stop, [this] { return static_cast<bool>(work_); })) return;
    Work work = std::move(work_);
    work_ = nullptr;
    const std::stop_token cancelled = cancel_.get_token();
    lock.unlock();
    work(cancelled);
    work = nullptr;  // whatever it captured goes before the caller is told
    lock.lock();
    finished_ = true;
    if (wake_fd_ >= 0) {
      const std::uint64_t one = 1;
      [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof one);
    }
  }
}

}  // namespace qarm::daemon::service
