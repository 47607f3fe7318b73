// Working-gas model: air plus stoichiometric products of a CH_y fuel, sensible properties.
// SPDX-License-Identifier: MIT
//
// The gas in a chamber is a mixture of fresh air and stoichiometric combustion products of the
// fuel C H_y, described by one composition variable, the products mass fraction Y ∈ [0, 1]:
//   CH_y + (1 + y/4)(O2 + 3.76 N2) → CO2 + (y/2) H2O + 3.76 (1 + y/4) N2.
// Internal energy is *sensible* (u(T) − u(298.15 K) per species), and combustion enters as an
// explicit source LHV·dm_burned (Benson–Whitehouse bookkeeping; fuel vapour is not a species).
// Mixture properties per kg are linear in Y:  u(T, Y) = (1 − Y) u_air(T) + Y u_prod(T).
// Species data: NASA7 polynomials (thermo/nasa7.h), or an optional constant-γ ideal gas.
// @tparam T double or ceres::Jet.
#pragma once

#include <array>
#include <cmath>

#include "core/scalar.h"
#include "core/units.h"
#include "thermo/nasa7.h"

namespace idisim::thermo {

/// Mass-basis polynomial of one fixed mixture, two ranges at T_mid: c_p(T)/R_mix = Σ a_k T^k.
struct MixturePolynomial {
  double gas_constant_j_kgk = 0;  ///< R_mix [J/(kg K)].
  double molar_mass_kg_mol = 0;   ///< M_mix [kg/mol].
  double t_mid_k = 1000.0;
  std::array<double, 5> low{};  ///< c_p/R_mix coefficients, T < T_mid.
  std::array<double, 5> high{};
  double u_offset_low = 0;   ///< so that u_s(T_ref) = 0 (low range) [J/kg].
  double u_offset_high = 0;  ///< continuity at T_mid [J/kg].
};

/// Which gas-property law a model uses.
enum class GasLaw { kNasa7, kConstantGamma };

/// Settings of the gas model.
struct GasSettings {
  GasLaw law = GasLaw::kNasa7;
  double fuel_h_to_c = 1.8;     ///< y in CH_y [-], domain [0, 4]. Default 1.8 (diesel).
  double constant_gamma = 1.4;  ///< γ for GasLaw::kConstantGamma [-], domain (1, 2).
};

/// Gas property evaluator. Coefficients are doubles (fixed data); the functions are generic.
class GasModel {
 public:
  explicit GasModel(const GasSettings& s = {}) { Setup(s); }

  void Setup(const GasSettings& s);

  const GasSettings& settings() const { return settings_; }
  /// Stoichiometric air-fuel ratio of CH_y [-].
  double StoichiometricAfr() const { return afr_st_; }
  /// O2 mass fraction of air [-].
  double AirO2MassFraction() const { return w_o2_air_; }
  const MixturePolynomial& air() const { return air_; }
  const MixturePolynomial& products() const { return prod_; }

  /// Specific gas constant R(Y) [J/(kg K)].
  template <typename T>
  T GasConstant(const T& y) const {
    if (settings_.law == GasLaw::kConstantGamma) return T(air_.gas_constant_j_kgk) + 0.0 * y;
    // R = R_u/M, 1/M = (1−Y)/M_air + Y/M_prod  →  linear in Y.
    return air_.gas_constant_j_kgk + (prod_.gas_constant_j_kgk - air_.gas_constant_j_kgk) * y;
  }

  /// Mole fraction of O2 [-].
  template <typename T>
  T O2MoleFraction(const T& y) const {
    const T r = GasConstant(y);
    // n_O2 per kg = (1−Y) w_O2,air / M_O2; n_total per kg = R/R_u.
    return (1.0 - y) * (w_o2_air_ / Nasa7Table()[kO2].molar_mass_kg_mol) * kUniversalGasConstant *
           (1.0 / r);
  }

  /// Sensible internal energy u_s(T, Y) [J/kg] and c_v(T, Y) [J/(kg K)] and ∂u/∂Y [J/kg].
  template <typename T>
  void Energy(const T& temp, const T& y, T* u, T* cv, T* du_dy) const {
    if (settings_.law == GasLaw::kConstantGamma) {
      const double cvc = air_.gas_constant_j_kgk / (settings_.constant_gamma - 1.0);
      *u = cvc * (temp - kReferenceTemperature);
      *cv = T(cvc) + 0.0 * temp;
      *du_dy = 0.0 * temp;
      return;
    }
    T ua, cva, up, cvp;
    MixtureEnergy(air_, temp, &ua, &cva);
    MixtureEnergy(prod_, temp, &up, &cvp);
    *u = ua + (up - ua) * y;
    *cv = cva + (cvp - cva) * y;
    *du_dy = up - ua;
  }

  /// Sensible enthalpy h_s = u_s + R (T − T_ref) ... of the mixture [J/kg] (consistent with
  /// Energy).
  template <typename T>
  T Enthalpy(const T& temp, const T& y) const {
    T u, cv, duy;
    Energy(temp, y, &u, &cv, &duy);
    return u + GasConstant(y) * temp;
  }

  /// γ = c_p/c_v [-].
  template <typename T>
  T Gamma(const T& temp, const T& y) const {
    T u, cv, duy;
    Energy(temp, y, &u, &cv, &duy);
    return (cv + GasConstant(y)) / cv;
  }

  /// Molar c_p of one species [J/(mol K)] and h including formation [J/mol] (reference tables).
  static double SpeciesCp(int species, double temp_k);
  static double SpeciesEnthalpy(int species, double temp_k);

 private:
  template <typename T>
  static void MixtureEnergy(const MixturePolynomial& m, const T& temp, T* u, T* cv) {
    const bool lo = Value(temp) < m.t_mid_k;
    const auto& a = lo ? m.low : m.high;
    const double r = m.gas_constant_j_kgk;
    // c_p/R = a0 + a1 T + a2 T² + a3 T³ + a4 T⁴ ; c_v = c_p − R
    const T cp_r = a[0] + temp * (a[1] + temp * (a[2] + temp * (a[3] + temp * a[4])));
    *cv = r * (cp_r - 1.0);
    // u/R = (a0 − 1) T + a1 T²/2 + a2 T³/3 + a3 T⁴/4 + a4 T⁵/5 + offset
    const T u_r =
        temp *
        ((a[0] - 1.0) +
         temp * (a[1] / 2.0 + temp * (a[2] / 3.0 + temp * (a[3] / 4.0 + temp * (a[4] / 5.0)))));
    *u = r * u_r + (lo ? m.u_offset_low : m.u_offset_high);
  }

  GasSettings settings_;
  MixturePolynomial air_, prod_;
  double afr_st_ = 14.5;
  double w_o2_air_ = 0.23;
};

}  // namespace idisim::thermo
