// Multi-cylinder load-acceptance transient (spec §5, §6 steps 1–4).
// SPDX-License-Identifier: MIT
//
// Per base step of the engine grid (MultiCylinderEngine): the cylinders' thermodynamics and the
// manifolds at the current ω, then, over the step's substeps, the crankshaft (Heun in φ, the
// angular acceleration solved exactly through the summed variable inertia of all cylinders) and the
// governor (Heun in time), as in the single-cylinder transient. Each cylinder reads the pump at its
// own static injection event with the ω and rack of that moment.
#include "multicyl/multi_transient.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "dynamics/crank_train.h"
#include "dynamics/load.h"
#include "governor/governor.h"
#include "transient/common.h"

namespace idisim::multicyl {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double RelChange(double a, double b, double scale) { return std::fabs(a - b) / scale; }

}  // namespace

void CycleTotals(const MultiCylinderEngine& e, double omega, FixedSpeedResult* r) {
  const auto& p = e.base_model();
  const auto& g = p.cylinder.geometry;
  r->cylinders = e.cylinder_totals();
  r->intake = e.intake_totals();
  r->exhaust = e.exhaust_totals();
  double work = 0;
  for (const auto& c : r->cylinders) work += c.work_j;
  r->fmep_pa = engine::SteadyFmep(p.cylinder.friction, g.compression_ratio, omega);
  r->indicated_torque_nm = work / (4.0 * kPi);
  r->brake_torque_nm =
      r->indicated_torque_nm - dynamics::FrictionTorque(r->fmep_pa, g, e.cylinders());
}

FixedSpeedResult RunFixedSpeed(MultiCylinderEngine* e, double omega, double fuel_kg, int max_cycles,
                               double tolerance) {
  const int n = e->cylinders();
  const double dt = e->base_step_rad() / omega;
  const auto fuel = [&](int, double) { return fuel_kg; };
  // Work scale: 1 bar of IMEP (keeps the test meaningful for motored cylinders).
  const double w_scale = 1e5 * e->SweptVolume();
  FixedSpeedResult r;
  std::vector<CylinderTotals> prev;
  double prev_in = 0, prev_ex = 0;
  for (int cycle = 1; cycle <= max_cycles; ++cycle) {
    e->BeginCycle();
    do {
      e->ThermoStep(omega, dt, fuel);
    } while (!e->FinishStep());
    r.cycles = cycle;
    CycleTotals(*e, omega, &r);
    bool ok = !prev.empty();
    for (int i = 0; ok && i < n; ++i) {
      const auto& a = r.cylinders[i];
      const auto& b = prev[i];
      ok = RelChange(a.work_j, b.work_j, std::max(std::fabs(b.work_j), w_scale)) < tolerance &&
           RelChange(a.trapped_mass_kg, b.trapped_mass_kg, b.trapped_mass_kg) < tolerance;
    }
    ok = ok && RelChange(r.intake.mass_end_kg, prev_in, prev_in) < tolerance &&
         RelChange(r.exhaust.mass_end_kg, prev_ex, prev_ex) < tolerance;
    prev = r.cylinders;
    prev_in = r.intake.mass_end_kg;
    prev_ex = r.exhaust.mass_end_kg;
    if (ok) {
      r.converged = true;
      break;
    }
  }
  return r;
}

transient::TransientResult RunMultiTransient(const engine::EngineModel& model,
                                             const transient::Hardware& hw, const EngineConfig& cfg,
                                             const transient::Scenario& sc,
                                             const transient::TransientOptions& opt) {
  using transient::CycleRecord;
  engine::EngineModel p = model;
  const auto& g = p.cylinder.geometry;
  const double w0 = sc.speed_rad_s;
  const double g_tot = sc.inertia_kg_m2;
  const double tol = p.config.numerics.steady_tolerance;
  const int n_cyl = cfg.CylinderCount();
  transient::TransientResult res;
  res.initial_speed_rad_s = w0;

  // Reference torque: the healthy engine at full-load fuel (spec §6 step 1 for the load scale).
  const double m_full = p.config.injection.full_load_fuel_kg;
  EngineConfig healthy = cfg;
  healthy.single_cylinder_philosophy = false;
  MultiCylinderEngine ref(p, hw, healthy, /*apply_overrides=*/false);
  ref.Initialize(w0);
  const double t_full = RunFixedSpeed(&ref, w0, m_full, sc.thermo_cycles_max, tol).brake_torque_nm;
  res.full_load_torque_nm = t_full;
  if (!std::isfinite(t_full))
    return transient::DivergedStart("the steady full-load cycle at the initial speed", w0, &res);
  if (!(t_full > 0)) return transient::CannotStart(t_full, m_full, w0, &res);

  // The engine as configured (full model for the initial equilibrium), started from the reference
  // engine's full-load state; fuel for the initial torque.
  MultiCylinderEngine eng(p, hw, healthy);
  eng.CopyStateFrom(ref);
  FixedSpeedResult init;
  const double m0 = transient::FuelForTorque(
      m_full, t_full, sc.initial_fraction * t_full,
      [&](double m) {
        init = RunFixedSpeed(&eng, w0, m, sc.thermo_cycles_max, tol);
        return init.brake_torque_nm;
      },
      -dynamics::FrictionTorque(engine::SteadyFmep(p.cylinder.friction, g.compression_ratio, w0), g,
                                n_cyl));
  res.thermo_cycles = init.cycles;
  if (!std::isfinite(m0) || !std::isfinite(init.brake_torque_nm))
    return transient::DivergedStart("the initial thermodynamic equilibrium", w0, &res);
  if (!init.converged)
    res.warnings.push_back("the initial thermodynamic equilibrium did not converge within " +
                           std::to_string(sc.thermo_cycles_max) + " cycles");
  res.initial_fuel_kg = m0;
  eng.SetSingleCylinderPhilosophy(cfg.single_cylinder_philosophy);

  // Governor at the initial point.
  governor::GovernorParams<double> gov = hw.governor;
  governor::GovernorState<double> gs = transient::InitialGovernor(hw.pump, w0, m0, &gov, &res);
  const dynamics::LoadParams<double> load = transient::ScenarioLoad(sc, t_full, w0);

  const int n_sub = eng.substeps();
  const double hs = eng.base_step_rad() / n_sub;
  const double eps_max = t_full / g_tot;
  const double vs = eng.SweptVolume();
  const double lhv = p.cylinder.lhv_j_kg;
  double omega = w0;
  double fmep = engine::SteadyFmep(p.cylinder.friction, g.compression_ratio, w0);
  double t = 0.0;
  bool pump_warned = false;
  const auto pump = [&](int, double w) {
    const double rack = governor::RackPosition(gov, gs.y);
    if (!pump_warned && !governor::InRange(hw.pump, w, rack)) {
      res.warnings.push_back("speed or rack left the fuel-pump map range (the map is clamped)");
      pump_warned = true;
    }
    return governor::PumpFuel(hw.pump, w, rack);
  };

  transient::StopRules stop_rules(sc, t_full, gov, opt.progress);
  for (int cycle = -sc.dynamic_cycles + 1;; ++cycle) {
    const bool settling = cycle <= 0;
    const double t_cycle_start = t;
    double tt = settling ? -1.0 : t;  // load time: the initial level while settling
    eng.BeginCycle();
    transient::CycleIntegrals sums;
    sums.w_start = omega;
    const double t_fr = dynamics::FrictionTorque(fmep, g, n_cyl);
    auto accel = [&](int j, double w, double tg, double time, double* t_in, double* t_l) {
      const auto in = eng.Inertia(j, w);
      const double tl = dynamics::LoadTorque(load, w, time);
      const double e = dynamics::AngularAcceleration(g_tot, in, tg, tl, t_fr);
      *t_in = in.At(e);
      *t_l = tl;
      return e;
    };
    bool stop = false;
    const int ref_cyl = cfg.ReferenceCylinder();
    const std::size_t samples_before = res.samples.size();
    do {
      const double phi = eng.Angle(eng.step());
      eng.ThermoStep(omega, eng.base_step_rad() / omega, pump);
      double tg_n = eng.GasTorque(0);
      for (int j = 0; j < n_sub && !stop; ++j) {
        const double tg_1 = eng.GasTorque(j + 1);
        const auto accel_at = [&](int end, double w, double tg, double time, double* t_in,
                                  double* t_l) { return accel(j + end, w, tg, time, t_in, t_l); };
        transient::CrankStep cs;
        if (!transient::AdvanceCrankAndGovernor(hs, tg_n, tg_1, tt, gov, accel_at, &omega, &gs,
                                                &sums, &cs)) {
          stop = true;
          break;
        }
        if (!settling) tt += cs.dt;
        tg_n = tg_1;
        if (opt.record_per_degree && !settling) {
          res.samples.push_back({tt, phi + (j + 1) * hs, omega, eng.Pressure(ref_cyl, j + 1), kNaN,
                                 tg_1, cs.t_in_end, cs.t_l_end, kNaN});
          for (int i = 0; i < n_cyl; ++i)
            res.sample_cylinder_pressures.push_back(eng.Pressure(i, j + 1));
        }
        if (omega < sc.stall_speed_rad_s) stop = true;
      }
      if (stop) break;
    } while (!eng.FinishStep());
    if (!settling) t = tt;

    CycleRecord rec;
    rec.cycle = cycle;
    rec.t_start_s = settling ? 0.0 : t_cycle_start;
    rec.t_end_s = settling ? 0.0 : t;
    transient::FillCycleMeans(sums, omega, fmep, t_fr, n_cyl * vs, gov, gs, &rec);
    const auto& tot = eng.cylinder_totals();
    double pmax_m = 0, pmax_p = 0;
    rec.combustion_efficiency_evo = kNaN;
    for (int i = 0; i < n_cyl; ++i) {
      CycleRecord::Cylinder c;
      c.fuel_kg = tot[i].fuel_kg;
      c.imep_pa = tot[i].work_j / vs;
      c.bmep_pa = c.imep_pa - fmep;
      c.brake_efficiency = c.fuel_kg > 0 ? c.bmep_pa * vs / (c.fuel_kg * lhv) : kNaN;
      c.pmax_main_pa = tot[i].pmax_main_pa;
      c.combustion_efficiency_evo = tot[i].combustion_efficiency_evo;
      c.pmax_pre_pa = tot[i].pmax_pre_pa;
      rec.total_fuel_kg += c.fuel_kg;
      pmax_m = std::max(pmax_m, c.pmax_main_pa);
      pmax_p = std::max(pmax_p, c.pmax_pre_pa);
      if (std::isfinite(c.combustion_efficiency_evo) &&
          !(rec.combustion_efficiency_evo <= c.combustion_efficiency_evo))
        rec.combustion_efficiency_evo = c.combustion_efficiency_evo;  // the lowest finite one
      rec.cylinders.push_back(c);
    }
    rec.fuel_kg = rec.total_fuel_kg / n_cyl;
    const double wb = rec.bmep_pa * vs * n_cyl;
    rec.bsfc_kg_j = (rec.total_fuel_kg > 0 && wb > 0) ? rec.total_fuel_kg / wb : kNaN;
    rec.pmax_main_pa = pmax_m;
    rec.pmax_pre_pa = pmax_p;
    rec.k1_factor = tot[cfg.ReferenceCylinder()].k1_factor;
    rec.intake_manifold_pa = eng.intake_totals().mean_pressure_pa;
    rec.exhaust_manifold_pa = eng.exhaust_totals().mean_pressure_pa;
    const std::array<double, 1> torque{rec.engine_torque_nm};  // the cylinders' sum
    const char* nonfinite = transient::NonFinitePart(omega, torque, gs, rec.total_fuel_kg);
    const bool finite = nonfinite == nullptr;
    if (finite) (settling ? res.settle_cycles : res.cycles).push_back(rec);  // not a NaN row
    if (!finite) {  // per degree, too: up to the last finite cycle
      res.samples.resize(samples_before);
      res.sample_cylinder_pressures.resize(samples_before * static_cast<std::size_t>(n_cyl));
    }

    if (stop_rules.Failed(nonfinite, omega, &res)) break;
    fmep = engine::TransientFmep(p.cylinder.friction, g.compression_ratio, rec.speed_rad_s,
                                 rec.mean_accel_rad_s2 / eps_max);
    if (!settling && stop_rules.Finished(rec, t, &res)) break;
  }
  res.simulated_time_s = t;
  transient::FinishResult(res.settle_cycles.empty() ? w0 : res.settle_cycles.back().speed_rad_s,
                          &res);
  return res;
}

}  // namespace idisim::multicyl
