#include "observe/schema.h"

namespace segway::embedded {
extern const char kSegwayIdl[];
}

namespace segway::observe {

std::string_view segway_idl() { return embedded::kSegwayIdl; }

}  // namespace segway::observe
