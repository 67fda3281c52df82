#pragma once
// Quanser's HIL SDK, loaded at run time: dlopen of the configured library and dlsym of the
// functions of hil_api.hpp, nothing more. The build never needs the SDK; a machine without it
// fails here, when the `hil` backend opens, with the path or symbol that is missing.

#include <stdexcept>
#include <string>

#include "qarm/hal/hil_api.hpp"

namespace qarm::hal {

/// The library or one of its functions is missing (qarmd exits 5).
class HilLoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct HilFunctions {
  hil::OpenFn open = nullptr;
  hil::CloseFn close = nullptr;
  hil::SetCardSpecificOptionsFn set_card_specific_options = nullptr;
  hil::ReadFn read = nullptr;
  hil::WriteOtherFn write_other = nullptr;
  hil::GetErrorMessageFn get_error_message = nullptr;
};

class HilLibrary {
 public:
  /// dlopen(path) (a name without '/' is searched as the dynamic loader does: ld.so.conf,
  /// LD_LIBRARY_PATH) and every function resolved; throws HilLoadError naming the path and
  /// dlerror(), or the first missing symbol.
  explicit HilLibrary(std::string path);
  ~HilLibrary();
  HilLibrary(const HilLibrary&) = delete;
  HilLibrary& operator=(const HilLibrary&) = delete;

  [[nodiscard]] const HilFunctions& api() const noexcept { return api_; }
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

  /// The SDK's own text for a negative result ("... (error -14)"); not real-time safe.
  [[nodiscard]] std::string error_message(hil::t_error result) const;

 private:
  std::string path_;
  void* handle_ = nullptr;
  HilFunctions api_;
};

}  // namespace qarm::hal
