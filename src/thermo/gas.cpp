// Gas model set-up: mixture polynomials of air and stoichiometric products.
// SPDX-License-Identifier: MIT
#include "thermo/gas.h"

#include "core/errors.h"

namespace idisim::thermo {
namespace {

double PolyU(const std::array<double, 5>& a, double t) {
  return t * ((a[0] - 1.0) + t * (a[1] / 2 + t * (a[2] / 3 + t * (a[3] / 4 + t * a[4] / 5))));
}

// Builds the mass-basis mixture polynomial from mole fractions x_i.
MixturePolynomial Build(const std::array<double, kNumSpecies>& x) {
  const auto& tab = Nasa7Table();
  MixturePolynomial m;
  double mm = 0;
  for (int i = 0; i < kNumSpecies; ++i) mm += x[i] * tab[i].molar_mass_kg_mol;
  m.molar_mass_kg_mol = mm;
  m.gas_constant_j_kgk = kUniversalGasConstant / mm;
  m.t_mid_k = tab[0].t_mid_k;
  // c_p,mix/R_mix = Σ x_i c_p,i/R_u  (molar mean), since R_mix = R_u/M_mix and per kg c_p = Σ x_i
  // c_p,i/M_mix.
  for (int k = 0; k < 5; ++k) {
    m.low[k] = 0;
    m.high[k] = 0;
    for (int i = 0; i < kNumSpecies; ++i) {
      m.low[k] += x[i] * tab[i].low[k];
      m.high[k] += x[i] * tab[i].high[k];
    }
  }
  const double r = m.gas_constant_j_kgk;
  m.u_offset_low = -r * PolyU(m.low, kReferenceTemperature);
  const double u_mid_low = r * PolyU(m.low, m.t_mid_k) + m.u_offset_low;
  m.u_offset_high = u_mid_low - r * PolyU(m.high, m.t_mid_k);
  return m;
}

}  // namespace

void GasModel::Setup(const GasSettings& s) {
  IDISIM_DEMAND(s.fuel_h_to_c >= 0 && s.fuel_h_to_c <= 4);
  IDISIM_DEMAND(s.constant_gamma > 1 && s.constant_gamma < 2);
  settings_ = s;
  const double y = s.fuel_h_to_c;
  const auto& tab = Nasa7Table();
  // Air: 0.21 O2 + 0.79 N2 (3.76 N2 per O2).
  const double n2_per_o2 = 3.76;
  std::array<double, kNumSpecies> xa{};
  xa[kO2] = 1.0 / (1.0 + n2_per_o2);
  xa[kN2] = n2_per_o2 / (1.0 + n2_per_o2);
  air_ = Build(xa);
  // Products per mol of fuel: 1 CO2, y/2 H2O, 3.76 (1 + y/4) N2.
  const double a_st = 1.0 + y / 4.0;
  std::array<double, kNumSpecies> xp{};
  const double n_co2 = 1.0, n_h2o = y / 2.0, n_n2 = n2_per_o2 * a_st;
  const double ntot = n_co2 + n_h2o + n_n2;
  xp[kCO2] = n_co2 / ntot;
  xp[kH2O] = n_h2o / ntot;
  xp[kN2] = n_n2 / ntot;
  prod_ = Build(xp);
  const double m_fuel = 12.011e-3 + 1.008e-3 * y;
  const double m_air = a_st * (1.0 + n2_per_o2) * air_.molar_mass_kg_mol;
  afr_st_ = m_air / m_fuel;
  w_o2_air_ = xa[kO2] * tab[kO2].molar_mass_kg_mol / air_.molar_mass_kg_mol;
}

double GasModel::SpeciesCp(int i, double t) {
  const auto& s = Nasa7Table()[i];
  const auto& a = t < s.t_mid_k ? s.low : s.high;
  return kUniversalGasConstant * (a[0] + t * (a[1] + t * (a[2] + t * (a[3] + t * a[4]))));
}

double GasModel::SpeciesEnthalpy(int i, double t) {
  const auto& s = Nasa7Table()[i];
  const auto& a = t < s.t_mid_k ? s.low : s.high;
  return kUniversalGasConstant *
         (t * (a[0] + t * (a[1] / 2 + t * (a[2] / 3 + t * (a[3] / 4 + t * a[4] / 5)))) + a[5]);
}

}  // namespace idisim::thermo
