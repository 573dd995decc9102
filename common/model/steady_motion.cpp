#include "model/steady_motion.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace segway {

SteadyMotion steady_motion(const SegwayParams& p, double speed) {
  if (!std::isfinite(speed)) throw std::invalid_argument("steady motion: the speed must be finite");
  SteadyMotion m;
  m.speed = speed;
  m.wheel_rate = -speed / p.R;
  m.bias_voltage = -p.motor.c_v * m.wheel_rate / p.motor.c_u;
  return m;
}

double max_steady_speed(const SegwayParams& p) {
  if (p.motor.c_v <= 0) return std::numeric_limits<double>::infinity();
  return p.motor.u0 * p.motor.c_u * p.R / p.motor.c_v;
}

}  // namespace segway
