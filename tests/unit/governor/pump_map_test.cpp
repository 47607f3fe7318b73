// Tests of governor/pump_map.h: validation, bilinear interpolation, clamping, jerk-pump default.
// SPDX-License-Identifier: MIT
#include "governor/pump_map.h"

#include <ceres/jet.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "core/units.h"

namespace {
namespace gov = idisim::governor;
using gov::PumpMap;

// Non-uniform axes, values from a bilinear function (reproduced exactly everywhere inside) or
// from a non-bilinear one.
PumpMap Table(bool bilinear) {
  PumpMap m;
  m.speed_rad_s = {50, 100, 180, 300};
  m.rack_m = {0.0, 0.002, 0.005, 0.012};
  for (double w : m.speed_rad_s) {
    for (double h : m.rack_m) {
      m.fuel_kg.push_back(bilinear ? 1e-6 + 2e-8 * w + 2e-3 * h + 1e-5 * w * h
                                   : 1e-6 + 3e-10 * w * w + 0.2 * h * h);
    }
  }
  return m;
}
double BilinearFn(double w, double h) { return 1e-6 + 2e-8 * w + 2e-3 * h + 1e-5 * w * h; }
}  // namespace

TEST_CASE("Pump map interpolation is exact at the nodes and bilinear between", "[governor][pump]") {
  const PumpMap m = Table(false);
  REQUIRE_FALSE(gov::Validate(m).has_value());
  for (std::size_t i = 0; i < m.speed_rad_s.size(); ++i) {
    for (std::size_t j = 0; j < m.rack_m.size(); ++j) {
      CHECK(gov::PumpFuel(m, m.speed_rad_s[i], m.rack_m[j]) == m.At(i, j));
    }
  }
  // Cell centre = mean of the four corners; edge midpoint = mean of two.
  CHECK(gov::PumpFuel(m, 140.0, 0.0035) ==
        Approx(0.25 * (m.At(1, 1) + m.At(1, 2) + m.At(2, 1) + m.At(2, 2))).epsilon(1e-14));
  CHECK(gov::PumpFuel(m, 180.0, 0.0085) == Approx(0.5 * (m.At(2, 2) + m.At(2, 3))).epsilon(1e-14));
  // A bilinear function is reproduced everywhere inside the table.
  const PumpMap b = Table(true);
  for (double w = 50; w <= 300; w += 13.7) {
    for (double h = 0; h <= 0.012; h += 0.00071) {
      CHECK(gov::PumpFuel(b, w, h) == Approx(BilinearFn(w, h)).epsilon(1e-12));
      CHECK(gov::InRange(b, w, h));
    }
  }
}

TEST_CASE("Pump map is clamped outside its range and InRange reports it", "[governor][pump]") {
  const PumpMap m = Table(false);
  CHECK(gov::PumpFuel(m, 10.0, 0.003) == gov::PumpFuel(m, 50.0, 0.003));
  CHECK(gov::PumpFuel(m, 500.0, 0.003) == gov::PumpFuel(m, 300.0, 0.003));
  CHECK(gov::PumpFuel(m, 120.0, -0.001) == gov::PumpFuel(m, 120.0, 0.0));
  CHECK(gov::PumpFuel(m, 120.0, 0.02) == gov::PumpFuel(m, 120.0, 0.012));
  CHECK(gov::PumpFuel(m, 1000.0, 1.0) == m.At(3, 3));
  CHECK_FALSE(gov::InRange(m, 10.0, 0.003));
  CHECK_FALSE(gov::InRange(m, 120.0, 0.0121));
  CHECK(gov::InRange(m, 300.0, 0.012));
  CHECK(gov::InRange(m, 50.0, 0.0));
}

TEST_CASE("Pump map derivative through ceres::Jet equals the cell slope", "[governor][pump]") {
  using J2 = ceres::Jet<double, 2>;
  const PumpMap b = Table(true);
  const J2 w(140.0, 0), h(0.0035, 1);
  const J2 f = gov::PumpFuel(b, w, h);
  CHECK(f.a == Approx(BilinearFn(140.0, 0.0035)).epsilon(1e-12));
  CHECK(f.v[0] == Approx(2e-8 + 1e-5 * 0.0035).epsilon(1e-10));
  CHECK(f.v[1] == Approx(2e-3 + 1e-5 * 140.0).epsilon(1e-10));
  // Clamped: zero slope outside.
  const J2 f_out = gov::PumpFuel(b, J2(400.0, 0), J2(0.0035, 1));
  CHECK(f_out.v[0] == 0.0);
}

TEST_CASE("Pump map validation catches bad tables", "[governor][pump]") {
  PumpMap m = Table(false);
  m.speed_rad_s[2] = 90;  // not increasing
  REQUIRE(gov::Validate(m).has_value());
  CHECK_THAT(*gov::Validate(m), Catch::Contains("speed_rad_s[2]"));
  CHECK_THAT(*gov::Validate(m), Catch::Contains("strictly increasing"));
  m = Table(false);
  m.rack_m[1] = m.rack_m[0];  // repeated node
  CHECK_THAT(*gov::Validate(m), Catch::Contains("rack_m[1]"));
  m = Table(false);
  m.fuel_kg.pop_back();
  CHECK_THAT(*gov::Validate(m), Catch::Contains("fuel_kg has 15 values"));
  m = Table(false);
  m.fuel_kg[5] = -1e-6;
  CHECK_THAT(*gov::Validate(m), Catch::Contains("fuel_kg[1][1]"));
  m = Table(false);
  m.fuel_kg[0] = std::nan("");
  CHECK_THAT(*gov::Validate(m), Catch::Contains("fuel_kg[0][0]"));
  m = Table(false);
  m.rack_m = {0.01};
  CHECK_THAT(*gov::Validate(m), Catch::Contains("rack_m has 1 points"));
  m = Table(false);
  m.speed_rad_s[0] = HUGE_VAL;
  CHECK_THAT(*gov::Validate(m), Catch::Contains("finite"));
}

TEST_CASE("Default jerk-pump map reproduces physics.md 6.3", "[governor][pump]") {
  const PumpMap m = gov::DefaultPumpMap();
  REQUIRE_FALSE(gov::Validate(m).has_value());
  const double w0 = idisim::units::RpmToRadS(1500.0);
  // 30 mg at the full-load rack and 1500 rpm, 30 x 12/11 mg at the stop; nothing below h0 = 1 mm.
  CHECK(gov::PumpFuel(m, w0, 0.012) == Approx(30e-6).epsilon(1e-12));
  CHECK(m.rack_m.back() == Approx(0.013).epsilon(1e-15));
  CHECK(gov::PumpFuel(m, w0, 0.013) == Approx(30e-6 * 12 / 11).epsilon(1e-12));
  CHECK(gov::PumpFuel(m, w0, 0.0005) == 0.0);
  CHECK(gov::PumpFuel(m, w0, 0.001) == Approx(0.0).margin(1e-18));
  // Linear in rack above h0, +a_N per unit relative speed.
  CHECK(gov::PumpFuel(m, w0, 0.0065) == Approx(15e-6).epsilon(1e-12));
  CHECK(gov::PumpFuel(m, 1.2 * w0, 0.012) == Approx(30e-6 * 1.02).epsilon(1e-12));
  // Bilinear interpolation reproduces the analytic form between nodes (linear in ω, piecewise
  // linear in h with the kink on a node).
  for (double rpm = 0; rpm <= 3000; rpm += 137) {
    for (double h = 0; h <= 0.013; h += 0.00037) {
      const double w = idisim::units::RpmToRadS(rpm);
      CHECK(gov::PumpFuel(m, w, h) ==
            Approx(gov::JerkPumpFuel(30e-6, w0, 0.1, 1.0 / 12, 0.012, w, h)).margin(1e-15));
    }
  }
  // Custom axes.
  const PumpMap c =
      gov::MakeJerkPumpMap(20e-6, w0, 0.05, 0.1, 0.015, {100, 200}, {0, 0.0015, 0.015});
  CHECK(c.fuel_kg.size() == 6);
  CHECK(c.At(1, 2) == Approx(20e-6 * (1 + 0.05 * (200 - w0) / w0)).epsilon(1e-14));
  CHECK(c.At(0, 1) == Approx(0.0).margin(1e-20));
}
