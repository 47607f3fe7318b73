// Quasi-steady compressible flow through a restriction (valves, prechamber throat).
// SPDX-License-Identifier: MIT
//
// Isentropic nozzle flow from upstream (p_u, T_u) to downstream pressure p_d, π = p_d/p_u:
//   ṁ = C_d A p_u / sqrt(R T_u) · Ψ(π),
//   Ψ = sqrt( 2γ/(γ−1) (π^{2/γ} − π^{(γ+1)/γ}) )          for π > π* = (2/(γ+1))^{γ/(γ−1)},
//   Ψ = sqrt( γ (2/(γ+1))^{(γ+1)/(γ−1)} )                    choked.
// Ref: Heywood (1988) App. C. The subsonic branch has an infinite slope at π → 1, which makes the
// flow stiff and non-differentiable at zero pressure difference. Below a pressure-difference band
// 1 − π < ε (default 2 %) Ψ is replaced by the quadratic e(a + b e), e = 1 − π, that matches Ψ and
// dΨ/dπ at 1 − π = ε and is 0 at π = 1. The result is C¹, odd in (p_a − p_b) up to the upstream
// state, and exactly zero at equal pressures.
// @tparam T double or ceres::Jet.
#pragma once

#include <cmath>
#include <limits>

#include "core/scalar.h"

namespace idisim::gas_exchange {

/// Upstream/downstream gas state at one side of a restriction.
template <typename T>
struct PortState {
  T p;      ///< pressure [Pa]
  T temp;   ///< temperature [K]
  T r;      ///< gas constant [J/(kg K)]
  T gamma;  ///< c_p/c_v [-]
};

/// Result of a restriction evaluation: ṁ > 0 from side a to side b [kg/s], and the partial
/// derivatives of ṁ with respect to p_a and p_b [kg/(s Pa)] (used by the W-method Jacobian).
template <typename T>
struct OrificeFlow {
  T mdot;
  T dmdot_dpa;
  T dmdot_dpb;
  bool a_upstream;  ///< true if side a is upstream (ṁ ≥ 0)
};

/// ln(1 − x), with the last x of this thread remembered (the band is fixed for a model).
inline double LogOneMinus(double x) {
  thread_local double last_x = std::numeric_limits<double>::quiet_NaN(), last_log = 0;
  if (x != last_x) {
    last_x = x;
    last_log = std::log(1.0 - x);
  }
  return last_log;
}

/// Ψ(π) and dΨ/dπ for 0 < π ≤ 1 with the low-Δp regularization.
template <typename T>
void FlowFunction(const T& pr, const T& gamma, double band, T* psi, T* dpsi) {
  using std::exp;
  using std::log;
  using std::sqrt;
  const T g1 = gamma - 1.0;
  const T inv_g = 1.0 / gamma;
  const T inv_g1 = 1.0 / g1;
  const T c = 2.0 * gamma * inv_g1;
  // Branches compare value parts only. Inside the low-Δp band (π > 1 − band > π*, since the
  // band is below 0.2 and π* ≈ 0.53) no critical-ratio test is needed; elsewhere it is done on
  // π^{(γ−1)/γ} ≤ 2/(γ+1), which the subsonic law needs anyway.
  const double prv = Value(pr);
  // Ψ² = c π^{2/γ} (1 − π^{(γ−1)/γ}); with s = π^{1/γ} = exp(ln π/γ) (one exp and one log per
  // call): π^{2/γ} = s², π^{(γ−1)/γ} = π/s.
  auto subsonic = [&](const T& x, const T& s, const T& q, T* f, T* df) {
    const T a = s * s;
    const T inner = c * a * (1.0 - q);
    *f = sqrt(inner);
    // d/dx [a − a q] = (2/γ) a/x − ((γ+1)/γ) a q/x
    const T dinner = c * a * (1.0 / x) * (2.0 * inv_g - (gamma + 1.0) * inv_g * q);
    *df = 0.5 * dinner * (1.0 / *f);
  };
  const T e = 1.0 - pr;
  if (1.0 - prv >= band) {
    const T s = exp(inv_g * log(pr));
    const T q = pr * (1.0 / s);
    if (Value(q) <= 2.0 / (Value(gamma) + 1.0)) {  // π ≤ π* = (2/(γ+1))^{γ/(γ−1)}: choked
      *psi = sqrt(gamma * exp((gamma + 1.0) * inv_g1 * log(2.0 / (gamma + 1.0))));
      *dpsi = 0.0 * pr;
      return;
    }
    subsonic(pr, s, q, psi, dpsi);
    return;
  }
  // Quadratic in e matched at e = band: f(e) = a e + b e², f(band) = f0, f'(band) = −dΨ/dπ.
  T f0, df0;
  const T xb = T(1.0 - band) + 0.0 * pr;
  const T sb = exp(inv_g * LogOneMinus(band));
  subsonic(xb, sb, xb * (1.0 / sb), &f0, &df0);
  const T s0 = -df0;
  const double inv_band = 1.0 / band;
  const T b = (s0 * band - f0) * (inv_band * inv_band);
  const T a = 2.0 * f0 * inv_band - s0;  // (f0 − b band²)/band
  *psi = e * (a + b * e);
  *dpsi = -(a + 2.0 * b * e);
}

/// Mass flow through a restriction of effective area C_d·A [m²] between sides a and b.
/// cda_ab applies when a is upstream, cda_ba when b is upstream.
template <typename T>
OrificeFlow<T> RestrictionFlow(const PortState<T>& a, const PortState<T>& b, const T& cda_ab,
                               const T& cda_ba, double band = 0.02) {
  using std::sqrt;
  OrificeFlow<T> out;
  const bool a_up = Value(a.p) >= Value(b.p);
  out.a_upstream = a_up;
  const PortState<T>& u = a_up ? a : b;
  const PortState<T>& d = a_up ? b : a;
  const T cda = a_up ? cda_ab : cda_ba;
  const T pr = d.p * (1.0 / u.p);
  T psi, dpsi;
  FlowFunction(pr, u.gamma, band, &psi, &dpsi);
  const T k = cda * (1.0 / sqrt(u.r * u.temp));
  const T m = k * u.p * psi;
  // ∂ṁ/∂p_u = k (Ψ − π dΨ/dπ), ∂ṁ/∂p_d = k dΨ/dπ
  const T dm_du = k * (psi - pr * dpsi);
  const T dm_dd = k * dpsi;
  if (a_up) {
    out.mdot = m;
    out.dmdot_dpa = dm_du;
    out.dmdot_dpb = dm_dd;
  } else {
    out.mdot = -m;
    out.dmdot_dpa = -dm_dd;
    out.dmdot_dpb = -dm_du;
  }
  return out;
}

}  // namespace idisim::gas_exchange
