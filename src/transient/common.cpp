// Shared pieces of the load-acceptance procedure (see common.h).
// SPDX-License-Identifier: MIT
#include "transient/common.h"

#include <cstdio>
#include <limits>

#include "core/console.h"
#include "core/units.h"

namespace idisim::transient {

double RackForFuel(const governor::PumpMap& map, const governor::GovernorParams<double>& g,
                   double omega, double fuel) {
  double lo = g.rack_min_m, hi = g.rack_max_m;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (governor::PumpFuel(map, omega, mid) < fuel ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

governor::GovernorState<double> InitialGovernor(const governor::PumpMap& pump, double omega0,
                                                double fuel, governor::GovernorParams<double>* gov,
                                                TransientResult* res) {
  const double h0 = RackForFuel(pump, *gov, omega0, fuel);
  res->initial_rack_m = h0;
  gov->preload_m = governor::PreloadForRack(*gov, omega0, h0);
  const auto steady = governor::SteadyState(*gov, omega0);
  if (!steady.stable)
    res->warnings.push_back(
        "governor sleeve is statically unstable at the initial speed (k <= b i^2 w^2)");
  return steady.state;
}

double FuelForTorque(double m_full, double t_full, double target_nm,
                     const std::function<double(double)>& torque, double t_zero_fuel) {
  const double frac = std::isfinite(t_zero_fuel) && t_full != t_zero_fuel
                          ? (target_nm - t_zero_fuel) / (t_full - t_zero_fuel)
                      : t_full != 0 ? target_nm / t_full
                                    : 0.0;
  double m_a = m_full, t_a = t_full;
  double m0 = m_full * std::clamp(frac, 0.0, 2.0);
  double t_b = torque(m0);
  for (int it = 0; it < 20 && std::fabs(t_b - target_nm) > 1e-4 * std::fabs(t_full); ++it) {
    const double m_new =
        std::clamp(m0 + (target_nm - t_b) * (m0 - m_a) / (t_b - t_a), 0.0, 2.0 * m_full);
    m_a = m0;
    t_a = t_b;
    m0 = m_new;
    t_b = torque(m0);
  }
  return m0;
}

dynamics::LoadParams<double> ScenarioLoad(const Scenario& sc, double t_full, double w0) {
  dynamics::LoadParams<double> load{};
  load.type = sc.load == LoadKind::kRigid    ? dynamics::LoadType::kRigid
              : sc.load == LoadKind::kLinear ? dynamics::LoadType::kLinear
                                             : dynamics::LoadType::kQuadratic;
  load.full_load_torque_nm = t_full;
  load.reference_speed_rad_s = w0;
  load.initial_fraction = sc.initial_fraction;
  load.final_fraction = sc.final_fraction;
  load.schedule_s = sc.schedule_s;
  load.ramp = dynamics::RampShape::kLinear;
  return load;
}

bool CycleConverged(const CycleRecord& rec, const CycleRecord& last, const Scenario& sc,
                    double t_full, const governor::GovernorParams<double>& gov) {
  auto rel = [](double a, double b, double scale) { return std::fabs(a - b) / scale; };
  return rel(rec.speed_rad_s, last.speed_rad_s, last.speed_rad_s) < sc.speed_tolerance &&
         rel(rec.engine_torque_nm, last.engine_torque_nm, t_full) < sc.speed_tolerance &&
         rel(rec.load_torque_nm, last.load_torque_nm, t_full) < sc.speed_tolerance &&
         rel(rec.sleeve_m, last.sleeve_m, gov.sleeve_ref_m) < sc.governor_tolerance &&
         rel(rec.servo_m, last.servo_m, gov.servo_ref_m) < sc.governor_tolerance;
}

void FillCycleMeans(const CycleIntegrals& s, double omega_end, double fmep_pa,
                    double friction_torque_nm, double swept_total_m3,
                    const governor::GovernorParams<double>& gov,
                    const governor::GovernorState<double>& gs, CycleRecord* rec) {
  rec->speed_rad_s = s.sum_dt > 0 ? s.sum_wdt / s.sum_dt : omega_end;
  rec->speed_end_rad_s = omega_end;
  rec->indicated_torque_nm = s.w_gas / (4.0 * kPi);
  rec->engine_torque_nm = (s.w_gas + s.w_in) / (4.0 * kPi) - friction_torque_nm;
  rec->load_torque_nm = s.w_load / (4.0 * kPi);
  rec->fmep_pa = fmep_pa;
  rec->bmep_pa = s.w_gas / swept_total_m3 - fmep_pa;
  rec->sleeve_m = gs.z;
  rec->servo_m = gs.y;
  rec->rack_m = governor::RackPosition(gov, gs.y);
  rec->mean_accel_rad_s2 = s.sum_dt > 0 ? (omega_end - s.w_start) / s.sum_dt : 0.0;
}

bool StopRules::Failed(const char* nonfinite, double omega, TransientResult* res) const {
  if (nonfinite != nullptr) {
    res->diverged = true;
    res->stop_reason = std::string("diverged (non-finite ") + nonfinite + ")";
    return true;
  }
  if (omega < sc_.stall_speed_rad_s) {
    res->stalled = true;
    res->stop_reason = "stalled (speed below the stall floor)";
    return true;
  }
  return false;
}

bool StopRules::Finished(const CycleRecord& rec, double t, TransientResult* res) {
  if (have_last_ && t > sc_.schedule_s) {
    converged_run_ = CycleConverged(rec, last_, sc_, t_full_, gov_) ? converged_run_ + 1 : 0;
    if (converged_run_ >= sc_.converged_cycles) {
      res->converged = true;
      // `rec` is the last entry of res->cycles; the run started converged_cycles − 1 cycles ago.
      const CycleRecord& first = res->cycles[res->cycles.size() - sc_.converged_cycles];
      res->equilibrium_cycle = first.cycle;
      res->equilibrium_time_s = first.t_end_s;
      res->stop_reason = "converged";
      return true;
    }
  }
  if (t >= sc_.max_time_s) {
    res->time_limit = true;
    res->stop_reason = "time limit";
    return true;
  }
  last_ = rec;
  have_last_ = true;
  if (progress_) ReportProgress(rec, t);
  return false;
}

void FinishResult(double ref, TransientResult* res) {
  res->initial_speed_rad_s = ref;
  if (res->cycles.empty()) {  // nothing ran after the load change (e.g. a diverged start)
    res->speed_droop = res->min_speed_rad_s = res->final_speed_rad_s = res->final_fuel_kg =
        res->final_total_fuel_kg = res->final_load_fraction = res->recovery_period_s =
            std::numeric_limits<double>::quiet_NaN();
    return;
  }
  std::size_t imin = 0;
  double droop = 0;
  for (std::size_t i = 0; i < res->cycles.size(); ++i) {
    droop = std::max(droop, std::fabs(res->cycles[i].speed_rad_s - ref) / ref);
    if (res->cycles[i].speed_rad_s < res->cycles[imin].speed_rad_s) imin = i;
  }
  const CycleRecord& last = res->cycles.back();
  res->speed_droop = droop;
  res->min_speed_rad_s = res->cycles[imin].speed_rad_s;
  res->min_speed_cycle = res->cycles[imin].cycle;
  res->final_speed_rad_s = last.speed_rad_s;
  res->final_fuel_kg = last.fuel_kg;
  res->final_total_fuel_kg = last.total_fuel_kg;
  res->final_load_fraction = last.load_torque_nm / res->full_load_torque_nm;
  // The recovery period refers to the final speed, which a run that stalled or ended on the time
  // limit before equilibrium does not know.
  const bool settled = !res->stalled && !res->diverged && !(res->time_limit && !res->converged);
  res->recovery_period_s =
      settled ? RecoveryPeriod(res->cycles, ref) : std::numeric_limits<double>::quiet_NaN();
  if (res->time_limit && !res->converged)
    res->warnings.push_back(
        "no recovery period: the run ended on the time limit before the equilibrium");
}

TransientResult DivergedStart(const std::string& where, double initial_speed,
                              TransientResult* res) {
  res->diverged = true;
  res->stop_reason = "diverged (non-finite state) in " + where + ", before the load change";
  res->initial_fuel_kg = std::numeric_limits<double>::quiet_NaN();  // never found
  FinishResult(initial_speed, res);
  return std::move(*res);
}

TransientResult CannotStart(double t_full, double m_full_kg, double initial_speed,
                            TransientResult* res) {
  res->cannot_start = true;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "no load acceptance: the brake torque at the full-load fuel (%.2f mg) and the "
                "initial speed (%.1f rpm) is %.1f N m, not positive (the engine does not fire, or "
                "friction exceeds its work), so the load fractions have no scale",
                m_full_kg / units::kKgPerMg, units::RadSToRpm(initial_speed), t_full);
  res->stop_reason = buf;
  res->initial_fuel_kg = std::numeric_limits<double>::quiet_NaN();
  FinishResult(initial_speed, res);
  return std::move(*res);
}

void ReportProgress(const CycleRecord& rec, double t_s) {
  if (rec.cycle % 10 != 0) return;
  std::fprintf(Console(), "transient: cycle %d, t = %.2f s, speed %.1f rpm, fuel %.2f mg\n",
               rec.cycle, t_s, units::RadSToRpm(rec.speed_rad_s), rec.fuel_kg / units::kKgPerMg);
}

}  // namespace idisim::transient
