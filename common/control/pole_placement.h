#pragma once
/// @file
/// State feedback u = −K·q by pole placement through the Frobenius form (11)-(13).

#include <Eigen/Dense>

#include "analysis/frobenius.h"

namespace segway {

/// In Frobenius coordinates u = −k·x shifts the last row of D from −a to −(a + k), so the
/// closed-loop polynomial is ∏(s − p_i) = s⁶ + d5 s⁵ + … + d0 when k = d − a; back in q,
/// K = k·G⁻¹.
/// @param poles  six closed-loop poles; complex ones in conjugate pairs.
/// @throws std::invalid_argument on a wrong count, an unpaired complex pole or a non-finite one;
///         std::domain_error when (A6, B6) is not controllable.
Eigen::Matrix<double, 1, 6> place_poles(const LinearModel& lin, const Eigen::Ref<const Eigen::VectorXcd>& poles);

/// The paper's design: all six poles at −λ0.
Eigen::Matrix<double, 1, 6> place_poles_at(const LinearModel& lin, double lambda0);

/// Eigenvalues of A − B·K.
Eigen::VectorXcd closed_loop_eigenvalues(const LinearModel& lin, const Eigen::Matrix<double, 1, 6>& K);

}  // namespace segway
