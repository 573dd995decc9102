#include "analysis/controllability.h"

#include <cmath>
#include <sstream>

namespace segway {

ControllabilityAnalysis analyze_controllability(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                const Eigen::Ref<const Eigen::VectorXd>& B, double u0,
                                                Eigen::Index phi1_index, Eigen::Index omega1_index,
                                                double tolerance) {
  ControllabilityAnalysis out;
  // Left eigenvectors of A are right eigenvectors of Aᵀ.
  Eigen::EigenSolver<Eigen::MatrixXd> es(A.transpose(), true);
  out.eigenvalues = es.eigenvalues();
  // The cyclic φ0 gives a zero eigenvalue that rounding can push to ±ε‖A‖.
  tolerance = std::max(tolerance, 1e-10 * A.norm());
  Eigen::Index unstable = -1;
  for (Eigen::Index i = 0; i < out.eigenvalues.size(); ++i) {
    if (out.eigenvalues[i].real() > tolerance) {
      ++out.unstable_count;
      unstable = i;
    }
  }
  if (out.unstable_count != 1) {
    std::ostringstream msg;
    msg << out.unstable_count << " unstable eigenvalues: the strip |e·q| < u0|β|/λ1 needs exactly one";
    out.reason = msg.str();
    return out;
  }
  const std::complex<double> lambda = out.eigenvalues[unstable];
  if (std::abs(lambda.imag()) > tolerance) {
    out.reason = "the unstable eigenvalue is complex";
    return out;
  }
  ControllabilityStrip s;
  s.lambda1 = lambda.real();
  s.e = es.eigenvectors().col(unstable).real().normalized();
  s.beta = s.e.dot(B);
  if (s.beta < 0) {
    s.e = -s.e;
    s.beta = -s.beta;
  }
  if (s.beta <= tolerance) {
    out.reason = "the unstable mode is not controllable (e·B = 0)";
    return out;
  }
  s.bound = u0 * s.beta / s.lambda1;
  s.limit_angle = s.bound / std::abs(s.e[phi1_index]);
  s.limit_rate = s.bound / std::abs(s.e[omega1_index]);
  out.strip = s;
  return out;
}

ControllabilityAnalysis analyze_controllability(const SegwayModel& model) {
  const LinearModel lin = linearize(model);
  return analyze_controllability(lin.A, lin.B, model.params().motor.u0, kPhi1, kOmega1);
}

ControllabilityAnalysis analyze_rigid_pendulum(const SegwayParams& params) {
  Eigen::MatrixXd A;
  Eigen::VectorXd B;
  linearize_rigid(params, A, B);
  return analyze_controllability(A, B, params.motor.u0, 1, 3);
}

ControllabilityAnalysis analyze_stiff_limit(const SegwayParams& params) {
  SegwayParams p = params;
  p.c0 = kStiffLimitC0;
  return analyze_controllability(SegwayModel(p));
}

}  // namespace segway
