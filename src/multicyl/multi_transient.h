// Load-acceptance transient and fixed-speed steady state of the multi-cylinder engine (spec §5,
// §6). SPDX-License-Identifier: MIT
#pragma once

#include <vector>

#include "engine/model.h"
#include "multicyl/config.h"
#include "multicyl/engine.h"
#include "transient/scenario.h"
#include "transient/transient.h"

namespace idisim::multicyl {

/// Periodic operation at constant speed with the same pump delivery `fuel_kg` for every cylinder
/// (times its delivery factor).
struct FixedSpeedResult {
  double brake_torque_nm = 0;  ///< Σ indicated work/(4π) − friction torque
  double indicated_torque_nm = 0;
  double fmep_pa = 0;
  std::vector<CylinderTotals> cylinders;  ///< of the last cycle
  ManifoldTotals intake, exhaust;         ///< of the last cycle
  int cycles = 0;
  bool converged = false;
};

/// Runs engine cycles at ω until every cylinder's indicated work and trapped mass and both
/// manifold masses change by less than `tolerance` (relative) from one cycle to the next, at most
/// `max_cycles`. The engine keeps its state (a start for the next run).
FixedSpeedResult RunFixedSpeed(MultiCylinderEngine* engine, double omega, double fuel_kg,
                               int max_cycles, double tolerance);

/// The figures of the engine cycle `engine` has just completed at ω (its totals, fmep, indicated
/// and brake torque) into `r`.
void CycleTotals(const MultiCylinderEngine& engine, double omega, FixedSpeedResult* r);

/// The load-acceptance transient of the scenario on the multi-cylinder engine. Load fractions are
/// of the full-load brake torque of the healthy engine (every cylinder at the model's base values),
/// so that a faulty cylinder faces the same load as the healthy engine. The initial point holds
/// the same rack for all cylinders.
transient::TransientResult RunMultiTransient(const engine::EngineModel& base,
                                             const transient::Hardware& hardware,
                                             const EngineConfig& cfg,
                                             const transient::Scenario& scenario,
                                             const transient::TransientOptions& options = {});

}  // namespace idisim::multicyl
