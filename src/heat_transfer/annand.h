// Annand heat transfer (eq. 6) with gas transport properties.
// SPDX-License-Identifier: MIT
//
//   q_w/F = a (λ_g/D) Re^b (T_w − T_g) + c (T_w⁴ − T_g⁴),   Re = ρ u D / μ       (W/m², into gas)
// Ref: Annand, Proc. IMechE 177 (1963) 973–996. a, b, c are calibrated; u and D are the chamber's
// velocity and length scales (main: mean piston speed and bore; prechamber: throat-driven swirl and
// the equivalent-sphere diameter, see docs/models/heat_transfer.md).
// Transport properties (air-like, 300–3000 K; within 4 % of Sutherland's law for air):
//   μ = 7.457e-6 + 4.1547e-8 T − 7.4793e-12 T²  [kg/(m s)]
//   λ = 6.1944e-3 + 7.3814e-5 T − 1.2491e-8 T²  [W/(m K)]
// @tparam T double or ceres::Jet.
#pragma once

#include <cmath>

namespace idisim::heat_transfer {

/// Annand constants of one chamber.
template <typename T>
struct AnnandParams {
  T a;         ///< convective constant a [-], domain (0, 2]; default 0.35 (main)
  T b;         ///< Reynolds exponent b [-], domain (0.3, 1); default 0.7
  T c_w_m2k4;  ///< radiative constant c [W/(m² K⁴)], ≥ 0; default 3.27e-8 (0.576 σ)

  template <typename U>
  AnnandParams<U> Cast() const {
    return {U(a), U(b), U(c_w_m2k4)};
  }
};

/// Dynamic viscosity μ(T) [kg/(m s)].
template <typename T>
T Viscosity(const T& temp) {
  return 7.457e-6 + temp * (4.1547e-8 - 7.4793e-12 * temp);
}

/// Thermal conductivity λ(T) [W/(m K)].
template <typename T>
T Conductivity(const T& temp) {
  return 6.1944e-3 + temp * (7.3814e-5 - 1.2491e-8 * temp);
}

/// Annand heat flux density into the gas for one surface at wall temperature T_w [W/m²].
template <typename T>
T AnnandFlux(const AnnandParams<T>& p, const T& rho, const T& temp, const T& velocity,
             const T& length, const T& wall_temp) {
  using std::exp;
  using std::log;
  const T re = rho * velocity * length * (1.0 / Viscosity(temp));
  const T hc = p.a * Conductivity(temp) * (1.0 / length) * exp(p.b * log(re));  // Re^b, Re > 0
  const T tw2 = wall_temp * wall_temp;
  const T tg2 = temp * temp;
  return hc * (wall_temp - temp) + p.c_w_m2k4 * (tw2 * tw2 - tg2 * tg2);
}

/// Convective coefficient h_c = a λ/D Re^b [W/(m² K)] (diagnostics).
template <typename T>
T AnnandCoefficient(const AnnandParams<T>& p, const T& rho, const T& temp, const T& velocity,
                    const T& length) {
  using std::exp;
  using std::log;
  const T re = rho * velocity * length * (1.0 / Viscosity(temp));
  return p.a * Conductivity(temp) * (1.0 / length) * exp(p.b * log(re));  // Re^b, Re > 0
}

}  // namespace idisim::heat_transfer
