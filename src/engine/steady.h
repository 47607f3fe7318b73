// Periodic steady-state operation of one cylinder at constant speed (solution procedure step 1).
// SPDX-License-Identifier: MIT
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "engine/cycle.h"

namespace idisim::engine {

/// One row of the crank-angle trace of the last cycle (SI; θ in rad, 0 = firing TDC).
struct TraceRow {
  double theta_rad;
  Diagnostics d;
  double heat_release_cum_j;  ///< cumulative heat release of both chambers since IVC [J]
};

/// Cycle-level results of a steady run (SI).
struct SteadySummary {
  double imep_gross_pa = 0, imep_net_pa = 0, fmep_pa = 0, bmep_pa = 0;
  double pmax_main_pa = 0, pmax_main_rad = 0, pmax_pre_pa = 0, pmax_pre_rad = 0;
  /// Crank angles (0 = firing TDC) at which 5, 10, 50, 90 % of the cycle's heat release is
  /// reached (both chambers, the model's own release LHV R); NaN when motored or without a trace
  double ca5_rad = 0, ca10_rad = 0, ca50_rad = 0, ca90_rad = 0;
  double max_dp_dtheta_pa_rad = 0;  ///< largest main-chamber pressure-rise rate [Pa/rad]
  double max_dp_dtheta_rad = 0;     ///< where the pressure-rise rate is largest [rad]
  double pre_lead_max_pa = 0;       ///< largest p_pre − p_main [Pa]; NaN without a prechamber
  /// Largest p_main − p_pre before the start of combustion (CA5; the compression lag) [Pa]; NaN
  /// without a prechamber.
  double pre_lag_max_pa = 0;
  /// Largest rise of the heat-release rate (both chambers) from one trace row to the next
  /// [J/rad per row]; NaN when motored.
  double max_hrr_step_j_rad = 0;
  double soi_dynamic_rad = 0;  ///< dynamic start of injection (static + offset + ω·delay) [rad]
  /// Ignition: where the first chamber's Livengood–Wu integral reaches 1 [rad]; NaN for a law
  /// without an ignition delay or when it never ignites.
  double ignition_rad = 0;
  double injected_at_ignition = 0;  ///< fuel injected by ignition / the cycle's fuel [-]
  double prepared_at_ignition = 0;  ///< fuel prepared (burned or not) by ignition / cycle's [-]
  bool has_combustion = false;
  double indicated_efficiency = 0;   ///< net indicated work / (M_f LHV), NaN when motored
  double bsfc_kg_j = 0;              ///< fuel per brake work [kg/J], NaN if brake work ≤ 0
  double volumetric_efficiency = 0;  ///< net intake mass / (ρ_intake V_s)
  double trapped_mass_kg = 0;        ///< total gas mass at IVC (chambers and crevices)
  double crevice_mass_max_kg = 0;    ///< largest gas mass in the crevices over the cycle
  double blow_by_kg = 0;             ///< net mass to the crankcase over the cycle
  double residual_fraction = 0;      ///< products mass fraction at IVC (main chamber)
  double combustion_efficiency = 0;  ///< burned / injected, over the whole cycle
  double combustion_efficiency_evo =
      std::numeric_limits<double>::quiet_NaN();  ///< burned by EVO / injected (NaN when motored)
  double heat_loss_j = 0, work_net_j = 0, fuel_energy_j = 0;
  double energy_closure_rel =
      0;  ///< |ΔE − (−W + Q + H_in − H_ex + Q_comb)| / scale of the last cycle
  double mass_closure_rel = 0;
  int cycles_to_converge = 0;  ///< cycles until the tolerance was met (−1 if not)
  int cycles_simulated = 0;    ///< including the one that diverged
  bool converged = false;
  bool diverged = false;  ///< a non-finite state: every figure above is NaN
  double step_rad = 0;
  int steps_per_cycle = 0;      ///< steps of the last cycle (accepted ones if error-controlled)
  bool adaptive_steps = false;  ///< error-controlled steps (numerics.step_tolerance > 0)
  int steps_rejected = 0;       ///< rejected trial steps of the last cycle
};

struct SteadyResult {
  SteadySummary summary;
  CycleState<double> end_state{};        ///< state at the end of the last cycle (= next IVC)
  double exhaust_products_fraction = 0;  ///< Y of the exhaust reservoir for the next cycle
  std::vector<TraceRow> trace;           ///< last cycle, sorted by θ in [−π·2, 2π)
  /// State at IVC at the start of the last simulated cycle (fuel pools and accumulators reset);
  /// the calibration starts its closed-cycle runs from it.
  CycleState<double> ivc_state{};
};

/// Options of a steady run.
struct SteadyOptions {
  bool record_trace = true;
  bool gas_exchange = true;
  bool heat_transfer = true;
  /// Optional start at IVC (e.g. the end state of a nearby steady run) instead of the default
  /// estimate (intake pressure, T_intake + 40 K); saves cycles in sequences of runs.
  const CycleState<double>* initial_state = nullptr;
  double initial_exhaust_products_fraction = 0.0;
  /// Where the cycle starts and SteadyResult::ivc_state is taken [rad, TDC frame]: the model's
  /// IVC when NaN; else an angle in [IVC, IVC + 60°] with both valves closed (a calibration whose
  /// intake timing offset is free starts every run at the latest IVC its bounds allow).
  double cycle_start_rad = std::numeric_limits<double>::quiet_NaN();
  /// The fixed grid whatever numerics.step_tolerance says: for runs whose figures enter a
  /// residual (the steps of error control follow the state, so they would put jumps into it) or
  /// start a transient, which steps on the fixed grid.
  bool fixed_steps = false;
};

/// Runs cycles at the model's operating point until periodic (or numerics.max_cycles).
SteadyResult RunSteady(const EngineModel& m, const SteadyOptions& opt = {});

}  // namespace idisim::engine
