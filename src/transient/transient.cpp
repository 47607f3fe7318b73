// Single-cylinder load-acceptance transient (spec §6 steps 1–4).
// SPDX-License-Identifier: MIT
//
// Per fixed crank-angle step (the cycle grid of engine::CycleGrid):
//  1. thermodynamics: one ROS2 step of the cycle state at the current ω (ω is frozen within the
//     step for the thermodynamics — a splitting whose error is O(h Δω/ω), Δω/ω ≈ 1e-4 per step);
//  2. crankshaft: dω/dφ = ε/ω with ε solved exactly from (9)–(10) including the inertia torque
//     of piston and rod, T_in = t0 + t_eps ε (variable effective inertia), by Heun's method;
//  3. governor (15) and servo (16) on a time basis, Heun over the step's dt, stops applied;
//  4. at the static injection angle the pump map is read at the current ω and rack, and the
//     injection event of this cycle is set (dynamic SOI = static + ω·delay).
// At the end of every cycle: cycle means, the friction of the next cycle with the transient term
// (8), and the previous-cycle fuel for the K1 correction (5).
#include "transient/transient.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/cycle_angle.h"
#include "dynamics/crank_train.h"
#include "dynamics/load.h"
#include "engine/integrate.h"
#include "engine/steady.h"
#include "governor/governor.h"
#include "transient/common.h"

namespace idisim::transient {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using engine::CycleState;

/// Brake torque [N m] of a steady run at (ω, fuel); also returns the run.
double SteadyBrakeTorque(const engine::EngineModel& base, double omega, double fuel,
                         engine::SteadyResult* out = nullptr,
                         const engine::SteadyResult* seed = nullptr) {
  engine::EngineModel p = base;
  p.config.operating.speed_rad_s = omega;
  p.config.operating.fuel_kg = fuel;
  engine::SteadyOptions opt;
  opt.record_trace = false;
  opt.fixed_steps = true;  // the transient steps on the fixed grid
  if (seed) {
    opt.initial_state = &seed->end_state;
    opt.initial_exhaust_products_fraction = seed->exhaust_products_fraction;
  }
  engine::SteadyResult r = engine::RunSteady(p, opt);
  const double torque = r.summary.bmep_pa * p.cylinder.geometry.SweptVolume() / (4.0 * kPi);
  if (out) *out = std::move(r);
  return torque;
}

}  // namespace

double RecoveryPeriod(const std::vector<CycleRecord>& c, double initial_speed) {
  if (c.size() < 2) return kNaN;
  const double final_speed = c.back().speed_rad_s;
  std::size_t imin = 0;
  for (std::size_t i = 1; i < c.size(); ++i)
    if (c[i].speed_rad_s < c[imin].speed_rad_s) imin = i;
  const double vmin = c[imin].speed_rad_s;
  auto t_mid = [&](std::size_t i) { return 0.5 * (c[i].t_start_s + c[i].t_end_s); };
  double target;
  std::size_t from;
  if (vmin < final_speed - 1e-9 * final_speed) {  // undershoot: recover 98 % of (final − min)
    target = vmin + 0.98 * (final_speed - vmin);
    from = imin;
    for (std::size_t i = from + 1; i < c.size(); ++i) {
      if (c[i].speed_rad_s >= target) {
        const double a = c[i - 1].speed_rad_s, b = c[i].speed_rad_s;
        return t_mid(i - 1) + (t_mid(i) - t_mid(i - 1)) * (target - a) / (b - a);
      }
    }
    return kNaN;
  }
  // Monotone fall to the final value: 98 % of the total change.
  target = initial_speed + 0.98 * (final_speed - initial_speed);
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i].speed_rad_s <= target) {
      if (i == 0) return t_mid(0);
      const double a = c[i - 1].speed_rad_s, b = c[i].speed_rad_s;
      return t_mid(i - 1) + (t_mid(i) - t_mid(i - 1)) * (target - a) / (b - a);
    }
  }
  return kNaN;
}

TransientResult RunTransient(const engine::EngineModel& model, const Hardware& hw,
                             const Scenario& sc, const TransientOptions& opt) {
  engine::EngineModel p = model;
  p.config.numerics.max_cycles = sc.thermo_cycles_max;
  p.config.boundary.p_crankcase_pa = hw.crankcase_pressure_pa;  // the blow-by's too
  const engine::ModelConfig& cfg = p.config;
  const engine::CylinderParams<double>& cyl = p.cylinder;
  const auto& g = cyl.geometry;
  const double w0 = sc.speed_rad_s;
  const double g_tot = sc.inertia_kg_m2;
  TransientResult res;
  res.initial_speed_rad_s = w0;

  // Reference torque and the initial operating point (spec §6 step 1).
  const double m_full = cfg.injection.full_load_fuel_kg;
  engine::SteadyResult full;
  const double t_full = SteadyBrakeTorque(p, w0, m_full, &full);
  res.full_load_torque_nm = t_full;
  if (full.summary.diverged || !std::isfinite(t_full))
    return DivergedStart("the steady full-load cycle at the initial speed", w0, &res);
  if (!(t_full > 0)) return CannotStart(t_full, m_full, w0, &res);
  const double t_init = sc.initial_fraction * t_full;
  // Fuel for the initial torque; the last steady run is the initial state.
  engine::SteadyResult init = full;
  const double m0 = FuelForTorque(m_full, t_full, t_init, [&](double m) {
    const engine::SteadyResult seed = init;
    return SteadyBrakeTorque(p, w0, m, &init, &seed);
  });
  res.thermo_cycles = init.summary.cycles_simulated;
  if (init.summary.diverged || !std::isfinite(m0))
    return DivergedStart("the initial thermodynamic equilibrium", w0, &res);
  if (!init.summary.converged)
    res.warnings.push_back("the initial thermodynamic equilibrium did not converge within " +
                           std::to_string(sc.thermo_cycles_max) + " cycles");
  res.initial_fuel_kg = m0;

  // Governor at the initial point: the speed setting ψ0 gives the initial rack at ω0.
  governor::GovernorParams<double> gov = hw.governor;
  governor::GovernorState<double> gs = InitialGovernor(hw.pump, w0, m0, &gov, &res);

  const dynamics::LoadParams<double> load = ScenarioLoad(sc, t_full, w0);

  thermo::GasModel gas(cfg.gas);
  engine::CycleModel<double> cm(cyl, cfg, gas);
  const std::vector<double> grid = engine::CycleGrid(cfg);
  const int n = static_cast<int>(grid.size()) - 1;
  const double phi_static = WrapToCycle(cfg.injection.static_timing_rad, grid[0]);
  const double eps_max = t_full / g_tot;  // 0 → 100 % load with no engine response
  const double p_cc = hw.crankcase_pressure_pa;

  CycleState<double> y = init.end_state;
  double y_ex = init.exhaust_products_fraction;
  double omega = w0;
  double prev_fuel = m0;
  double fmep = engine::SteadyFmep(cyl.friction, g.compression_ratio, w0);
  double t = 0.0;
  bool pump_warned = false;

  // The crank-angle functions at the grid nodes, the same in every cycle: main-chamber volume,
  // J(φ) and J'(φ) of the crank train, and R1(φ) of the gas torque (10).
  std::vector<double> node_volume(grid.size()), node_r1(grid.size());
  std::vector<dynamics::VariableInertia<double>> node_inertia(grid.size());
  for (std::size_t i = 0; i < grid.size(); ++i) {
    node_volume[i] = geometry::MainVolume(g, grid[i]);
    node_r1[i] = geometry::KinematicR1(g, grid[i]);
    node_inertia[i] = dynamics::ReciprocatingInertia(hw.crank, g, grid[i]);
  }
  auto main_pressure = [&](std::size_t node, const CycleState<double>& s) {
    return cm.Props(s, engine::kMain, node_volume[node]).p;
  };
  auto gas_torque = [&](std::size_t node, double pm) {
    return dynamics::GasTorqueFromR1(pm - p_cc, g, node_r1[node]);
  };
  auto accel = [&](const dynamics::VariableInertia<double>& vi, double w, double tg, double tt,
                   double* t_in, double* t_l) {
    const auto in = dynamics::InertiaTorque(vi, w);
    const double tl = dynamics::LoadTorque(load, w, tt);
    const double tfr = dynamics::FrictionTorque(fmep, g);
    const double e = dynamics::AngularAcceleration(g_tot, in, tg, tl, tfr);
    if (t_in) *t_in = in.At(e);
    if (t_l) *t_l = tl;
    return e;
  };

  const int total_settle = sc.dynamic_cycles;
  StopRules stop(sc, t_full, gov, opt.progress);
  // Load change starts at t = 0 = the start of the first transient cycle. Settle cycles run
  // before it with the load held at the initial level (time clamped below 0).
  double t_settle = -1e9;
  for (int cycle = -total_settle + 1;; ++cycle) {
    const bool settling = cycle <= 0;
    const std::size_t samples_before = res.samples.size();
    const double t_cycle_start = settling ? t_settle : t;
    engine::CycleState<double> start = y;
    engine::ResetForNewCycle(&start);
    y = start;
    engine::CycleConditions cond = engine::MakeConditions(cfg, omega, 0.0, prev_fuel, y_ex);
    engine::CycleStepper<double> stepper(cm, cond);
    double fuel = 0.0;
    CycleIntegrals sums;
    sums.w_start = omega;
    double pmax_m = 0, pmax_p = 0, y_evo = kNaN, q_evo = kNaN;
    const double evo = WrapToCycle(cfg.exhaust.Opens(), grid[0]);
    double tg_n = gas_torque(0, main_pressure(0, y));
    double tt = settling ? -1.0 : t;  // load time: the initial level while settling
    for (int i = 0; i < n; ++i) {
      const double phi = grid[i], h = grid[i + 1] - phi;
      if (phi <= phi_static && phi_static < phi + h) {
        const double rack = governor::RackPosition(gov, gs.y);
        if (!pump_warned && !governor::InRange(hw.pump, omega, rack)) {
          res.warnings.push_back("speed or rack left the fuel-pump map range (the map is clamped)");
          pump_warned = true;
        }
        fuel = governor::PumpFuel(hw.pump, omega, rack);
        cond = engine::MakeConditions(cfg, omega, fuel, prev_fuel, y_ex);
        stepper.SetConditions(cond);
      }
      stepper.SetSpeed(omega);
      stepper.Step(phi, h, &y);
      const double pm_1 = main_pressure(i + 1, y);
      const double tg_1 = gas_torque(i + 1, pm_1);
      // Crankshaft and governor over the step.
      CrankStep cs;
      const auto accel_at = [&](int end, double w, double tg, double time, double* t_in,
                                double* t_l) {
        return accel(node_inertia[end == 0 ? i : i + 1], w, tg, time, t_in, t_l);
      };
      if (!AdvanceCrankAndGovernor(h, tg_n, tg_1, tt, gov, accel_at, &omega, &gs, &sums, &cs))
        break;
      const double tin_1 = cs.t_in_end, tl_1 = cs.t_l_end;
      if (!settling) tt += cs.dt;
      tg_n = tg_1;
      pmax_m = std::max(pmax_m, pm_1);
      const double pp_1 =
          p.HasPrechamber() ? cm.Props(y, engine::kPre, g.prechamber_volume_m3).p : pm_1;
      pmax_p = std::max(pmax_p, pp_1);
      if (std::isnan(y_evo) && phi + h >= evo) {
        y_evo =
            y[engine::kMain + engine::kBurned] * cm.AfrPlusOne() / y[engine::kMain + engine::kMass];
        q_evo = y[engine::kCombMain] + y[engine::kCombPre];
      }
      if (opt.record_per_degree && !settling) {
        TransientResult::Sample smp{tt,
                                    phi + h,
                                    omega,
                                    pm_1,
                                    p.HasPrechamber() ? pp_1 : kNaN,
                                    tg_1,
                                    tin_1,
                                    tl_1,
                                    fuel * combustion::InjectionRateShape(cond.injection, phi + h)};
        res.samples.push_back(smp);
      }
      if (omega < sc.stall_speed_rad_s) break;
    }
    if (!settling) t = tt;
    if (!std::isnan(y_evo)) y_ex = std::clamp(y_evo, 0.0, 1.0);
    const char* nonfinite = NonFinitePart(omega, y, gs, fuel);
    const bool finite = nonfinite == nullptr;
    if (!finite)
      res.samples.resize(samples_before);  // per degree, too: up to the last finite cycle

    CycleRecord rec;
    rec.cycle = cycle;
    rec.t_start_s = settling ? 0.0 : t_cycle_start;
    rec.t_end_s = settling ? 0.0 : t;
    FillCycleMeans(sums, omega, fmep, dynamics::FrictionTorque(fmep, g), g.SweptVolume(), gov, gs,
                   &rec);
    rec.fuel_kg = fuel;
    rec.total_fuel_kg = fuel;
    const double wb = rec.bmep_pa * g.SweptVolume();
    rec.bsfc_kg_j = (fuel > 0 && wb > 0) ? fuel / wb : kNaN;
    rec.pmax_main_pa = pmax_m;
    rec.pmax_pre_pa = pmax_p;  // = pmax_m without a prechamber
    rec.k1_factor = stepper.k1_factor();
    rec.combustion_efficiency_evo = fuel > 0 ? q_evo / (fuel * cyl.lhv_j_kg) : kNaN;
    if (finite) (settling ? res.settle_cycles : res.cycles).push_back(rec);  // not a NaN row

    if (stop.Failed(nonfinite, omega, &res)) break;
    // Next cycle: friction with the transient term (8), previous fuel for (5).
    fmep = engine::TransientFmep(cyl.friction, g.compression_ratio, rec.speed_rad_s,
                                 rec.mean_accel_rad_s2 / eps_max);
    prev_fuel = fuel;
    if (!settling && stop.Finished(rec, t, &res)) break;
  }

  // Results (spec §7).
  res.simulated_time_s = t;
  FinishResult(res.settle_cycles.empty() ? w0 : res.settle_cycles.back().speed_rad_s, &res);
  return res;
}

}  // namespace idisim::transient
