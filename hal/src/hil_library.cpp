#include "qarm/hal/hil_library.hpp"

#include <dlfcn.h>

#include <array>

namespace qarm::hal {
namespace {

template <class Fn>
void resolve(void* handle, const std::string& path, const char* name, Fn& out) {
  dlerror();
  void* symbol = dlsym(handle, name);
  if (symbol == nullptr) {
    const char* why = dlerror();
    throw HilLoadError("HIL SDK " + path + ": no function " + name +
                       (why != nullptr ? std::string(" (") + why + ")" : ""));
  }
  out = reinterpret_cast<Fn>(symbol);  // NOLINT(cppcoreguidelines-pro-type-reinterpret-cast): dlsym's contract
}

}  // namespace

HilLibrary::HilLibrary(std::string path) : path_(std::move(path)) {
  // RTLD_NOW: every symbol the SDK needs is bound here, not in the cycle's first call.
  handle_ = dlopen(path_.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle_ == nullptr) {
    const char* why = dlerror();
    throw HilLoadError("HIL SDK library " + path_ + " cannot be loaded: " + (why != nullptr ? why : "unknown error") +
                       " (backend.hil.library; is Quanser's HIL SDK installed?)");
  }
  try {
    resolve(handle_, path_, hil::kOpenName, api_.open);
    resolve(handle_, path_, hil::kCloseName, api_.close);
    resolve(handle_, path_, hil::kSetCardSpecificOptionsName, api_.set_card_specific_options);
    resolve(handle_, path_, hil::kReadName, api_.read);
    resolve(handle_, path_, hil::kWriteOtherName, api_.write_other);
    resolve(handle_, path_, hil::kGetErrorMessageName, api_.get_error_message);
  } catch (...) {
    dlclose(handle_);
    throw;
  }
}

HilLibrary::~HilLibrary() { dlclose(handle_); }

std::string HilLibrary::error_message(hil::t_error result) const {
  std::array<char, 512> text{};
  std::string message;
  // A message longer than the buffer comes back cut short, with a negative result: keep it.
  api_.get_error_message(nullptr, result, text.data(), text.size());
  text.back() = '\0';
  message = text.data();
  if (message.empty()) message = "no message from the SDK";
  return message + " (error " + std::to_string(result) + ")";
}

}  // namespace qarm::hal
