// Two-chamber (main + prechamber) single-zone cycle model: state, right-hand side, one cycle.
// SPDX-License-Identifier: MIT
//
// Per chamber c (main, prechamber), state per unit crank angle φ [rad]:
//   m   gas mass [kg]               dm/dφ   = Σ ṁ_in/ω − Σ ṁ_out/ω + R
//   T   temperature [K]             m c_v dT/dφ = dU/dφ − u dm/dφ − m ∂u/∂Y dY/dφ
//   m_b burned-fuel equivalent [kg] (products mass fraction Y = m_b (1 + AFR_st)/m)
//   M_i fuel delivered (net) [kg], M_u unprepared [kg], M_p prepared, unburnt [kg]
// with the first law for an open system (sensible energies, explicit LHV source):
//   dU/dφ = −p dV/dφ + Q̇_w/ω + Σ h_up ṁ/ω (signed) + LHV R
// Flows: intake and exhaust valves (main chamber, against reservoirs whose state is held over a
// step: the ambient of a single cylinder, or a manifold) and the throat
// (both directions); fuel pools and burned products travel with the throat flow in proportion
// to the upstream mass. Whitehouse–Way P, R in each chamber with its own p_O2, T (eqs. 2–3).
// Integrated with ROS2 (numerics/ros2.h) at a fixed step in crank angle; the stiff rates
// (throat, valves, reaction) form the low-rank W-matrix.
// @tparam T double or ceres::Jet.
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include "combustion/injection.h"
#include "combustion/whitehouse_way.h"
#include "core/scalar.h"
#include "engine/engine_params.h"
#include "gas_exchange/orifice.h"
#include "gas_exchange/valve.h"
#include "geometry/slider_crank.h"
#include "heat_transfer/annand.h"
#include "numerics/ros2.h"
#include "thermo/gas.h"

namespace idisim::engine {

/// Indices of the state vector.
enum : int {
  kMass = 0,
  kTemp = 1,
  kBurned = 2,
  kFuelIn = 3,
  kFuelUnprep = 4,
  kFuelPrep = 5,
  kChamberStride = 6,
  kMain = 0,
  kPre = 6,
  kWork = 12,          ///< ∫ p dV of the main chamber [J]
  kHeatMain = 13,      ///< ∫ Q̇_w dt, main (into gas) [J]
  kHeatPre = 14,       ///< prechamber [J]
  kCombMain = 15,      ///< ∫ LHV R dφ, main [J]
  kCombPre = 16,       ///< prechamber [J]
  kMassIn = 17,        ///< net mass through the intake valve into the cylinder [kg]
  kEnthIn = 18,        ///< net enthalpy through the intake valve into the cylinder [J]
  kMassEx = 19,        ///< net mass through the exhaust valve out of the cylinder [kg]
  kEnthEx = 20,        ///< net enthalpy out through the exhaust valve [J]
  kFuelInjected = 21,  ///< fuel injected [kg]
  kBurnedIn = 22,  ///< net burned-equivalent mass through the intake valve into the cylinder [kg]
  kBurnedEx = 23,  ///< net burned-equivalent mass out through the exhaust valve [kg]
  kStateSize = 24,
};

/// Maximum number of rank-one terms: intake, exhaust, throat, two preparations, two reactions.
constexpr int kMaxJacobianTerms = 7;

template <typename T>
using CycleState = std::array<T, kStateSize>;

/// State of the gas on the far side of a valve (an ambient reservoir or a manifold), held
/// constant over a step. r, gamma and h are derived from (p, T, Y) by CycleModel::Prepare.
struct ReservoirState {
  double p_pa = 1.013e5;
  double t_k = 298.0;
  double y = 0.0;                  ///< products mass fraction [-]
  double r = 0, gamma = 0, h = 0;  ///< R [J/(kg K)], c_p/c_v, sensible h [J/kg]
  bool prepared = false;
};

/// Conditions that are fixed over one cycle (the transient and the multi-cylinder engine change
/// ω and the reservoirs between steps).
struct CycleConditions {
  double omega_rad_s = 157.08;  ///< crank speed ω [rad/s]
  double fuel_kg = 0;           ///< M_tot this cycle [kg]
  double previous_fuel_kg = 0;  ///< M'_tot for the transient K1 correction [kg]
  ReservoirState intake;        ///< gas behind the intake valve
  ReservoirState exhaust;       ///< gas behind the exhaust valve
  combustion::InjectionEvent injection;
  bool gas_exchange = true;   ///< false: valves closed (closed-system tests)
  bool heat_transfer = true;  ///< false: adiabatic
};

/// Instantaneous diagnostics of one evaluation (double, for traces).
struct Diagnostics {
  double p_main = 0, p_pre = 0, t_main = 0, t_pre = 0, v_main = 0;
  double mdot_throat = 0;     ///< main → prechamber [kg/s]
  double mdot_intake = 0;     ///< into the cylinder [kg/s]
  double mdot_exhaust = 0;    ///< out of the cylinder [kg/s]
  double injection_rate = 0;  ///< [kg/rad]
  double prep_main = 0, prep_pre = 0, react_main = 0, react_pre = 0;  ///< [kg/rad]
  double hrr_main = 0, hrr_pre = 0;                                   ///< heat release [J/rad]
  double qw_main = 0, qw_pre = 0;  ///< wall heat into gas [J/rad]
  double lift_intake = 0, lift_exhaust = 0;
};

/// Thermodynamic properties of one chamber at one instant.
template <typename T>
struct ChamberProps {
  T m, temp, y, r, p, u, cv, du_dy, gamma, h, vol;
};

/// The cycle model: right-hand side and one-cycle integration.
template <typename T>
class CycleModel {
 public:
  CycleModel(const EngineParams<T>& p, const thermo::GasModel& gas) : p_(p), gas_(gas) {
    afr1_ = 1.0 + gas_.StoichiometricAfr();
  }

  const EngineParams<T>& params() const { return p_; }
  const thermo::GasModel& gas() const { return gas_; }

  /// Fills the derived properties (R, γ, h) of a reservoir from its p, T, Y.
  void Prepare(ReservoirState* r) const {
    double u, cv, duy;
    r->r = gas_.GasConstant(r->y);
    gas_.Energy(r->t_k, r->y, &u, &cv, &duy);
    r->gamma = (cv + r->r) / cv;
    r->h = u + r->r * r->t_k;
    r->prepared = true;
  }
  /// Both reservoirs of a set of conditions.
  void Prepare(CycleConditions* c) const {
    Prepare(&c->intake);
    Prepare(&c->exhaust);
  }

  /// Properties of a chamber from the state.
  ChamberProps<T> Props(const CycleState<T>& s, int base, const T& vol) const {
    ChamberProps<T> c;
    c.m = s[base + kMass];
    c.temp = s[base + kTemp];
    c.y = s[base + kBurned] * afr1_ / c.m;
    c.r = gas_.GasConstant(c.y);
    c.vol = vol;
    c.p = c.m * c.r * c.temp / vol;
    gas_.Energy(c.temp, c.y, &c.u, &c.cv, &c.du_dy);
    c.gamma = (c.cv + c.r) / c.cv;
    c.h = c.u + c.r * c.temp;
    return c;
  }

  /// Right-hand side dy/dφ; optional low-rank Jacobian and diagnostics.
  void Rhs(double phi, const CycleState<T>& s, const CycleConditions& cond, const T& k1_factor,
           CycleState<T>* dy, numerics::LowRankJacobian<T, kStateSize, kMaxJacobianTerms>* jac,
           Diagnostics* diag) const {
    using std::abs;
    using std::sqrt;
    const auto& cal = p_.cal;
    const auto& g = cal.geometry;
    const double w = cond.omega_rad_s;
    const double inv_w = 1.0 / w;
    const bool idi = p_.HasPrechamber();

    const geometry::KinematicState<T> kin = geometry::Kinematics(g, phi);
    const T& vm = kin.volume;
    const T& dvm = kin.volume_rate;
    const ChamberProps<T> cm = Props(s, kMain, vm);
    ChamberProps<T> cp = cm;
    if (idi) cp = Props(s, kPre, g.prechamber_volume_m3);

    CycleState<T> raw;
    raw.fill(T(0.0));
    // Explicit φ-dependence of the main-chamber pressure at fixed state: ∂p/∂φ = −p/V dV/dφ.
    const T dp_main_dphi = -cm.p / vm * dvm;

    // Compression/expansion work and work accumulator.
    raw[kMain + kTemp] -= cm.p * dvm;  // kTemp row holds dE until Transform
    raw[kWork] += cm.p * dvm;

    // Heat transfer (Annand), main chamber: mean piston speed, bore.
    const T cbar = geometry::MeanPistonSpeed(g, w);
    T qw_main = T(0.0), qw_pre = T(0.0);
    // Throat flow first (its velocity drives the prechamber heat transfer).
    gas_exchange::OrificeFlow<T> throat{T(0.0), T(0.0), T(0.0), true};
    if (idi) {
      gas_exchange::PortState<T> a{cm.p, cm.temp, cm.r, cm.gamma};
      gas_exchange::PortState<T> b{cp.p, cp.temp, cp.r, cp.gamma};
      throat = gas_exchange::RestrictionFlow(a, b, cal.throat_cd_in * cal.throat_area_m2,
                                             cal.throat_cd_out * cal.throat_area_m2,
                                             p_.numerics.flow_band);
    }
    if (cond.heat_transfer) {
      const T head = g.PistonArea(), piston = g.PistonArea(), liner = kin.liner_area;
      const T rho = cm.m / vm;
      const T hc = heat_transfer::AnnandCoefficient(cal.annand_main, rho, cm.temp, cbar, g.bore_m);
      auto surf = [&](const T& area, const T& tw) {
        const T tw2 = tw * tw, tg2 = cm.temp * cm.temp;
        return area * (hc * (tw - cm.temp) + cal.annand_main.c_w_m2k4 * (tw2 * tw2 - tg2 * tg2));
      };
      qw_main = surf(head, cal.wall_head_k) + surf(piston, cal.wall_piston_k) +
                surf(liner, cal.wall_liner_k);
      if (idi) {
        const T rho_p = cp.m / cp.vol;
        const T v_throat = throat.mdot / (rho_p * cal.throat_area_m2);
        const T vel =
            sqrt(cal.swirl_velocity_ratio * cal.swirl_velocity_ratio * v_throat * v_throat +
                 cbar * cbar);
        const T hp = heat_transfer::AnnandCoefficient(cal.annand_pre, rho_p, cp.temp, vel,
                                                      cal.prechamber_ht_length_m);
        const T tw = cal.wall_prechamber_k;
        const T tw2 = tw * tw, tg2 = cp.temp * cp.temp;
        qw_pre = cal.prechamber_ht_area_m2 *
                 (hp * (tw - cp.temp) + cal.annand_pre.c_w_m2k4 * (tw2 * tw2 - tg2 * tg2));
      }
    }
    raw[kMain + kTemp] += qw_main * inv_w;
    raw[kHeatMain] += qw_main * inv_w;
    if (idi) {
      raw[kPre + kTemp] += qw_pre * inv_w;
      raw[kHeatPre] += qw_pre * inv_w;
    }

    // Injection (into the prechamber for IDI, the main chamber for DI).
    const int inj_base = idi ? kPre : kMain;
    double inj = 0;
    if (cond.fuel_kg > 0) inj = cond.fuel_kg * combustion::InjectionRateShape(cond.injection, phi);
    raw[inj_base + kFuelIn] += inj;
    raw[inj_base + kFuelUnprep] += inj;
    raw[kFuelInjected] += inj;

    // Rank-one terms: rate_k · raw_k.
    CycleState<T> unit;
    auto add_term = [&](const T& rate, const CycleState<T>& r) {
      for (int i = 0; i < kStateSize; ++i) raw[i] += rate * r[i];
    };
    // dp/dm = R T/V, dp/dT = m R/V for the Jacobian rows of a pressure.
    auto add_dp = [&](numerics::RankOneTerm<T, kStateSize>& term, int base,
                      const ChamberProps<T>& c, const T& coef) {
      term.AddV(base + kMass, coef * c.r * c.temp / c.vol);
      term.AddV(base + kTemp, coef * c.m * c.r / c.vol);
    };

    // Flow between two chambers / reservoirs; q > 0 from "from" to "to". Fills unit contributions.
    auto chamber_flow_unit = [&](int from, int to, const ChamberProps<T>& up, CycleState<T>* r) {
      r->fill(T(0.0));
      const T inv_m = 1.0 / up.m;
      for (int side = 0; side < 2; ++side) {
        const int base = side == 0 ? from : to;
        const double sgn = side == 0 ? -1.0 : 1.0;
        (*r)[base + kMass] += sgn;
        (*r)[base + kTemp] += sgn * up.h;
        (*r)[base + kBurned] += sgn * s[from + kBurned] * inv_m;
        (*r)[base + kFuelIn] += sgn * s[from + kFuelUnprep] * inv_m;
        (*r)[base + kFuelUnprep] += sgn * s[from + kFuelUnprep] * inv_m;
        (*r)[base + kFuelPrep] += sgn * s[from + kFuelPrep] * inv_m;
      }
    };

    if (idi) {
      const T q = throat.mdot * inv_w;
      if (throat.a_upstream)
        chamber_flow_unit(kMain, kPre, cm, &unit);
      else {
        chamber_flow_unit(kPre, kMain, cp, &unit);
        for (auto& x : unit) x = -x;  // unit is per positive main→pre rate
      }
      add_term(q, unit);
      if (jac) {
        auto& t = jac->Add();
        t.u = unit;
        add_dp(t, kMain, cm, throat.dmdot_dpa * inv_w);
        add_dp(t, kPre, cp, throat.dmdot_dpb * inv_w);
        t.rate_dphi = throat.dmdot_dpa * inv_w * dp_main_dphi;
      }
      if (diag) diag->mdot_throat = Value(throat.mdot);
    }

    // Valves (main chamber). Reservoir side: accumulators only.
    auto valve_flow = [&](const gas_exchange::Valve& v, bool is_intake,
                          const ReservoirState& res_in) {
      double a_fwd, a_bwd;
      if (!gas_exchange::EffectiveAreas(v, phi, &a_fwd, &a_bwd)) return;
      // Reservoir properties are fixed data (double) over the step.
      ReservoirState rs = res_in;
      if (!rs.prepared) Prepare(&rs);
      const double y_r = rs.y, h_r = rs.h;
      gas_exchange::PortState<T> res{T(rs.p_pa), T(rs.t_k), T(rs.r), T(rs.gamma)};
      gas_exchange::PortState<T> cyl{cm.p, cm.temp, cm.r, cm.gamma};
      // ṁ > 0 into the cylinder (reservoir upstream: forward coefficient).
      const auto f =
          gas_exchange::RestrictionFlow(res, cyl, T(a_fwd), T(a_bwd), p_.numerics.flow_band);
      const T q = f.mdot * inv_w;
      unit.fill(T(0.0));
      const int acc_m = is_intake ? kMassIn : kMassEx;
      const int acc_h = is_intake ? kEnthIn : kEnthEx;
      const int acc_b = is_intake ? kBurnedIn : kBurnedEx;
      const double acc_sgn = is_intake ? 1.0 : -1.0;  // exhaust accumulators count outflow
      if (f.a_upstream) {
        unit[kMain + kMass] = T(1.0);
        unit[kMain + kTemp] = T(h_r);
        unit[kMain + kBurned] = T(y_r / afr1_);
        unit[acc_m] = T(acc_sgn);
        unit[acc_h] = T(acc_sgn * h_r);
        unit[acc_b] = T(acc_sgn * y_r / afr1_);
      } else {
        const T inv_m = 1.0 / cm.m;
        unit[kMain + kMass] = T(1.0);
        unit[kMain + kTemp] = cm.h;
        unit[kMain + kBurned] = s[kMain + kBurned] * inv_m;
        unit[kMain + kFuelIn] = s[kMain + kFuelUnprep] * inv_m;
        unit[kMain + kFuelUnprep] = s[kMain + kFuelUnprep] * inv_m;
        unit[kMain + kFuelPrep] = s[kMain + kFuelPrep] * inv_m;
        unit[acc_m] = T(acc_sgn);
        unit[acc_h] = acc_sgn * cm.h;
        unit[acc_b] = acc_sgn * s[kMain + kBurned] * inv_m;
      }
      add_term(q, unit);
      if (jac) {
        auto& t = jac->Add();
        t.u = unit;
        add_dp(t, kMain, cm, f.dmdot_dpb * inv_w);
        t.rate_dphi = f.dmdot_dpb * inv_w * dp_main_dphi;
      }
      if (diag) (is_intake ? diag->mdot_intake : diag->mdot_exhaust) = acc_sgn * Value(f.mdot);
    };
    if (cond.gas_exchange) {
      valve_flow(p_.intake, true, cond.intake);
      valve_flow(p_.exhaust, false, cond.exhaust);
    }

    // Whitehouse–Way in each chamber.
    const double n_rpm = w * 30.0 / kPi;
    auto combustion = [&](int base, const ChamberProps<T>& c,
                          const combustion::WhitehouseWayParams<T>& ww, int acc, double* dp,
                          double* dr) {
      if (Value(s[base + kFuelIn]) <= 0) return;
      T po2 = c.p * gas_.O2MoleFraction(c.y);
      if (Value(po2) <= 0) po2 = T(0.0) * po2;
      T dprep;
      const T prep = combustion::PreparationRate(ww, k1_factor, s[base + kFuelIn],
                                                 s[base + kFuelUnprep], po2, &dprep);
      unit.fill(T(0.0));
      unit[base + kFuelUnprep] = T(-1.0);
      unit[base + kFuelPrep] = T(1.0);
      add_term(prep, unit);
      if (jac) {
        auto& t = jac->Add();
        t.u = unit;
        t.AddV(base + kFuelUnprep, dprep);
      }
      if (dp) *dp = Value(prep);
      if (Value(po2) <= 0) return;
      const T k = combustion::ReactionRateConstant(ww, po2, c.temp, n_rpm);
      const T rate = k * s[base + kFuelPrep];
      unit.fill(T(0.0));
      unit[base + kFuelPrep] = T(-1.0);
      unit[base + kMass] = T(1.0);
      unit[base + kBurned] = T(1.0);
      unit[base + kTemp] = cal.lhv_j_kg;
      unit[acc] = cal.lhv_j_kg;
      add_term(rate, unit);
      if (jac) {
        auto& t = jac->Add();
        t.u = unit;
        t.AddV(base + kFuelPrep, k);
        // ∂R/∂T (thermal runaway) is left out on purpose: it is a growing mode, and putting a
        // positive eigenvalue into W = I − γhJ makes W near-singular when γhλ ≈ 1 (tried: the
        // full-load cycle then loses 30 % of its IMEP at the default step).
      }
      if (dr) *dr = Value(rate);
    };
    combustion(kMain, cm, cal.ww_main, kCombMain, diag ? &diag->prep_main : nullptr,
               diag ? &diag->react_main : nullptr);
    if (idi)
      combustion(kPre, cp, cal.ww_pre, kCombPre, diag ? &diag->prep_pre : nullptr,
                 diag ? &diag->react_pre : nullptr);

    // Transform raw (dm, dE, ...) to state derivatives, and the Jacobian columns likewise.
    Transform(cm, kMain, &raw);
    if (idi)
      Transform(cp, kPre, &raw);
    else
      for (int i = kPre; i < kPre + kChamberStride; ++i) raw[i] = T(0.0);
    *dy = raw;
    if (jac) {
      for (int k = 0; k < jac->count; ++k) {
        Transform(cm, kMain, &jac->terms[k].u);
        if (idi)
          Transform(cp, kPre, &jac->terms[k].u);
        else
          for (int i = kPre; i < kPre + kChamberStride; ++i) jac->terms[k].u[i] = T(0.0);
      }
    }
    if (diag) {
      diag->p_main = Value(cm.p);
      diag->p_pre = idi ? Value(cp.p) : Value(cm.p);
      diag->t_main = Value(cm.temp);
      diag->t_pre = idi ? Value(cp.temp) : Value(cm.temp);
      diag->v_main = Value(vm);
      diag->injection_rate = inj;
      diag->hrr_main = diag->react_main * Value(cal.lhv_j_kg);
      diag->hrr_pre = diag->react_pre * Value(cal.lhv_j_kg);
      diag->qw_main = Value(qw_main) * inv_w;
      diag->qw_pre = Value(qw_pre) * inv_w;
      diag->lift_intake = gas_exchange::ValveLift(p_.intake, phi);
      diag->lift_exhaust = gas_exchange::ValveLift(p_.exhaust, phi);
    }
  }

  /// Stored energy Σ m u_s of both chambers [J] (energy-closure checks).
  T StoredEnergy(double phi, const CycleState<T>& s) const {
    const T vm = geometry::MainVolume(p_.cal.geometry, phi);
    T e = Props(s, kMain, vm).m * Props(s, kMain, vm).u;
    if (p_.HasPrechamber()) {
      const auto c = Props(s, kPre, p_.cal.geometry.prechamber_volume_m3);
      e += c.m * c.u;
    }
    return e;
  }

  double AfrPlusOne() const { return afr1_; }

 private:
  void Transform(const ChamberProps<T>& c, int base, CycleState<T>* r) const {
    const T dm = (*r)[base + kMass];
    const T de = (*r)[base + kTemp];
    const T dmb = (*r)[base + kBurned];
    const T dyv = afr1_ * (dmb * c.m - s_burned(c) * dm) / (c.m * c.m);
    (*r)[base + kTemp] = (de - c.u * dm - c.m * c.du_dy * dyv) / (c.m * c.cv);
  }
  T s_burned(const ChamberProps<T>& c) const { return c.y * c.m / afr1_; }

  const EngineParams<T>& p_;
  const thermo::GasModel& gas_;
  double afr1_;
};

}  // namespace idisim::engine
