// Steady-state runner (double) built on the scalar-generic cycle.
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/cycle_angle.h"
#include "core/units.h"
#include "engine/integrate.h"
#include "engine/steady.h"

namespace idisim::engine {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Interp(double x0, double y0, double x1, double y1, double x) {
  return y0 + (y1 - y0) * (x - x0) / (x1 - x0);
}

/// A diverged run: every figure is NaN (written as null), nothing converged.
void MarkDiverged(int cycle, SteadySummary* s) {
  for (double* v : {&s->imep_gross_pa,
                    &s->imep_net_pa,
                    &s->fmep_pa,
                    &s->bmep_pa,
                    &s->pmax_main_pa,
                    &s->pmax_main_rad,
                    &s->pmax_pre_pa,
                    &s->pmax_pre_rad,
                    &s->ca5_rad,
                    &s->ca10_rad,
                    &s->ca50_rad,
                    &s->ca90_rad,
                    &s->max_dp_dtheta_pa_rad,
                    &s->max_dp_dtheta_rad,
                    &s->pre_lead_max_pa,
                    &s->pre_lag_max_pa,
                    &s->max_hrr_step_j_rad,
                    &s->ignition_rad,
                    &s->injected_at_ignition,
                    &s->prepared_at_ignition,
                    &s->indicated_efficiency,
                    &s->bsfc_kg_j,
                    &s->volumetric_efficiency,
                    &s->trapped_mass_kg,
                    &s->crevice_mass_max_kg,
                    &s->blow_by_kg,
                    &s->residual_fraction,
                    &s->combustion_efficiency,
                    &s->combustion_efficiency_evo,
                    &s->heat_loss_j,
                    &s->work_net_j,
                    &s->fuel_energy_j,
                    &s->energy_closure_rel,
                    &s->mass_closure_rel})
    *v = kNaN;
  s->diverged = true;
  s->converged = false;
  s->cycles_to_converge = -1;
  s->cycles_simulated = cycle;
}

}  // namespace

SteadyResult RunSteady(const EngineModel& m, const SteadyOptions& opt) {
  const ModelConfig& p = m.config;
  const CylinderParams<double>& cyl = m.cylinder;
  thermo::GasModel gas(p.gas);
  CycleModel<double> model(cyl, p, gas);
  const double omega = p.operating.speed_rad_s;
  const double fuel = p.operating.fuel_kg;
  const double phi0 = std::isnan(opt.cycle_start_rad) ? IvcAngle(p) : opt.cycle_start_rad;
  if (!std::isnan(opt.cycle_start_rad)) {
    // Within 60° after IVC; a start up to 0.5° before it (a finite-difference step beyond a
    // bound) misses only the last of the closing lift, which is quadratic in the angle there.
    const double after_ivc = PhaseAfter(phi0 + units::DegToRad(0.5), IvcAngle(p));
    if (!(after_ivc <= units::DegToRad(60.5)))
      throw std::invalid_argument("RunSteady: cycle start " +
                                  std::to_string(units::RadToDeg(phi0)) +
                                  " deg is not within 60 deg after IVC at " +
                                  std::to_string(units::RadToDeg(IvcAngle(p))) + " deg");
  }
  const std::vector<double> grid = CycleGrid(p, phi0);
  const int n = static_cast<int>(grid.size()) - 1;
  const auto& g = cyl.geometry;

  double y_ex = opt.initial_state ? opt.initial_exhaust_products_fraction : 0.0;
  CycleState<double> y = opt.initial_state
                             ? *opt.initial_state
                             : InitialState<double>(model, phi0, p.boundary.p_intake_pa,
                                                    p.boundary.t_intake_k + 40.0, 0.0);
  SteadyResult res;
  SteadySummary& s = res.summary;
  s.step_rad = p.numerics.step_rad;
  s.steps_per_cycle = n;
  const bool adaptive = p.numerics.step_tolerance > 0 && !opt.fixed_steps;
  s.adaptive_steps = adaptive;
  s.cycles_to_converge = -1;
  double prev_imep = kNaN;
  double total_release = 0;
  const int max_cycles = p.numerics.max_cycles;
  bool record = false;
  const bool crevices = model.HasCrevicesOrBlowBy();
  for (int cycle = 1; cycle <= max_cycles + 1; ++cycle) {
    CycleConditions cond = MakeConditions(p, omega, fuel, fuel, y_ex);
    cond.gas_exchange = opt.gas_exchange;
    cond.heat_transfer = opt.heat_transfer;
    CycleState<double> start = y;
    ResetForNewCycle(&start);
    y = start;
    res.ivc_state = start;
    const double e0 = model.StoredEnergy(phi0, start);
    double w180 = kNaN, w540 = kNaN, prev_phi = phi0, prev_w = 0;
    double y_evo = kNaN, q_evo = kNaN;
    double pm = -1, pm_phi = 0, pp = -1, pp_phi = 0, crevice_max = 0;
    double ign_prev = 0, ign_phi = kNaN, inj_ign = kNaN, prep_ign = kNaN, prep_prev = 0,
           inj_prev = 0;
    const double evo = WrapToCycle(p.exhaust.Opens(), phi0);
    if (record) res.trace.clear();
    auto obs = [&](int i, double phi, const CycleState<double>& st,
                   const CycleMemory<double>& mem) {
      const double w = st[kWork];
      if (std::isnan(w180) && phi >= kPi) w180 = Interp(prev_phi, prev_w, phi, w, kPi);
      if (std::isnan(w540) && phi >= 3 * kPi) w540 = Interp(prev_phi, prev_w, phi, w, 3 * kPi);
      if (std::isnan(y_evo) && phi >= evo) {
        y_evo = st[kMain + kBurned] * model.AfrPlusOne() / st[kMain + kMass];
        q_evo = st[kCombMain] + st[kCombPre];
      }
      // Ignition: the first chamber's Livengood–Wu integral reaching 1 (interpolated), with the
      // fuel injected and prepared (M_i − M_u of both chambers) by then.
      const double ign = std::max(st[kIgnitionMain], st[kIgnitionPre]);
      const double prep = st[kMain + kFuelIn] - st[kMain + kFuelUnprep] + st[kPre + kFuelIn] -
                          st[kPre + kFuelUnprep];
      if (std::isnan(ign_phi) && i > 0 && ign >= 1.0 && ign_prev < 1.0) {
        ign_phi = Interp(ign_prev, prev_phi, ign, phi, 1.0);
        inj_ign = Interp(prev_phi, inj_prev, phi, st[kFuelInjected], ign_phi);
        prep_ign = Interp(prev_phi, prep_prev, phi, prep, ign_phi);
      }
      ign_prev = ign;
      prep_prev = prep;
      inj_prev = st[kFuelInjected];
      prev_phi = phi;
      prev_w = w;
      const double vm = geometry::MainVolume(g, phi);
      const auto cm = model.Props(st, kMain, vm);
      if (cm.p > pm) {
        pm = cm.p;
        pm_phi = phi;
      }
      if (m.HasPrechamber()) {
        const auto cpr = model.Props(st, kPre, g.prechamber_volume_m3);
        if (cpr.p > pp) {
          pp = cpr.p;
          pp_phi = phi;
        }
      }
      if (crevices) crevice_max = std::max(crevice_max, model.CreviceMass(phi, st));
      if (record && i < n) {
        TraceRow row;
        row.theta_rad = phi;
        CycleState<double> dummy;
        model.Rhs(phi, st, cond, mem, &dummy, nullptr, &row.d);
        row.heat_release_cum_j = st[kCombMain] + st[kCombPre];
        res.trace.push_back(row);
      }
    };
    if (adaptive) {
      AdaptiveStepStats st;
      IntegrateCycleAdaptive(model, cond, grid, p.numerics.step_tolerance, &y, obs, &st);
      s.steps_per_cycle = st.accepted;
      s.steps_rejected = st.rejected;
    } else {
      IntegrateCycle(model, cond, grid, &y, obs);
    }
    total_release = y[kCombMain] + y[kCombPre];
    const double vs = g.SweptVolume();
    const double imep = y[kWork] / vs;
    bool finite = std::isfinite(imep);
    for (double v : y) finite = finite && std::isfinite(v);
    if (!finite) {  // diverged: no more cycles, and no figure from an earlier cycle survives
      MarkDiverged(cycle, &s);
      res.trace.clear();
      return res;
    }
    // Convergence: IVC state and IMEP.
    double change = 0;
    for (int base : {kMain, kPre}) {
      if (base == kPre && !m.HasPrechamber()) continue;
      change =
          std::max(change, std::fabs(y[base + kMass] - start[base + kMass]) / start[base + kMass]);
      change =
          std::max(change, std::fabs(y[base + kTemp] - start[base + kTemp]) / start[base + kTemp]);
    }
    if (!std::isnan(prev_imep))
      change = std::max(change, std::fabs(imep - prev_imep) / std::max(std::fabs(imep), 1e5));
    else
      change = std::max(change, 1.0);
    prev_imep = imep;
    if (!std::isnan(y_evo)) y_ex = std::clamp(y_evo, 0.0, 1.0);
    s.cycles_simulated = cycle;

    // Summary of this cycle.
    s.imep_net_pa = imep;
    s.imep_gross_pa = (w180 + (y[kWork] - w540)) / vs;
    s.fmep_pa = SteadyFmep(cyl.friction, g.compression_ratio, omega);
    s.bmep_pa = s.imep_net_pa - s.fmep_pa;
    s.pmax_main_pa = pm;
    pm_phi = ToTdcFrame(pm_phi);
    pp_phi = ToTdcFrame(pp_phi);
    s.pmax_main_rad = pm_phi;
    s.soi_dynamic_rad = ToTdcFrame(cond.injection.start_rad);
    s.ignition_rad = fuel > 0 ? ToTdcFrame(ign_phi) : kNaN;
    s.injected_at_ignition = fuel > 0 ? inj_ign / fuel : kNaN;
    s.prepared_at_ignition = fuel > 0 ? prep_ign / fuel : kNaN;
    s.pmax_pre_pa = m.HasPrechamber() ? pp : pm;
    s.pmax_pre_rad = m.HasPrechamber() ? pp_phi : pm_phi;
    const double rho_in = p.boundary.p_intake_pa / (gas.GasConstant(0.0) * p.boundary.t_intake_k);
    s.volumetric_efficiency = y[kMassIn] / (rho_in * vs);
    s.trapped_mass_kg = start[kMain + kMass] + (m.HasPrechamber() ? start[kPre + kMass] : 0.0);
    // The crevices hold part of the trapped gas (at the chamber pressure and T_cr).
    const double crevice0 = crevices ? model.CreviceMass(phi0, start) : 0.0;
    const double crevice1 = crevices ? model.CreviceMass(grid[n], y) : 0.0;
    if (crevices) s.trapped_mass_kg += crevice0;
    s.crevice_mass_max_kg = crevice_max;
    s.blow_by_kg = y[kBlowByMass];
    s.residual_fraction = start[kMain + kBurned] * model.AfrPlusOne() / start[kMain + kMass];
    const double q_comb = y[kCombMain] + y[kCombPre];
    s.fuel_energy_j = fuel * cyl.lhv_j_kg;
    s.has_combustion = fuel > 0;
    s.combustion_efficiency = fuel > 0 ? q_comb / s.fuel_energy_j : kNaN;
    s.combustion_efficiency_evo = fuel > 0 ? q_evo / s.fuel_energy_j : kNaN;
    s.indicated_efficiency = fuel > 0 ? y[kWork] / s.fuel_energy_j : kNaN;
    const double wb = s.bmep_pa * vs;
    s.bsfc_kg_j = (fuel > 0 && wb > 0) ? fuel / wb : kNaN;
    s.heat_loss_j = -(y[kHeatMain] + y[kHeatPre]);
    s.work_net_j = y[kWork];
    const double e1 = model.StoredEnergy(grid[n], y);
    double balance = -y[kWork] + y[kHeatMain] + y[kHeatPre] + y[kEnthIn] - y[kEnthEx] + q_comb;
    double scale = std::max(
        {std::fabs(y[kEnthIn]) + std::fabs(y[kEnthEx]) + std::fabs(q_comb) + std::fabs(y[kWork]),
         1e-9});
    // The chambers' gas: what went into the crevices and out with the blow-by left it.
    if (crevices) {
      balance -= y[kCreviceEnth] + y[kBlowByEnth];
      scale += std::fabs(y[kBlowByEnth]);
    }
    s.energy_closure_rel = std::fabs((e1 - e0) - balance) / scale;
    // Mass: chambers and crevices (their content p V_cr/(R T_cr)); the blow-by left them.
    double mass0 = start[kMain + kMass] + start[kPre + kMass];
    double mass1 = y[kMain + kMass] + y[kPre + kMass];
    const double burned = (y[kCombMain] + y[kCombPre]) / cyl.lhv_j_kg;
    double flows = y[kMassIn] - y[kMassEx] + burned;
    if (crevices) {
      mass0 += crevice0;
      mass1 += crevice1;
      flows -= y[kBlowByMass];
    }
    s.mass_closure_rel = std::fabs((mass1 - mass0) - flows) / mass0;

    if (record) break;
    if (change < p.numerics.steady_tolerance) {
      s.converged = true;
      s.cycles_to_converge = cycle;
      if (!opt.record_trace) break;
      record = true;  // one more (identical-state) cycle with the trace recorded
    } else if (cycle == max_cycles) {
      if (!opt.record_trace) break;
      record = true;
    }
  }
  res.end_state = y;
  res.exhaust_products_fraction = y_ex;
  // Burn angles from the cumulative heat release of the recorded cycle (in integration order,
  // from IVC), the fraction of the cycle's total release; the pressure-rise rate and the
  // prechamber's lead from the same rows.
  auto burn_angle = [&](double frac) {
    if (!s.has_combustion || res.trace.empty() || !(total_release > 0)) return kNaN;
    const double q = frac * total_release;
    for (size_t i = 1; i < res.trace.size(); ++i) {
      const auto& a = res.trace[i - 1];
      const auto& b = res.trace[i];
      if (a.heat_release_cum_j < q && b.heat_release_cum_j >= q)
        return ToTdcFrame(
            Interp(a.heat_release_cum_j, a.theta_rad, b.heat_release_cum_j, b.theta_rad, q));
    }
    return kNaN;
  };
  s.ca5_rad = burn_angle(0.05);
  s.ca10_rad = burn_angle(0.10);
  s.ca50_rad = burn_angle(0.50);
  s.ca90_rad = burn_angle(0.90);
  s.max_dp_dtheta_pa_rad = kNaN;
  s.max_dp_dtheta_rad = kNaN;
  s.pre_lead_max_pa = kNaN;
  s.pre_lag_max_pa = kNaN;
  s.max_hrr_step_j_rad = s.has_combustion && !res.trace.empty() ? 0.0 : kNaN;
  for (size_t i = 1; i < res.trace.size(); ++i) {
    const auto& a = res.trace[i - 1].d;
    const auto& b = res.trace[i].d;
    const double dphi = res.trace[i].theta_rad - res.trace[i - 1].theta_rad;
    if (dphi > 0) {
      const double rate = (b.p_main - a.p_main) / dphi;
      if (!(s.max_dp_dtheta_pa_rad >= rate)) {
        s.max_dp_dtheta_pa_rad = rate;
        s.max_dp_dtheta_rad =
            ToTdcFrame(0.5 * (res.trace[i].theta_rad + res.trace[i - 1].theta_rad));
      }
    }
    if (s.has_combustion)
      s.max_hrr_step_j_rad =
          std::max(s.max_hrr_step_j_rad, (b.hrr_main + b.hrr_pre) - (a.hrr_main + a.hrr_pre));
  }
  if (m.HasPrechamber()) {
    // Before the start of combustion (CA5; the whole cycle when motored), in integration order.
    const double soc = std::isnan(s.ca5_rad) ? kNaN : WrapToCycle(s.ca5_rad, phi0);
    for (const auto& r : res.trace) {
      if (!(s.pre_lead_max_pa >= r.d.p_pre - r.d.p_main))
        s.pre_lead_max_pa = r.d.p_pre - r.d.p_main;
      if ((std::isnan(soc) || r.theta_rad < soc) && !(s.pre_lag_max_pa >= r.d.p_main - r.d.p_pre))
        s.pre_lag_max_pa = r.d.p_main - r.d.p_pre;
    }
  }
  // Sort the trace into −2π..2π (0 = firing TDC).
  for (auto& r : res.trace) r.theta_rad = ToTdcFrame(r.theta_rad, 1e-12);
  std::stable_sort(res.trace.begin(), res.trace.end(),
                   [](const TraceRow& a, const TraceRow& b) { return a.theta_rad < b.theta_rad; });
  return res;
}

}  // namespace idisim::engine
