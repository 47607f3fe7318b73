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
    c.y = s[base + kBurned] * afr1_ * (1.0 / c.m);
    c.r = gas_.GasConstant(c.y);
    c.vol = vol;
    c.p = c.m * c.r * c.temp * (1.0 / vol);
    gas_.Energy(c.temp, c.y, &c.u, &c.cv, &c.du_dy);
    c.gamma = (c.cv + c.r) * (1.0 / c.cv);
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
    const ChamberProps<T> cp = idi ? Props(s, kPre, g.prechamber_volume_m3) : cm;
    const TransformCoefs tf_main = Coefs(cm);
    const TransformCoefs tf_pre = idi ? Coefs(cp) : tf_main;

    // raw is accumulated in place in *dy (in a local copy if dy aliases s).
    CycleState<T> local;
    CycleState<T>& raw = dy == &s ? local : *dy;
    raw.fill(T(0.0));
    // Explicit φ-dependence of the main-chamber pressure at fixed state: ∂p/∂φ = −p/V dV/dφ.
    const T inv_vm = 1.0 / vm;
    const T inv_vp = idi ? T(1.0 / cp.vol) : inv_vm;
    const T dp_main_dphi = -cm.p * inv_vm * dvm;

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
      const T rho = cm.m * inv_vm;
      const T hc = heat_transfer::AnnandCoefficient(cal.annand_main, rho, cm.temp, cbar, g.bore_m);
      auto surf = [&](const T& area, const T& tw) {
        const T tw2 = tw * tw, tg2 = cm.temp * cm.temp;
        return area * (hc * (tw - cm.temp) + cal.annand_main.c_w_m2k4 * (tw2 * tw2 - tg2 * tg2));
      };
      qw_main = surf(head, cal.wall_head_k) + surf(piston, cal.wall_piston_k) +
                surf(liner, cal.wall_liner_k);
      if (idi) {
        const T rho_p = cp.m * inv_vp;
        const T v_throat = throat.mdot * (1.0 / (rho_p * cal.throat_area_m2));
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

    // Rank-one terms: rate_k · u_k with a sparse u_k (ClearU/SetU). With a Jacobian each term is
    // built in place in it, and its chamber rows are transformed like those of raw once it is
    // complete; without one, in a scratch term.
    using Term = numerics::RankOneTerm<T, kStateSize>;
    Term scratch;
    auto new_term = [&]() -> Term& {
      if (!jac) {
        scratch.StartSparseU();
        return scratch;
      }
      Term& t = jac->Add();
      t.ClearU();
      return t;
    };
    // dp/dm = R T/V, dp/dT = m R/V for the Jacobian rows of a pressure.
    auto add_dp = [&](Term& term, int base, const ChamberProps<T>& c, const T& coef) {
      const T& inv_vol = base == kMain ? inv_vm : inv_vp;
      term.AddV(base + kMass, coef * c.r * c.temp * inv_vol);
      term.AddV(base + kTemp, coef * c.m * c.r * inv_vol);
    };

    if (idi) {
      const T q = throat.mdot * inv_w;
      // u per positive main → prechamber rate; the pools travel with the upstream composition.
      const int from = throat.a_upstream ? kMain : kPre;
      const ChamberProps<T>& up = throat.a_upstream ? cm : cp;
      const T inv_m = 1.0 / up.m;
      Term& t = new_term();
      for (int side = 0; side < 2; ++side) {
        const int base = side == 0 ? kMain : kPre;
        const double sgn = side == 0 ? -1.0 : 1.0;
        t.SetU(base + kMass, T(sgn));
        t.SetU(base + kTemp, sgn * up.h);
        t.SetU(base + kBurned, sgn * s[from + kBurned] * inv_m);
        t.SetU(base + kFuelIn, sgn * s[from + kFuelUnprep] * inv_m);
        t.SetU(base + kFuelUnprep, sgn * s[from + kFuelUnprep] * inv_m);
        t.SetU(base + kFuelPrep, sgn * s[from + kFuelPrep] * inv_m);
      }
      t.AddScaledU(q, &raw);
      if (jac) {
        add_dp(t, kMain, cm, throat.dmdot_dpa * inv_w);
        add_dp(t, kPre, cp, throat.dmdot_dpb * inv_w);
        t.rate_dphi = throat.dmdot_dpa * inv_w * dp_main_dphi;
        Transform(tf_main, kMain, &t.u);
        Transform(tf_pre, kPre, &t.u);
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
      const int acc_m = is_intake ? kMassIn : kMassEx;
      const int acc_h = is_intake ? kEnthIn : kEnthEx;
      const int acc_b = is_intake ? kBurnedIn : kBurnedEx;
      const double acc_sgn = is_intake ? 1.0 : -1.0;  // exhaust accumulators count outflow
      Term& t = new_term();
      if (f.a_upstream) {
        t.SetU(kMain + kMass, T(1.0));
        t.SetU(kMain + kTemp, T(h_r));
        t.SetU(kMain + kBurned, T(y_r / afr1_));
        t.SetU(acc_m, T(acc_sgn));
        t.SetU(acc_h, T(acc_sgn * h_r));
        t.SetU(acc_b, T(acc_sgn * y_r / afr1_));
      } else {
        const T inv_m = 1.0 / cm.m;
        t.SetU(kMain + kMass, T(1.0));
        t.SetU(kMain + kTemp, cm.h);
        t.SetU(kMain + kBurned, s[kMain + kBurned] * inv_m);
        t.SetU(kMain + kFuelIn, s[kMain + kFuelUnprep] * inv_m);
        t.SetU(kMain + kFuelUnprep, s[kMain + kFuelUnprep] * inv_m);
        t.SetU(kMain + kFuelPrep, s[kMain + kFuelPrep] * inv_m);
        t.SetU(acc_m, T(acc_sgn));
        t.SetU(acc_h, acc_sgn * cm.h);
        t.SetU(acc_b, acc_sgn * s[kMain + kBurned] * inv_m);
      }
      t.AddScaledU(q, &raw);
      if (jac) {
        add_dp(t, kMain, cm, f.dmdot_dpb * inv_w);
        t.rate_dphi = f.dmdot_dpb * inv_w * dp_main_dphi;
        Transform(tf_main, kMain, &t.u);
      }
      if (diag) (is_intake ? diag->mdot_intake : diag->mdot_exhaust) = acc_sgn * Value(f.mdot);
    };
    if (cond.gas_exchange) {
      valve_flow(p_.intake, true, cond.intake);
      valve_flow(p_.exhaust, false, cond.exhaust);
    }

    // Whitehouse–Way in each chamber.
    const double n_rpm = w * 30.0 / kPi;
    auto combustion = [&](int base, const ChamberProps<T>& c, const TransformCoefs& tf,
                          const combustion::WhitehouseWayParams<T>& ww, int acc, double* dp,
                          double* dr) {
      if (Value(s[base + kFuelIn]) <= 0) return;
      T po2 = c.p * gas_.O2MoleFraction(c.y);
      if (Value(po2) <= 0) po2 = T(0.0) * po2;
      T dprep;
      const T prep = combustion::PreparationRate(ww, k1_factor, s[base + kFuelIn],
                                                 s[base + kFuelUnprep], po2, &dprep);
      // Preparation moves fuel between two pools only: no chamber rows to transform.
      Term& tp = new_term();
      tp.SetU(base + kFuelUnprep, T(-1.0));
      tp.SetU(base + kFuelPrep, T(1.0));
      tp.AddScaledU(prep, &raw);
      if (jac) tp.AddV(base + kFuelUnprep, dprep);
      if (dp) *dp = Value(prep);
      if (Value(po2) <= 0) return;
      const T k = combustion::ReactionRateConstant(ww, po2, c.temp, n_rpm);
      const T rate = k * s[base + kFuelPrep];
      Term& tr = new_term();
      tr.SetU(base + kFuelPrep, T(-1.0));
      tr.SetU(base + kMass, T(1.0));
      tr.SetU(base + kBurned, T(1.0));
      tr.SetU(base + kTemp, cal.lhv_j_kg);
      tr.SetU(acc, cal.lhv_j_kg);
      tr.AddScaledU(rate, &raw);
      if (jac) {
        tr.AddV(base + kFuelPrep, k);
        // ∂R/∂T (thermal runaway) is left out on purpose: it is a growing mode, and putting a
        // positive eigenvalue into W = I − γhJ makes W near-singular when γhλ ≈ 1 (tried: the
        // full-load cycle then loses 30 % of its IMEP at the default step).
        Transform(tf, base, &tr.u);
      }
      if (dr) *dr = Value(rate);
    };
    combustion(kMain, cm, tf_main, cal.ww_main, kCombMain, diag ? &diag->prep_main : nullptr,
               diag ? &diag->react_main : nullptr);
    if (idi)
      combustion(kPre, cp, tf_pre, cal.ww_pre, kCombPre, diag ? &diag->prep_pre : nullptr,
                 diag ? &diag->react_pre : nullptr);

    // Transform raw (dm, dE, ...) to state derivatives (the Jacobian columns are done above).
    Transform(tf_main, kMain, &raw);
    if (idi)
      Transform(tf_pre, kPre, &raw);
    else
      for (int i = kPre; i < kPre + kChamberStride; ++i) raw[i] = T(0.0);
    if (&raw != dy) *dy = raw;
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
  /// Coefficients of the linear map (dm, dE, dm_b) → dT/dφ of one chamber:
  ///   m c_v dT = dE − u dm − m ∂u/∂Y dY,  m dY = (1 + AFR_st) dm_b − Y dm,
  /// so dT = e dE + m_coef dm + b dm_b (computed once per chamber and evaluation).
  struct TransformCoefs {
    T e, m_coef, b;
  };
  TransformCoefs Coefs(const ChamberProps<T>& c) const {
    TransformCoefs k;
    k.e = 1.0 / (c.m * c.cv);
    k.m_coef = (c.du_dy * c.y - c.u) * k.e;
    k.b = -afr1_ * c.du_dy * k.e;
    return k;
  }
  /// Replaces the dE row of a chamber by dT/dφ.
  static void Transform(const TransformCoefs& k, int base, CycleState<T>* r) {
    T& row = (*r)[base + kTemp];
    row = k.e * row + k.m_coef * (*r)[base + kMass] + k.b * (*r)[base + kBurned];
  }

  const EngineParams<T>& p_;
  const thermo::GasModel& gas_;
  double afr1_;
};

}  // namespace idisim::engine
