#pragma once
/// @file
/// Physical parameters of the segway of the paper (eq. 14) and its DC motor (eqs. 5-6).
/// Pure data and pure checks: no I/O. The config layer maps YAML keys onto these fields.

namespace segway {

/// DC motor, eq. (5) with the dissipative back-EMF sign (see docs/paper-reproduction.md):
/// @f[ L = c_u u - c_v(\dot\varphi_1 - \dot\varphi_0), \quad |u| \le u_0 @f]
struct MotorParams {
  double u0 = 24.0;   ///< voltage bound [V], eq. (6)
  double c_u = 2.0;   ///< torque per volt [N·m/V]
  double c_v = 4.0;   ///< back-EMF coefficient [N·m·s]
};

/// Nameplate data of a DC motor, from which c_u and c_v follow (NOTES.md).
struct MotorNameplate {
  double stall_torque = 48.0;     ///< [N·m] at nominal voltage and zero speed
  double rated_torque = 24.0;     ///< [N·m] at nominal speed
  double nominal_speed = 6.0;     ///< [rad/s]
  double nominal_voltage = 24.0;  ///< [V]
};

/// c_u = L_stall / U_nom, c_v = (L_stall − L_rated) / ω_nom, u0 = U_nom.
/// @throws std::invalid_argument when the nameplate is not physical (names the field).
MotorParams motor_from_nameplate(const MotorNameplate& plate);

/// Mechanical and motor parameters; defaults are eq. (14) and the values of NOTES.md.
struct SegwayParams {
  // Wheel.
  double M = 10.0;     ///< wheel mass [kg]
  double R = 0.2;      ///< wheel radius [m]
  double rho = 0.1;    ///< wheel radius of gyration [m]
  // First link (pivot O at the wheel centre, hinge D at its end).
  double m1 = 25.0;    ///< [kg]
  double rho1 = 0.1;   ///< radius of gyration about its centre of mass [m]
  double r1 = 0.25;    ///< OC1 [m]
  double l = 0.5;      ///< OD, length of the first link [m]
  // Second link.
  double m2 = 50.0;    ///< [kg]
  double rho2 = 0.3;   ///< radius of gyration about its centre of mass [m]
  double r2 = 0.25;    ///< DC2 [m]
  double g = 9.8;      ///< [m/s²]
  // Inter-link spring, eqs. (2)-(3).
  double c0 = 100.0;   ///< rotational stiffness [N·m/rad]
  double b0 = 5.0;     ///< rotational viscous coefficient [N·m·s/rad]
  MotorParams motor;
};

/// The coefficients of the kinetic energy (1).
struct InertiaCoefficients {
  double a00, a11, a22, a12, a01, a02;
  double I1, I2;  ///< link inertias about O and D: I = m(ρ² + r²)
};

/// @f[ a_{00} = M(R^2+\rho^2) + (m_1+m_2)R^2,\ a_{11} = I_1 + m_2 l^2,\ a_{22} = I_2,
///     a_{12} = m_2 r_2 l,\ a_{01} = (m_1 r_1 + m_2 l)R,\ a_{02} = m_2 r_2 R @f]
InertiaCoefficients inertia_coefficients(const SegwayParams& p);

/// Checks every field: finite; masses, lengths, radii, g, c_u and u0 > 0; c0, b0, c_v ≥ 0.
/// @throws std::invalid_argument naming the field and the rule it breaks.
void validate(const SegwayParams& p);

}  // namespace segway
