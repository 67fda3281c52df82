// qarm-sandbox-exec UNIT_FILE -- COMMAND ARGS...
//
// Runs COMMAND under the seccomp part of a systemd unit's sandbox, set up as systemd's
// exec_child() sets it up, without systemd as PID 1 (tests/daemon/service/sandbox_test.cpp):
//   RestrictAddressFamilies=  socket() of a family not allowed fails with EAFNOSUPPORT; socketpair()
//                             too, which systemd leaves alone (stricter than systemd, never looser)
//   SystemCallFilter=         an allow-list (with @default, as systemd adds it) or a deny-list; @group
//                             names expanded by `systemd-analyze syscall-filter`; a call outside the
//                             filter kills the process with SIGSYS (SystemCallErrorNumber=: that errno)
//   SystemCallArchitectures=native  a call through another ABI kills the process
//   MemoryDenyWriteExecute=, RestrictNamespaces=yes, LockPersonality=  as systemd's own filters
// with no_new_privs set. The rest of the sandbox (User=, capabilities, limits, mounts,
// PrivateNetwork=, DevicePolicy=) is not reproduced. Exit status 125: the unit could not be
// applied; 127: COMMAND could not be executed; otherwise COMMAND's.

#include <sched.h>
#include <seccomp.h>
#include <sys/mman.h>
#include <sys/personality.h>
#include <sys/prctl.h>
#include <sys/shm.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

constexpr int kCannotApply = 125;
constexpr int kCannotExecute = 127;

// What a unit asks of the seccomp sandbox, its lines merged as systemd merges them.
struct Sandbox {
  bool restrict_families = false;
  bool families_allow_list = false;
  std::set<int> families;
  bool filter_syscalls = false;
  bool syscall_allow_list = false;
  std::map<std::string, int> syscalls;  ///< name -> errno of its own, or -1 for the list's action
  int syscall_errno = -1;               ///< SystemCallErrorNumber=; -1 kills the process
  bool native_only = false;
  bool deny_write_execute = false;
  bool restrict_namespaces = false;
  bool lock_personality = false;
};

#define QARM_NAMED(x) \
  { #x, x }
const std::map<std::string, int> kFamilies = {
    QARM_NAMED(AF_UNIX),       QARM_NAMED(AF_LOCAL),     QARM_NAMED(AF_INET),      QARM_NAMED(AF_INET6),
    QARM_NAMED(AF_NETLINK),    QARM_NAMED(AF_PACKET),    QARM_NAMED(AF_BLUETOOTH), QARM_NAMED(AF_CAN),
    QARM_NAMED(AF_ALG),        QARM_NAMED(AF_VSOCK),     QARM_NAMED(AF_XDP),       QARM_NAMED(AF_TIPC),
    QARM_NAMED(AF_KEY),        QARM_NAMED(AF_APPLETALK), QARM_NAMED(AF_AX25),      QARM_NAMED(AF_IPX),
    QARM_NAMED(AF_X25),        QARM_NAMED(AF_RDS),       QARM_NAMED(AF_LLC),       QARM_NAMED(AF_IB),
    QARM_NAMED(AF_MPLS),       QARM_NAMED(AF_NFC),       QARM_NAMED(AF_KCM),       QARM_NAMED(AF_QIPCRTR),
    QARM_NAMED(AF_SMC),        QARM_NAMED(AF_BRIDGE),    QARM_NAMED(AF_ATMPVC),    QARM_NAMED(AF_ATMSVC),
    QARM_NAMED(AF_PPPOX),      QARM_NAMED(AF_RXRPC),     QARM_NAMED(AF_ISDN),      QARM_NAMED(AF_PHONET),
    QARM_NAMED(AF_IEEE802154), QARM_NAMED(AF_CAIF),      QARM_NAMED(AF_SECURITY),  QARM_NAMED(AF_ROSE),
    QARM_NAMED(AF_NETROM),     QARM_NAMED(AF_IUCV),      QARM_NAMED(AF_WANPIPE),   QARM_NAMED(AF_ECONET)};
const std::map<std::string, int> kErrnos = {QARM_NAMED(EPERM),  QARM_NAMED(EACCES),      QARM_NAMED(ENOSYS),
                                            QARM_NAMED(EINVAL), QARM_NAMED(EOPNOTSUPP),  QARM_NAMED(ENOENT),
                                            QARM_NAMED(ENODEV), QARM_NAMED(EAFNOSUPPORT)};
#undef QARM_NAMED

[[noreturn]] void fail(const std::string& why) { throw std::runtime_error(why); }

// libseccomp's SCMP_A0() and friends are C compound literals, which ISO C++ does not have.
std::vector<scmp_arg_cmp> condition(unsigned arg, scmp_compare op, scmp_datum_t a, scmp_datum_t b = 0) {
  return {scmp_arg_cmp{arg, op, a, b}};
}

std::string trimmed(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return {};
  return s.substr(first, s.find_last_not_of(" \t\r\n") - first + 1);
}

std::vector<std::string> words(const std::string& value) {
  std::istringstream in(value);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

bool boolean(const std::string& key, const std::string& value) {
  for (const char* yes : {"yes", "true", "on", "1"}) {
    if (value == yes) return true;
  }
  for (const char* no : {"no", "false", "off", "0", ""}) {
    if (value == no) return false;
  }
  fail(key + "=" + value + ": not a boolean (a list is not modelled)");
}

int errno_named(const std::string& name) {
  if (const auto it = kErrnos.find(name); it != kErrnos.end()) return it->second;
  if (!name.empty() && name.find_first_not_of("0123456789") == std::string::npos) return std::stoi(name);
  fail("errno '" + name + "' is not known here");
}

// The members of `group` as `systemd-analyze syscall-filter @group` lists them: the group's name,
// then one entry a line, indented, "# ..." its description. Entries may be groups themselves.
std::vector<std::string> group_members(const std::string& group) {
  if (group.find_first_not_of("@abcdefghijklmnopqrstuvwxyz0123456789-_") != std::string::npos) {
    fail("'" + group + "' is not a group name");
  }
  FILE* pipe = popen(("systemd-analyze syscall-filter --no-pager " + group + " 2>&1").c_str(), "r");
  if (pipe == nullptr) fail("cannot run systemd-analyze: " + std::string(std::strerror(errno)));
  std::string output;
  std::vector<std::string> members;
  bool header_seen = false;
  char line[512];
  while (std::fgets(line, sizeof line, pipe) != nullptr) {
    output += line;
    const std::string entry = trimmed(line);
    if (entry.empty() || entry[0] == '#') continue;
    if (line[0] != ' ') {
      header_seen = header_seen || entry == group;
    } else if (header_seen) {
      members.push_back(entry);
    }
  }
  if (pclose(pipe) != 0 || !header_seen) fail("systemd-analyze syscall-filter " + group + ": " + output);
  return members;
}

// The system calls `name` stands for: itself, or a group's members with nested groups expanded.
std::set<std::string> expanded(const std::string& name) {
  static std::map<std::string, std::set<std::string>> cache;
  if (name.empty() || name[0] != '@') return {name};
  if (const auto it = cache.find(name); it != cache.end()) return it->second;
  cache[name] = {};  // a group that names itself again adds nothing the second time
  std::set<std::string> calls;
  for (const std::string& member : group_members(name)) calls.merge(expanded(member));
  return cache[name] = calls;
}

void add_address_families(Sandbox& s, const std::string& value) {
  if (value.empty() || value == "none") {  // "" lifts the restriction, "none" allows no family
    s.restrict_families = value == "none";
    s.families_allow_list = true;
    s.families.clear();
    return;
  }
  const bool invert = value[0] == '~';
  if (!s.restrict_families) {
    s.restrict_families = true;
    s.families_allow_list = !invert;
  }
  for (const std::string& name : words(value.substr(invert ? 1 : 0))) {
    const auto family = kFamilies.find(name);
    if (family == kFamilies.end()) fail("RestrictAddressFamilies: unknown family " + name);
    if (invert != s.families_allow_list) {
      s.families.insert(family->second);
    } else {
      s.families.erase(family->second);
    }
  }
}

// As systemd's seccomp_parse_syscall_filter(): an entry joins the set when the line's sense is
// the list's (or it carries an errno of its own on an allow-list), else it leaves it.
void add_syscall_filter(Sandbox& s, const std::string& value) {
  if (value.empty()) {
    s.filter_syscalls = false;
    s.syscalls.clear();
    return;
  }
  const bool invert = value[0] == '~';
  if (!s.filter_syscalls) {
    s.filter_syscalls = true;
    s.syscall_allow_list = !invert;
    if (s.syscall_allow_list) {
      for (const std::string& call : expanded("@default")) s.syscalls[call] = -1;
    }
  }
  for (const std::string& word : words(value.substr(invert ? 1 : 0))) {
    const auto colon = word.find(':');
    const int own_errno = colon == std::string::npos ? -1 : errno_named(word.substr(colon + 1));
    const bool joins = invert != s.syscall_allow_list || (invert && s.syscall_allow_list && own_errno >= 0);
    for (const std::string& call : expanded(word.substr(0, colon))) {
      if (joins) {
        s.syscalls[call] = own_errno;
      } else {
        s.syscalls.erase(call);
      }
    }
  }
}

void apply_line(Sandbox& s, const std::string& key, const std::string& value) {
  if (key == "RestrictAddressFamilies") add_address_families(s, value);
  if (key == "SystemCallFilter") add_syscall_filter(s, value);
  if (key == "SystemCallErrorNumber") s.syscall_errno = value.empty() || value == "kill" ? -1 : errno_named(value);
  if (key == "SystemCallArchitectures") {
    if (!value.empty() && value != "native") fail("SystemCallArchitectures=" + value + ": only native is modelled");
    s.native_only = value == "native";
  }
  if (key == "MemoryDenyWriteExecute") s.deny_write_execute = boolean(key, value);
  if (key == "RestrictNamespaces") s.restrict_namespaces = boolean(key, value);
  if (key == "LockPersonality") s.lock_personality = boolean(key, value);
}

// The [Service] section's lines, comments and continuations as systemd reads them.
Sandbox read_unit(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("cannot read " + path);
  Sandbox s;
  std::string section;
  std::string line;
  for (std::string raw; std::getline(in, raw);) {
    line += raw;
    if (!line.empty() && line.back() == '\\') {
      line.back() = ' ';
      continue;
    }
    const std::string text = trimmed(line);
    line.clear();
    if (text.empty() || text[0] == '#' || text[0] == ';') continue;
    if (text[0] == '[') {
      section = text;
      continue;
    }
    const auto equals = text.find('=');
    if (section == "[Service]" && equals != std::string::npos) {
      apply_line(s, trimmed(text.substr(0, equals)), trimmed(text.substr(equals + 1)));
    }
  }
  return s;
}

// One seccomp filter of the stack; the kernel takes the strictest verdict of them all.
class Filter {
 public:
  Filter(std::uint32_t default_action, bool native_only) : ctx_(seccomp_init(default_action)) {
    if (ctx_ == nullptr) fail("seccomp_init failed");
    if (native_only) {
      seccomp_attr_set(ctx_, SCMP_FLTATR_ACT_BADARCH, SCMP_ACT_KILL_PROCESS);
      return;
    }
    seccomp_attr_set(ctx_, SCMP_FLTATR_ACT_BADARCH, SCMP_ACT_ALLOW);
#if defined(__x86_64__)
    seccomp_arch_add(ctx_, SCMP_ARCH_X86);
    seccomp_arch_add(ctx_, static_cast<std::uint32_t>(SCMP_ARCH_X32));
#elif defined(__aarch64__)
    seccomp_arch_add(ctx_, SCMP_ARCH_ARM);
#endif
  }
  ~Filter() { seccomp_release(ctx_); }
  Filter(const Filter&) = delete;
  Filter& operator=(const Filter&) = delete;

  /// A rule on `call`; a call libseccomp does not know, or that no architecture here has, is skipped.
  void rule(std::uint32_t action, const std::string& call, const std::vector<scmp_arg_cmp>& conditions = {}) {
    const int number = seccomp_syscall_resolve_name(call.c_str());
    if (number == __NR_SCMP_ERROR) return;
    const int rc = seccomp_rule_add_array(ctx_, action, number, static_cast<unsigned>(conditions.size()),
                                          conditions.empty() ? nullptr : conditions.data());
    if (rc < 0 && number >= 0) fail("seccomp rule on " + call + ": " + std::strerror(-rc));
  }
  void load() {
    if (const int rc = seccomp_load(ctx_); rc < 0) fail(std::string("seccomp_load: ") + std::strerror(-rc));
  }

 private:
  scmp_filter_ctx ctx_;
};

void load_address_families(const Sandbox& s) {
  Filter f(SCMP_ACT_ALLOW, s.native_only);
  for (const char* call : {"socket", "socketpair"}) {
    for (int family = 0; family < AF_MAX; ++family) {
      if ((s.families.count(family) != 0) == s.families_allow_list) continue;
      f.rule(SCMP_ACT_ERRNO(EAFNOSUPPORT), call, condition(0, SCMP_CMP_EQ, static_cast<scmp_datum_t>(family)));
    }
    if (s.families_allow_list) {  // and every family this kernel may add later
      f.rule(SCMP_ACT_ERRNO(EAFNOSUPPORT), call, condition(0, SCMP_CMP_GE, AF_MAX));
    }
  }
  f.load();
}

// systemd's MemoryDenyWriteExecute=, RestrictNamespaces=yes and LockPersonality= filters.
void load_memory_namespace_and_personality(const Sandbox& s) {
  Filter f(SCMP_ACT_ALLOW, s.native_only);
  const auto has = [](unsigned arg, scmp_datum_t bits) { return condition(arg, SCMP_CMP_MASKED_EQ, bits, bits); };
  if (s.deny_write_execute) {
    for (const char* call : {"mmap", "mmap2"}) f.rule(SCMP_ACT_ERRNO(EPERM), call, has(2, PROT_EXEC | PROT_WRITE));
    for (const char* call : {"mprotect", "pkey_mprotect"}) f.rule(SCMP_ACT_ERRNO(EPERM), call, has(2, PROT_EXEC));
    f.rule(SCMP_ACT_ERRNO(EPERM), "shmat", has(2, SHM_EXEC));
  }
  if (s.restrict_namespaces) {
    for (const int flag :
         {CLONE_NEWCGROUP, CLONE_NEWIPC, CLONE_NEWNET, CLONE_NEWNS, CLONE_NEWPID, CLONE_NEWUSER, CLONE_NEWUTS}) {
      for (const char* call : {"unshare", "clone"}) {
        f.rule(SCMP_ACT_ERRNO(EPERM), call, has(0, static_cast<scmp_datum_t>(flag)));
      }
    }
    f.rule(SCMP_ACT_ERRNO(EPERM), "setns");
    f.rule(SCMP_ACT_ERRNO(ENOSYS), "clone3");  // its flags cannot be inspected: the C library falls back to clone
  }
  if (s.lock_personality) {
    const auto current = static_cast<scmp_datum_t>(personality(0xffffffff));
    f.rule(SCMP_ACT_ERRNO(EPERM), "personality", condition(0, SCMP_CMP_NE, current));
  }
  f.load();
}

void load_syscall_filter(const Sandbox& s) {
  const std::uint32_t refused =
      s.syscall_errno >= 0 ? SCMP_ACT_ERRNO(static_cast<std::uint32_t>(s.syscall_errno)) : SCMP_ACT_KILL_PROCESS;
  const std::uint32_t listed = s.syscall_allow_list ? SCMP_ACT_ALLOW : refused;
  const std::uint32_t others = s.syscall_allow_list ? refused : SCMP_ACT_ALLOW;
  Filter f(others, s.native_only);
  for (const auto& [call, own_errno] : s.syscalls) {
    const std::uint32_t action = own_errno >= 0 ? SCMP_ACT_ERRNO(static_cast<std::uint32_t>(own_errno)) : listed;
    if (action != others) f.rule(action, call);
  }
  f.load();
}

// In systemd's order: the system-call filter last, as close to execve() as it can be.
void enter_sandbox(const Sandbox& s) {
  if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) fail("PR_SET_NO_NEW_PRIVS: " + std::string(std::strerror(errno)));
  if (s.native_only) Filter(SCMP_ACT_ALLOW, true).load();
  if (s.restrict_families) load_address_families(s);
  if (s.deny_write_execute || s.restrict_namespaces || s.lock_personality) load_memory_namespace_and_personality(s);
  if (s.filter_syscalls) load_syscall_filter(s);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || std::strcmp(argv[2], "--") != 0) {
    std::fprintf(stderr, "usage: qarm-sandbox-exec UNIT_FILE -- COMMAND ARGS...\n");
    return kCannotApply;
  }
  try {
    enter_sandbox(read_unit(argv[1]));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qarm-sandbox-exec: %s: %s\n", argv[1], e.what());
    return kCannotApply;
  }
  execvp(argv[3], argv + 3);
  std::fprintf(stderr, "qarm-sandbox-exec: %s: %s\n", argv[3], std::strerror(errno));
  return kCannotExecute;
}
