// The production physics, term by term: every rate the cycle's right-hand side computes, at the
// states a real cycle passes through, against an independent statement of its equation
// (tests/support/reference_physics.h), and the first law that assembles them. Each TEST_CASE names
// the term it guards, so that a deliberate fault (scripts/mutation_check.sh) points at it.
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "core/units.h"
#include "engine/cycle.h"
#include "engine/integrate.h"
#include "engine/steady.h"
#include "gas_exchange/valve.h"
#include "multicyl/multi_transient.h"
#include "support/cycle_nodes.h"
#include "support/e6_params.h"
#include "support/reference_physics.h"
#include "transient/transient.h"

namespace {

using idisim::kPi;
using idisim::engine::EngineModel;
using idisim::test::CycleNode;
using idisim::test::RecordedCycle;
namespace ref = idisim::test::ref;
namespace eng = idisim::engine;

/// The state of one chamber at a node, from the state vector alone.
struct Chamber {
  double m, t, y, r, p, v, rho, u, cv, duy, h, gamma;
};

Chamber ChamberAt(const RecordedCycle& rc, const CycleNode& n, bool pre) {
  const auto& g = rc.p.cylinder.geometry;
  const int base = pre ? eng::kPre : eng::kMain;
  Chamber c;
  c.m = n.s[base + eng::kMass];
  c.t = n.s[base + eng::kTemp];
  c.y = n.s[base + eng::kBurned] * (1.0 + rc.gas->StoichiometricAfr()) / c.m;
  c.r = rc.gas->GasConstant(c.y);
  c.v = pre ? g.prechamber_volume_m3
            : ref::MainVolume(g.bore_m, g.stroke_m, g.con_rod_m, g.compression_ratio,
                              g.prechamber_volume_m3, n.phi);
  c.p = c.m * c.r * c.t / c.v;
  c.rho = c.m / c.v;
  rc.gas->Energy(c.t, c.y, &c.u, &c.cv, &c.duy);
  c.h = c.u + c.r * c.t;
  c.gamma = (c.cv + c.r) / c.cv;
  return c;
}

/// Models of the tests: the E-6 fixture at full load, at low load, motored; the DI variant.
EngineModel E6(double fuel_mg) {
  auto p = idisim::test::E6Params();
  p.config.operating.fuel_kg = fuel_mg * 1e-6;
  return p;
}

EngineModel Di(double fuel_mg) {
  auto p = idisim::test::AsDi(E6(fuel_mg));
  idisim::test::MainWw(p) = {0.05, 1.5e6, 7500, 0.4, 0.4};
  p.config.injection.static_timing_rad = -20.0 * idisim::units::kRadPerDeg;
  return p;
}

/// The delay law's constants of the tests (both chambers; the main chamber prepares faster).
idisim::combustion::WhitehouseWayDelayParams<double> DelayLaw(double k1) {
  return {{k1, 3e5, 8000, 0.4, 0.4}, {0.44e-3, 1.19, 4650.0, 0.6, 0.1}, 600.0};
}

/// The E-6 with the delay law in both chambers and a burning jet that mixes β of its fuel.
EngineModel WithDelayLaw(EngineModel p, double jet_mixing) {
  p.cylinder.prechamber->combustion = DelayLaw(0.01);
  p.cylinder.main.combustion = DelayLaw(0.05);
  p.cylinder.prechamber->jet_mixing = jet_mixing;
  return p;
}

double MeanPistonSpeed(const RecordedCycle& rc) {
  return rc.p.cylinder.geometry.stroke_m * rc.omega / kPi;
}

/// Worst relative difference over the nodes where |reference| exceeds `floor_frac` of its
/// largest value; counts the nodes compared.
struct Agreement {
  double worst = 0;
  int compared = 0;
  double at_phi_deg = 0;
  void Add(double model, double reference, double scale, double phi) {
    const double d = std::fabs(model - reference) / scale;
    ++compared;
    if (d > worst) {
      worst = d;
      at_phi_deg = phi * idisim::units::kDegPerRad;
    }
  }
};

/// A rate of each chamber, as the cycle computed it (`model(node, pre)`), against its reference
/// (`reference(node, pre, chamber, p_O2 [bar])`) at every node: worst difference below 1e-9 of
/// the peak, and a non-zero peak.
template <typename Model, typename Reference>
void CheckChamberRate(const char* label, const RecordedCycle& rc, Model model,
                      Reference reference) {
  for (int ch = 0; ch < (rc.p.HasPrechamber() ? 2 : 1); ++ch) {
    const bool pre = ch == 1;
    double peak = 0;
    std::vector<double> want;
    for (const auto& n : rc.nodes) {
      const Chamber c = ChamberAt(rc, n, pre);
      want.push_back(reference(n, pre, c, c.p * rc.gas->O2MoleFraction(c.y) / 1e5));
      peak = std::max(peak, std::fabs(want.back()));
    }
    Agreement a;
    for (size_t i = 0; i < rc.nodes.size(); ++i)
      a.Add(model(rc.nodes[i], pre), want[i], peak, rc.nodes[i].phi);
    INFO(label << (pre ? ", prechamber" : ", main chamber") << ": peak " << peak
               << " kg/rad, worst " << a.worst << " at " << a.at_phi_deg << " deg");
    CHECK(peak > 0);
    CHECK(a.worst < 1e-9);
  }
}

}  // namespace

TEST_CASE("wall heat (Annand, main chamber): the cycle's rate is eq. (6) at every state",
          "[physics][term][heat_transfer]") {
  for (const auto& [label, p] : {std::pair{"E-6 full load", E6(30)},
                                 std::pair{"E-6 motored", E6(0)}, std::pair{"DI 20 mg", Di(20)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const auto& c = rc->p.cylinder;
    const auto& g = c.geometry;
    const double cbar = MeanPistonSpeed(*rc);
    const double ap = kPi * g.bore_m * g.bore_m / 4.0;
    double peak = 0;
    std::vector<double> qref;
    for (const auto& n : rc->nodes) {
      const Chamber cm = ChamberAt(*rc, n, false);
      const double liner = ref::LinerArea(g.bore_m, g.stroke_m, g.con_rod_m, g.compression_ratio,
                                          g.prechamber_volume_m3, n.phi);
      const auto& an = idisim::test::MainAnnand(rc->p);
      auto surface = [&](double area, double tw) {
        return area * ref::AnnandFlux(an.a, an.b, an.c_w_m2k4, cm.rho, cm.t, cbar, g.bore_m, tw);
      };
      const double q = surface(ap, c.main.wall_head_k) + surface(ap, c.main.wall_piston_k) +
                       surface(liner, c.main.wall_liner_k);
      qref.push_back(q);
      peak = std::max(peak, std::fabs(q));
    }
    Agreement a;
    for (size_t i = 0; i < rc->nodes.size(); ++i)
      a.Add(rc->nodes[i].d.qw_main * rc->omega, qref[i], peak, rc->nodes[i].phi);
    INFO(label << ": worst |Q_model - Q_eq6| / max|Q| = " << a.worst << " at " << a.at_phi_deg
               << " deg; peak " << peak << " W");
    CHECK(a.compared > 500);
    CHECK(a.worst < 1e-9);
  }
}

TEST_CASE(
    "wall heat (Annand, prechamber): the cycle's rate is eq. (6) with the throat-driven "
    "velocity",
    "[physics][term][heat_transfer]") {
  const auto rc = idisim::test::RecordSteadyCycle(E6(30));
  const auto& c = rc->p.cylinder;
  const double cbar = MeanPistonSpeed(*rc);
  double peak = 0;
  std::vector<double> qref;
  for (const auto& n : rc->nodes) {
    const Chamber cp = ChamberAt(*rc, n, true);
    // Velocity scale: √((s v_t)² + c̄²), v_t = ṁ_throat/(ρ_pc A_t) (docs/models: prechamber).
    const double vt = n.d.mdot_throat / (cp.rho * c.prechamber->throat_area_m2);
    const double u = std::sqrt(std::pow(c.prechamber->swirl_velocity_ratio * vt, 2) + cbar * cbar);
    const auto& an = idisim::test::PreAnnand(rc->p);
    const double q =
        c.prechamber->ht_area_m2 * ref::AnnandFlux(an.a, an.b, an.c_w_m2k4, cp.rho, cp.t, u,
                                                   c.prechamber->ht_length_m, c.prechamber->wall_k);
    qref.push_back(q);
    peak = std::max(peak, std::fabs(q));
  }
  Agreement a;
  for (size_t i = 0; i < rc->nodes.size(); ++i)
    a.Add(rc->nodes[i].d.qw_pre * rc->omega, qref[i], peak, rc->nodes[i].phi);
  INFO("worst |Q_model - Q_eq6| / max|Q| = " << a.worst << " at " << a.at_phi_deg << " deg");
  CHECK(a.worst < 1e-9);
}

TEST_CASE("wall heat: the closed motored cycle's total heat loss is the time integral of eq. (6)",
          "[physics][term][heat_transfer]") {
  // The heat the cycle integrates (the kHeat accumulators, also the energy equation's source)
  // against a trapezoidal quadrature in time of eq. (6) along the computed states.
  const auto rc = idisim::test::RecordClosedCycle(E6(0), 1.0e5, 330.0);
  const auto& c = rc->p.cylinder;
  const auto& g = c.geometry;
  const double cbar = MeanPistonSpeed(*rc);
  const double ap = kPi * g.bore_m * g.bore_m / 4.0;
  auto flux_main = [&](const CycleNode& n) {
    const Chamber cm = ChamberAt(*rc, n, false);
    const auto& an = idisim::test::MainAnnand(rc->p);
    const double liner = ref::LinerArea(g.bore_m, g.stroke_m, g.con_rod_m, g.compression_ratio,
                                        g.prechamber_volume_m3, n.phi);
    auto s = [&](double area, double tw) {
      return area * ref::AnnandFlux(an.a, an.b, an.c_w_m2k4, cm.rho, cm.t, cbar, g.bore_m, tw);
    };
    return s(ap, c.main.wall_head_k) + s(ap, c.main.wall_piston_k) + s(liner, c.main.wall_liner_k);
  };
  double q = 0;
  for (size_t i = 1; i < rc->nodes.size(); ++i) {
    const double dt = (rc->nodes[i].phi - rc->nodes[i - 1].phi) / rc->omega;
    q += 0.5 * dt * (flux_main(rc->nodes[i - 1]) + flux_main(rc->nodes[i]));
  }
  const double model = rc->end()[eng::kHeatMain];
  INFO("main chamber: model " << model << " J, quadrature of eq. (6) " << q << " J");
  CHECK(q < -1.0);  // a motored cycle loses heat near TDC, more than it gains in the intake stroke
  CHECK(model == Approx(q).epsilon(2e-3));
}

TEST_CASE(
    "throat flow: main <-> prechamber is the compressible orifice law with C_d,in and "
    "C_d,out",
    "[physics][term][throat]") {
  const auto rc = idisim::test::RecordSteadyCycle(E6(30));
  const auto& c = rc->p.cylinder;
  const double band = rc->p.config.numerics.flow_band;
  Agreement in, out;
  int beyond_band = 0;
  double peak = 0;
  for (const auto& n : rc->nodes) peak = std::max(peak, std::fabs(n.d.mdot_throat));
  for (const auto& n : rc->nodes) {
    const Chamber cm = ChamberAt(*rc, n, false), cp = ChamberAt(*rc, n, true);
    const bool into = cm.p >= cp.p;
    const Chamber& up = into ? cm : cp;
    const Chamber& dn = into ? cp : cm;
    const double cd = into ? c.prechamber->throat_cd_in : c.prechamber->throat_cd_out;
    const double m =
        ref::NozzleFlow(cd * c.prechamber->throat_area_m2, up.p, up.t, up.r, up.gamma, dn.p, band);
    (into ? in : out).Add(n.d.mdot_throat, into ? m : -m, peak, n.phi);
    if (1.0 - dn.p / up.p > band) ++beyond_band;
  }
  // Most of the throat flow runs inside the low-Δp band (|Δp| < 2 % of p): the regularized law
  // is the throat law of this engine, so it is checked everywhere.
  INFO(beyond_band << " nodes beyond the low-dp band");
  INFO("main -> prechamber: " << in.compared << " nodes, worst " << in.worst << " at "
                              << in.at_phi_deg << " deg; prechamber -> main: " << out.compared
                              << " nodes, worst " << out.worst << " at " << out.at_phi_deg);
  CHECK(in.compared > 20);
  CHECK(out.compared > 20);
  CHECK(in.worst < 1e-9);
  CHECK(out.worst < 1e-9);
}

TEST_CASE(
    "valve flows: intake and exhaust mass flows are the orifice law with the lift-dependent "
    "area",
    "[physics][term][valve]") {
  for (const auto& [label, p] :
       {std::pair{"E-6 full load", E6(30)}, std::pair{"DI 20 mg", Di(20)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const double band = rc->p.config.numerics.flow_band;
    Agreement in_fwd, in_bwd, ex_fwd, ex_bwd;
    double peak_in = 0, peak_ex = 0;
    for (const auto& n : rc->nodes) {
      peak_in = std::max(peak_in, std::fabs(n.d.mdot_intake));
      peak_ex = std::max(peak_ex, std::fabs(n.d.mdot_exhaust));
    }
    for (const auto& n : rc->nodes) {
      const Chamber cm = ChamberAt(*rc, n, false);
      // intake: reservoir → cylinder with the forward (inflow) coefficient, back-flow backward;
      // exhaust: cylinder → reservoir with the backward (outflow) coefficient.
      for (int valve = 0; valve < 2; ++valve) {
        const bool intake = valve == 0;
        const auto& v = intake ? rc->p.config.intake : rc->p.config.exhaust;
        const auto& res = intake ? rc->cond.intake : rc->cond.exhaust;
        double a_fwd, a_bwd;
        const double model = intake ? n.d.mdot_intake : n.d.mdot_exhaust;  // in / out [kg/s]
        if (!idisim::gas_exchange::EffectiveAreas(v, n.phi, &a_fwd, &a_bwd)) {
          CHECK(model == 0.0);
          continue;
        }
        double u_, cv_, duy_;
        rc->gas->Energy(res.t_k, res.y, &u_, &cv_, &duy_);
        const double r_res = rc->gas->GasConstant(res.y);
        const double g_res = (cv_ + r_res) / cv_;
        const bool res_up = res.p_pa >= cm.p;
        const double into_cyl =
            res_up ? ref::NozzleFlow(a_fwd, res.p_pa, res.t_k, r_res, g_res, cm.p, band)
                   : -ref::NozzleFlow(a_bwd, cm.p, cm.t, cm.r, cm.gamma, res.p_pa, band);
        const double expected = intake ? into_cyl : -into_cyl;
        Agreement& a = intake ? (res_up ? in_fwd : in_bwd) : (res_up ? ex_bwd : ex_fwd);
        a.Add(model, expected, intake ? peak_in : peak_ex, n.phi);
      }
    }
    INFO(label << ": intake in " << in_fwd.compared << " worst " << in_fwd.worst << ", intake back "
               << in_bwd.compared << " worst " << in_bwd.worst << "; exhaust out "
               << ex_fwd.compared << " worst " << ex_fwd.worst << ", exhaust back "
               << ex_bwd.compared << " worst " << ex_bwd.worst);
    CHECK(in_fwd.compared > 50);
    CHECK(ex_fwd.compared > 50);
    CHECK(in_fwd.worst < 1e-9);
    CHECK(in_bwd.worst < 1e-9);
    CHECK(ex_fwd.worst < 1e-9);
    CHECK(ex_bwd.worst < 1e-9);
  }
}

TEST_CASE("injection: the cycle's injection rate is the gamma law (1) and delivers M_tot",
          "[physics][term][injection]") {
  for (const auto& [label, p] : {std::pair{"E-6 full load", E6(30)}, std::pair{"E-6 8 mg", E6(8)},
                                 std::pair{"DI 20 mg", Di(20)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const auto& inj = rc->p.config.injection;
    // Dynamic start φ_s = static + ω·delay; duration ∝ (M/M_full)^e; φ_d = duration/q99(n).
    double phi_s = inj.static_timing_rad + rc->omega * inj.delay_s;
    while (phi_s < rc->nodes.front().phi) phi_s += 4 * kPi;
    const double duration = inj.duration_full_load_rad *
                            std::pow(rc->fuel / inj.full_load_fuel_kg, inj.duration_exponent);
    // q99 of Γ(n): solved here by bisection on the series of P(n, t).
    auto gamma_p = [&](double n, double t) {
      double sum = 1.0 / n, term = 1.0 / n;
      for (int k = 1; k < 400; ++k) {
        term *= t / (n + k);
        sum += term;
      }
      return sum * std::exp(-t + n * std::log(t) - std::lgamma(n));
    };
    double lo = 0, hi = 60;
    for (int i = 0; i < 100; ++i) {
      const double mid = 0.5 * (lo + hi);
      (gamma_p(inj.shape_n, mid) < 0.99 ? lo : hi) = mid;
    }
    const double phi_d = duration / (0.5 * (lo + hi));
    double peak = 0;
    for (const auto& n : rc->nodes)
      peak = std::max(peak, rc->fuel * ref::InjectionShape(n.phi, phi_s, phi_d, inj.shape_n));
    Agreement a;
    for (const auto& n : rc->nodes)
      a.Add(n.d.injection_rate, rc->fuel * ref::InjectionShape(n.phi, phi_s, phi_d, inj.shape_n),
            peak, n.phi);
    const double delivered = rc->end()[eng::kFuelInjected];
    INFO(label << ": worst rate difference " << a.worst << " of the peak at " << a.at_phi_deg
               << " deg; delivered " << delivered << " kg of " << rc->fuel);
    CHECK(a.worst < 1e-9);
    CHECK(delivered == Approx(rc->fuel).epsilon(1e-4));
  }
}

TEST_CASE(
    "fuel preparation (Whitehouse-Way eq. 2): each chamber's rate is K1 M_i^(1-x) M_u^x "
    "p_O2^y",
    "[physics][term][combustion]") {
  for (const auto& [label, p] : {std::pair{"E-6 full load", E6(30)}, std::pair{"E-6 8 mg", E6(8)},
                                 std::pair{"DI 20 mg", Di(20)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    CheckChamberRate(
        label, *rc, [](const CycleNode& n, bool pre) { return pre ? n.d.prep_pre : n.d.prep_main; },
        [&](const CycleNode& n, bool pre, const Chamber& /*gas*/, double po2_bar) {
          const auto& ww = pre ? idisim::test::PreWw(rc->p) : idisim::test::MainWw(rc->p);
          const int base = pre ? eng::kPre : eng::kMain;
          return ref::Preparation(ww.k1_per_deg, n.mem.k1_factor, n.s[base + eng::kFuelIn],
                                  n.s[base + eng::kFuelUnprep], po2_bar, ww.x, ww.y);
        });
  }
}

TEST_CASE(
    "reaction (Whitehouse-Way eq. 3): each chamber's rate is K2 p_O2/(N sqrt T) "
    "exp(-act/T) M_p",
    "[physics][term][combustion]") {
  for (const auto& [label, p] : {std::pair{"E-6 full load", E6(30)}, std::pair{"E-6 8 mg", E6(8)},
                                 std::pair{"DI 20 mg", Di(20)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const double n_rpm = rc->omega * 30.0 / kPi;
    CheckChamberRate(
        label, *rc,
        [](const CycleNode& n, bool pre) { return pre ? n.d.react_pre : n.d.react_main; },
        [&](const CycleNode& n, bool pre, const Chamber& c, double po2_bar) {
          const auto& ww = pre ? idisim::test::PreWw(rc->p) : idisim::test::MainWw(rc->p);
          const int base = pre ? eng::kPre : eng::kMain;
          // A chamber without fuel has no combustion term at all.
          if (!(n.s[base + eng::kFuelIn] > 0)) return 0.0;
          return ref::Reaction(ww.k2_per_deg, ww.act_k, po2_bar, n_rpm, c.t,
                               n.s[base + eng::kFuelPrep]);
        });
  }
}

TEST_CASE(
    "reaction (whitehouse_way_flame): each chamber's rate is eq. 3 at T_r = T + g(xi) dT_f "
    "x_O2/x_O2,air, limited by the burn time",
    "[physics][term][combustion]") {
  // The cycle with the flame law in both chambers, against eq. (3) written out at the reaction
  // temperature that this test computes from the state alone: ξ from the heat-release
  // accumulators and the fuel injected, x_O2 from the burned-gas fraction.
  auto p = E6(30);
  idisim::combustion::WhitehouseWayFlameParams<double> pre{
      {0.012, 3e7, 12000, 0.4, 0.4}, 1800.0, 0.02, 1e-4};
  auto main = pre;
  main.ww.k1_per_deg = 0.06;
  p.cylinder.prechamber->combustion = pre;
  p.cylinder.main.combustion = main;
  const auto rc = idisim::test::RecordSteadyCycle(p);
  const double n_rpm = rc->omega * 30.0 / kPi;
  const double lhv = rc->p.cylinder.lhv_j_kg;
  const double x_air = rc->gas->O2MoleFraction(0.0);
  double peak_gate = 0;
  CheckChamberRate(
      "E-6 full load, flame law", *rc,
      [](const CycleNode& n, bool pre_ch) { return pre_ch ? n.d.react_pre : n.d.react_main; },
      [&](const CycleNode& n, bool pre_ch, const Chamber& c, double po2_bar) {
        const auto& w = pre_ch ? pre : main;
        const int base = pre_ch ? eng::kPre : eng::kMain;
        // No fuel or no oxygen (a rich prechamber's products): no reaction.
        if (!(n.s[base + eng::kFuelIn] > 0) || !(po2_bar > 0)) return 0.0;
        const double injected = n.s[eng::kFuelInjected];
        const double xi =
            injected > 0 ? (n.s[eng::kCombMain] + n.s[eng::kCombPre]) / (lhv * injected) : 0.0;
        const double gate = xi * xi / (xi * xi + 0.02 * 0.02);
        peak_gate = std::max(peak_gate, gate);
        const double tr = c.t + gate * 1800.0 * rc->gas->O2MoleFraction(c.y) / x_air;
        const double m_p = n.s[base + eng::kFuelPrep];
        const double k = ref::Reaction(w.ww.k2_per_deg, w.ww.act_k, po2_bar, n_rpm, tr, 1.0);
        return k / (1.0 + k * rc->omega * 1e-4) * m_p;
      });
  CHECK(peak_gate > 0.99);  // the flame was established in this cycle
}

TEST_CASE(
    "ignition (whitehouse_way_delay): each chamber's Livengood-Wu rate is Wolfer's delay at the "
    "wall-heated spray temperature, and the state is its integral",
    "[physics][term][combustion][ignition]") {
  const auto rc = idisim::test::RecordSteadyCycle(WithDelayLaw(E6(30), 0.7));
  const double f0 = 1e-3, delta = 10.0;
  for (int ch = 0; ch < 2; ++ch) {
    const bool pre = ch == 1;
    const int base = pre ? eng::kPre : eng::kMain;
    const int row = pre ? eng::kIgnitionPre : eng::kIgnitionMain;
    const auto w = DelayLaw(pre ? 0.01 : 0.05);
    const double t_wall =
        pre ? rc->p.cylinder.prechamber->wall_k : rc->p.cylinder.main.wall_piston_k;
    Agreement rate, integral;
    double peak = 0, integrated = 0, last_i = 0;
    std::vector<double> want;
    for (const auto& n : rc->nodes) {
      const Chamber c = ChamberAt(*rc, n, pre);
      double r = 0;
      if (n.s[base + eng::kFuelIn] > 0 || n.s[base + eng::kFuelPrep] > 0) {
        // τ = A (p/atm)^−n exp(E/T_s), T_s = T + w δ ln(1 + e^{(T_w − T)/δ}); weight F/(F + F_0).
        const double ts =
            c.t + w.delay.wall_heating * delta * std::log1p(std::exp((t_wall - c.t) / delta));
        const double tau = w.delay.a_s * std::pow(c.p / 101325.0, -w.delay.p_exponent) *
                           std::exp(w.delay.temperature_k / ts);
        const double f = n.s[eng::kFuelInjected] / rc->fuel;
        r = f / (f + f0) / (rc->omega * tau);
      }
      want.push_back(r);
      peak = std::max(peak, r);
    }
    for (size_t i = 0; i < rc->nodes.size(); ++i) {
      const auto& n = rc->nodes[i];
      rate.Add(n.dy[row], want[i], peak, n.phi);
      // The state against the trapezoidal integral of the reference rate (second order in h).
      if (i > 0) integrated += 0.5 * (want[i] + want[i - 1]) * (n.phi - rc->nodes[i - 1].phi);
      // Up to ignition (I ≤ 1; after it the burn heats the chamber within a step and the
      // trapezoid, not the integrator, is the coarse one), in units of the delay. The main
      // chamber's integral starts when the first fuel comes through the throat, between nodes,
      // where a trapezoid of node values cannot follow it: only the prechamber's is compared.
      if (pre && n.s[row] <= 1.0) integral.Add(n.s[row], integrated, 1.0, n.phi);
      last_i = n.s[row];
    }
    INFO((pre ? "prechamber" : "main chamber")
         << ": peak rate " << peak << " /rad, worst " << rate.worst << "; integral worst "
         << integral.worst << " at " << integral.at_phi_deg << " deg, final I " << last_i);
    CHECK(peak > 0);
    CHECK(rate.worst < 1e-9);
    if (!pre) continue;
    CHECK(integral.compared > 10);
    CHECK(integral.worst < 1e-2);  // 0.5 % of the delay on the 0.4° grid
  }
  // The prechamber ignites in this cycle (its integral passes 1).
  CHECK(rc->end()[eng::kIgnitionPre] > 1.0);
}

TEST_CASE(
    "reaction (whitehouse_way_delay): each chamber's rate is G k3(T + G dT_f x_O2/x_O2,air) M_p, "
    "G lit by either chamber's Livengood-Wu integral",
    "[physics][term][combustion]") {
  const auto rc = idisim::test::RecordSteadyCycle(WithDelayLaw(E6(30), 0.7));
  const double n_rpm = rc->omega * 30.0 / kPi;
  const double x_air = rc->gas->O2MoleFraction(0.0);
  double peak_lit = 0;
  CheckChamberRate(
      "E-6 full load, delay law", *rc,
      [](const CycleNode& n, bool pre) { return pre ? n.d.react_pre : n.d.react_main; },
      [&](const CycleNode& n, bool pre, const Chamber& c, double po2_bar) {
        const auto w = DelayLaw(pre ? 0.01 : 0.05);
        const int base = pre ? eng::kPre : eng::kMain;
        if (!(n.s[base + eng::kFuelIn] > 0 || n.s[base + eng::kFuelPrep] > 0) || !(po2_bar > 0))
          return 0.0;
        auto gate = [](double i) {
          const double g0 = 0.5 * (1.0 + std::tanh(-1.0 / 0.1));
          return (0.5 * (1.0 + std::tanh((i - 1.0) / 0.1)) - g0) / (1.0 - g0);
        };
        const double lit =
            1.0 - (1.0 - gate(n.s[eng::kIgnitionMain])) * (1.0 - gate(n.s[eng::kIgnitionPre]));
        peak_lit = std::max(peak_lit, lit);
        const double tr = c.t + lit * w.flame_dt_k * rc->gas->O2MoleFraction(c.y) / x_air;
        return lit * ref::Reaction(w.ww.k2_per_deg, w.ww.act_k, po2_bar, n_rpm, tr,
                                   n.s[base + eng::kFuelPrep]);
      });
  CHECK(peak_lit > 0.99);
}

TEST_CASE(
    "fuel preparation: the K1 factor is (SMD_0/SMD)^2 with the gas density at the dynamic "
    "start of injection (eq. 4)",
    "[physics][term][combustion]") {
  for (const auto& [label, p] : {std::pair{"E-6 full load", E6(30)}, std::pair{"E-6 8 mg", E6(8)},
                                 std::pair{"DI 20 mg", Di(20)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const auto& inj = rc->p.config.injection;
    double phi_s = inj.static_timing_rad + rc->omega * inj.delay_s;
    while (phi_s < rc->nodes.front().phi) phi_s += 4 * kPi;
    // Injection-chamber density at φ_s, linear between the nodes around it.
    const bool idi = rc->p.HasPrechamber();
    double rho = 0;
    for (size_t i = 1; i < rc->nodes.size(); ++i) {
      const auto &a = rc->nodes[i - 1], &b = rc->nodes[i];
      if (a.phi <= phi_s && phi_s < b.phi) {
        const double ra = ChamberAt(*rc, a, idi).rho, rb = ChamberAt(*rc, b, idi).rho;
        rho = ra + (rb - ra) * (phi_s - a.phi) / (b.phi - a.phi);
      }
    }
    REQUIRE(rho > 0);
    const double v_mm3 = rc->fuel / inj.fuel_density_kg_m3 * 1e9;
    const double smd = ref::Smd(inj.smd_coefficient, inj.delta_p_mpa, rho, v_mm3);
    const double want = std::pow(inj.smd_reference_um / smd, 2);
    INFO(label << ": rho_g(SOI) " << rho << " kg/m3, SMD " << smd << " um, K1 factor "
               << rc->nodes.back().mem.k1_factor << " (eq. 4: " << want << ")");
    CHECK(rc->nodes.back().mem.k1_factor == Approx(want).epsilon(1e-9));
  }
}

namespace {

/// The right-hand side reassembled from the term rates (each checked against its own equation)
/// and the gas properties: dm = Σṁ/ω + R; dE = −p dV + Q̇/ω + Σ h_up ṁ/ω + LHV R;
/// m c_v dT = dE − u dm − m ∂u/∂Y dY with m dY = (1 + AFR) dm_b − Y dm. The crevice and blow-by
/// flows (zero without them) leave a chamber with its enthalpy and come back with the enthalpy
/// at the crevice temperature, both with the chamber's burned-equivalent share.
void CheckFirstLaw(const char* label, const EngineModel& p) {
  struct Sum {  // a balance and the sum of the magnitudes of its contributions (its scale)
    double v = 0, a = 0;
    void operator+=(double x) {
      v += x;
      a += std::fabs(x);
    }
    void operator-=(double x) { *this += -x; }
  };
  {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const bool idi = rc->p.HasPrechamber();
    const double w = rc->omega, afr1 = 1.0 + rc->gas->StoichiometricAfr();
    const double lhv = rc->p.cylinder.lhv_j_kg;
    const auto& g = rc->p.cylinder.geometry;
    auto res_props = [&](const idisim::engine::ReservoirState& r, double* h, double* yb) {
      double u, cv, duy;
      rc->gas->Energy(r.t_k, r.y, &u, &cv, &duy);
      *h = u + rc->gas->GasConstant(r.y) * r.t_k;
      *yb = r.y / afr1;  // burned-equivalent per kg of gas
    };
    double h_in, yb_in, h_ex, yb_ex;
    res_props(rc->cond.intake, &h_in, &yb_in);
    res_props(rc->cond.exhaust, &h_ex, &yb_ex);
    // Scales of the accumulator rows: their largest magnitude over the cycle.
    double s_work = 0, s_heat = 0, s_flow = 0, s_comb = 0, s_inj = 0, s_crev = 0, s_bb = 0;
    for (const auto& n : rc->nodes) {
      s_work = std::max(s_work, std::fabs(n.dy[eng::kWork]));
      s_heat = std::max({s_heat, std::fabs(n.d.qw_main), std::fabs(n.d.qw_pre)});
      s_flow = std::max({s_flow, std::fabs(n.d.mdot_intake / w), std::fabs(n.d.mdot_exhaust / w)});
      s_comb = std::max({s_comb, lhv * n.d.react_main, lhv * n.d.react_pre});
      s_inj = std::max(s_inj, n.d.injection_rate);
      s_crev = std::max(
          {s_crev, std::fabs(n.d.mdot_crevice_main / w), std::fabs(n.d.mdot_crevice_pre / w)});
      s_bb = std::max(s_bb, std::fabs(n.d.mdot_blow_by / w));
    }
    Agreement temp[2], mass[2], burned[2], pools[2], acc;
    for (const auto& n : rc->nodes) {
      const Chamber cm = ChamberAt(*rc, n, false);
      const Chamber cp = idi ? ChamberAt(*rc, n, true) : cm;
      const auto& d = n.d;
      // Per chamber: net mass, energy and burned-equivalent inflow per rad, and the pools' inflow.
      Sum dm[2], de[2], dmb[2], dpool[2][3];  // pools: M_i, M_u, M_p
      const int bases[2] = {eng::kMain, eng::kPre};
      auto concentration = [&](int ch, int k) { return n.s[bases[ch] + k] / (ch ? cp.m : cm.m); };
      // valves: intake (into the cylinder > 0), exhaust (out of the cylinder > 0)
      const double qi = d.mdot_intake / w, qe = d.mdot_exhaust / w;
      dm[0] += qi;
      dm[0] -= qe;
      de[0] += (qi > 0 ? h_in : cm.h) * qi;
      de[0] -= (qe > 0 ? cm.h : h_ex) * qe;
      dmb[0] += (qi > 0 ? yb_in : concentration(0, eng::kBurned)) * qi;
      dmb[0] -= (qe > 0 ? concentration(0, eng::kBurned) : yb_ex) * qe;
      for (int k = 0; k < 3; ++k) {
        // Fuel pools leave with the cylinder gas; M_i travels with the unprepared fuel's share.
        const int pool = k == 2 ? eng::kFuelPrep : eng::kFuelUnprep;
        if (qi < 0) dpool[0][k] += concentration(0, pool) * qi;
        if (qe > 0) dpool[0][k] -= concentration(0, pool) * qe;
      }
      if (idi) {  // throat, main → prechamber > 0
        const double qt = d.mdot_throat / w;
        const int up = qt > 0 ? 0 : 1;
        const Chamber& cu = up == 0 ? cm : cp;
        dm[0] -= qt;
        dm[1] += qt;
        de[0] -= cu.h * qt;
        de[1] += cu.h * qt;
        dmb[0] -= concentration(up, eng::kBurned) * qt;
        dmb[1] += concentration(up, eng::kBurned) * qt;
        for (int k = 0; k < 3; ++k) {
          const int pool = k == 2 ? eng::kFuelPrep : eng::kFuelUnprep;
          dpool[0][k] -= concentration(up, pool) * qt;
          dpool[1][k] += concentration(up, pool) * qt;
        }
        // The burning jet (out of the prechamber): the share β of its unprepared fuel arrives
        // in the main chamber prepared.
        if (up == 1) {
          const double mixed =
              rc->p.cylinder.prechamber->jet_mixing * concentration(1, eng::kFuelUnprep) * qt;
          dpool[0][0] += mixed;
          dpool[0][1] += mixed;
          dpool[0][2] -= mixed;
        }
      }
      // crevices (into the crevice > 0) and blow-by (out of the main chamber > 0)
      const double t_cr[2] = {
          0.5 * (rc->p.cylinder.main.wall_piston_k + rc->p.cylinder.main.wall_liner_k),
          idi ? rc->p.cylinder.prechamber->wall_k : 0.0};
      auto h_wall = [&](int ch) {
        const Chamber& c = ch ? cp : cm;
        double u, cv, duy;
        rc->gas->Energy(t_cr[ch], c.y, &u, &cv, &duy);
        return u + c.r * t_cr[ch];
      };
      const double qc[2] = {d.mdot_crevice_main / w, d.mdot_crevice_pre / w};
      for (int ch = 0; ch < (idi ? 2 : 1); ++ch) {
        if (qc[ch] == 0) continue;
        dm[ch] -= qc[ch];
        de[ch] -= (qc[ch] > 0 ? (ch ? cp : cm).h : h_wall(ch)) * qc[ch];
        dmb[ch] -= concentration(ch, eng::kBurned) * qc[ch];
      }
      const double qb = d.mdot_blow_by / w;
      if (qb != 0) {
        dm[0] -= qb;
        de[0] -= (qb > 0 ? cm.h : h_wall(0)) * qb;
        dmb[0] -= concentration(0, eng::kBurned) * qb;
      }
      // injection into the prechamber (IDI) or the main chamber (DI)
      const int inj = idi ? 1 : 0;
      dpool[inj][0] += d.injection_rate;
      dpool[inj][1] += d.injection_rate;
      // preparation, reaction, wall heat, piston work
      const double prep[2] = {d.prep_main, d.prep_pre}, react[2] = {d.react_main, d.react_pre};
      const double qw[2] = {d.qw_main, d.qw_pre};
      const double dv = ref::MainVolumeRate(g.bore_m, g.stroke_m, g.con_rod_m, n.phi);
      de[0] -= cm.p * dv;
      for (int ch = 0; ch < (idi ? 2 : 1); ++ch) {
        dpool[ch][1] -= prep[ch];
        dpool[ch][2] += prep[ch];
        dpool[ch][2] -= react[ch];
        dm[ch] += react[ch];
        dmb[ch] += react[ch];
        de[ch] += qw[ch];
        de[ch] += lhv * react[ch];
      }
      for (int ch = 0; ch < (idi ? 2 : 1); ++ch) {
        const Chamber& c = ch ? cp : cm;
        const int b = bases[ch];
        const double mdy = afr1 * dmb[ch].v - c.y * dm[ch].v;  // m dY
        const double dt = (de[ch].v - c.u * dm[ch].v - c.duy * mdy) / (c.m * c.cv);
        const double t_scale = (de[ch].a + std::fabs(c.u) * dm[ch].a +
                                std::fabs(c.duy) * (afr1 * dmb[ch].a + dm[ch].a)) /
                                   (c.m * c.cv) +
                               1e-12;
        temp[ch].Add(n.dy[b + eng::kTemp], dt, t_scale, n.phi);
        mass[ch].Add(n.dy[b + eng::kMass], dm[ch].v, dm[ch].a + 1e-30, n.phi);
        burned[ch].Add(n.dy[b + eng::kBurned], dmb[ch].v, dmb[ch].a + 1e-30, n.phi);
        for (int k = 0; k < 3; ++k)
          pools[ch].Add(n.dy[b + eng::kFuelIn + k], dpool[ch][k].v, dpool[ch][k].a + 1e-30, n.phi);
      }
      // accumulators
      acc.Add(n.dy[eng::kWork], cm.p * dv, s_work, n.phi);
      acc.Add(n.dy[eng::kHeatMain], d.qw_main, s_heat, n.phi);
      acc.Add(n.dy[eng::kMassIn], qi, s_flow, n.phi);
      acc.Add(n.dy[eng::kMassEx], qe, s_flow, n.phi);
      if (s_comb > 0) acc.Add(n.dy[eng::kCombMain], lhv * d.react_main, s_comb, n.phi);
      if (s_inj > 0) acc.Add(n.dy[eng::kFuelInjected], d.injection_rate, s_inj, n.phi);
      if (idi) {
        acc.Add(n.dy[eng::kHeatPre], d.qw_pre, s_heat, n.phi);
        if (s_comb > 0) acc.Add(n.dy[eng::kCombPre], lhv * d.react_pre, s_comb, n.phi);
      }
      // crevice and blow-by accumulators: exactly zero without the terms
      if (s_crev > 0) {
        acc.Add(n.dy[eng::kCreviceMain], qc[0], s_crev, n.phi);
        acc.Add(n.dy[eng::kCrevicePre], qc[1], s_crev, n.phi);
        double hc = 0;
        for (int ch = 0; ch < (idi ? 2 : 1); ++ch)
          if (qc[ch] != 0) hc += (qc[ch] > 0 ? (ch ? cp : cm).h : h_wall(ch)) * qc[ch];
        acc.Add(n.dy[eng::kCreviceEnth], hc, s_crev * std::fabs(cm.h), n.phi);
      } else {
        CHECK(n.dy[eng::kCreviceMain] == 0.0);
        CHECK(n.dy[eng::kCrevicePre] == 0.0);
        CHECK(n.dy[eng::kCreviceEnth] == 0.0);
      }
      if (s_bb > 0) {
        acc.Add(n.dy[eng::kBlowByMass], qb, s_bb, n.phi);
        acc.Add(n.dy[eng::kBlowByEnth], (qb > 0 ? cm.h : h_wall(0)) * qb, s_bb * std::fabs(cm.h),
                n.phi);
      } else {
        CHECK(n.dy[eng::kBlowByMass] == 0.0);
        CHECK(n.dy[eng::kBlowByEnth] == 0.0);
      }
    }
    for (int ch = 0; ch < (idi ? 2 : 1); ++ch) {
      INFO(label << (ch ? ", prechamber" : ", main chamber") << ": worst relative difference dT "
                 << temp[ch].worst << " at " << temp[ch].at_phi_deg << " deg, dm " << mass[ch].worst
                 << ", dm_b " << burned[ch].worst << ", fuel pools " << pools[ch].worst << " at "
                 << pools[ch].at_phi_deg);
      CHECK(temp[ch].worst < 1e-9);
      CHECK(mass[ch].worst < 1e-9);
      CHECK(burned[ch].worst < 1e-9);
      CHECK(pools[ch].worst < 1e-9);
    }
    INFO(label << ": accumulators (work, heat, combustion, valve masses, injected) worst "
               << acc.worst << " at " << acc.at_phi_deg << " deg");
    CHECK(acc.worst < 1e-9);
  }
}
}  // namespace

TEST_CASE("first law: each chamber's dm/dphi, dT/dphi and pools are the balance of its terms",
          "[physics][term][first_law]") {
  for (const auto& [label, p] :
       {std::pair{"E-6 full load", E6(30)}, std::pair{"E-6 motored", E6(0)},
        std::pair{"DI 20 mg", Di(20)},
        std::pair{"E-6 full load, delay law and burning jet", WithDelayLaw(E6(30), 0.7)}})
    CheckFirstLaw(label, p);
}

TEST_CASE("gas state: pressure is m R(Y) T / V with the slider-crank volume (A1)",
          "[physics][term][geometry]") {
  const auto rc = idisim::test::RecordSteadyCycle(E6(30));
  Agreement pm, pp, vm;
  for (const auto& n : rc->nodes) {
    const Chamber cm = ChamberAt(*rc, n, false), cp = ChamberAt(*rc, n, true);
    pm.Add(n.d.p_main, cm.p, cm.p, n.phi);
    pp.Add(n.d.p_pre, cp.p, cp.p, n.phi);
    vm.Add(n.d.v_main, cm.v, cm.v, n.phi);
  }
  INFO("worst relative difference: p_main " << pm.worst << ", p_pre " << pp.worst << ", V "
                                            << vm.worst);
  CHECK(pm.worst < 1e-12);
  CHECK(pp.worst < 1e-12);
  CHECK(vm.worst < 1e-12);
}

TEST_CASE("work: the cycle's indicated work is the quadrature of p dV", "[physics][term][work]") {
  const auto rc = idisim::test::RecordSteadyCycle(E6(30));
  double w = 0;
  for (size_t i = 1; i < rc->nodes.size(); ++i) {
    const auto &a = rc->nodes[i - 1], &b = rc->nodes[i];
    w += 0.5 * (a.d.p_main + b.d.p_main) * (b.d.v_main - a.d.v_main);
  }
  const auto& g = rc->p.cylinder.geometry;
  const double vs = kPi * g.bore_m * g.bore_m / 4.0 * g.stroke_m;
  INFO("IMEP: model " << rc->end()[eng::kWork] / vs / 1e5 << " bar, trapezoid " << w / vs / 1e5
                      << " bar");
  CHECK(rc->end()[eng::kWork] == Approx(w).epsilon(2e-3));
  CHECK(w / vs > 5e5);
}

TEST_CASE("heat release: the closed fired cycle releases LHV times the fuel burned",
          "[physics][term][combustion]") {
  // Valves shut: the fuel burned is what was injected minus what is left unprepared or prepared
  // in both chambers; the heat the cycle integrates must be LHV times it.
  for (const auto& [label, p] : {std::pair{"E-6 20 mg", E6(20)}, std::pair{"DI 20 mg", Di(20)}}) {
    const auto rc = idisim::test::RecordClosedCycle(p, 1.0e5, 330.0);
    const auto& y = rc->end();
    const double left =
        y[eng::kMain + eng::kFuelUnprep] + y[eng::kMain + eng::kFuelPrep] +
        (rc->p.HasPrechamber() ? y[eng::kPre + eng::kFuelUnprep] + y[eng::kPre + eng::kFuelPrep]
                               : 0.0);
    const double burned = y[eng::kFuelInjected] - left;
    const double q = y[eng::kCombMain] + y[eng::kCombPre];
    const double m_gas =
        y[eng::kMain + eng::kMass] + (rc->p.HasPrechamber() ? y[eng::kPre + eng::kMass] : 0.0);
    const double m_gas0 = rc->start()[eng::kMain + eng::kMass] +
                          (rc->p.HasPrechamber() ? rc->start()[eng::kPre + eng::kMass] : 0.0);
    INFO(label << ": burned " << burned << " kg of " << rc->fuel << ", heat " << q << " J = LHV x "
               << q / rc->p.cylinder.lhv_j_kg << " kg; gas mass gained " << m_gas - m_gas0);
    CHECK(burned > 0.5 * rc->fuel);
    CHECK(q == Approx(rc->p.cylinder.lhv_j_kg * burned).epsilon(1e-9));
    // The burned fuel joins the gas (fuel vapour is not a species before it burns).
    CHECK(m_gas - m_gas0 == Approx(burned).epsilon(1e-7));
  }
}

TEST_CASE("friction (Millington-Hartless eq. 7, transient eq. 8): the fmep of every run",
          "[physics][term][friction]") {
  auto p = E6(30);
  const auto& f = idisim::test::Mh(p);
  const double c0_bar = f.cr_coefficient_pa / 1e5;
  const double c1_bar_rpm = f.speed_coefficient_pa_s * (2 * kPi / 60.0) / 1e5;
  SECTION("steady runs") {
    for (const double rpm : {1500.0, 2200.0}) {
      for (const double cr : {21.29, 18.0}) {
        auto q = p;
        q.config.operating.speed_rad_s = rpm * kPi / 30.0;
        q.cylinder.geometry.compression_ratio = cr;
        idisim::engine::SteadyOptions so;
        so.record_trace = false;
        const auto r = idisim::engine::RunSteady(q, so);
        INFO(rpm << " rpm, CR " << cr << ": fmep " << r.summary.fmep_pa / 1e5 << " bar");
        CHECK(r.summary.fmep_pa / 1e5 ==
              Approx(ref::FmepBar(c0_bar, c1_bar_rpm, cr, rpm)).epsilon(1e-12));
        CHECK(r.summary.bmep_pa ==
              Approx(r.summary.imep_net_pa - r.summary.fmep_pa).epsilon(1e-12));
      }
    }
    CHECK(ref::FmepBar(c0_bar, c1_bar_rpm, 21.29, 1500.0) == Approx(3.3347).epsilon(1e-4));
  }
  SECTION("single-cylinder transient with c_fr = 0.8") {
    idisim::transient::Scenario sc;
    sc.speed_rad_s = 1500.0 * kPi / 30.0;
    sc.max_time_s = 0.6;
    const double c_fr = 0.8;  // the model's /friction/c_fr
    idisim::engine::EngineModel with_c_fr = p;
    with_c_fr.cylinder.friction.c_fr = c_fr;
    idisim::transient::TransientOptions opt;
    opt.progress = false;
    const auto r = idisim::transient::RunTransient(with_c_fr, idisim::test::E6Hardware(), sc, opt);
    REQUIRE(r.cycles.size() > 5);
    std::vector<idisim::transient::CycleRecord> all = r.settle_cycles;
    all.insert(all.end(), r.cycles.begin(), r.cycles.end());
    const double eps_max = r.full_load_torque_nm / sc.inertia_kg_m2;
    CHECK(all.front().fmep_pa / 1e5 ==
          Approx(ref::FmepBar(c0_bar, c1_bar_rpm, 21.29, 1500.0)).epsilon(1e-12));
    double worst = 0;
    bool moved = false;
    for (size_t i = 1; i < all.size(); ++i) {
      const double rpm = all[i - 1].speed_rad_s * 30.0 / kPi;
      const double want = ref::FmepBar(c0_bar, c1_bar_rpm, 21.29, rpm) *
                          (1.0 + c_fr * std::fabs(all[i - 1].mean_accel_rad_s2 / eps_max));
      worst = std::max(worst, std::fabs(all[i].fmep_pa / 1e5 - want) / want);
      moved = moved || std::fabs(all[i - 1].mean_accel_rad_s2) > 1.0;
    }
    INFO("worst relative difference of the cycle fmep from eq. (7)-(8): " << worst);
    CHECK(moved);
    CHECK(worst < 1e-12);
  }
  SECTION("four-cylinder engine at fixed speed") {
    idisim::multicyl::EngineConfig cfg;
    cfg.cylinders.assign(4,
                         {p.config.injection.static_timing_rad, p.config.injection.delay_s, 1.0});
    idisim::multicyl::MultiCylinderEngine e(p, idisim::test::E6Hardware(), cfg);
    const double w = 1800.0 * kPi / 30.0;
    e.Initialize(w);
    const auto r = idisim::multicyl::RunFixedSpeed(&e, w, 20e-6, 2, 1e-4);
    CHECK(r.fmep_pa / 1e5 ==
          Approx(ref::FmepBar(c0_bar, c1_bar_rpm, 21.29, 1800.0)).epsilon(1e-12));
    CHECK(r.brake_torque_nm == Approx(r.indicated_torque_nm -
                                      r.fmep_pa * 4 * p.cylinder.geometry.SweptVolume() / (4 * kPi))
                                   .epsilon(1e-12));
  }
}

// ---------------------------------------------------------------------------------------------
// Crevices and blow-by (docs/models/crevices.md): the E-6 with both crevices, the DI variant with
// the main one, each also with the blow-by orifice.

namespace {

constexpr double kMm3 = 1e-9, kMm2 = 1e-6;

EngineModel WithCrevices(EngineModel p, double main_mm3, double pre_mm3, double blow_by_mm2) {
  p.cylinder.main.crevice_volume_m3 = main_mm3 * kMm3;
  if (p.cylinder.prechamber) p.cylinder.prechamber->crevice_volume_m3 = pre_mm3 * kMm3;
  p.cylinder.main.blow_by_area_m2 = blow_by_mm2 * kMm2;
  return p;
}

/// The crevice (ring-pack) temperature of a chamber, from the walls: ½(T_piston + T_liner) for
/// the main chamber, the prechamber wall for the prechamber.
double CreviceTemperature(const EngineModel& p, bool pre) {
  return pre ? p.cylinder.prechamber->wall_k
             : 0.5 * (p.cylinder.main.wall_piston_k + p.cylinder.main.wall_liner_k);
}

/// A chamber's gas (its composition) at temperature t: sensible h and γ.
void AtTemperature(const RecordedCycle& rc, const Chamber& c, double t, double* h, double* g) {
  double u, cv, duy;
  rc.gas->Energy(t, c.y, &u, &cv, &duy);
  *h = u + c.r * t;
  *g = (cv + c.r) / cv;
}

double CreviceVolume(const EngineModel& p, bool pre) {
  return pre ? p.cylinder.prechamber->crevice_volume_m3 : p.cylinder.main.crevice_volume_m3;
}

}  // namespace

TEST_CASE(
    "crevice: each crevice holds p V_cr/(R T_cr) and its inflow is d/dt(p V_cr/(R T_cr)) at "
    "every node",
    "[physics][term][crevice]") {
  for (const auto& [label, p] :
       {std::pair{"E-6 full load, both crevices", WithCrevices(E6(30), 300, 200, 0)},
        std::pair{"E-6 motored, both crevices and blow-by", WithCrevices(E6(0), 300, 200, 0.1)},
        std::pair{"DI 20 mg, main crevice", WithCrevices(Di(20), 400, 0, 0)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const auto& g = rc->p.cylinder.geometry;
    for (int ch = 0; ch < (rc->p.HasPrechamber() ? 2 : 1); ++ch) {
      const bool pre = ch == 1;
      const double v_cr = CreviceVolume(rc->p, pre), t_cr = CreviceTemperature(rc->p, pre);
      double peak_m = 0, peak_x = 0;
      for (const auto& n : rc->nodes) {
        const Chamber c = ChamberAt(*rc, n, pre);
        peak_m = std::max(peak_m, ref::CreviceMass(c.p, v_cr, c.r, t_cr));
        peak_x = std::max(peak_x, std::fabs(pre ? n.d.mdot_crevice_pre : n.d.mdot_crevice_main));
      }
      peak_x /= rc->omega;
      Agreement mass, inflow, acc;
      int filling = 0, emptying = 0;
      for (const auto& n : rc->nodes) {
        const Chamber c = ChamberAt(*rc, n, pre);
        const int b = pre ? eng::kPre : eng::kMain;
        const double dv = pre ? 0.0 : ref::MainVolumeRate(g.bore_m, g.stroke_m, g.con_rod_m, n.phi);
        const double x = (pre ? n.d.mdot_crevice_pre : n.d.mdot_crevice_main) / rc->omega;
        mass.Add(pre ? n.d.crevice_pre : n.d.crevice_main, ref::CreviceMass(c.p, v_cr, c.r, t_cr),
                 peak_m, n.phi);
        inflow.Add(x,
                   ref::CreviceInflow(v_cr, t_cr, c.m, c.t, c.v, n.dy[b + eng::kMass],
                                      n.dy[b + eng::kTemp], dv),
                   peak_x, n.phi);
        acc.Add(n.dy[pre ? eng::kCrevicePre : eng::kCreviceMain], x, peak_x, n.phi);
        (x > 0 ? filling : emptying) += 1;
      }
      INFO(label << (pre ? ", prechamber" : ", main chamber") << ": peak crevice mass "
                 << peak_m * 1e6 << " mg, worst " << mass.worst << " at " << mass.at_phi_deg
                 << " deg; inflow worst " << inflow.worst << " at " << inflow.at_phi_deg
                 << " deg; accumulator worst " << acc.worst << "; " << filling << " nodes filling, "
                 << emptying << " emptying");
      CHECK(peak_m > 1e-7);
      CHECK(filling > 50);
      CHECK(emptying > 50);
      CHECK(mass.worst < 1e-12);
      CHECK(inflow.worst < 1e-9);
      CHECK(acc.worst < 1e-12);
    }
  }
}

TEST_CASE(
    "crevice: flow into the crevice carries the chamber gas's enthalpy, flow out the crevice "
    "gas's at T_cr",
    "[physics][term][crevice]") {
  for (const auto& [label, p] :
       {std::pair{"E-6 full load, both crevices", WithCrevices(E6(30), 300, 200, 0)},
        std::pair{"DI 20 mg, main crevice", WithCrevices(Di(20), 400, 0, 0)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const bool idi = rc->p.HasPrechamber();
    double peak = 0;
    std::vector<double> want;
    int in = 0, out = 0;
    for (const auto& n : rc->nodes) {
      double hx = 0;
      for (int ch = 0; ch < (idi ? 2 : 1); ++ch) {
        const bool pre = ch == 1;
        const Chamber c = ChamberAt(*rc, n, pre);
        const double x = (pre ? n.d.mdot_crevice_pre : n.d.mdot_crevice_main) / rc->omega;
        double h_cr, g_cr;
        AtTemperature(*rc, c, CreviceTemperature(rc->p, pre), &h_cr, &g_cr);
        hx += (x > 0 ? c.h : h_cr) * x;
        (x > 0 ? in : out) += 1;
      }
      want.push_back(hx);
      peak = std::max(peak, std::fabs(hx));
    }
    Agreement a;
    for (size_t i = 0; i < rc->nodes.size(); ++i)
      a.Add(rc->nodes[i].dy[eng::kCreviceEnth], want[i], peak, rc->nodes[i].phi);
    INFO(label << ": enthalpy into the crevices, worst " << a.worst << " of the peak " << peak
               << " J/rad at " << a.at_phi_deg << " deg; " << in << " inflows, " << out
               << " outflows");
    CHECK(in > 50);
    CHECK(out > 50);
    CHECK(a.worst < 1e-9);
  }
}

TEST_CASE(
    "crevice and blow-by: each chamber's first law with the crevice and blow-by flows is the "
    "balance of its terms",
    "[physics][term][crevice][blow_by]") {
  CheckFirstLaw("E-6 full load, both crevices and blow-by", WithCrevices(E6(30), 300, 200, 0.1));
  CheckFirstLaw("E-6 motored, main crevice", WithCrevices(E6(0), 300, 0, 0));
  CheckFirstLaw("DI 20 mg, crevice and blow-by", WithCrevices(Di(20), 400, 0, 0.1));
}

TEST_CASE(
    "crevice: a closed adiabatic motored cycle keeps chamber + crevice mass and gets the crevice "
    "gas back by BDC",
    "[physics][term][crevice]") {
  // Valves shut, no wall heat, no fuel: the gas of the chambers and crevices is constant; the
  // crevices fill on compression (the most near TDC) and give it back on expansion, so that at
  // BDC each holds only p V_cr/(R T_cr) of the BDC pressure, and what flowed in net since IVC is
  // that less what it held at IVC.
  const auto rc =
      idisim::test::RecordClosedCycle(WithCrevices(E6(0), 300, 200, 0), 1.0e5, 330.0, false);
  const auto& pr = rc->p;
  auto crevices = [&](const CycleNode& n, double* main, double* pre) {
    const Chamber cm = ChamberAt(*rc, n, false), cp = ChamberAt(*rc, n, true);
    *main = ref::CreviceMass(cm.p, CreviceVolume(pr, false), cm.r, CreviceTemperature(pr, false));
    *pre = ref::CreviceMass(cp.p, CreviceVolume(pr, true), cp.r, CreviceTemperature(pr, true));
    return cm.m + cp.m + *main + *pre;
  };
  double m0_main, m0_pre;
  const double total0 = crevices(rc->nodes.front(), &m0_main, &m0_pre);
  double worst = 0, peak = 0, peak_phi = 0;
  const CycleNode* bdc = nullptr;
  for (const auto& n : rc->nodes) {
    double cr_main, cr_pre;
    const double total = crevices(n, &cr_main, &cr_pre);
    worst = std::max(worst, std::fabs(total - total0) / total0);
    if (cr_main + cr_pre > peak) {
      peak = cr_main + cr_pre;
      peak_phi = n.phi;
    }
    if (!bdc && n.phi >= kPi - 1e-9) bdc = &n;
  }
  REQUIRE(bdc != nullptr);
  double bdc_main, bdc_pre;
  crevices(*bdc, &bdc_main, &bdc_pre);
  const double back_main = bdc->s[eng::kCreviceMain] - (bdc_main - m0_main);
  const double back_pre = bdc->s[eng::kCrevicePre] - (bdc_pre - m0_pre);
  INFO("chamber + crevice mass: worst relative change "
       << worst << "; crevices hold at most " << peak * 1e6 << " mg at " << peak_phi * 180 / kPi
       << " deg, " << (bdc_main + bdc_pre) * 1e6 << " mg at BDC; net inflow IVC to BDC "
       << "less the change of content: main " << back_main << ", prechamber " << back_pre << " kg");
  CHECK(std::fabs(peak_phi) < 2 * kPi / 180);  // fullest at TDC
  CHECK(peak > 10 * (bdc_main + bdc_pre));     // most of it comes back
  CHECK(worst < 2e-5);  // the crevice gas is a function of the state: as exact as the steps
  CHECK(std::fabs(back_main) < 1e-4 * peak);
  CHECK(std::fabs(back_pre) < 1e-4 * peak);
  // The adiabatic cycle with crevices loses what the crevice gas gave to the crevice walls: the
  // chambers end with less energy than they began, the balance closing with the crevice
  // enthalpy flow.
  const double e0 = rc->model->StoredEnergy(rc->nodes.front().phi, rc->start());
  const double e1 = rc->model->StoredEnergy(rc->nodes.back().phi, rc->end());
  const double balance = -rc->end()[eng::kWork] - rc->end()[eng::kCreviceEnth];
  double gross_work = 0;  // ∮|p dV|, the scale of the balance
  for (size_t i = 1; i < rc->nodes.size(); ++i)
    gross_work += std::fabs(rc->nodes[i].s[eng::kWork] - rc->nodes[i - 1].s[eng::kWork]);
  INFO("stored energy change " << e1 - e0 << " J, -W - H_crevice " << balance << " J, of "
                               << gross_work << " J of gross work");
  CHECK(rc->end()[eng::kCreviceEnth] > 0);  // the crevice gas came back cooler than it went in
  CHECK(e1 - e0 == Approx(balance).margin(1e-4 * gross_work));
}

TEST_CASE(
    "blow-by: the flow to the crankcase is the orifice law from the crevice at T_cr, its mass "
    "the time integral of it",
    "[physics][term][blow_by]") {
  for (const auto& [label, p] :
       {std::pair{"E-6 full load, blow-by", WithCrevices(E6(30), 0, 0, 0.1)},
        std::pair{"DI 20 mg, crevice and blow-by", WithCrevices(Di(20), 400, 0, 0.1)}}) {
    const auto rc = idisim::test::RecordSteadyCycle(p);
    const double band = rc->p.config.numerics.flow_band;
    const double a_bb = rc->p.cylinder.main.blow_by_area_m2;
    const double p_cc = rc->cond.crankcase_pa;
    const double t_cr = CreviceTemperature(rc->p, false);
    double peak = 0, peak_h = 0;
    std::vector<double> want, want_h;
    int out = 0, in = 0;
    for (const auto& n : rc->nodes) {
      const Chamber cm = ChamberAt(*rc, n, false);
      double h_cr, g_cr;
      AtTemperature(*rc, cm, t_cr, &h_cr, &g_cr);
      const bool leaves = cm.p >= p_cc;
      const double m = leaves ? ref::NozzleFlow(a_bb, cm.p, t_cr, cm.r, g_cr, p_cc, band)
                              : -ref::NozzleFlow(a_bb, p_cc, t_cr, cm.r, g_cr, cm.p, band);
      (leaves ? out : in) += 1;
      want.push_back(m);
      want_h.push_back((leaves ? cm.h : h_cr) * m / rc->omega);
      peak = std::max(peak, std::fabs(m));
      peak_h = std::max(peak_h, std::fabs(want_h.back()));
    }
    Agreement rate, enthalpy;
    double integral = 0;
    for (size_t i = 0; i < rc->nodes.size(); ++i) {
      const auto& n = rc->nodes[i];
      rate.Add(n.d.mdot_blow_by, want[i], peak, n.phi);
      enthalpy.Add(n.dy[eng::kBlowByEnth], want_h[i], peak_h, n.phi);
      if (i > 0) {
        const double dt = (n.phi - rc->nodes[i - 1].phi) / rc->omega;
        integral += 0.5 * dt * (want[i - 1] + want[i]);
      }
    }
    const double model = rc->end()[eng::kBlowByMass];
    INFO(label << ": peak " << peak * 1e3 << " g/s, worst " << rate.worst << " at "
               << rate.at_phi_deg << " deg (" << out << " nodes out, " << in
               << " in); enthalpy worst " << enthalpy.worst << "; per cycle: model " << model * 1e6
               << " mg, quadrature " << integral * 1e6 << " mg");
    CHECK(out > 100);
    CHECK(in > 20);
    CHECK(rate.worst < 1e-9);
    CHECK(enthalpy.worst < 1e-9);
    CHECK(model > 0);
    CHECK(model == Approx(integral).epsilon(2e-3));
  }
}

TEST_CASE(
    "crevice and blow-by: steady runs close mass (chambers and crevices, less the blow-by) and "
    "energy, and the terms vanish continuously",
    "[physics][crevice][blow_by]") {
  idisim::engine::SteadyOptions so;
  so.record_trace = false;
  for (auto [label, p] : {std::pair{"E-6 full load", WithCrevices(E6(30), 300, 200, 0.1)},
                          std::pair{"DI 20 mg", WithCrevices(Di(20), 400, 0, 0.1)}}) {
    // At 0.25 deg, as "Steady E-6 runs close mass and energy"; the crevice gas is a function of
    // the state (not a state), so its mass closes only as well as the integration.
    p.config.numerics.step_rad = p.config.numerics.coarse_step_rad = 0.25 * kPi / 180;
    const auto r = idisim::engine::RunSteady(p, so);
    const auto& s = r.summary;
    INFO(label << ": mass closure " << s.mass_closure_rel << ", energy closure "
               << s.energy_closure_rel << ", blow-by " << s.blow_by_kg * 1e6
               << " mg, crevices hold at most " << s.crevice_mass_max_kg * 1e6 << " mg");
    CHECK(s.converged);
    CHECK(s.mass_closure_rel < 1e-4);
    CHECK(s.energy_closure_rel < 1e-3);
    CHECK(s.blow_by_kg > 0);
    CHECK(s.crevice_mass_max_kg > 0);
  }
  // Switched off by a zero and nearly off by a tiny value: the same run to first order.
  for (const auto& [label, p] :
       {std::pair{"E-6 full load", E6(30)}, std::pair{"DI 20 mg", Di(20)}}) {
    const auto off = idisim::engine::RunSteady(p, so).summary;
    const auto tiny = idisim::engine::RunSteady(WithCrevices(p, 1e-6, 1e-6, 1e-9), so).summary;
    INFO(label << ": IMEP off " << off.imep_net_pa << ", tiny terms " << tiny.imep_net_pa);
    CHECK(tiny.imep_net_pa == Approx(off.imep_net_pa).epsilon(1e-7));
    CHECK(tiny.pmax_main_pa == Approx(off.pmax_main_pa).epsilon(1e-7));
    CHECK(off.blow_by_kg == 0.0);
    CHECK(off.crevice_mass_max_kg == 0.0);
  }
}
