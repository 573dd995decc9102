#include "plant_backend.h"

namespace segway::plant {

const char* backend_error_name(BackendError e) noexcept {
  switch (e) {
    case BackendError::kNone: return "none";
    case BackendError::kConfig: return "config";
    case BackendError::kIo: return "io";
    case BackendError::kDisconnected: return "disconnected";
    case BackendError::kTimeout: return "timeout";
    case BackendError::kProtocol: return "protocol";
    case BackendError::kVersionMismatch: return "version_mismatch";
    case BackendError::kBoardFault: return "board_fault";
    case BackendError::kSolver: return "solver";
  }
  return "unknown";
}

}  // namespace segway::plant
