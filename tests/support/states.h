#pragma once
/// @file
/// States and eigenvalues as the model tests write them.

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <complex>

#include "model/segway_model.h"

namespace segway::test {
/// (0, φ1, 0, 0, ω1, 0): a lean and its rate, the rest zero.
inline Vector6 lean(double phi1, double omega1 = 0.0) {
  Vector6 x = Vector6::Zero();
  x[kPhi1] = phi1;
  x[kOmega1] = omega1;
  return x;
}

/// The distance from x to the nearest entry of v.
inline double nearest(const Eigen::VectorXcd& v, std::complex<double> x) {
  double best = INFINITY;
  for (Eigen::Index i = 0; i < v.size(); ++i) best = std::min(best, std::abs(v[i] - x));
  return best;
}
}  // namespace segway::test
