// Crank-train dynamics: variable inertia of piston + rigid con-rod, gas, inertia and friction
// torques, and the exact solve of the crankshaft balance for ε (eqs. 9, 10, 12, A1–A10).
// SPDX-License-Identifier: MIT
//
// Frame: crank centre O at the origin, cylinder axis = +Y (towards the head), crank angle φ from
// TDC of this cylinder, increasing in the direction of rotation. Crankpin C = (r sin φ, r cos φ),
// piston pin P = (0, r cos φ + L cos β) on the axis, rod angle L sin β = r sin φ (sin β = λ sin φ),
// rod CG at G = C + x_rod e, e = (P − C)/L = (−sin β, cos β).
//
// Lagrange (kinetic energy of the mechanism ½ J(φ) ω²):
//   J(φ)  = m_p (dx/dφ)² + m_rod |dr_G/dφ|² + G_rod (dβ/dφ)²
//         = m_rot r² + m_rec r² R1² + ΔG (dβ/dφ)²,   m_rec = m_p + m_rod x_rod/L,
//           m_rot = m_rod (1 − x_rod/L),  ΔG = G_rod − m_rod x_rod (L − x_rod)
//   T_in  = −(J ε + ½ J' ω²)  = t0 + t_eps ε,  t0 = −½ J' ω², t_eps = −J
// Newton–Euler (same torque, derived independently, see RodForcesNewtonEuler):
//   N_Tin = N5 cos(φ + β) + N6 sin(φ + β)    (A10),   T_in = N_Tin r
// Crankshaft balance (9) with (10), solved exactly for ε (variable effective inertia):
//   (G_tot + J(φ)) ε = T_gas − ½ J' ω² − T_l − T_fr
//   ε = (T_gas + t0 − T_l − T_fr) / (G_tot − t_eps)
// Gas torque (10): T_gas = (p − p_cc) A_p r R1(φ).  Friction torque (12): T_fr = fmep V_s / (4π)
// per cylinder (four-stroke), identical to the spec's fmep F_p r /(2π) since F_p r = V_s/2.
// Ref: Rakopoulos, Giakoumis et al. (1997/98) App. A; Heywood (1988) ch. 2; Taylor, The ICE in
// theory and practice vol. 2 ch. 8 (equivalent two-mass rod).
// @tparam T double or ceres::Jet.
#pragma once

#include <cmath>
#include <optional>
#include <sstream>
#include <string>

#include "core/scalar.h"
#include "core/units.h"
#include "dynamics/load.h"
#include "geometry/slider_crank.h"

namespace idisim::dynamics {

/// Masses of one cylinder's piston and con-rod.
template <typename T>
struct CrankTrainParams {
  /// m_p [kg], ≥ 0: piston + rings + gudgeon pin (everything moving with the pin).
  /// Default 0.8 kg [E] (physics.md §10).
  T piston_mass_kg;
  /// m_rod [kg], ≥ 0. Default 1.2 kg [E] (physics.md §10).
  T rod_mass_kg;
  /// x_rod [m], distance of the rod CG from the crankpin centre along the rod, in [0, L].
  /// Default L/3 = 0.080167 m [D]: puts m_rod/3 at the pin, so m_rec = 1.2 kg, m_rot = 0.8 kg
  /// as in physics.md §10.
  T rod_cg_from_crankpin_m;
  /// G_rod [kg m²], ≥ 0, moment of inertia of the rod about its CG (axis ∥ crankshaft).
  /// Default 0.013 kg m² [E] ≈ 0.84 × the two-mass-equivalent value m_rod x_rod (L − x_rod)
  /// = 0.01542 kg m² (real rods lie below it).
  T rod_inertia_kg_m2;

  template <typename U>
  CrankTrainParams<U> Cast() const {
    return {U(piston_mass_kg), U(rod_mass_kg), U(rod_cg_from_crankpin_m), U(rod_inertia_kg_m2)};
  }
};

/// Defaults of CrankTrainParams for a rod of length L [m] (E-6: 0.2405 m).
template <typename T>
CrankTrainParams<T> DefaultCrankTrainParams(double con_rod_m = 0.2405) {
  return {T(0.8), T(1.2), T(con_rod_m / 3.0), T(0.013)};
}

/// Checks masses ≥ 0, G_rod ≥ 0 and 0 ≤ x_rod ≤ L; the message names field, value, constraint.
inline std::optional<std::string> Validate(const CrankTrainParams<double>& p,
                                           const geometry::CylinderGeometry<double>& g) {
  std::ostringstream m;
  auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!finite_nonneg(p.piston_mass_kg)) {
    m << "piston_mass_kg = " << p.piston_mass_kg << ": violated constraint piston_mass_kg >= 0";
  } else if (!finite_nonneg(p.rod_mass_kg)) {
    m << "rod_mass_kg = " << p.rod_mass_kg << ": violated constraint rod_mass_kg >= 0";
  } else if (!finite_nonneg(p.rod_cg_from_crankpin_m) || p.rod_cg_from_crankpin_m > g.con_rod_m) {
    m << "rod_cg_from_crankpin_m = " << p.rod_cg_from_crankpin_m
      << ": violated constraint 0 <= rod_cg_from_crankpin_m <= con_rod_m = " << g.con_rod_m;
  } else if (!finite_nonneg(p.rod_inertia_kg_m2)) {
    m << "rod_inertia_kg_m2 = " << p.rod_inertia_kg_m2
      << ": violated constraint rod_inertia_kg_m2 >= 0";
  } else if (!(g.con_rod_m > g.CrankRadius())) {
    m << "con_rod_m = " << g.con_rod_m << ": violated constraint con_rod_m > stroke_m/2";
  } else {
    return std::nullopt;
  }
  return m.str();
}

// ---------------------------------------------------------------------------------------------
// Kinematics of the rod (A5, A6 divided by ω², ε)

/// Rod angle and its φ-derivatives: sin β = λ sin φ; β' = dβ/dφ, β'' = d²β/dφ².
/// ω_rod = β' ω (A5), ε_rod = β' ε + β'' ω² (A6).
template <typename T>
struct RodAngle {
  T sin_beta;  ///< sin β [-]
  T cos_beta;  ///< cos β = (1 − λ² sin² φ)^½ [-]
  T dbeta;     ///< β' = λ cos φ / cos β [-]
  T d2beta;    ///< β'' = λ sin φ (λ² − 1) / cos³ β [-]
};

template <typename T>
RodAngle<T> RodAngleOf(const geometry::CylinderGeometry<T>& g, double phi) {
  using std::sqrt;
  const double s = std::sin(phi), c = std::cos(phi);
  const T lam = g.Lambda();
  RodAngle<T> a;
  a.sin_beta = lam * s;
  a.cos_beta = sqrt(1.0 - lam * lam * s * s);
  a.dbeta = lam * c / a.cos_beta;
  a.d2beta = lam * s * (lam * lam - 1.0) / (a.cos_beta * a.cos_beta * a.cos_beta);
  return a;
}

/// Exact slider-crank kinematics at one angle, as φ-derivatives (multiply by ω, ω² + ε).
template <typename T>
struct CrankKinematics {
  T r1, r2;          ///< R1 = (dx/dφ)/r, R2 = (d²x/dφ²)/r [-] (A2, A3 without ε)
  RodAngle<T> beta;  ///< rod angle and derivatives
  T vg_x, vg_y;      ///< dr_G/dφ [m/rad], rod CG
  T ag_x, ag_y;      ///< d²r_G/dφ² [m/rad²]
};

template <typename T>
CrankKinematics<T> CrankKinematicsOf(const CrankTrainParams<T>& p,
                                     const geometry::CylinderGeometry<T>& g, double phi) {
  const double s = std::sin(phi), c = std::cos(phi);
  const T r = g.CrankRadius();
  const T a = p.rod_cg_from_crankpin_m / g.con_rod_m;  // x_rod / L
  CrankKinematics<T> k;
  k.beta = RodAngleOf(g, phi);
  const T lam = g.Lambda();
  const T q = k.beta.cos_beta;
  k.r1 = s * (1.0 + lam * c / q);
  k.r2 = c + lam * (std::cos(2.0 * phi) + lam * lam * s * s * s * s) / (q * q * q);
  // r_G = (1 − a) C + a P, C = r (sin φ, cos φ), P = (0, r + L − x).
  k.vg_x = (1.0 - a) * r * c;
  k.vg_y = -(1.0 - a) * r * s - a * r * k.r1;
  k.ag_x = -(1.0 - a) * r * s;
  k.ag_y = -(1.0 - a) * r * c - a * r * k.r2;
  return k;
}

// ---------------------------------------------------------------------------------------------
// Lagrange form

/// J(φ) and dJ/dφ of one cylinder's piston + rod.
template <typename T>
struct VariableInertia {
  T j;        ///< J(φ) [kg m²], kinetic energy of piston + rod = ½ J ω²
  T dj_dphi;  ///< dJ/dφ [kg m²/rad]
};

/// J(φ) = m_p (dx/dφ)² + m_rod |dr_G/dφ|² + G_rod β'² and its analytic φ-derivative
/// J' = 2 [m_p r² R1 R2 + m_rod (dr_G/dφ · d²r_G/dφ²) + G_rod β' β''].
/// J includes the constant part m_rod (1 − x_rod/L)² r² + …; its cycle mean is
/// CycleMeanInertia (a few 1e-3 kg m² for the E-6), see docs/models/dynamics.md on G_tot.
template <typename T>
VariableInertia<T> ReciprocatingInertia(const CrankTrainParams<T>& p,
                                        const geometry::CylinderGeometry<T>& g, double phi) {
  const CrankKinematics<T> k = CrankKinematicsOf(p, g, phi);
  const T r = g.CrankRadius();
  const T dx = r * k.r1;
  VariableInertia<T> out;
  out.j = p.piston_mass_kg * dx * dx + p.rod_mass_kg * (k.vg_x * k.vg_x + k.vg_y * k.vg_y) +
          p.rod_inertia_kg_m2 * k.beta.dbeta * k.beta.dbeta;
  out.dj_dphi = 2.0 * (p.piston_mass_kg * r * r * k.r1 * k.r2 +
                       p.rod_mass_kg * (k.vg_x * k.ag_x + k.vg_y * k.ag_y) +
                       p.rod_inertia_kg_m2 * k.beta.dbeta * k.beta.d2beta);
  return out;
}

/// Inertia torque on the crankshaft, linear in ε: T_in = t0 + t_eps ε.
template <typename T>
struct InertiaTorqueTerms {
  T t0;     ///< −½ J'(φ) ω² [N m]
  T t_eps;  ///< −J(φ) [kg m²] (N m per rad/s²)
  /// T_in at angular acceleration ε [rad/s²] → [N m].
  T At(const T& eps) const { return t0 + t_eps * eps; }
  /// Sum over cylinders (each at its own φ).
  InertiaTorqueTerms& operator+=(const InertiaTorqueTerms& o) {
    t0 += o.t0;
    t_eps += o.t_eps;
    return *this;
  }
};

/// T_in = −(J ε + ½ J' ω²) as {t0, t_eps} from J(φ), J'(φ) at speed ω [rad/s] (J depends on φ
/// only, so a caller that visits the same angle at two speeds evaluates it once).
template <typename T>
InertiaTorqueTerms<T> InertiaTorque(const VariableInertia<T>& vi, const T& omega) {
  return {-0.5 * vi.dj_dphi * omega * omega, -vi.j};
}

/// T_in = −(J ε + ½ J' ω²) as {t0, t_eps} at angle φ [rad] and speed ω [rad/s].
template <typename T>
InertiaTorqueTerms<T> InertiaTorque(const CrankTrainParams<T>& p,
                                    const geometry::CylinderGeometry<T>& g, double phi,
                                    const T& omega) {
  return InertiaTorque(ReciprocatingInertia(p, g, phi), omega);
}

/// Exact solution of the crankshaft balance (9)+(10) for ε [rad/s²]:
/// (G_tot − t_eps) ε = T_gas + t0 − T_l − T_fr. `inertia` may be the sum over cylinders.
/// g_tot_kg_m2 = G_tot [kg m²] (crankshaft + flywheel + load, without J(φ)); torques [N m].
template <typename T>
T AngularAcceleration(const T& g_tot_kg_m2, const InertiaTorqueTerms<T>& inertia,
                      const T& gas_torque_nm, const T& load_torque_nm,
                      const T& friction_torque_nm) {
  return (gas_torque_nm + inertia.t0 - load_torque_nm - friction_torque_nm) /
         (g_tot_kg_m2 - inertia.t_eps);
}

/// Cycle mean of J(φ) [kg m²] (periodic trapezoid over 2π, spectrally accurate; n ≥ 8).
template <typename T>
T CycleMeanInertia(const CrankTrainParams<T>& p, const geometry::CylinderGeometry<T>& g,
                   int n = 720) {
  T sum = T(0.0);
  for (int i = 0; i < n; ++i) sum += ReciprocatingInertia(p, g, 2.0 * kPi * i / n).j;
  return sum / double(n);
}

// ---------------------------------------------------------------------------------------------
// Newton–Euler form (Appendix A, A7–A10 re-derived)

/// Pin forces of one crank train. Unit vectors: e = (−sin β, cos β) along the rod from crankpin to
/// piston pin, n = (cos β, sin β) across it (at φ = β = 0, n is the crankpin's direction of
/// motion).
template <typename T>
struct RodForces {
  T pin_across_n;  ///< F_P·n [N]: force of the piston on the rod at the piston pin, across rod
  T pin_along_n;   ///< F_P·e [N]: same, along the rod (negative = rod in compression)
  T side_force_n;  ///< N_w [N]: force of the liner on the piston along +X (> 0 for φ ∈ (0, π)
                   ///< under gas load: the piston then bears on the −X side of the liner)
  T crankpin_x_n;  ///< force of the rod on the crankpin, X component [N]
  T crankpin_y_n;  ///< force of the rod on the crankpin, Y component [N]
  T n5_n;          ///< N5 [N]: force of the rod on the crankpin across the rod (along n)
  T n6_n;          ///< N6 [N]: same, along the rod, positive towards the crank (along −e)
  T radial_n;      ///< same, along the crank radius, positive outwards (from O to C) [N]
  T tangential_n;  ///< N_T = N5 cos(φ + β) + N6 sin(φ + β) [N] (A10)
  T torque_nm;     ///< N_T r [N m], positive in the direction of rotation
};

/// Newton–Euler pin forces at angle φ [rad], ω [rad/s], ε [rad/s²], with the gas force on the
/// piston gas_force_n = (p − p_cc) A_p [N] (positive towards the crank). Gravity neglected.
/// Piston (mass m_p at the pin):  m_p ÿ_P = −F_gas − F_P,y ;  0 = N_w − F_P,x.
/// Rod, moment about the crankpin C (a moving point, so the CG term appears):
///   L e × F_P = G_rod β̈ + x_rod e × m_rod a_G   →  F_P·n = (x_rod m_rod a_G·n − G_rod β̈)/L.
/// Along the rod, from the piston's axial balance: F_P·e = (F_P,y − (F_P·n) sin β)/cos β.
/// Rod translation: F_C = m_rod a_G − F_P (force of the crank on the rod); the rod pushes the
/// crankpin with −F_C, whose n, −e components are N5, N6.
/// With gas_force_n = 0 the result is the inertia part: torque_nm = N_Tin r = t0 + t_eps ε.
template <typename T>
RodForces<T> RodForcesNewtonEuler(const CrankTrainParams<T>& p,
                                  const geometry::CylinderGeometry<T>& g, double phi,
                                  const T& omega, const T& eps, const T& gas_force_n) {
  const CrankKinematics<T> k = CrankKinematicsOf(p, g, phi);
  const T r = g.CrankRadius();
  const T w2 = omega * omega;
  const T sb = k.beta.sin_beta, cb = k.beta.cos_beta;
  // Accelerations: piston pin (Y), rod CG, rod angle.
  const T acc_pin_y = -r * (k.r2 * w2 + k.r1 * eps);  // ÿ_P = −ẍ
  const T acc_g_x = k.vg_x * eps + k.ag_x * w2;
  const T acc_g_y = k.vg_y * eps + k.ag_y * w2;
  const T beta_dd = k.beta.dbeta * eps + k.beta.d2beta * w2;
  // Components along e = (−sβ, cβ) and n = (cβ, sβ).
  const T acc_g_n = acc_g_x * cb + acc_g_y * sb;
  const T acc_g_e = -acc_g_x * sb + acc_g_y * cb;
  RodForces<T> f;
  const T pin_y = -gas_force_n - p.piston_mass_kg * acc_pin_y;  // F_P,y
  f.pin_across_n =
      (p.rod_cg_from_crankpin_m * p.rod_mass_kg * acc_g_n - p.rod_inertia_kg_m2 * beta_dd) /
      g.con_rod_m;
  f.pin_along_n = (pin_y - f.pin_across_n * sb) / cb;
  const T pin_x = -f.pin_along_n * sb + f.pin_across_n * cb;
  f.side_force_n = pin_x;
  // Force of the rod on the crankpin: F_P − m_rod a_G.
  f.n5_n = f.pin_across_n - p.rod_mass_kg * acc_g_n;
  f.n6_n = -(f.pin_along_n - p.rod_mass_kg * acc_g_e);
  f.crankpin_x_n = pin_x - p.rod_mass_kg * acc_g_x;
  f.crankpin_y_n = pin_y - p.rod_mass_kg * acc_g_y;
  const double s = std::sin(phi), c = std::cos(phi);
  f.radial_n = f.crankpin_x_n * s + f.crankpin_y_n * c;
  // cos(φ + β), sin(φ + β).
  const T cpb = c * cb - s * sb;
  const T spb = s * cb + c * sb;
  f.tangential_n = f.n5_n * cpb + f.n6_n * spb;
  f.torque_nm = f.tangential_n * r;
  return f;
}

// ---------------------------------------------------------------------------------------------
// Equivalent two-mass rod and the classical result

/// Dynamically equivalent two-mass model of piston + rod.
template <typename T>
struct TwoMassModel {
  T reciprocating_kg;              ///< m_rec = m_p + m_rod x_rod/L, at the piston pin [kg]
  T rotating_kg;                   ///< m_rot = m_rod (1 − x_rod/L), at the crankpin [kg]
  T equivalent_rod_inertia_kg_m2;  ///< G_rod making the rod equivalent: m_rod x_rod (L − x_rod)
};

template <typename T>
TwoMassModel<T> TwoMassEquivalent(const CrankTrainParams<T>& p,
                                  const geometry::CylinderGeometry<T>& g) {
  const T a = p.rod_cg_from_crankpin_m / g.con_rod_m;
  return {p.piston_mass_kg + p.rod_mass_kg * a, p.rod_mass_kg * (1.0 - a),
          p.rod_mass_kg * p.rod_cg_from_crankpin_m * (g.con_rod_m - p.rod_cg_from_crankpin_m)};
}

/// Classical torque of a reciprocating point mass m_rec [kg] at the pin [N m], exact kinematics:
/// T = −m_rec b r R1, b = r (ω² R2 + ε R1) (A3)  →  −m_rec r² R1 (ω² R2 + ε R1).
/// The rotating mass adds −m_rot r² ε (usually lumped into G_tot).
template <typename T>
T ClassicalTwoMassInertiaTorque(const T& m_rec_kg, const geometry::CylinderGeometry<T>& g,
                                double phi, const T& omega, const T& eps) {
  const T r = g.CrankRadius();
  const T r1 = geometry::KinematicR1(g, phi);
  const T r2 = geometry::KinematicR2(g, phi);
  return -m_rec_kg * r * r * r1 * (omega * omega * r2 + eps * r1);
}

// ---------------------------------------------------------------------------------------------
// Gas and friction torques

/// Gas torque (10) [N m] with R1(φ) given (e.g. tabulated at the grid nodes): (p − p_cc) A_p r R1.
template <typename T>
T GasTorqueFromR1(const T& dp_pa, const geometry::CylinderGeometry<T>& g, const T& r1) {
  return dp_pa * g.PistonArea() * g.CrankRadius() * r1;
}

/// Gas torque (10) [N m]: (p − p_cc) A_p r R1(φ); dp_pa = p_gas − p_crankcase [Pa].
/// Equals (p − p_cc) dV/dφ, so ∫ T_gas dφ = ∫ (p − p_cc) dV.
template <typename T>
T GasTorque(const T& dp_pa, const geometry::CylinderGeometry<T>& g, double phi) {
  return GasTorqueFromR1(dp_pa, g, T(geometry::KinematicR1(g, phi)));
}

/// Friction torque (12) [N m], constant over the cycle: fmep V_s n_cyl / (4π) for a four-stroke
/// (friction work per cycle fmep V_s n_cyl over 4π of crank angle). Identical to the spec's
/// fmep F_p r/(2π) per cylinder (F_p r = V_s/2). fmep_pa ≥ 0 [Pa]; subtract it in the balance.
template <typename T>
T FrictionTorque(const T& fmep_pa, const geometry::CylinderGeometry<T>& g, int n_cylinders = 1) {
  return fmep_pa * g.SweptVolume() * double(n_cylinders) / (4.0 * kPi);
}

}  // namespace idisim::dynamics
