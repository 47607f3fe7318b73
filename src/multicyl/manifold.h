// Intake and exhaust manifolds as filling-and-emptying control volumes (double).
// SPDX-License-Identifier: MIT
//
// State: gas mass m, sensible internal energy U = m u_s(T, Y) and burned-equivalent mass m_b
// (products fraction Y = m_b (1 + AFR_st)/m). The cylinders exchange mass, enthalpy and burned
// mass with a manifold through their valves; the manifold exchanges them with the ambient through
// one restriction (air cleaner, tail pipe) and loses heat to its wall. Balances per step:
//   Δm = Σ Δm_valves + Δm_ambient,  ΔU = Σ ΔH_valves + ΔH_ambient + Q_wall,  Δm_b likewise,
// so the manifold's mass and energy are conserved to round-off: what a cylinder's accumulators
// report leaving (or entering) through a valve enters (or leaves) the manifold exactly.
// The valve exchange is sequential (each cylinder sees the manifold left by the previous one);
// the ambient restriction is linearly implicit over the step, so the small, stiff manifold–ambient
// time constant does not limit the step. T follows from U by Newton's method on u_s(T, Y).
#pragma once

#include <algorithm>
#include <cmath>

#include "engine/cycle.h"
#include "gas_exchange/orifice.h"
#include "multicyl/config.h"
#include "thermo/gas.h"

namespace idisim::multicyl {

struct ManifoldState {
  double m = 0;   ///< gas mass [kg]
  double u = 0;   ///< sensible internal energy U [J]
  double mb = 0;  ///< burned-equivalent mass [kg]
  double t = 0;   ///< temperature [K] (derived from U; kept as the Newton start)
};

/// A manifold at (p, T, Y) filling volume V.
inline ManifoldState MakeManifold(const thermo::GasModel& gas, double volume_m3, double p_pa,
                                  double t_k, double y) {
  ManifoldState s;
  s.m = p_pa * volume_m3 / (gas.GasConstant(y) * t_k);
  double u, cv, duy;
  gas.Energy(t_k, y, &u, &cv, &duy);
  s.u = s.m * u;
  s.mb = y * s.m / (1.0 + gas.StoichiometricAfr());
  s.t = t_k;
  return s;
}

inline double ProductsFraction(const thermo::GasModel& gas, const ManifoldState& s) {
  return std::clamp(s.mb * (1.0 + gas.StoichiometricAfr()) / s.m, 0.0, 1.0);
}

/// Solves u_s(T, Y) = U/m for T by Newton's method from the stored T (u_s is monotone in T).
/// Per step T moves by a fraction of a kelvin, so one iteration usually meets the tolerance:
/// Newton's error after a correction dT is O(dT² c_v'/c_v) ≈ 1e-4 dT² [K].
inline void UpdateTemperature(const thermo::GasModel& gas, ManifoldState* s) {
  const double y = ProductsFraction(gas, *s);
  const double target = s->u / s->m;
  double t = s->t > 0 ? s->t : 300.0;
  for (int it = 0; it < 20; ++it) {
    double u, cv, duy;
    gas.Energy(t, y, &u, &cv, &duy);
    const double dt = (target - u) / cv;
    t += dt;
    if (std::fabs(dt) < 1e-2) break;
  }
  s->t = t;
}

/// The reservoir a valve sees: p, T, Y of the manifold, with R, γ, h prepared.
inline engine::ReservoirState ReservoirOf(const engine::CycleModel<double>& model,
                                          const ManifoldState& s, double volume_m3) {
  engine::ReservoirState r;
  r.y = ProductsFraction(model.gas(), s);
  r.t_k = s.t;
  r.p_pa = s.m * model.gas().GasConstant(r.y) * s.t / volume_m3;
  model.Prepare(&r);
  return r;
}

/// Adds what flowed from the manifold into a cylinder (dm, dh, dmb > 0 into the cylinder) and
/// updates T.
inline void ExchangeWithCylinder(const thermo::GasModel& gas, double dm_into_cylinder,
                                 double dh_into_cylinder, double dmb_into_cylinder,
                                 ManifoldState* s) {
  s->m -= dm_into_cylinder;
  s->u -= dh_into_cylinder;
  s->mb -= dmb_into_cylinder;
  UpdateTemperature(gas, s);
}

/// Flow through the restriction between the manifold and the ambient `amb` over dt [s], linearly
/// implicit in the manifold pressure, and the wall heat over dt (implicit in T). Returns the mass
/// that entered the manifold from the ambient [kg] (negative: left to the ambient).
inline double ExchangeWithAmbient(const engine::CycleModel<double>& model, const ManifoldParams& mp,
                                  const engine::ReservoirState& amb, double dt, double flow_band,
                                  ManifoldState* s) {
  const thermo::GasModel& gas = model.gas();
  const engine::ReservoirState in = ReservoirOf(model, *s, mp.volume_m3);
  gas_exchange::PortState<double> a{amb.p_pa, amb.t_k, amb.r, amb.gamma};
  gas_exchange::PortState<double> b{in.p_pa, in.t_k, in.r, in.gamma};
  const double cda = mp.CdA();
  const auto f = gas_exchange::RestrictionFlow(a, b, cda, cda, flow_band);
  // dp/dm of the manifold for gas entering at its own temperature, adiabatic: γ R T / V.
  const double dp_dm = in.gamma * in.r * in.t_k / mp.volume_m3;
  const double dm = dt * f.mdot / (1.0 + dt * (-f.dmdot_dpb) * dp_dm);
  const double h_up = f.a_upstream ? amb.h : in.h;
  const double y_up = f.a_upstream ? amb.y : in.y;
  s->m += dm;
  s->u += dm * h_up;
  s->mb += dm * y_up / (1.0 + gas.StoichiometricAfr());
  // Wall heat, implicit in T with c_v of the start of the step: Q = dt hA (T_w − T_new).
  if (mp.heat_transfer_w_k > 0) {
    const double cv = in.r / (in.gamma - 1.0);
    s->u += dt * mp.heat_transfer_w_k * (mp.wall_k - in.t_k) /
            (1.0 + dt * mp.heat_transfer_w_k / (s->m * cv));
  }
  UpdateTemperature(gas, s);
  return dm;
}

}  // namespace idisim::multicyl
