// Millington–Hartless friction mean effective pressure with the transient term (eqs. 7–8).
// SPDX-License-Identifier: MIT
//
//   fmep_st = c0 CR + c1 N                  [bar, N in rpm], c0 = 0.123 bar, c1 = 4.774e-4 bar/rpm
//   (7) fmep    = fmep_st (1 + c_fr |ε/ε_max|) (8)
// Ref: Millington & Hartless, SAE 680590 (1968), as used by Rakopoulos et al. (1997).
// Internally in Pa and rad/s.
#pragma once

#include <cmath>

#include "core/units.h"

namespace idisim::friction {

/// Friction constants.
template <typename T>
struct FrictionParams {
  T cr_coefficient_pa;       ///< c0 [Pa per unit CR], ≥ 0; default 0.123 bar
  T speed_coefficient_pa_s;  ///< c1 [Pa per rad/s], ≥ 0; default 4.774e-4 bar/rpm
  T c_fr;                    ///< transient multiplier c_fr [-], ≥ 0; default 0

  template <typename U>
  FrictionParams<U> Cast() const {
    return {U(cr_coefficient_pa), U(speed_coefficient_pa_s), U(c_fr)};
  }
};

/// Steady fmep [Pa] at compression ratio cr and speed ω [rad/s] (7).
template <typename T, typename W>
T SteadyFmep(const FrictionParams<T>& f, const T& cr, const W& omega) {
  return f.cr_coefficient_pa * cr + f.speed_coefficient_pa_s * omega;
}

/// Transient fmep [Pa] (8): eps_ratio = ε/ε_max of the previous cycle.
template <typename T, typename W, typename E>
T TransientFmep(const FrictionParams<T>& f, const T& cr, const W& omega, const E& eps_ratio) {
  using std::abs;
  return SteadyFmep(f, cr, omega) * (1.0 + f.c_fr * abs(eps_ratio));
}

}  // namespace idisim::friction
