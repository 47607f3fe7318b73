// What a toothed wheel or an encoder records of a run (transient/wheel_signal.h), against closed
// forms: at constant speed every edge time is φ/ω; with ω(φ) = ω0 (1 + ε sin φ) the time of an
// angle is ∫ dφ/ω, integrated here independently (Simpson on a fine grid); the window is the
// last whole cycles from a firing TDC; wheels parse and refuse by their rule.
// SPDX-License-Identifier: MIT
#include "transient/wheel_signal.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/units.h"

namespace {

using idisim::kPi;
using idisim::transient::AngleTimeRecord;
using idisim::transient::ParseWheel;
using idisim::transient::SampleWheel;
using idisim::transient::Wheel;
using idisim::transient::WheelEdges;

constexpr double kCycle = 4 * kPi;

/// A run's record as the transients write it: cycle angles restarting at IVC (−150°) every 4π,
/// step h, times by the trapezoid of 1/ω (what the crank step integrates).
AngleTimeRecord Record(double (*omega)(double), int cycles, double h) {
  std::vector<double> a, t, w;
  const double ivc = -150.0 * idisim::units::kRadPerDeg;
  const int n = static_cast<int>(std::lround(kCycle / h));
  double time = 0, prev = ivc;
  for (int c = 0; c < cycles; ++c)
    for (int k = 1; k <= n; ++k) {
      const double x = ivc + k * h, g = c * kCycle + x;  // cycle angle, unwrapped angle
      time += 0.5 * h * (1 / omega(prev) + 1 / omega(g));
      prev = g;
      a.push_back(x);
      t.push_back(time);
      w.push_back(omega(g));
    }
  return AngleTimeRecord(a, t, w);
}

double Constant(double) { return 150.0; }
double Rippled(double x) { return 150.0 * (1 + 0.02 * std::sin(2 * x)); }
double Rough(double x) { return 150.0 * (1 + 0.1 * std::sin(2 * x + 0.3)); }

/// ∫_{φ_start}^{x} dφ/ω by Simpson's rule with 20000 intervals.
double TimeOf(double (*omega)(double), double start, double x) {
  const int n = 20000;
  const double h = (x - start) / n;
  double s = 1 / omega(start) + 1 / omega(x);
  for (int k = 1; k < n; ++k) s += (k % 2 ? 4.0 : 2.0) / omega(start + k * h);
  return s * h / 3;
}

}  // namespace

TEST_CASE("wheel signal: a 60-2 wheel at constant speed has every edge at phi/omega",
          "[transient][wheel]") {
  const double h = 0.4 * idisim::units::kRadPerDeg;
  const AngleTimeRecord r = Record(Constant, 3, h);
  const auto s = SampleWheel(r, Wheel{60, 2}, 1);
  REQUIRE(s.cycles == 1);
  // 58 edges a revolution over two revolutions and the closing edge.
  REQUIRE(s.angle_rad.size() == 2 * 58 + 1);
  // The last whole cycle from a firing TDC: the record spans −150° + 0.4° … 3·720 − 150°, so
  // its whole cycles start at 0 and 720°; the last starts at 720°.
  CHECK(s.from_rad == Approx(kCycle));
  const double t0 = (kCycle - r.first_angle() + h) / 150.0;  // the record's time at 720°
  for (std::size_t k = 0; k < s.angle_rad.size(); ++k)
    CHECK(s.value[k] == Approx(t0 + s.angle_rad[k] / 150.0).epsilon(1e-12));
  // Teeth 58 and 59 of each revolution are the gap.
  CHECK(s.angle_rad[57] == Approx(57 * 2 * kPi / 60));
  CHECK(s.angle_rad[58] == Approx(2 * kPi));
  CHECK(s.angle_rad.back() == Approx(kCycle));
  CHECK(s.end_time_s - s.start_time_s == Approx(kCycle / 150.0).epsilon(1e-12));
  // Every whole cycle when asked for 0 (or more than there are).
  CHECK(SampleWheel(r, Wheel{60, 2}, 0).cycles == 2);
  CHECK(SampleWheel(r, Wheel{60, 2}, 9).cycles == 2);
  CHECK(SampleWheel(r, Wheel{60, 2}, 0).from_rad == Approx(0).margin(1e-12));
}

TEST_CASE("wheel signal: edge times and encoder speeds follow the integral of 1/omega",
          "[transient][wheel]") {
  // Fine steps: the record's trapezoid converges to the smooth ripple's time.
  const double fine = 0.4 * idisim::units::kRadPerDeg;
  const AngleTimeRecord r = Record(Rippled, 2, fine);
  const double start = r.first_angle() - fine;  // where the record's time is 0
  const auto s = SampleWheel(r, Wheel{36, 1}, 1);
  REQUIRE(s.cycles == 1);
  REQUIRE(s.angle_rad.size() == 2 * 35 + 1);
  for (std::size_t k = 0; k < s.angle_rad.size(); ++k)
    CHECK(s.value[k] == Approx(TimeOf(Rippled, start, s.from_rad + s.angle_rad[k])).epsilon(2e-6));
  const auto e = SampleWheel(r, Wheel{0, 0}, 1);
  REQUIRE(e.angle_rad.size() == 720);
  for (std::size_t d = 0; d < 720; d += 7)
    CHECK(e.value[d] == Approx(Rippled(e.from_rad + e.angle_rad[d])).epsilon(1e-5));

  // Coarse steps (15°) of a 10 % ripple: between samples 1/ω is linear in φ, so an edge's time is
  // the integral of that piecewise-linear 1/ω (here by Simpson on a fine grid), to rounding.
  const double h = 15 * idisim::units::kRadPerDeg;
  const AngleTimeRecord c = Record(Rough, 2, h);
  const double c0 = c.first_angle() - h;
  std::vector<double> node_a, node_inv;
  for (int k = 0; k <= 2 * 48; ++k) {
    node_a.push_back(c0 + k * h);
    node_inv.push_back(1 / Rough(c0 + k * h));
  }
  const auto inv = [&](double x) {
    const int k = std::min(static_cast<int>((x - c0) / h), 2 * 48 - 1);
    const double u = (x - node_a[k]) / h;
    return node_inv[k] + u * (node_inv[k + 1] - node_inv[k]);
  };
  const auto cs = SampleWheel(c, Wheel{60, 2}, 1);
  for (std::size_t k = 0; k < cs.angle_rad.size(); k += 5) {
    const double x = cs.from_rad + cs.angle_rad[k];
    const int n = 96000;
    const double dx = (x - c0) / n;
    double t = 0;
    for (int i = 0; i < n; ++i) t += 0.5 * dx * (inv(c0 + i * dx) + inv(c0 + (i + 1) * dx));
    CHECK(cs.value[k] == Approx(t).epsilon(1e-7));
  }
  const auto ce = SampleWheel(c, Wheel{0, 0}, 1);
  for (std::size_t d = 3; d < 720; d += 11)
    CHECK(ce.value[d] == Approx(1 / inv(ce.from_rad + ce.angle_rad[d])).epsilon(1e-12));
}

TEST_CASE("wheel signal: a record shorter than a whole cycle gives none", "[transient][wheel]") {
  std::vector<double> a{0.1, 0.2, 6.0}, t{0, 0.001, 0.04}, w{150, 150, 150};
  CHECK(SampleWheel(AngleTimeRecord(a, t, w), Wheel{60, 2}, 0).cycles == 0);
}

TEST_CASE("wheel signal: wheels parse, and a wrong one is refused with its rule",
          "[transient][wheel]") {
  CHECK(ParseWheel("60-2", "--w").teeth == 60);
  CHECK(ParseWheel("60-2", "--w").missing == 2);
  CHECK(ParseWheel("36", "--w").missing == 0);
  CHECK(ParseWheel("encoder", "--w").encoder());
  for (const char* bad : {"60-30", "4-1", "60-", "-2", "sixty", "60-2x", "2000"}) {
    INFO(bad);
    try {
      ParseWheel(bad, "--speed-signal");
      FAIL("accepted");
    } catch (const idisim::ConfigError& e) {
      const std::string m = e.what();
      CHECK(m.find("--speed-signal \"" + std::string(bad) + "\"") != std::string::npos);
    }
  }
  CHECK(WheelEdges(Wheel{60, 2}, 2).size() == 4 * 58 + 1);
}
