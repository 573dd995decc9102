#include "control/control_law.h"

#include <cmath>
#include <stdexcept>

namespace segway {

LinearStateFeedback::LinearStateFeedback(const Eigen::Matrix<double, 1, 6>& K, double u0, bool saturate)
    : K_(K), u0_(u0), saturate_(saturate) {
  if (!K_.allFinite()) throw std::invalid_argument("feedback gain K must be finite");
  if (saturate_ && !(std::isfinite(u0_) && u0_ > 0.0)) throw std::invalid_argument("u0 must be a finite number > 0");
}

}  // namespace segway
