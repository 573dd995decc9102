#include "model/parameter_box.h"

namespace segway {

const std::vector<BoxParameter>& default_box_parameters() {
  static const std::vector<BoxParameter> params = {
      {"m2", &SegwayParams::m2, nullptr},           {"c0", &SegwayParams::c0, nullptr},
      {"b0", &SegwayParams::b0, nullptr},           {"c_u", nullptr, &MotorParams::c_u},
      {"c_v", nullptr, &MotorParams::c_v},          {"m1", &SegwayParams::m1, nullptr},
      {"l", &SegwayParams::l, nullptr}};
  return params;
}

SegwayParams box_corner(const SegwayParams& nominal, const std::vector<BoxParameter>& parameters, double fraction,
                        int corner) {
  SegwayParams p = nominal;
  for (std::size_t k = 0; k < parameters.size(); ++k) parameters[k].of(p) *= (corner >> k & 1) ? 1 + fraction : 1 - fraction;
  return p;
}

}  // namespace segway
