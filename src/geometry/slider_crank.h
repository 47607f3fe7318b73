// Slider-crank kinematics (Appendix A, eqs. A1–A3, A5–A6): piston travel, volume, areas.
// SPDX-License-Identifier: MIT
//
//   x(φ) = r(1 − cos φ) + L[1 − (1 − λ² sin² φ)^½],  λ = r/L                      (A1)
//   c = dx/dt = r ω R1,  R1 = sin φ [1 + λ cos φ (1 − λ² sin² φ)^−½]                 (A2)
//   b = d²x/dt² = r ω² R2 (+ ε r R1),
//   R2 = cos φ + λ(cos 2φ + λ² sin⁴ φ)(1 − λ² sin² φ)^−3/2                           (A3)
//   V_main(φ) = V_dead + A_p x(φ)
// φ = 0 at TDC, in radians. Ref: Heywood (1988) ch. 2; Rakopoulos et al. (1997) App. A.
// @tparam T double or ceres::Jet.
#pragma once

#include <cmath>
#include <limits>

#include "core/units.h"

namespace idisim::geometry {

/// Cylinder geometry [SI]. Main dead volume is derived from the compression ratio.
template <typename T>
struct CylinderGeometry {
  T bore_m;                ///< D [m], > 0. E-6: 0.0762.
  T stroke_m;              ///< S = 2r [m], > 0. E-6: 0.1112.
  T con_rod_m;             ///< L [m], > S/2. E-6: 0.2405.
  T compression_ratio;     ///< CR = (V_s + V_c)/V_c [-], > 1. E-6: 21.29.
  T prechamber_volume_m3;  ///< V_pc [m³], ≥ 0 and < V_c. E-6: 11.5e-6.

  T CrankRadius() const { return 0.5 * stroke_m; }
  T Lambda() const { return CrankRadius() * (1.0 / con_rod_m); }
  T PistonArea() const { return 0.25 * kPi * bore_m * bore_m; }
  T SweptVolume() const { return PistonArea() * stroke_m; }
  T ClearanceVolume() const { return SweptVolume() * (1.0 / (compression_ratio - 1.0)); }
  /// Main-chamber volume at TDC, V_c − V_pc [m³].
  T MainDeadVolume() const { return ClearanceVolume() - prechamber_volume_m3; }

  template <typename U>
  CylinderGeometry<U> Cast() const {
    return {U(bore_m), U(stroke_m), U(con_rod_m), U(compression_ratio), U(prechamber_volume_m3)};
  }
};

/// Piston travel from TDC x(φ) [m] (A1).
template <typename T>
T PistonTravel(const CylinderGeometry<T>& g, double phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T r = g.CrankRadius();
  const T lam = g.Lambda();
  const double s = sin(phi);
  return r * (1.0 - cos(phi)) + g.con_rod_m * (1.0 - sqrt(1.0 - lam * lam * s * s));
}

/// Kinematic factor R1(φ) [-] (A2): dx/dφ = r R1.
template <typename T>
T KinematicR1(const CylinderGeometry<T>& g, double phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T lam = g.Lambda();
  const double s = sin(phi);
  return s * (1.0 + lam * cos(phi) / sqrt(1.0 - lam * lam * s * s));
}

/// Kinematic factor R2(φ) [-] (A3, without the ε term): d²x/dφ² = r R2.
template <typename T>
T KinematicR2(const CylinderGeometry<T>& g, double phi) {
  using std::cos;
  using std::pow;
  using std::sin;
  using std::sqrt;
  const T lam = g.Lambda();
  const double s = sin(phi);
  const T q = 1.0 - lam * lam * s * s;
  return cos(phi) + lam * (cos(2.0 * phi) + lam * lam * s * s * s * s) / (q * sqrt(q));
}

/// Main-chamber volume V(φ) [m³].
template <typename T>
T MainVolume(const CylinderGeometry<T>& g, double phi) {
  return g.MainDeadVolume() + g.PistonArea() * PistonTravel(g, phi);
}

/// dV/dφ of the main chamber [m³/rad].
template <typename T>
T MainVolumeRate(const CylinderGeometry<T>& g, double phi) {
  return g.PistonArea() * g.CrankRadius() * KinematicR1(g, phi);
}

/// Main-chamber heat-transfer areas [m²]: head, piston crown, and exposed liner
/// π D (x + h_dead), h_dead = V_dead/A_p (the dead volume as a disc of bore area).
template <typename T>
void MainChamberAreas(const CylinderGeometry<T>& g, double phi, T* head, T* piston, T* liner) {
  *head = g.PistonArea();
  *piston = g.PistonArea();
  *liner = kPi * g.bore_m * (PistonTravel(g, phi) + g.MainDeadVolume() / g.PistonArea());
}

/// Everything the cycle needs at one crank angle, with one sin/cos evaluation.
template <typename T>
struct KinematicState {
  T travel;       ///< x(φ) [m]
  T volume;       ///< V_main(φ) [m³]
  T volume_rate;  ///< dV/dφ [m³/rad]
  T liner_area;   ///< exposed liner area π D (x + h_dead) [m²]
};

/// sin φ and cos φ, with the last angle of this thread remembered: a ROS2 step evaluates the
/// right-hand side at φ and φ + h, and the next step again at φ + h.
inline void SinCosCached(double phi, double* s, double* c) {
  struct Entry {
    double phi, s, c;
  };
  thread_local Entry last{std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0};
  if (phi != last.phi) last = Entry{phi, std::sin(phi), std::cos(phi)};
  *s = last.s;
  *c = last.c;
}

template <typename T>
KinematicState<T> Kinematics(const CylinderGeometry<T>& g, double phi) {
  using std::sqrt;
  double s, c;
  SinCosCached(phi, &s, &c);
  const T r = g.CrankRadius();
  const T lam = g.Lambda();
  const T root = sqrt(1.0 - lam * lam * s * s);
  KinematicState<T> k;
  k.travel = r * (1.0 - c) + g.con_rod_m * (1.0 - root);
  const T ap = g.PistonArea();
  const T vdead = g.MainDeadVolume();
  k.volume = vdead + ap * k.travel;
  k.volume_rate = ap * r * s * (1.0 + lam * c * (1.0 / root));
  k.liner_area = kPi * g.bore_m * (k.travel + vdead * (1.0 / ap));
  return k;
}

/// Mean piston speed c̄ = 2 S N/60 = S ω/π [m/s].
template <typename T, typename W>
auto MeanPistonSpeed(const CylinderGeometry<T>& g, const W& omega_rad_s) {
  return g.stroke_m * (omega_rad_s / kPi);
}

}  // namespace idisim::geometry
