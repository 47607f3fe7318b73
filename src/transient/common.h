// Pieces of the load-acceptance procedure shared by the single- and multi-cylinder transients.
// SPDX-License-Identifier: MIT
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "dynamics/load.h"
#include "governor/governor.h"
#include "governor/pump_map.h"
#include "transient/scenario.h"
#include "transient/transient.h"

namespace idisim::transient {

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
/// stalled run and for one that ended on the time limit before the stop criteria were met.
void FinishResult(double ref, TransientResult* res);

/// Progress line on stderr every tenth cycle.
void ReportProgress(const CycleRecord& rec, double t_s);

}  // namespace idisim::transient
