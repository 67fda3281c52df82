#pragma once
// The files a client names (a trajectory, a gain file) are read, parsed and checked here, on a
// thread of its own, one at a time: however large a file is within the limits, the command
// thread goes on reading its sockets meanwhile, so a stop or a hold is never kept waiting behind
// a load. A load can be cancelled (a stop supersedes it, or qarmd is shutting down); the work
// sees its std::stop_token and gives up at its next check. Not real-time.

#include <condition_variable>
#include <functional>
#include <mutex>
#include <stop_token>
#include <thread>

namespace qarm::daemon::service {

class FileLoader {
 public:
  using Work = std::function<void(const std::stop_token&)>;

  /// `wake_fd`, an eventfd, is written once each piece of work has finished, so the command
  /// thread's poll returns at once; -1: nobody is woken.
  explicit FileLoader(int wake_fd = -1);
  /// Cancels the work under way and waits for the thread.
  ~FileLoader();
  FileLoader(const FileLoader&) = delete;
  FileLoader& operator=(const FileLoader&) = delete;

  /// Hands `work` to the thread. Only when idle() (the previous work was collected).
  void run(Work work);
  /// No work handed over and not yet collected.
  [[nodiscard]] bool idle() const noexcept;
  /// The work handed over has finished: what it wrote is the caller's now, and the loader is
  /// idle again. False while it runs (and when idle).
  bool collect();
  /// Asks the work under way to give up (its stop_token says so); it still has to be collected.
  void cancel();
  /// For the eventfd the loader writes: the command thread's own.
  void set_wake_fd(int wake_fd) noexcept;

 private:
  void serve(const std::stop_token& stop);

  mutable std::mutex mutex_;
  std::condition_variable_any wake_;
  Work work_;                ///< handed over, not yet started
  bool busy_ = false;        ///< handed over and not yet collected
  bool finished_ = false;    ///< the work has returned
  std::stop_source cancel_;  ///< the current work's
  int wake_fd_ = -1;
  std::jthread thread_;
};

}  // namespace qarm::daemon::service
