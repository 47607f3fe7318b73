// Transient scenario: the load change, inertia, transient constants and stop criteria (SI).
// SPDX-License-Identifier: MIT
#pragma once

#include <string>

namespace idisim::transient {

/// Load law T_l = τ + k ω^s (11).
enum class LoadKind { kRigid, kLinear, kQuadratic };

/// A load-acceptance scenario. Fractions are of the full-load brake torque at the initial speed.
struct Scenario {
  std::string name;
  std::string model_path;         ///< engine model file (resolved, absolute or cwd-relative)
  double speed_rad_s = 157.0796;  ///< initial speed ω0
  LoadKind load = LoadKind::kLinear;
  double initial_fraction = 0.15;    ///< load before the change [-]
  double final_fraction = 1.0;       ///< load after the change [-]
  double schedule_s = 0.2;           ///< ramp time of the change, 0 = step [s]
  double inertia_kg_m2 = 1.5;        ///< G_tot [kg m²]
  double c_fr = 0.0;                 ///< transient friction constant of (8)
  double c_comb = 0.0;               ///< transient combustion constant of (5)
  double max_time_s = 8.0;           ///< stop after this simulated time from the load change
  double stall_speed_rad_s = 31.4;   ///< stall floor
  int thermo_cycles_max = 30;        ///< limit of the initial thermodynamic equilibrium
  int dynamic_cycles = 2;            ///< cycles with dynamics on before the load change
  double speed_tolerance = 2e-4;     ///< convergence: cycle-mean speed and torques, relative
  double governor_tolerance = 1e-3;  ///< convergence: governor positions, relative
  int converged_cycles = 3;          ///< consecutive cycles that must meet the tolerances
};

}  // namespace idisim::transient
