// Plausibility invariants of a run's figures: a result that breaks one is physically impossible
// and the run fails (exit 3) naming it, whatever else it computed. SPDX-License-Identifier: MIT
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "engine/combustion_check.h"
#include "engine/steady.h"

namespace idisim::engine {

/// Largest combustion efficiency accepted [-]: burned ≤ injected, with room for the residual's
/// fuel of the previous cycle in a cycle that is periodic only to the steady tolerance.
constexpr double kMaxCombustionEfficiency = 1.0 + 1e-3;
/// Volumetric efficiency range accepted [-]: net inflow through the intake valve, at most 1.3 of
/// the swept volume at intake density (ram effects of a tuned intake stay below).
constexpr double kMinVolumetricEfficiency = 0.0, kMaxVolumetricEfficiency = 1.3;
/// Largest relative energy closure error of a steady cycle (the default grid closes to about
/// 2e-3 at full load; docs/validation.md, "Conservation and numerics").
constexpr double kMaxEnergyClosure = 1e-2;
/// Largest relative mass closure error of a steady cycle (a linear invariant: about 1e-14).
constexpr double kMaxMassClosure = 1e-6;

/// The combustion-efficiency invariant of a cycle ("" if it holds or there is no fuel).
inline std::string CombustionEfficiencyViolation(double efficiency, const char* what) {
  if (!(std::isfinite(efficiency) && efficiency > kMaxCombustionEfficiency)) return "";
  char buf[240];
  std::snprintf(buf, sizeof buf,
                "%s %.4f > 1: more fuel burned than injected (invariant: combustion efficiency "
                "<= %.3f)",
                what, efficiency, kMaxCombustionEfficiency);
  return buf;
}

/// The first invariant a converged or unconverged (finite) steady result breaks, "" if none:
/// combustion efficiency ≤ 1 (cycle and at EVO), 0 ≤ volumetric efficiency ≤ 1.3, energy and
/// mass closed.
inline std::string PlausibilityViolation(const SteadySummary& s) {
  if (s.diverged) return "";
  for (const auto& [v, what] :
       {std::pair{s.combustion_efficiency, "combustion efficiency"},
        std::pair{s.combustion_efficiency_evo, "combustion efficiency at EVO"}})
    if (auto m = CombustionEfficiencyViolation(v, what); !m.empty()) return m;
  char buf[300];
  if (!(s.volumetric_efficiency >= kMinVolumetricEfficiency &&
        s.volumetric_efficiency <= kMaxVolumetricEfficiency)) {
    std::snprintf(buf, sizeof buf,
                  "volumetric efficiency %.3g outside [%.1f, %.1f]%s (invariant: 0 <= "
                  "volumetric efficiency <= %.1f)",
                  s.volumetric_efficiency, kMinVolumetricEfficiency, kMaxVolumetricEfficiency,
                  s.volumetric_efficiency < 0 ? ": the net flow through the intake valve is out of "
                                                "the cylinder (check the boundary pressures)"
                                              : "",
                  kMaxVolumetricEfficiency);
    return buf;
  }
  if (!(s.energy_closure_rel <= kMaxEnergyClosure)) {
    std::snprintf(buf, sizeof buf,
                  "energy not closed over the cycle: relative error %.3g > %.0e (invariant: "
                  "energy closure; a finer /numerics/step_deg reduces it)",
                  s.energy_closure_rel, kMaxEnergyClosure);
    return buf;
  }
  if (!(s.mass_closure_rel <= kMaxMassClosure)) {
    std::snprintf(buf, sizeof buf,
                  "mass not closed over the cycle: relative error %.3g > %.0e (invariant: mass "
                  "closure)",
                  s.mass_closure_rel, kMaxMassClosure);
    return buf;
  }
  return "";
}

/// Overall fuel-air equivalence ratio of a steady run on its fresh charge (trapped mass less the
/// residual), NaN without air; afr_st is the gas law's stoichiometric air-fuel ratio.
inline double FreshChargeEquivalenceRatio(double fuel_kg, double afr_st, const SteadySummary& s) {
  const double air_kg = s.trapped_mass_kg * (1.0 - s.residual_fraction);
  return air_kg > 0 ? fuel_kg * afr_st / air_kg : std::nan("");
}

/// The warnings of a steady run at its operating point (simulate's, passed on by init): richer
/// than stoichiometric, and the fuel not burned by EVO (combustion_check.h).
inline std::vector<std::string> SteadyRunWarnings(double fuel_kg, double afr_st,
                                                  const SteadySummary& s) {
  std::vector<std::string> warnings;
  const double phi = FreshChargeEquivalenceRatio(fuel_kg, afr_st, s);
  if (std::isfinite(phi) && phi > 1.0) {
    char w[240];
    std::snprintf(w, sizeof w,
                  "fuel-air equivalence ratio %.2f > 1 (%.1f mg fuel for %.1f mg fresh air): "
                  "richer than stoichiometric, far outside a diesel's operating range; the "
                  "combustion burns only what the oxygen allows",
                  phi, fuel_kg * 1e6, s.trapped_mass_kg * (1.0 - s.residual_fraction) * 1e6);
    warnings.push_back(w);
  }
  if (const auto w = CombustionWarning(s.combustion_efficiency_evo); !w.empty())
    warnings.push_back(w);
  return warnings;
}

}  // namespace idisim::engine
