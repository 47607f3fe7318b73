// NASA 7-coefficient polynomials for the species of idisim's mixture (O2, N2, CO2, H2O).
// SPDX-License-Identifier: MIT
//
//   c_p/R = a1 + a2 T + a3 T² + a4 T³ + a5 T⁴
//   h/(R T) = a1 + a2 T/2 + a3 T²/3 + a4 T³/4 + a5 T⁴/5 + a6/T   (formation enthalpy included)
// Coefficients: GRI-Mech 3.0 (Cantera data/gri30.yaml), low range below T_mid, high above.
#pragma once

#include <array>

namespace idisim::thermo {

/// One species' NASA7 data. Molar basis: mol (not kmol).
struct Nasa7Species {
  const char* name;
  double molar_mass_kg_mol;    ///< M [kg/mol].
  double t_mid_k;              ///< Range boundary [K].
  std::array<double, 7> low;   ///< a1..a7 for T < T_mid.
  std::array<double, 7> high;  ///< a1..a7 for T >= T_mid.
};

enum Species { kO2 = 0, kN2 = 1, kCO2 = 2, kH2O = 3, kNumSpecies = 4 };

/// GRI-Mech 3.0 data for O2, N2, CO2, H2O (all with T_mid = 1000 K).
inline const std::array<Nasa7Species, kNumSpecies>& Nasa7Table() {
  static const std::array<Nasa7Species, kNumSpecies> table = {{
      {"O2",
       31.998e-3,
       1000.0,
       {3.78245636, -2.99673416e-03, 9.84730201e-06, -9.68129509e-09, 3.24372837e-12, -1063.94356,
        3.65767573},
       {3.28253784, 1.48308754e-03, -7.57966669e-07, 2.09470555e-10, -2.16717794e-14, -1088.45772,
        5.45323129}},
      {"N2",
       28.014e-3,
       1000.0,
       {3.298677, 1.4082404e-03, -3.963222e-06, 5.641515e-09, -2.444854e-12, -1020.8999, 3.950372},
       {2.92664, 1.4879768e-03, -5.68476e-07, 1.0097038e-10, -6.753351e-15, -922.7977, 5.980528}},
      {"CO2",
       44.009e-3,
       1000.0,
       {2.35677352, 8.98459677e-03, -7.12356269e-06, 2.45919022e-09, -1.43699548e-13, -48371.9697,
        9.90105222},
       {3.85746029, 4.41437026e-03, -2.21481404e-06, 5.23490188e-10, -4.72084164e-14, -48759.166,
        2.27163806}},
      {"H2O",
       18.015e-3,
       1000.0,
       {4.19864056, -2.0364341e-03, 6.52040211e-06, -5.48797062e-09, 1.77197817e-12, -30293.7267,
        -0.849032208},
       {3.03399249, 2.17691804e-03, -1.64072518e-07, -9.7041987e-11, 1.68200992e-14, -30004.2971,
        4.9667701}},
  }};
  return table;
}

}  // namespace idisim::thermo
