// Fit of model constants to published figures with Ceres: transient targets (the governor and
// pump constants) and steady targets at named operating points (combustion constants from bench
// summaries: p_max, CA50, burn duration, ...).
// SPDX-License-Identifier: MIT
//
// Least squares: residual_k = (y_k(θ) − target_k)/tolerance_k, where y_k are outputs of full
// simulations: the transient (speed droop, time of the speed minimum, recovery period, settling
// time, equilibrium cycle, final fuel) and periodic steady runs at the recipe's operating points
// (SteadyQuantity), optionally as a ratio to the same quantity at another point; θ are model-file
// values named by JSON pointer. The simulations are run in double and their outputs are only
// piecewise smooth (cycle-discrete events, interpolated burn angles), so derivatives are central
// numeric differences with a relative step, and bounds keep θ physical.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "engine/model.h"
#include "engine/steady.h"
#include "transient/hardware.h"
#include "transient/scenario.h"
#include "transient/transient.h"

namespace idisim::calibration {

struct GovernorTarget {
  std::string name;   ///< transient: speed_droop_pct, min_speed_time_s, recovery_period_s,
                      ///< settling_time_s, equilibrium_cycle, final_fuel_mg; steady: SteadyQuantity
  std::string point;  ///< operating point of a steady target ("" = the transient)
  std::string relative_to;  ///< steady: divide by the same quantity at this point ("" = none)
  std::string source;       ///< where the value and its tolerance come from (reported)
  double value = 0;
  double tolerance = 1;
  /// "name" for a transient target, "point:name" or "point:name/relative_to" for a steady one.
  std::string Label() const {
    if (point.empty()) return name;
    return point + ":" + name + (relative_to.empty() ? "" : "/" + relative_to);
  }
};

/// A steady operating point of a target-fit recipe: speed, fuel and model values set there.
struct SteadyPoint {
  std::string name;
  double speed_rpm = 1500, fuel_mg = 30;
  std::vector<std::pair<std::string, double>> values;  ///< model pointer → file value
};

struct GovernorFree {
  std::string pointer;  ///< model-file pointer, e.g. /governor/servo_B
  double initial = 0;   ///< file units
  double lower = 0, upper = 0;
  bool log_scale = false;  ///< "scale": "log": multi-start values log-uniform between the bounds
};

/// Multi-start: the fit from `starts` points (start 0 the recipe's initial values, the others a
/// Sobol or Latin-hypercube design over the bounds); the result is the start with the lowest final
/// cost among those that did not fail (ties: the lower start).
struct TargetMultiStart {
  int starts = 1;
  std::string design = "sobol";  ///< "sobol" or "lhs"
  unsigned long long seed = 1;   ///< of the Latin hypercube
  int threads = 0;               ///< 0: all cores
};

struct GovernorRecipe {
  std::string path;
  std::string scenario;  ///< resolved path ("" when every target is steady)
  std::vector<std::string> scenario_sets;
  std::string model;           ///< resolved path of /model: the model of a recipe without scenario
  std::string model_override;  ///< engine model replacing the scenario's /model ("" = keep)
  std::vector<SteadyPoint> points;
  std::vector<GovernorFree> free;
  std::vector<GovernorTarget> targets;
  int max_iterations = 30;
  double relative_step = 1e-3;
  TargetMultiStart multistart;
  bool progress = true;  ///< the solver's iterations on stderr (not a recipe key)
  std::string document;  ///< the recipe after --set, as JSON text (provenance)
};

/// What the fit varies and runs: the scenario, the engine model and its transient hardware.
struct GovernorFitProblem {
  transient::Scenario scenario;
  engine::EngineModel model;
  transient::Hardware hardware;
};

/// The value at a model-file pointer of the model or the hardware (file units), and setting it.
double GovernorFitValue(const GovernorFitProblem& p, const std::string& pointer);
void SetGovernorFitValue(GovernorFitProblem* p, const std::string& pointer, double file_value);

struct GovernorFitResult {
  std::vector<double> values;   ///< fitted, file units (order of recipe.free)
  std::vector<double> outputs;  ///< achieved target quantities (order of recipe.targets)
  std::vector<double> initial_outputs;
  double initial_cost = 0, final_cost = 0;
  int iterations = 0;
  std::string termination;
  std::string full_report;
  int simulations = 0;
  double wall_time_s = 0;
  GovernorFitProblem fitted;  ///< the model and hardware with the fitted values
  transient::TransientResult final_run;
  /// Why the fit has no usable result ("" if it has one): the solver failed, or a target is
  /// undefined at the end point (e.g. the engine stalls or diverges there).
  std::string failure;
  /// Multi-start: every start (in order) and which one is the result.
  struct Start {
    std::vector<double> initial, values, outputs;
    double initial_cost = 0, final_cost = 0;
    int iterations = 0, simulations = 0;
    std::string termination, failure;
  };
  std::vector<Start> starts;
  int best_start = 0;
};

/// Largest cycle-to-cycle change of the spec §6 step 4 stop test between cycle records `rec` and
/// `last`, each change divided by its tolerance (the same quantities and scales as
/// transient::CycleConverged: mean speed relative to the previous speed, engine and load torque
/// relative to `t_full`, sleeve z and servo y relative to z0 and y0). CycleConverged holds exactly
/// when this ratio is < 1.
double StopCriterionRatio(const transient::CycleRecord& rec, const transient::CycleRecord& last,
                          const transient::Scenario& sc, double t_full,
                          const governor::GovernorParams<double>& gov);

/// Continuous stand-in for the equilibrium cycle of the transient (TransientResult::
/// equilibrium_cycle, the first cycle from which the stop criteria hold for good): with ρ_k =
/// StopCriterionRatio(cycle k, cycle k−1), k_v the last cycle with ρ ≥ 1 and f ∈ [0, 1) the
/// log-linear position of ρ = 1 between k_v and k_v + 1, N = k_v + 1 + f. N equals the discrete
/// cycle k_v + 1 when ρ_{k_v} → 1⁺ and moves to the next cycle as ρ_{k_v+1} → 1⁻, so it is
/// continuous in the parameters as long as the last crossing of ρ = 1 does not jump to another
/// extremum. Only cycles ending after the load ramp are tested (as in the transient). NaN after a
/// stall.
double EquilibriumCycle(const transient::TransientResult& r, const transient::Scenario& sc,
                        const governor::GovernorParams<double>& gov);

/// The steady quantities a target may name.
const std::vector<std::string>& SteadyQuantityNames();

/// The steady quantity `name` of a steady run of `m` (file units: bar, degrees ATDC, g/kWh; NaN
/// if undefined, e.g. a burn angle when motored or any figure of a diverged run).
/// ignition_delay_deg is CA5 minus the dynamic start of injection.
double SteadyQuantity(const engine::SteadyResult& r, const engine::EngineModel& m,
                      const std::string& name);

/// The model at a steady point: the problem's model with the point's speed, fuel and values.
engine::EngineModel PointModel(const GovernorFitProblem& p, const SteadyPoint& point);

/// The target quantity `name` of a transient result (NaN if undefined, e.g. after a stall).
/// equilibrium_cycle needs the scenario and the governor constants of the run (NaN without them).
double TargetQuantity(const transient::TransientResult& r, const std::string& name,
                      const transient::Scenario* sc = nullptr,
                      const governor::GovernorParams<double>* gov = nullptr);

/// Runs the fit from `base` (the recipe's scenario and model, loaded by io/). Progress on stderr.
GovernorFitResult FitGovernor(const GovernorRecipe& recipe, const GovernorFitProblem& base);

/// FitGovernor from every start of recipe.multistart, on its threads (progress: one line per
/// finished start); bit-identical whatever the thread count. With one start it is FitGovernor.
GovernorFitResult FitTargets(const GovernorRecipe& recipe, const GovernorFitProblem& base);

}  // namespace idisim::calibration
