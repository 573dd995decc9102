#include "plant_backend.h"

#include <iterator>

namespace segway::plant {

const char* backend_error_name(BackendError e) noexcept {
  static constexpr const char* kNames[] = {"none",     "config",           "io",          "disconnected", "timeout",
                                           "protocol", "version_mismatch", "board_fault", "solver"};  // in enum order
  static_assert(std::size(kNames) == static_cast<std::size_t>(BackendError::kSolver) + 1, "a name per error");
  const auto i = static_cast<std::size_t>(e);
  return i < std::size(kNames) ? kNames[i] : "unknown";
}

}  // namespace segway::plant
