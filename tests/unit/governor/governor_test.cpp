// Tests of governor/governor.h: sensing element (15), servomechanism (16), stops, rack linkage,
// defaults (physics.md §6.2), and a mean-value closed-loop check of the defaults.
// SPDX-License-Identifier: MIT
#include "governor/governor.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>

#include "core/units.h"
#include "governor/pump_map.h"

namespace {
namespace gov = idisim::governor;
using gov::GovernorParams;
using gov::GovernorState;
const double kW0 = idisim::units::RpmToRadS(1500.0);

const GovernorParams<double> kGov = gov::DefaultGovernorParams<double>();

// One classical RK4 step of the governor at constant ω, then projection onto the stops.
GovernorState<double> Step(const GovernorParams<double>& p, const GovernorState<double>& s,
                           double omega, double dt) {
  auto add = [](const GovernorState<double>& a, const gov::GovernorRates<double>& r, double h) {
    return GovernorState<double>{a.z + h * r.dz_dt, a.zdot + h * r.dzdot_dt, a.y + h * r.dy_dt};
  };
  const auto k1 = gov::GovernorDerivative(p, s, omega);
  const auto k2 = gov::GovernorDerivative(p, add(s, k1, 0.5 * dt), omega);
  const auto k3 = gov::GovernorDerivative(p, add(s, k2, 0.5 * dt), omega);
  const auto k4 = gov::GovernorDerivative(p, add(s, k3, dt), omega);
  GovernorState<double> n{
      s.z + dt / 6 * (k1.dz_dt + 2 * k2.dz_dt + 2 * k3.dz_dt + k4.dz_dt),
      s.zdot + dt / 6 * (k1.dzdot_dt + 2 * k2.dzdot_dt + 2 * k3.dzdot_dt + k4.dzdot_dt),
      s.y + dt / 6 * (k1.dy_dt + 2 * k2.dy_dt + 2 * k3.dy_dt + k4.dy_dt)};
  return gov::ClampGovernorState(p, n);
}

GovernorState<double> Run(const GovernorParams<double>& p, GovernorState<double> s, double omega,
                          double t_end, double dt = 1e-4) {
  const int n = int(std::lround(t_end / dt));
  for (int i = 0; i < n; ++i) s = Step(p, s, omega, dt);
  return s;
}

// Crankshaft speed at which the sleeve equilibrium is z: (a + b z) ω_g² = k (ψ0 + z).
double SpeedForSleeve(const GovernorParams<double>& p, double z) {
  return std::sqrt(p.spring_rate_n_m * (p.preload_m + z) /
                   (p.centrifugal_a_kg_m + p.centrifugal_b_kg * z)) /
         p.drive_ratio;
}
}  // namespace

TEST_CASE("Governor defaults follow physics.md section 6.2", "[governor]") {
  CHECK_FALSE(gov::Validate(kGov).has_value());
  // Two 0.1 kg flyweights at 30 mm, κ = 1.
  const auto fw = gov::FlyweightCoefficientsOf(2, 0.1, 0.030, 1.0);
  CHECK(fw.a_kg_m == Approx(0.006).epsilon(1e-15));
  CHECK(fw.b_kg == Approx(0.2).epsilon(1e-15));
  // physics.md check value: F_c = 148 N at 1500 rpm with i_g = 1.
  CHECK(fw.a_kg_m * kW0 * kW0 == Approx(148.0).margin(0.5));
  // Speed setting: equilibrium at z0 = 5 mm at 1500 rpm; ψ0 = 9.39 mm.
  CHECK(kGov.preload_m == Approx(9.39317e-3).epsilon(1e-5));
  CHECK(gov::EquilibriumSleeve(kGov, kW0) == Approx(kGov.sleeve_ref_m).epsilon(1e-12));
  // Sleeve loop at 1500 rpm: ≈ 12 Hz, ζ ≈ 0.5 (physics.md: ~15 Hz, 10–30; ζ 0.5).
  const double keff = gov::StaticStabilityMargin(kGov, kW0);
  const double wn = std::sqrt(keff / kGov.sleeve_mass_kg);
  CHECK(wn / (2 * idisim::kPi) == Approx(12.2).margin(0.1));
  CHECK(kGov.damping_n_s_m / (2 * std::sqrt(keff * kGov.sleeve_mass_kg)) ==
        Approx(0.5).margin(0.01));
  // Servo time constant D/B = 0.08 s (physics.md [S] JSBSim).
  CHECK(kGov.servo_d_s / kGov.servo_b == Approx(0.08).epsilon(1e-12));
  // Statically stable far above the operating range.
  CHECK(gov::MaxStaticallyStableSpeed(kGov) > idisim::units::RpmToRadS(2300.0));
}

TEST_CASE("Default droop: full rack travel over about 7.5 % speed, 5 % no load to full load",
          "[governor]") {
  // Rack h → servo y → sleeve z = z0 (1 + B y_s) → speed.
  auto speed_for_rack = [](double h) {
    const double y = gov::ServoForRack(kGov, h);
    const double z =
        kGov.sleeve_ref_m * (1 + kGov.servo_b * (y - kGov.servo_ref_m) / kGov.servo_ref_m);
    return SpeedForSleeve(kGov, z);
  };
  // Full servo travel: the rack from its stop (13 mm) to closed (1 mm, no delivery).
  const double band = (speed_for_rack(0.001) - speed_for_rack(0.013)) / kW0;
  const double w_full = speed_for_rack(0.012);  // the full-load rack (30 mg at 1500 rpm)
  CHECK(band > 0.065);
  CHECK(band < 0.085);
  // No load ≈ 1/3 of full-load fuel (friction only) ↔ h ≈ 1 + 11/3 mm on the default pump.
  const double droop = (speed_for_rack(1e-3 + 11e-3 / 3) - w_full) / kW0;
  CHECK(droop > 0.04);
  CHECK(droop < 0.06);
  // The steady state reproduces the same rack at those speeds.
  CHECK(gov::SteadyState(kGov, w_full * (1 + 1e-9)).rack_m == Approx(0.012).margin(1e-8));
}

TEST_CASE("Sleeve ODE (15) at constant speed settles on the analytic equilibrium", "[governor]") {
  for (double f : {0.99, 1.0, 1.02}) {
    const double w = f * kW0;
    INFO("omega/omega0 = " << f);
    REQUIRE(gov::StaticStabilityMargin(kGov, w) > 0);
    const GovernorState<double> s0{kGov.sleeve_ref_m, 0.0, kGov.servo_ref_m};
    const auto s = Run(kGov, s0, w, 3.0);
    const double z_eq = gov::EquilibriumSleeve(kGov, w);
    REQUIRE(z_eq > kGov.sleeve_min_m);
    REQUIRE(z_eq < kGov.sleeve_max_m);
    CHECK(s.z == Approx(z_eq).epsilon(1e-9));
    CHECK(s.zdot == Approx(0.0).margin(1e-9));
    // Closed form of the equilibrium against the force balance.
    const double wg2 = 0.25 * w * w;
    CHECK((kGov.centrifugal_a_kg_m + kGov.centrifugal_b_kg * z_eq) * wg2 ==
          Approx(kGov.spring_rate_n_m * (kGov.preload_m + z_eq)).epsilon(1e-12));
    // Servo: y_s = z_s / B.
    const auto ss = gov::SteadyState(kGov, w);
    CHECK(ss.stable);
    CHECK(s.y == Approx(ss.state.y).epsilon(1e-8));
    CHECK(ss.state.y ==
          Approx(kGov.servo_ref_m * (1 + (z_eq / kGov.sleeve_ref_m - 1) / kGov.servo_b))
              .epsilon(1e-12));
  }
}

TEST_CASE("Preload for a speed and for a rack round-trip through the steady state", "[governor]") {
  auto p = kGov;
  p.preload_m = gov::PreloadForSpeed(p, 0.8 * kW0, 0.006);
  CHECK(gov::EquilibriumSleeve(p, 0.8 * kW0) == Approx(0.006).epsilon(1e-12));
  const double h = 0.006;
  p.preload_m = gov::PreloadForRack(p, 0.95 * kW0, h);
  CHECK(gov::SteadyState(p, 0.95 * kW0).rack_m == Approx(h).epsilon(1e-12));
  CHECK(gov::RackPosition(p, gov::ServoForRack(p, h)) == Approx(h).epsilon(1e-14));
}

TEST_CASE("Static stability condition k > b i^2 w^2", "[governor]") {
  const double wmax = gov::MaxStaticallyStableSpeed(kGov);
  CHECK(wmax == Approx(std::sqrt(3000.0 / 0.2) / 0.5).epsilon(1e-14));
  CHECK(gov::StaticStabilityMargin(kGov, 0.999 * wmax) > 0);
  CHECK(gov::StaticStabilityMargin(kGov, 1.001 * wmax) < 0);
  CHECK_FALSE(gov::SteadyState(kGov, 1.01 * wmax).stable);
  // Beyond it the sleeve runs out to its outer stop and stays there.
  const auto s = Run(kGov, {kGov.sleeve_ref_m, 0.0, kGov.servo_ref_m}, 1.01 * wmax, 1.0);
  CHECK(s.z == kGov.sleeve_max_m);
  CHECK(s.zdot == 0.0);
  // Without centrifugal b there is no limit.
  auto p = kGov;
  p.centrifugal_b_kg = 0;
  CHECK(std::isinf(gov::MaxStaticallyStableSpeed(p)));
}

TEST_CASE("Servo (16) is a first-order lag with time constant D/B and gain 1/B", "[governor]") {
  // Hold the sleeve at z0 (1 + 0.1) and integrate y alone from y0.
  const double z = kGov.sleeve_ref_m * 1.1;
  const double y_inf = kGov.servo_ref_m * (1 + 0.1 / kGov.servo_b);
  const double tau = kGov.servo_d_s / kGov.servo_b;
  double y = kGov.servo_ref_m, t = 0;
  const double dt = 1e-4;
  for (int i = 1; i <= 3000; ++i) {
    const double k1 = gov::ServoRate(kGov, z, y);
    const double k2 = gov::ServoRate(kGov, z, y + 0.5 * dt * k1);
    const double k3 = gov::ServoRate(kGov, z, y + 0.5 * dt * k2);
    const double k4 = gov::ServoRate(kGov, z, y + dt * k3);
    y += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    t = i * dt;
    if (i % 400 == 0) {
      INFO("t = " << t);
      CHECK(y == Approx(y_inf + (kGov.servo_ref_m - y_inf) * std::exp(-t / tau)).epsilon(1e-10));
    }
    if (i == 800) {  // t = τ: 63.2 % of the step
      CHECK((y - kGov.servo_ref_m) / (y_inf - kGov.servo_ref_m) ==
            Approx(1 - std::exp(-1.0)).epsilon(1e-9));
    }
  }
  REQUIRE(y_inf < kGov.servo_max_m);
}

TEST_CASE("Servo and rack end stops", "[governor]") {
  // At a stop the rate is zero while pushing outwards, and free inwards.
  CHECK(gov::ServoRate(kGov, 2 * kGov.sleeve_ref_m, kGov.servo_max_m) == 0.0);
  CHECK(gov::ServoRate(kGov, 0.5 * kGov.sleeve_ref_m, kGov.servo_max_m) < 0.0);
  CHECK(gov::ServoRate(kGov, 0.0, kGov.servo_min_m) == 0.0);
  CHECK(gov::ServoRate(kGov, 1.5 * kGov.sleeve_ref_m, kGov.servo_min_m) > 0.0);
  // Beyond the stop, the position is clamped.
  CHECK(gov::ServoRate(kGov, 2 * kGov.sleeve_ref_m, kGov.servo_max_m + 1e-3) == 0.0);
  CHECK(gov::ClampGovernorState(kGov, {0.005, 0.0, 0.02}).y == kGov.servo_max_m);
  CHECK(gov::ClampGovernorState(kGov, {-0.001, -0.1, 0.0}).z == kGov.sleeve_min_m);
  CHECK(gov::ClampGovernorState(kGov, {-0.001, -0.1, 0.0}).zdot == 0.0);
  // Overspeed 8 %: the sleeve moves out, the servo runs into its outer stop, the rack closes.
  auto s = Run(kGov, {kGov.sleeve_ref_m, 0.0, kGov.servo_ref_m}, 1.08 * kW0, 2.0);
  CHECK(s.y == kGov.servo_max_m);
  CHECK(gov::RackPosition(kGov, s.y) == Approx(0.001).epsilon(1e-14));  // no delivery
  // Underspeed 30 %: the flyweights are on the inner stop (z = 0), full rack.
  s = Run(kGov, {kGov.sleeve_ref_m, 0.0, kGov.servo_ref_m}, 0.7 * kW0, 2.0);
  CHECK(s.z == kGov.sleeve_min_m);
  CHECK(s.zdot == 0.0);
  CHECK(s.y == kGov.servo_min_m);
  CHECK(gov::RackPosition(kGov, s.y) == Approx(0.013).epsilon(1e-15));  // the stop
  CHECK(gov::SteadyState(kGov, 0.7 * kW0).state.z == kGov.sleeve_min_m);
  // Rack stops: a full-load stop below the linkage's range clamps h.
  auto p = kGov;
  p.rack_max_m = 0.010;
  CHECK(gov::RackPosition(p, 0.0) == 0.010);
  CHECK(gov::RackPosition(p, 0.005) == Approx(0.013 - 0.8 * 0.005).epsilon(1e-14));
  CHECK(gov::RackPosition(p, -1.0) == 0.010);
  CHECK(gov::RackPosition(p, 1.0) == Approx(0.001).epsilon(1e-12));  // the servo stop y_max
}

TEST_CASE("Falling speed raises the rack", "[governor]") {
  // Statically: rack decreases with speed.
  double prev = 1;
  for (double f = 0.9; f <= 1.1; f += 0.005) {
    const double h = gov::SteadyState(kGov, f * kW0).rack_m;
    CHECK(h <= prev);
    prev = h;
  }
  // Linkage: rack decreases as the servo travels out.
  CHECK(gov::RackPosition(kGov, 0.004) > gov::RackPosition(kGov, 0.005));
  // Dynamically: from equilibrium at 1500 rpm, a 2 % speed drop moves the servo in, rack out.
  const auto ss = gov::SteadyState(kGov, kW0);
  const auto r0 = gov::GovernorDerivative(kGov, ss.state, 0.98 * kW0);
  CHECK(r0.dzdot_dt < 0);
  CHECK(r0.dy_dt == Approx(0.0).margin(1e-15));  // sleeve not yet moved
  const auto s = Run(kGov, ss.state, 0.98 * kW0, 0.05);
  CHECK(s.z < ss.state.z);
  CHECK(s.y < ss.state.y);
  CHECK(gov::RackPosition(kGov, s.y) > ss.rack_m);
  const auto s_end = Run(kGov, ss.state, 0.98 * kW0, 2.0);
  CHECK(gov::RackPosition(kGov, s_end.y) ==
        Approx(gov::SteadyState(kGov, 0.98 * kW0).rack_m).epsilon(1e-7));
  CHECK(gov::SteadyState(kGov, 0.98 * kW0).rack_m > ss.rack_m + 1e-3);
}

TEST_CASE("GovernorParams validation names the field", "[governor]") {
  auto p = kGov;
  p.sleeve_mass_kg = 0;
  REQUIRE(gov::Validate(p).has_value());
  CHECK_THAT(*gov::Validate(p), Catch::Contains("sleeve_mass_kg"));
  p = kGov;
  p.rack_at_servo_max_m = 0.013;
  p.rack_at_servo_min_m = 0.001;  // reversed linkage: rising speed would raise fuel
  CHECK_THAT(*gov::Validate(p), Catch::Contains("falling speed must raise the rack"));
  p = kGov;
  p.servo_ref_m = 0.02;
  CHECK_THAT(*gov::Validate(p), Catch::Contains("servo_ref_m"));
  p = kGov;
  p.servo_d_s = -1;
  CHECK_THAT(*gov::Validate(p), Catch::Contains("servo_d_s"));
}

TEST_CASE("Mean-value closed loop with the defaults: load step 15 -> 75 % settles with droop",
          "[governor][closed-loop]") {
  // Single-cylinder E-6 as a mean-value plant: T_ind = η LHV m_f/(4π), fmep 3.33 bar
  // (13.4 N m), rigid load f · 24 N m, G = 1.5 kg m², fuel torque lagging the rack by a
  // first-order 40 ms delay (physics.md §6.4 check).
  const gov::PumpMap pump = gov::DefaultPumpMap();
  const double kt = 0.37 * 42.5e6 / (4 * idisim::kPi);  // N m per kg of fuel per cycle
  const double t_fr = 13.44, t_full = 24.0, g = 1.5, tau_f = 0.04;
  // Initial steady point: 15 % load at 1500 rpm.
  const double mf0 = (0.15 * t_full + t_fr) / kt;
  const double h0 = 1e-3 + 11e-3 * mf0 / 30e-6;  // jerk form at the reference speed
  REQUIRE(gov::PumpFuel(pump, kW0, h0) == Approx(mf0).epsilon(1e-12));
  auto p = kGov;
  p.preload_m = gov::PreloadForRack(p, kW0, h0);
  GovernorState<double> s = gov::SteadyState(p, kW0).state;
  double w = kW0, tq = kt * mf0;
  const double dt = 2e-4;
  double w_min = w, w_at_4 = 0;
  for (int i = 0; i < int(6.0 / dt); ++i) {
    const double t = i * dt;
    const double load = (t < 0.5 ? 0.15 : 0.75) * t_full;
    // Explicit midpoint for the plant, RK4 for the governor (fine for this sanity check).
    const double h = gov::RackPosition(p, s.y);
    const double target = kt * gov::PumpFuel(pump, w, h);
    const double dw = (tq - t_fr - load) / g;
    const double dq = (target - tq) / tau_f;
    const double wm = w + 0.5 * dt * dw, qm = tq + 0.5 * dt * dq;
    const auto sm = Step(p, s, w, 0.5 * dt);
    const double hm = gov::RackPosition(p, sm.y);
    w += dt * (qm - t_fr - load) / g;
    tq += dt * (kt * gov::PumpFuel(pump, wm, hm) - qm) / tau_f;
    s = Step(p, s, wm, dt);
    w_min = std::min(w_min, w);
    if (std::abs(t - 4.0) < 0.5 * dt) w_at_4 = w;
  }
  const double drop = (kW0 - w) / kW0;
  INFO("final drop " << drop << ", max dip " << (kW0 - w_min) / kW0);
  CHECK(drop > 0.015);
  CHECK(drop < 0.045);
  CHECK((kW0 - w_min) / kW0 < 0.08);         // no stall, moderate dip
  CHECK(std::abs(w - w_at_4) / kW0 < 1e-3);  // settled (no limit cycle)
  CHECK(gov::RackPosition(p, s.y) > h0);
}

TEST_CASE("Governor step substeps a stiff sleeve and follows the analytic relaxation of (15)",
          "[governor]") {
  // A heavily damped sleeve (f/m = 3.3e4 1/s) over the coarse crank steps of 1 deg at 1500 rpm
  // (f dt/m = 3.7): a single Heun step per crank step is outside Heun's stability region;
  // GovernorStep substeps it.
  GovernorParams<double> p = kGov;
  p.damping_n_s_m = 1e4;
  const double w = 1.01 * kW0;
  const double dt = idisim::units::DegToRad(1.0) / kW0;
  const double kp = gov::StaticStabilityMargin(p, w);
  REQUIRE(kp > 0);
  const double z_eq = gov::EquilibriumSleeve(p, w);
  const double z0 = p.sleeve_ref_m;
  // m z'' + f z' + k' z = F, z(0) = z0, z'(0) = 0: two real roots (overdamped).
  const double m = p.sleeve_mass_kg, f = p.damping_n_s_m;
  const double disc = std::sqrt(f * f - 4 * m * kp);
  const double l1 = (-f + disc) / (2 * m), l2 = (-f - disc) / (2 * m);
  const auto exact = [&](double t) {
    return z_eq + (z0 - z_eq) * (l1 * std::exp(l2 * t) - l2 * std::exp(l1 * t)) / (l1 - l2);
  };
  GovernorState<double> sub{z0, 0.0, p.servo_ref_m}, single = sub;
  // 0.22 s: the fast mode (m/f = 30 us) has long decayed, the slow one (f/k' ~ 3 s) has begun.
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    sub = gov::GovernorStep(p, sub, w, w, dt);
    single = gov::GovernorHeunStep(p, single, w, w, dt);
  }
  CHECK(sub.z == Approx(exact(n * dt)).epsilon(1e-6));
  CHECK(std::isfinite(sub.zdot));
  // Without the substeps the fast mode grows and ends on a stop (or not finite).
  CHECK_FALSE(std::abs(single.z - exact(n * dt)) < 1e-3 * z0);
}

TEST_CASE("Governor step is one Heun step for the default and the shipped E-6 governor",
          "[governor]") {
  for (double damping : {kGov.damping_n_s_m, 650.0821673368721})  // models/ricardo-e6/engine.json
    for (double rpm : {500.0, 1500.0, 2500.0}) {
      INFO("damping " << damping << " N s/m, speed " << rpm << " rpm");
      GovernorParams<double> g = kGov;
      g.damping_n_s_m = damping;
      const double w = idisim::units::RpmToRadS(rpm);
      const double dt = idisim::units::DegToRad(0.4) / w;
      REQUIRE(dt * gov::GovernorFastestRate(g, w) <= gov::kGovernorMaxRateStep);
      const GovernorState<double> s{kGov.sleeve_ref_m * 1.1, 0.01, kGov.servo_ref_m};
      const auto a = gov::GovernorStep(g, s, w, 1.001 * w, dt);
      const auto b = gov::GovernorHeunStep(g, s, w, 1.001 * w, dt);
      CHECK(a.z == b.z);
      CHECK(a.zdot == b.zdot);
      CHECK(a.y == b.y);
    }
}
