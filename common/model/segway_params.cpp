#include "model/segway_params.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace segway {
namespace {

void require(bool ok, std::string_view field, std::string_view rule, double value) {
  if (ok) return;
  std::ostringstream msg;
  msg << field << " must be " << rule << " (got " << value << ")";
  throw std::invalid_argument(msg.str());
}
void positive(double v, std::string_view field) {
  require(std::isfinite(v) && v > 0.0, field, "a finite number > 0", v);
}
void non_negative(double v, std::string_view field) {
  require(std::isfinite(v) && v >= 0.0, field, "a finite number >= 0", v);
}

}  // namespace

MotorParams motor_from_nameplate(const MotorNameplate& plate) {
  positive(plate.stall_torque, "stall_torque");
  non_negative(plate.rated_torque, "rated_torque");
  positive(plate.nominal_speed, "nominal_speed");
  positive(plate.nominal_voltage, "nominal_voltage");
  require(plate.rated_torque <= plate.stall_torque, "rated_torque",
          "<= stall_torque", plate.rated_torque);
  return {.u0 = plate.nominal_voltage,
          .c_u = plate.stall_torque / plate.nominal_voltage,
          .c_v = (plate.stall_torque - plate.rated_torque) / plate.nominal_speed};
}

InertiaCoefficients inertia_coefficients(const SegwayParams& p) {
  InertiaCoefficients a{};
  a.I1 = p.m1 * (p.rho1 * p.rho1 + p.r1 * p.r1);
  a.I2 = p.m2 * (p.rho2 * p.rho2 + p.r2 * p.r2);
  a.a00 = p.M * (p.R * p.R + p.rho * p.rho) + (p.m1 + p.m2) * p.R * p.R;
  a.a11 = a.I1 + p.m2 * p.l * p.l;
  a.a22 = a.I2;
  a.a12 = p.m2 * p.r2 * p.l;
  a.a01 = (p.m1 * p.r1 + p.m2 * p.l) * p.R;
  a.a02 = p.m2 * p.r2 * p.R;
  return a;
}

void validate(const SegwayParams& p) {
  positive(p.M, "M");
  positive(p.R, "R");
  positive(p.rho, "rho");
  positive(p.m1, "m1");
  positive(p.rho1, "rho1");
  positive(p.r1, "r1");
  positive(p.l, "l");
  positive(p.m2, "m2");
  positive(p.rho2, "rho2");
  positive(p.r2, "r2");
  positive(p.g, "g");
  non_negative(p.c0, "c0");
  non_negative(p.b0, "b0");
  positive(p.motor.u0, "u0");
  positive(p.motor.c_u, "c_u");
  non_negative(p.motor.c_v, "c_v");
}

}  // namespace segway
