#pragma once
// Running the command-line tools as a user does, for the CLI tests.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "wait_until.hpp"

extern "C" char** environ;

namespace qarm::test {

struct Outcome {
  int status = -1;     ///< exit status, -1 if it did not exit normally
  std::string output;  ///< stdout and stderr
};

/// Runs `command` through the shell, stderr folded into stdout.
inline Outcome run_command(const std::string& command) {
  Outcome o;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return o;
  std::array<char, 4096> buffer{};
  while (std::fgets(buffer.data(), buffer.size(), pipe) != nullptr) o.output += buffer.data();
  const int raw = pclose(pipe);
  o.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return o;
}

/// The whole file; empty if it cannot be read.
inline std::string read_whole_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// `text` with the first `from` replaced; throws if `from` is absent.
inline std::string replace_first(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::runtime_error("'" + from + "' is not in the text");
  return text.replace(at, from.size(), to);
}

/// Starts `program` with `args` (argv[0] is added), stdout and stderr to `log`, the test's
/// environment with `extra_env` ("NAME=value") in front of it. Returns the pid, -1 on failure.
inline pid_t spawn_process(const std::string& program, const std::vector<std::string>& args, const std::string& log,
                           const std::vector<std::string>& extra_env = {}) {
  std::vector<std::string> arg_storage = {program};
  arg_storage.insert(arg_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : arg_storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> env_storage = extra_env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry(*e);
    bool overridden = false;
    for (const auto& x : extra_env) overridden = overridden || entry.rfind(x.substr(0, x.find('=') + 1), 0) == 0;
    if (!overridden) env_storage.push_back(entry);
  }
  std::vector<char*> envp;
  for (auto& e : env_storage) envp.push_back(e.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = -1;
  if (posix_spawn(&pid, program.c_str(), &actions, nullptr, argv.data(), envp.data()) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&actions);
  return pid;
}

/// Starts `program` with `args` as a service manager would (fork, then exec with every signal at
/// its default disposition and none blocked, stdout and stderr to `log`). posix_spawn leaves
/// glibc's reserved signal 32 ignored in the child, so a test of what that signal does needs
/// this. Returns the pid, -1 on failure.
inline pid_t spawn_with_default_signals(const std::string& program, const std::vector<std::string>& args,
                                        const std::string& log) {
  std::vector<std::string> arg_storage = {program};
  arg_storage.insert(arg_storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : arg_storage) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  // The child of a threaded process: async-signal-safe calls only, until exec. The kernel's
  // sigaction is used, since glibc's refuses its reserved signals.
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);  // NOLINT(cppcoreguidelines-pro-type-vararg)
  if (fd < 0) ::_exit(127);
  ::dup2(fd, 1);
  ::dup2(fd, 2);
  struct KernelSigaction {
    void (*handler)(int);
    unsigned long flags;
    void (*restorer)();
    unsigned long mask;
  } const default_action{SIG_DFL, 0, nullptr, 0};
  for (long sig = 1; sig <= 64; ++sig) {
    if (sig != SIGKILL && sig != SIGSTOP)
      ::syscall(SYS_rt_sigaction, sig, &default_action, nullptr, sizeof(unsigned long));
  }
  const unsigned long none = 0;
  ::syscall(SYS_rt_sigprocmask, SIG_SETMASK, &none, nullptr, sizeof none);
  ::execve(program.c_str(), argv.data(), environ);
  ::_exit(127);
}

/// Waits for `pid` to exit; its exit status, or -1 when a signal ended it. A process still
/// there after `timeout_s` fails the test and is killed, so a test never hangs on a child.
inline int wait_exit(pid_t pid, double timeout_s = kEventTimeoutS) {
  int raw = 0;
  const bool exited =
      wait_until([&] { return waitpid(pid, &raw, WNOHANG) == pid; }, timeout_s, std::chrono::milliseconds(5));
  if (!exited) {
    ADD_FAILURE() << "process " << pid << " did not exit within " << timeout_s << " s; killed";
    kill(pid, SIGKILL);
    waitpid(pid, &raw, 0);
    return -1;
  }
  return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
}

}  // namespace qarm::test
