#include "analysis/linearization.h"

namespace segway {

SecondOrderLinearModel linearize_second_order(const SegwayModel& model) {
  const auto& p = model.params();
  const auto& a = model.coefficients();
  SecondOrderLinearModel m;
  m.A3 = model.mass_matrix(Vector3::Zero());
  const double cv = p.motor.c_v;
  // ∂/∂ω of ∂Φ/∂ω − Q: joint damping and back-EMF (Q = (−L, L, 0), L ∋ −c_v(ω1 − ω0)).
  m.B3 << cv, -cv, 0.0,
         -cv, cv + p.b0, -p.b0,
          0.0, -p.b0, p.b0;
  const double k1 = a.a01 * p.g / p.R;
  const double k2 = a.a02 * p.g / p.R;
  m.C3 << 0.0, 0.0, 0.0,
          0.0, p.c0 - k1, -p.c0,
          0.0, -p.c0, p.c0 - k2;
  m.b3 = Vector3(-p.motor.c_u, p.motor.c_u, 0.0);
  return m;
}

void to_first_order(const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                    const Eigen::Ref<const Eigen::MatrixXd>& C, const Eigen::Ref<const Eigen::VectorXd>& b,
                    Eigen::MatrixXd& A_out, Eigen::VectorXd& B_out) {
  const Eigen::Index n = A.rows();
  const auto lu = A.partialPivLu();
  A_out = Eigen::MatrixXd::Zero(2 * n, 2 * n);
  A_out.topRightCorner(n, n).setIdentity();
  A_out.bottomLeftCorner(n, n) = -lu.solve(C);
  A_out.bottomRightCorner(n, n) = -lu.solve(B);
  B_out = Eigen::VectorXd::Zero(2 * n);
  B_out.tail(n) = lu.solve(b);
}

LinearModel linearize(const SegwayModel& model) {
  const SecondOrderLinearModel m = linearize_second_order(model);
  Eigen::MatrixXd A;
  Eigen::VectorXd B;
  to_first_order(m.A3, m.B3, m.C3, m.b3, A, B);
  return LinearModel{A, B};
}

void linearize_rigid(const SegwayParams& p, Eigen::MatrixXd& A_out, Eigen::VectorXd& B_out) {
  validate(p);
  const InertiaCoefficients a = inertia_coefficients(p);
  // T = ½(a00 φ0'² + (a11 + 2a12 + a22) θ'² + 2(a01 + a02) cosθ φ0'θ'), Π = (a01 + a02)(g/R) cosθ.
  const double coupling = a.a01 + a.a02;
  Eigen::Matrix2d A2, B2, C2;
  A2 << a.a00, coupling, coupling, a.a11 + 2.0 * a.a12 + a.a22;
  const double cv = p.motor.c_v;
  B2 << cv, -cv, -cv, cv;
  C2 << 0.0, 0.0, 0.0, -coupling * p.g / p.R;
  const Eigen::Vector2d b2(-p.motor.c_u, p.motor.c_u);
  to_first_order(A2, B2, C2, b2, A_out, B_out);
}

}  // namespace segway
