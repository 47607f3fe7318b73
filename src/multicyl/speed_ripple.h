// The crankshaft's speed over one engine cycle at a steady operating point (the signal a toothed
// wheel or an encoder gives), from the multi-cylinder engine run at its mean speed.
// SPDX-License-Identifier: MIT
//
// At a steady point the load and friction torques are constant and equal, over the cycle, to the
// mean gas torque. The crankshaft's kinetic energy then follows the gas torque's departure from
// its mean (a rigid crankshaft, the variable inertia of the pistons and rods included):
//   ½ J(φ) ω(φ)² = E0 + ∫_0^φ (T_gas(φ') − T̄_gas) dφ',   J(φ) = G_tot + Σ_i J_i(φ − θ_i),
// with E0 such that the time-mean speed 4π / ∮ dφ/ω is the given mean speed. The thermodynamics
// are those of the engine at the constant mean speed (the ripple, of the order of 1 %, changes the
// time per degree by as much; its effect on the pressures is neglected).
#pragma once

#include <vector>

#include "multicyl/engine.h"
#include "multicyl/multi_transient.h"

namespace idisim::multicyl {

/// One engine cycle of crank speed and gas torque, on the engine's substep grid.
struct SpeedRipple {
  /// Crank angle of the reference cylinder (the first of the firing order), 0 at its firing TDC,
  /// ascending over [0, 4π) [rad].
  std::vector<double> angle_rad;
  std::vector<double> speed_rad_s;  ///< ω(φ) [rad/s]
  /// Gas torque of each cylinder at the samples [N m]: cylinder_torque_nm[i][k].
  std::vector<std::vector<double>> cylinder_torque_nm;
  double mean_speed_rad_s = 0;  ///< time mean, = the speed it was run at
  std::vector<double> time_s;   ///< time at each sample from the first (1/ω linear between)
  double cycle_time_s = 0;      ///< time of the whole cycle, 4π / mean speed
  FixedSpeedResult steady;      ///< the fixed-speed run (its last cycle)

  /// Time at angle x [rad] (any real: whole cycles add cycle_time_s) from the first sample.
  double TimeAt(double x) const;
  /// Mean speed over [a, b] (b ≥ a, angles in the reference frame, any cycle): Δφ / ∫ dφ/ω; the
  /// speed at a for b = a.
  double MeanSpeed(double a, double b) const;
};

/// Runs `engine` at ω̄ = `mean_speed_rad_s` with the pump delivery `fuel_kg` (times each cylinder's
/// delivery factor) for `cycles` engine cycles from its present state (a fixed count: the result is
/// smooth in the engine's parameters), and returns the speed and torques of the last cycle for a
/// total inertia `inertia_kg_m2` (engine, flywheel and load). The speeds are NaN where no steady
/// point exists (the crankshaft would stop within the cycle).
SpeedRipple SteadySpeedRipple(MultiCylinderEngine* engine, double mean_speed_rad_s, double fuel_kg,
                              int cycles, double inertia_kg_m2);

}  // namespace idisim::multicyl
