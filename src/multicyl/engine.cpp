// Multi-cylinder engine (see engine.h for the scheme).
// SPDX-License-Identifier: MIT
#include "multicyl/engine.h"

#include <algorithm>
#include <cmath>

#include "core/cycle_angle.h"
#include "core/errors.h"
#include "dynamics/crank_train.h"

namespace idisim::multicyl {

MultiCylinderEngine::MultiCylinderEngine(const engine::EngineModel& base,
                                         const transient::Hardware& hw, const EngineConfig& cfg,
                                         bool apply_overrides)
    : base_(base), hw_(hw), cfg_(cfg), gas_(base.config.gas) {
  afr1_ = 1.0 + gas_.StoichiometricAfr();
  const int n = cfg_.CylinderCount();
  const auto& nm = base_.config.numerics;
  const int per_interval =
      std::max(1, static_cast<int>(std::lround(4.0 * kPi / (n * nm.coarse_step_rad))));
  n_steps_ = n * per_interval;
  h_ = 4.0 * kPi / n_steps_;
  n_sub_ = std::max(1, static_cast<int>(std::ceil(h_ / nm.step_rad - 1e-9)));
  phi0_ = engine::IvcAngle(base_.config);
  {
    const double evo = WrapToCycle(base_.config.exhaust.Opens(), phi0_);
    // The base step that ends at or after EVO (as the single-cylinder paths read it).
    evo_step_ =
        std::clamp(static_cast<int>(std::ceil((evo - phi0_) / h_ - 1e-9)) - 1, 0, n_steps_ - 1);
  }
  ref_ = cfg_.ReferenceCylinder();
  scp_ = cfg_.single_cylinder_philosophy;

  for (int i = 0; i < n; ++i) {
    auto c = std::make_unique<Cylinder>();
    c->cfg = base_.config;
    c->cfg.boundary.p_crankcase_pa = hw_.crankcase_pressure_pa;  // the blow-by's too
    if (apply_overrides) {
      c->cfg.injection.static_timing_rad = cfg_.cylinders[i].static_timing_rad;
      c->cfg.injection.delay_s = cfg_.cylinders[i].delay_s;
      c->fuel_factor = cfg_.cylinders[i].fuel_delivery_factor;
    }
    c->model = std::make_unique<engine::CycleModel<double>>(base_.cylinder, c->cfg, gas_);
    c->ivc_step = static_cast<int>(std::lround(cfg_.TdcOffset(i) / h_)) % n_steps_;
    const double a = WrapToCycle(c->cfg.injection.static_timing_rad, phi0_);  // [IVC, IVC + 4π)
    // The base step that contains the static event (by index, so that an event on a step
    // boundary is seen exactly once).
    c->event_step =
        std::clamp(static_cast<int>(std::floor((a - phi0_) / h_ + 1e-9)), 0, n_steps_ - 1);
    c->p_sub.assign(n_sub_ + 1, 0.0);
    cyl_.push_back(std::move(c));
  }

  // Local tables: kinematics and inertia at every substep point of every local base step.
  const auto& g = base_.cylinder.geometry;
  double ws = nm.window_start_rad, we = nm.window_end_rad;
  WrapIntervalToCycle(&ws, &we, phi0_);
  const int w = n_sub_ + 1;
  tab_.fine.assign(n_steps_, 0);
  tab_.lever.assign(n_steps_ * w, 0.0);
  tab_.j.assign(n_steps_ * w, 0.0);
  tab_.dj.assign(n_steps_ * w, 0.0);
  tab_.vol.assign(n_steps_ * w, 0.0);
  for (int kk = 0; kk < n_steps_; ++kk) {
    const double a = phi0_ + kk * h_;
    tab_.fine[kk] = (a < we - 1e-12 && a + h_ > ws + 1e-12) ? 1 : 0;
    for (int j = 0; j < w; ++j) {
      const double psi = a + j * h_ / n_sub_;
      const auto vi = dynamics::ReciprocatingInertia(hw_.crank, g, psi);
      tab_.lever[kk * w + j] = g.PistonArea() * g.CrankRadius() * geometry::KinematicR1(g, psi);
      tab_.j[kk * w + j] = vi.j;
      tab_.dj[kk * w + j] = vi.dj_dphi;
      tab_.vol[kk * w + j] = geometry::MainVolume(g, psi);
    }
  }
  replay_.assign(n_steps_, StepRecord{});
  for (auto& r : replay_) r.p_sub.assign(w, 0.0);
  totals_.assign(n, CylinderTotals{});

  const auto& b = base_.config.boundary;
  amb_in_ = engine::ReservoirState{b.p_intake_pa, b.t_intake_k, 0.0};
  amb_ex_ = engine::ReservoirState{b.p_exhaust_pa, b.t_exhaust_k, 0.0};
  cyl_[0]->model->Prepare(&amb_in_);
  cyl_[0]->model->Prepare(&amb_ex_);
}

int MultiCylinderEngine::LocalStep(int i) const {
  return WrapStep(k_ - cyl_[i]->ivc_step, n_steps_);
}

double MultiCylinderEngine::MainPressure(const engine::CycleState<double>& y, double vol) const {
  const double m = y[engine::kMain + engine::kMass];
  const double yb = y[engine::kMain + engine::kBurned] * afr1_ / m;
  return m * gas_.GasConstant(yb) * y[engine::kMain + engine::kTemp] / vol;
}

double MultiCylinderEngine::CylinderMass(int i) const {
  const auto& y = cyl_[i]->y;
  double m = y[engine::kMain + engine::kMass];
  if (base_.HasPrechamber()) m += y[engine::kPre + engine::kMass];
  return m;
}

void MultiCylinderEngine::SetPreviousFuel(double fuel_kg) {
  for (auto& c : cyl_) c->prev_fuel = c->fuel = fuel_kg * c->fuel_factor;
}

void MultiCylinderEngine::RefreshReservoirs() {
  const auto& m0 = *cyl_[0]->model;
  res_in_ = ReservoirOf(m0, man_in_, cfg_.intake.volume_m3);
  res_ex_ = ReservoirOf(m0, man_ex_, cfg_.exhaust.volume_m3);
}

void MultiCylinderEngine::Initialize(double omega) {
  const auto& b = base_.config.boundary;
  man_in_ = MakeManifold(gas_, cfg_.intake.volume_m3, b.p_intake_pa, b.t_intake_k, 0.0);
  man_ex_ = MakeManifold(gas_, cfg_.exhaust.volume_m3, b.p_exhaust_pa, b.t_exhaust_k, 0.0);
  RefreshReservoirs();
  k_ = 0;
  for (int i = 0; i < cylinders(); ++i) {
    Cylinder& c = *cyl_[i];
    const double psi = phi0_ + LocalStep(i) * h_;
    c.y = engine::InitialState<double>(*c.model, psi, b.p_intake_pa, b.t_intake_k + 40.0, 0.0);
    c.fuel = c.prev_fuel = 0.0;
    c.stepper = std::make_unique<engine::CycleStepper<double>>(
        *c.model, engine::MakeConditions(c.cfg, omega, 0.0, 0.0, 0.0));
  }
  BeginCycle();
}

void MultiCylinderEngine::CopyStateFrom(const MultiCylinderEngine& o) {
  IDISIM_DEMAND(o.cylinders() == cylinders() && o.n_steps_ == n_steps_ && o.n_sub_ == n_sub_);
  for (int i = 0; i < cylinders(); ++i) {
    Cylinder& c = *cyl_[i];
    const Cylinder& d = *o.cyl_[i];
    c.y = d.y;
    c.fuel = d.fuel;
    c.prev_fuel = d.prev_fuel;
    c.p_sub = d.p_sub;
    c.stepper = std::make_unique<engine::CycleStepper<double>>(*c.model, *d.stepper);
  }
  replay_ = o.replay_;
  man_in_ = o.man_in_;
  man_ex_ = o.man_ex_;
  res_in_ = o.res_in_;
  res_ex_ = o.res_ex_;
  amb_ex_ = o.amb_ex_;
  k_ = o.k_;
  BeginCycle();
}

void MultiCylinderEngine::BeginCycle() {
  totals_.assign(cylinders(), CylinderTotals{});
  tot_in_ = ManifoldTotals{};
  tot_ex_ = ManifoldTotals{};
  tot_in_.mass_start_kg = man_in_.m;
  tot_ex_.mass_start_kg = man_ex_.m;
}

void MultiCylinderEngine::AdvanceCylinder(int i, double omega, const FuelAtEvent& fuel,
                                          StepRecord* rec) {
  using namespace engine;
  Cylinder& c = *cyl_[i];
  const int kk = LocalStep(i);
  const int w = n_sub_ + 1;
  const double psi = phi0_ + kk * h_;
  rec->fuel = -1;
  rec->ivc_mass = -1;
  rec->q_evo = -1;
  if (kk == 0) {  // IVC: a new cycle of this cylinder
    ResetForNewCycle(&c.y);
    c.prev_fuel = c.fuel;
    c.fuel = 0.0;
    c.stepper->Restart(MakeConditions(c.cfg, omega, 0.0, c.prev_fuel, 0.0));
    rec->ivc_mass = c.y[kMain + kMass] + (base_.HasPrechamber() ? c.y[kPre + kMass] : 0.0);
  }
  if (kk == c.event_step) {  // static injection event: the pump
    c.fuel = c.fuel_factor * fuel(i, omega);
    c.stepper->SetConditions(MakeConditions(c.cfg, omega, c.fuel, c.prev_fuel, 0.0));
    rec->fuel = c.fuel;
  }
  c.stepper->SetSpeed(omega);
  c.stepper->SetReservoirs(res_in_, res_ex_);
  const CycleState<double> before = c.y;
  rec->p_sub.resize(w);
  rec->p_sub[0] = MainPressure(c.y, tab_.vol[kk * w]);
  double pmax_pre = 0;
  auto pre_pressure = [&]() {
    if (!base_.HasPrechamber()) return 0.0;
    const double m = c.y[kPre + kMass];
    const double yb = c.y[kPre + kBurned] * afr1_ / m;
    return m * gas_.GasConstant(yb) * c.y[kPre + kTemp] /
           base_.cylinder.geometry.prechamber_volume_m3;
  };
  if (tab_.fine[kk]) {
    const double hs = h_ / n_sub_;
    for (int j = 0; j < n_sub_; ++j) {
      c.stepper->Step(psi + j * hs, hs, &c.y);
      rec->p_sub[j + 1] = MainPressure(c.y, tab_.vol[kk * w + j + 1]);
      pmax_pre = std::max(pmax_pre, pre_pressure());
    }
  } else {
    c.stepper->Step(psi, h_, &c.y);
    const double p1 = MainPressure(c.y, tab_.vol[kk * w + n_sub_]);
    for (int j = 1; j <= n_sub_; ++j)
      rec->p_sub[j] = rec->p_sub[0] + (p1 - rec->p_sub[0]) * j / n_sub_;
    pmax_pre = pre_pressure();
  }
  rec->pmax_pre = pmax_pre;
  rec->dwork = c.y[kWork] - before[kWork];
  rec->dm_in = c.y[kMassIn] - before[kMassIn];
  rec->dh_in = c.y[kEnthIn] - before[kEnthIn];
  rec->dmb_in = c.y[kBurnedIn] - before[kBurnedIn];
  rec->dm_ex = c.y[kMassEx] - before[kMassEx];
  rec->dh_ex = c.y[kEnthEx] - before[kEnthEx];
  rec->dmb_ex = c.y[kBurnedEx] - before[kBurnedEx];
  rec->k1 = Value(c.stepper->k1_factor());
  if (kk == evo_step_) {
    rec->q_evo = c.y[kCombMain] + c.y[kCombPre];
    rec->fuel_evo = c.fuel;
  }
}

void MultiCylinderEngine::ApplyRecord(const StepRecord& rec, int i) {
  Cylinder& c = *cyl_[i];
  const auto& m0 = *cyl_[0]->model;
  if (rec.dm_in != 0.0 || rec.dh_in != 0.0) {
    ExchangeWithCylinder(gas_, rec.dm_in, rec.dh_in, rec.dmb_in, &man_in_);
    tot_in_.from_cylinders_kg -= rec.dm_in;
    res_in_ = ReservoirOf(m0, man_in_, cfg_.intake.volume_m3);
  }
  if (rec.dm_ex != 0.0 || rec.dh_ex != 0.0) {
    ExchangeWithCylinder(gas_, -rec.dm_ex, -rec.dh_ex, -rec.dmb_ex, &man_ex_);
    tot_ex_.from_cylinders_kg += rec.dm_ex;
    res_ex_ = ReservoirOf(m0, man_ex_, cfg_.exhaust.volume_m3);
  }
  c.p_sub = rec.p_sub;
  CylinderTotals& t = totals_[i];
  t.work_j += rec.dwork;
  for (double p : rec.p_sub) t.pmax_main_pa = std::max(t.pmax_main_pa, p);
  t.pmax_pre_pa = std::max(t.pmax_pre_pa, base_.HasPrechamber() ? rec.pmax_pre : t.pmax_main_pa);
  if (rec.fuel >= 0) {
    t.fuel_kg = rec.fuel;
    c.fuel = rec.fuel;
    t.injected = true;
  }
  // The K1 factor of the cycle that injected in the window, followed to the end of the window so
  // that it includes the SMD ratio sampled at the dynamic start of injection (after the event).
  if (t.injected) t.k1_factor = rec.k1;
  if (rec.ivc_mass >= 0) t.trapped_mass_kg = rec.ivc_mass;
  if (rec.q_evo >= 0)
    t.combustion_efficiency_evo = rec.fuel_evo > 0
                                      ? rec.q_evo / (rec.fuel_evo * base_.cylinder.lhv_j_kg)
                                      : std::numeric_limits<double>::quiet_NaN();
}

void MultiCylinderEngine::ThermoStep(double omega, double dt_s, const FuelAtEvent& fuel) {
  const int n = cylinders();
  StepRecord rec;
  // Processing order: the firing order, rotated by the current firing interval, so that every
  // cylinder stands in the same place of the sequence at the same phase of its own cycle (a fixed
  // order would favour one cylinder at the manifolds and break the symmetry of identical ones).
  const int q = k_ / (n_steps_ / n);
  for (int pos = 0; pos < n; ++pos) {
    const int i = cfg_.firing_order[(q + pos) % n] - 1;
    if (scp_ && i != ref_) {
      ApplyRecord(replay_[LocalStep(i)], i);
      continue;
    }
    AdvanceCylinder(i, omega, fuel, &rec);
    ApplyRecord(rec, i);
    if (i == ref_) replay_[LocalStep(i)] = rec;
  }
  // Ambient exchange of both manifolds; the tail-pipe gas flowing back is exhaust gas.
  const auto& m0 = *cyl_[0]->model;
  const double band = base_.config.numerics.flow_band;
  tot_in_.from_ambient_kg += ExchangeWithAmbient(m0, cfg_.intake, amb_in_, dt_s, band, &man_in_);
  amb_ex_.y = ProductsFraction(gas_, man_ex_);
  m0.Prepare(&amb_ex_);
  tot_ex_.from_ambient_kg += ExchangeWithAmbient(m0, cfg_.exhaust, amb_ex_, dt_s, band, &man_ex_);
  RefreshReservoirs();
  tot_in_.mean_pressure_pa += res_in_.p_pa / n_steps_;
  tot_in_.mean_temperature_k += res_in_.t_k / n_steps_;
  tot_ex_.mean_pressure_pa += res_ex_.p_pa / n_steps_;
  tot_ex_.mean_temperature_k += res_ex_.t_k / n_steps_;
}

double MultiCylinderEngine::GasTorque(int j) const {
  const double p_cc = hw_.crankcase_pressure_pa;
  const int w = n_sub_ + 1;
  double t = 0;
  for (int i = 0; i < cylinders(); ++i)
    t += (cyl_[i]->p_sub[j] - p_cc) * tab_.lever[LocalStep(i) * w + j];
  return t;
}

double MultiCylinderEngine::CylinderGasTorque(int i, int j) const {
  return (cyl_[i]->p_sub[j] - hw_.crankcase_pressure_pa) *
         tab_.lever[LocalStep(i) * (n_sub_ + 1) + j];
}

dynamics::InertiaTorqueTerms<double> MultiCylinderEngine::Inertia(int j, double omega) const {
  const int w = n_sub_ + 1;
  double jt = 0, djt = 0;
  for (int i = 0; i < cylinders(); ++i) {
    jt += tab_.j[LocalStep(i) * w + j];
    djt += tab_.dj[LocalStep(i) * w + j];
  }
  return dynamics::InertiaTorque(dynamics::VariableInertia<double>{jt, djt}, omega);
}

bool MultiCylinderEngine::FinishStep() {
  if (++k_ < n_steps_) return false;
  k_ = 0;
  tot_in_.mass_end_kg = man_in_.m;
  tot_ex_.mass_end_kg = man_ex_.m;
  return true;
}

}  // namespace idisim::multicyl
