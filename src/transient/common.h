// Pieces of the load-acceptance procedure shared by the single- and multi-cylinder transients.
// SPDX-License-Identifier: MIT
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "core/errors.h"
#include "dynamics/load.h"
#include "governor/governor.h"
#include "governor/pump_map.h"
#include "transient/scenario.h"
#include "transient/transient.h"

namespace idisim::transient {

/// Integrals of one engine cycle over its crank-angle steps (trapezoidal in φ).
struct CycleIntegrals {
  double w_start = 0;                      ///< ω at the start of the cycle
  double sum_dt = 0, sum_wdt = 0;          ///< ∫dt, ∫ω dt
  double w_gas = 0, w_in = 0, w_load = 0;  ///< ∫T dφ of gas, inertia and load torque
};

/// What one crank step returns besides the new ω.
struct CrankStep {
  double dt = 0;        ///< duration of the step [s]
  double t_in_end = 0;  ///< inertia torque at the end of the step
  double t_l_end = 0;   ///< load torque at the end of the step
};

/// One crank-angle step h of the crankshaft and the governor (spec §6 step 3): ω by Heun's method
/// in φ with dω/dφ = ε/ω, ε solved exactly at both ends by accel(end, ω, T_gas, t, &T_in, &T_l)
/// (end 0: start of the step, 1: its end); then the governor over the step's dt with ω linear.
/// Adds the step to `sums`. Returns false (and sets ω = 0) when ω leaves (0, ∞).
template <typename Accel>
bool AdvanceCrankAndGovernor(double h, double tg0, double tg1, double load_time,
                             const governor::GovernorParams<double>& gov, Accel&& accel,
                             double* omega, governor::GovernorState<double>* gs,
                             CycleIntegrals* sums, CrankStep* out) {
  double tin_n, tl_n, tin_1, tl_1;
  const double w = *omega;
  const double f_n = accel(0, w, tg0, load_time, &tin_n, &tl_n) / w;
  const double w_star = w + h * f_n;
  if (!(w_star > 0)) {
    *omega = 0;
    return false;
  }
  const double e_1 = accel(1, w_star, tg1, load_time + h / w, &tin_1, &tl_1);
  const double w_new = w + 0.5 * h * (f_n + e_1 / w_star);
  if (!(w_new > 0) || !std::isfinite(w_new)) {
    *omega = 0;
    return false;
  }
  const double dt = 0.5 * h * (1.0 / w + 1.0 / w_new);
  *gs = governor::GovernorStep(gov, *gs, w, w_new, dt);
  sums->sum_dt += dt;
  sums->sum_wdt += 0.5 * (w + w_new) * dt;
  sums->w_gas += 0.5 * h * (tg0 + tg1);
  sums->w_in += 0.5 * h * (tin_n + tin_1);
  sums->w_load += 0.5 * h * (tl_n + tl_1);
  *omega = w_new;
  *out = CrankStep{dt, tin_1, tl_1};
  return true;
}

/// The part of a cycle's end state that is not finite ("crank speed", "cylinder state", "governor
/// state", "fuel"), or nullptr if all is finite.
template <typename State>
const char* NonFinitePart(double omega, const State& cylinder,
                          const governor::GovernorState<double>& gs, double fuel_kg) {
  if (!std::isfinite(omega)) return "crank speed";
  for (double v : cylinder)
    if (!std::isfinite(v)) return "cylinder state";
  if (!std::isfinite(gs.z) || !std::isfinite(gs.zdot) || !std::isfinite(gs.y))
    return "governor state";
  if (!std::isfinite(fuel_kg)) return "fuel";
  return nullptr;
}

/// The cycle means of a record that follow from the integrals, the friction and the governor:
/// speeds, torques, bmep (over `swept_total`, all cylinders), fmep, z, y, rack, mean ε.
void FillCycleMeans(const CycleIntegrals& s, double omega_end, double fmep_pa,
                    double friction_torque_nm, double swept_total_m3,
                    const governor::GovernorParams<double>& gov,
                    const governor::GovernorState<double>& gs, CycleRecord* rec);

/// The stop rules of spec §6 step 4 with their bookkeeping across cycles.
class StopRules {
 public:
  StopRules(const Scenario& sc, double t_full, const governor::GovernorParams<double>& gov,
            bool progress)
      : sc_(sc), t_full_(t_full), gov_(gov), progress_(progress) {
    IDISIM_DEMAND(sc.converged_cycles >= 1);
  }
  /// Every cycle: a non-finite state (`nonfinite` names its part, nullptr if all is finite) or a
  /// stall ends the run (sets the reason in `res`).
  bool Failed(const char* nonfinite, double omega, TransientResult* res) const;
  /// Cycles after the load change started: convergence or the time limit ends the run.
  bool Finished(const CycleRecord& rec, double t, TransientResult* res);

 private:
  const Scenario& sc_;
  double t_full_;
  const governor::GovernorParams<double>& gov_;
  bool progress_;
  int converged_run_ = 0;
  CycleRecord last_{};
  bool have_last_ = false;
};

/// The governor at the initial point: sets the speed setting (spring preload) of `gov` so that at
/// ω0 it holds the rack at which the pump delivers `fuel`, and returns its steady state there.
/// Records the rack in res->initial_rack_m and warns when the sleeve is statically unstable.
governor::GovernorState<double> InitialGovernor(const governor::PumpMap& pump, double omega0,
                                                double fuel, governor::GovernorParams<double>* gov,
                                                TransientResult* res);

/// Rack h at which the pump delivers `fuel` at ω (bisection; the map rises with h).
double RackForFuel(const governor::PumpMap& map, const governor::GovernorParams<double>& g,
                   double omega, double fuel);

/// Fuel per cylinder [kg] at which the steady brake torque equals `target_nm`: secant iteration
/// from the full-load point (m_full, t_full) and a linear first guess. `torque(m)` runs the steady
/// point at fuel m and returns its brake torque (it keeps its own last run as the initial state).
/// `t_zero_fuel`, if finite, is an estimate of the torque without fuel (minus the friction
/// torque); the first guess is then the line through it and the full-load point instead of
/// m_full · target/t_full.
double FuelForTorque(double m_full, double t_full, double target_nm,
                     const std::function<double(double)>& torque,
                     double t_zero_fuel = std::numeric_limits<double>::quiet_NaN());

/// The load law of the scenario, fractions of `t_full` at the reference speed `w0`.
dynamics::LoadParams<double> ScenarioLoad(const Scenario& sc, double t_full, double w0);

/// Spec §6 step 4 between two consecutive cycle records (relative changes of mean speed and
/// torques below speed_tolerance, of governor positions below governor_tolerance).
bool CycleConverged(const CycleRecord& rec, const CycleRecord& last, const Scenario& sc,
                    double t_full, const governor::GovernorParams<double>& gov);

/// Fills droop, minimum, finals and the recovery period from the cycle records (spec §7); `ref`
/// is the speed before the load change. The recovery period is NaN (null in summary.json) for a
/// stalled or diverged run and for one that ended on the time limit before the stop criteria were
/// met; without any cycle after the load change every figure is NaN.
void FinishResult(double ref, TransientResult* res);

/// The result of a run whose steady start (`where`) diverged: diverged, no cycles, every figure
/// NaN. Returns *res (moved).
TransientResult DivergedStart(const std::string& where, double initial_speed, TransientResult* res);

/// The result of a run whose engine gives no positive brake torque `t_full` at full-load fuel at
/// the initial speed: cannot_start, no cycles, every figure NaN. Returns *res (moved).
TransientResult CannotStart(double t_full, double m_full_kg, double initial_speed,
                            TransientResult* res);

/// Progress line on stderr every tenth cycle.
void ReportProgress(const CycleRecord& rec, double t_s);

}  // namespace idisim::transient
