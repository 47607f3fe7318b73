// The faulty-cylinder fit (calibration/diagnose.h) and the speed ripple it fits
// (multicyl/speed_ripple.h): the energy balance of the ripple, and recovery of faults from
// synthetic speed signals of the four-cylinder E-6 engine.
// SPDX-License-Identifier: MIT
#include "calibration/diagnose.h"

#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <random>
#include <sstream>
#include <string>

#include "core/units.h"
#include "io/multi_model_json.h"
#include "multicyl/speed_ripple.h"

namespace {

using idisim::calibration::Diagnose;
using idisim::calibration::DiagnoseOptions;
using idisim::calibration::ModelSignal;
using idisim::calibration::SpeedSignal;
using idisim::multicyl::MultiCylinderEngine;

constexpr double kW = 1500.0 * idisim::kPi / 30.0;
constexpr double kFuel = 24e-6;
constexpr double kInertia = 0.8;

std::string ModelPath() {
  return std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6-4cyl/engine.json";
}

/// The signal of the engine with `sets` applied (a fault), at steady state.
SpeedSignal Synthetic(const std::vector<std::string>& sets, int teeth, double noise_rel,
                      unsigned seed) {
  const auto m = idisim::io::LoadMultiModel(ModelPath(), sets);
  MultiCylinderEngine e(m.base.model, *m.base.hardware, m.config);
  e.Initialize(kW);
  e.SetPreviousFuel(kFuel);
  idisim::multicyl::RunFixedSpeed(&e, kW, kFuel, 40, 1e-8);
  const auto r = idisim::multicyl::SteadySpeedRipple(&e, kW, kFuel, 2, kInertia);
  SpeedSignal s = ModelSignal(r, teeth, 2, 1);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, noise_rel);
  for (double& w : s.speed_rad_s) w *= 1.0 + g(rng);
  return s;
}

idisim::calibration::Diagnosis Run(const SpeedSignal& s, int threads = 2) {
  const auto m = idisim::io::LoadMultiModel(ModelPath());
  DiagnoseOptions o;
  o.inertia_kg_m2 = kInertia;
  o.fuel_kg = 20e-6;  // not the truth: the fit finds the level
  o.threads = threads;
  o.noise_rad_s = 5e-4 * kW;
  return Diagnose(m.base.model, *m.base.hardware, m.config, s, o);
}

}  // namespace

TEST_CASE("speed ripple: the crankshaft's equation of motion holds along the cycle",
          "[diagnose][physics]") {
  // J(φ) ω dω/dφ + ½ J'(φ) ω² = T_gas(φ) − T̄_gas, with J' from the crank train's own table
  // (the ripple itself uses only J: the energy form), by central differences of ω.
  const auto m = idisim::io::LoadMultiModel(ModelPath());
  MultiCylinderEngine e(m.base.model, *m.base.hardware, m.config);
  e.Initialize(kW);
  idisim::multicyl::RunFixedSpeed(&e, kW, kFuel, 40, 1e-8);
  const auto r = idisim::multicyl::SteadySpeedRipple(&e, kW, kFuel, 2, kInertia);
  const std::size_t n = r.angle_rad.size();
  REQUIRE(n > 100);
  // J and J' at the samples: the engine's inertia terms at each sample point (t_eps = −J_recip,
  // t0 = −½ J' ω²), recomputed on one more cycle with the same grid.
  std::vector<double> jt, djt, total;
  e.BeginCycle();
  std::vector<std::pair<double, std::array<double, 3>>> rows;
  do {
    const double phi = e.Angle(e.step());
    e.ThermoStep(kW, e.base_step_rad() / kW, [&](int, double) { return kFuel; });
    for (int j = 0; j < e.substeps(); ++j) {
      const auto in = e.Inertia(j, kW);
      double a = std::fmod(phi + j * e.base_step_rad() / e.substeps(), 4 * idisim::kPi);
      if (a < 0) a += 4 * idisim::kPi;
      rows.push_back({a, {kInertia - in.t_eps, -2 * in.t0 / (kW * kW), e.GasTorque(j)}});
    }
  } while (!e.FinishStep());
  std::sort(rows.begin(), rows.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  REQUIRE(rows.size() == n);
  double mean = 0;
  for (const auto& x : rows) mean += x.second[2] / n;
  double worst = 0, scale = 0;
  for (std::size_t k = 1; k + 1 < n; ++k) {
    CHECK(rows[k].first == Approx(r.angle_rad[k]).margin(1e-9));
    const double dw =
        (r.speed_rad_s[k + 1] - r.speed_rad_s[k - 1]) / (r.angle_rad[k + 1] - r.angle_rad[k - 1]);
    const double w = r.speed_rad_s[k];
    const double lhs = rows[k].second[0] * w * dw + 0.5 * rows[k].second[1] * w * w;
    const double rhs = rows[k].second[2] - mean;
    worst = std::max(worst, std::fabs(lhs - rhs));
    scale = std::max(scale, std::fabs(rhs));
  }
  INFO("worst |J w dw/dphi + 1/2 J' w^2 - (T - mean T)| = " << worst << " N m of " << scale);
  CHECK(worst < 0.002 * scale);
  // The time-mean speed is the speed it was run at.
  CHECK(r.cycle_time_s == Approx(4 * idisim::kPi / kW).epsilon(1e-12));
}

TEST_CASE("speed ripple: times and mean speeds over any interval are the integral of 1/omega",
          "[diagnose]") {
  const auto m = idisim::io::LoadMultiModel(ModelPath());
  MultiCylinderEngine e(m.base.model, *m.base.hardware, m.config);
  e.Initialize(kW);
  idisim::multicyl::RunFixedSpeed(&e, kW, kFuel, 20, 1e-6);
  const auto r = idisim::multicyl::SteadySpeedRipple(&e, kW, kFuel, 1, kInertia);
  const double cyc = 4 * idisim::kPi;
  // ∫ dφ/ω by the midpoint rule on a fine grid of the samples' linear interpolation of ω
  // (independent of TimeAt's closed form for 1/ω linear: agree to the interpolation's order).
  auto speed_at = [&](double x) {
    x = std::fmod(x, cyc);
    if (x < 0) x += cyc;
    const std::size_t n = r.angle_rad.size();
    std::size_t k =
        std::upper_bound(r.angle_rad.begin(), r.angle_rad.end(), x) - r.angle_rad.begin();
    const std::size_t lo = k == 0 ? n - 1 : k - 1, hi = k % n;
    double x0 = r.angle_rad[lo], x1 = r.angle_rad[hi];
    if (x1 <= x0) x1 += cyc;
    double xx = x < x0 ? x + cyc : x;
    return r.speed_rad_s[lo] + (xx - x0) / (x1 - x0) * (r.speed_rad_s[hi] - r.speed_rad_s[lo]);
  };
  auto integral = [&](double a, double b) {
    const int steps = 20000;
    double t = 0;
    for (int i = 0; i < steps; ++i)
      t += (b - a) / steps / speed_at(a + (i + 0.5) * (b - a) / steps);
    return t;
  };
  for (const auto& [a, b] : std::vector<std::pair<double, double>>{{0.1, 0.2},
                                                                   {cyc - 0.05, cyc + 0.05},
                                                                   {-0.3, 0.4},
                                                                   {2.0, 2.0 + 2.5 * cyc},
                                                                   {5.0, 12.0}}) {
    INFO("interval [" << a << ", " << b << "]");
    CHECK(r.TimeAt(b) - r.TimeAt(a) == Approx(integral(a, b)).epsilon(1e-7));
    CHECK(r.MeanSpeed(a, b) == Approx((b - a) / integral(a, b)).epsilon(1e-7));
  }
  CHECK(r.MeanSpeed(0.7, 0.7) == Approx(speed_at(0.7)).epsilon(1e-9));
}

TEST_CASE("speed ripple: twice the inertia halves the ripple", "[diagnose][physics]") {
  const auto m = idisim::io::LoadMultiModel(ModelPath());
  MultiCylinderEngine e(m.base.model, *m.base.hardware, m.config);
  e.Initialize(kW);
  idisim::multicyl::RunFixedSpeed(&e, kW, kFuel, 40, 1e-8);
  auto span = [&](double inertia) {
    MultiCylinderEngine e2(m.base.model, *m.base.hardware, m.config);
    e2.CopyStateFrom(e);
    const auto r = idisim::multicyl::SteadySpeedRipple(&e2, kW, kFuel, 1, inertia);
    const auto [lo, hi] = std::minmax_element(r.speed_rad_s.begin(), r.speed_rad_s.end());
    return *hi - *lo;
  };
  // With a large flywheel the reciprocating part of J no longer matters: ripple ∝ 1/G.
  CHECK(span(20.0) / span(40.0) == Approx(2.0).epsilon(0.01));
  CHECK(span(0.8) > 4.0 * span(4.0));  // and less than 5: the pistons' and rods' inertia
  CHECK(span(0.8) < 5.0 * span(4.0));
}

TEST_CASE("diagnose: cylinder 3 at 10 deg BTDC is found with its retard from a 60-2 wheel",
          "[diagnose][slow]") {
  const auto d = Run(Synthetic({"/cylinders/2/static_injection_deg_btdc=10"}, 60, 5e-4, 1));
  INFO(d.verdict);
  CHECK(d.converged);
  CHECK(d.faulty_cylinder == 3);
  CHECK(d.ranking.front() == 3);
  CHECK(d.cylinders[2].timing_offset_deg == Approx(28.0).margin(1.5));
  CHECK(std::fabs(d.cylinders[2].timing_offset_deg - 28.0) < 3 * d.cylinders[2].timing_sigma_deg);
  CHECK(std::fabs(d.cylinders[2].timing_relative_deg - 28.0) <
        2 * d.cylinders[2].timing_relative_sigma_deg);
  for (int i : {0, 1, 3}) CHECK_FALSE(d.cylinders[i].flagged);
  CHECK(d.cylinders[2].z > 6);
  CHECK(d.verdict.rfind("cylinder 3: timing retarded by ", 0) == 0);
}

TEST_CASE("diagnose: a healthy engine is healthy, a cylinder short of fuel is found",
          "[diagnose][slow]") {
  const auto h = Run(Synthetic({}, 60, 5e-4, 2));
  INFO(h.verdict);
  CHECK(h.faulty_cylinder == 0);
  CHECK(h.verdict.rfind("healthy", 0) == 0);
  for (const auto& c : h.cylinders) {
    CHECK(std::fabs(c.timing_relative_deg) < 3 * c.timing_relative_sigma_deg + 0.5);
    CHECK(c.fuel_ratio == Approx(1.0).margin(0.05));
  }
  // An error of the signal's TDC reference is no cylinder's fault: every cylinder moves together.
  {
    SpeedSignal shifted = Synthetic({}, 60, 5e-4, 2);
    for (auto& a : shifted.from_rad) a += 3.0 * idisim::units::kRadPerDeg;
    for (auto& a : shifted.to_rad) a += 3.0 * idisim::units::kRadPerDeg;
    const auto sd = Run(shifted);
    INFO(sd.verdict);
    CHECK(sd.faulty_cylinder == 0);
  }
  // The fuel the fit finds is the pump delivery the signal was made with (24 mg), not the 20 mg
  // it started from.
  const auto f = Run(Synthetic({"/cylinders/1/fuel_delivery_factor=0.85"}, 0, 5e-4, 3));
  INFO(f.verdict);
  CHECK(f.faulty_cylinder == 2);
  CHECK(f.cylinders[1].fuel_ratio == Approx(0.85).margin(0.05));
  CHECK(f.cylinders[0].fuel_mg == Approx(24.0).margin(1.0));
  CHECK(f.verdict.find("less fuel than the median cylinder") != std::string::npos);
}

TEST_CASE("diagnose: too short a signal or too few cylinders is an error, not a verdict",
          "[diagnose]") {
  const auto m = idisim::io::LoadMultiModel(ModelPath());
  DiagnoseOptions o;
  o.inertia_kg_m2 = kInertia;
  o.fuel_kg = kFuel;
  SpeedSignal s;
  for (int k = 0; k < 12; ++k) {  // 12 samples over the cycle: fewer than 2n + 10 = 18
    s.from_rad.push_back(k * 60.0 * idisim::units::kRadPerDeg);
    s.to_rad.push_back(s.from_rad.back());
    s.speed_rad_s.push_back(kW);
  }
  REQUIRE_THROWS_WITH(Diagnose(m.base.model, *m.base.hardware, m.config, s, o),
                      Catch::Contains("12 samples") && Catch::Contains("at least 18"));
  auto two = m.config;
  two.cylinders.resize(2);
  two.firing_order = {1, 2};
  REQUIRE_THROWS_WITH(Diagnose(m.base.model, *m.base.hardware, two, s, o),
                      Catch::Contains("at least 3 cylinders"));
}
