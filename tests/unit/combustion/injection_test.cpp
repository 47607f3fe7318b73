// Tests of combustion/injection.h: gamma-law injection rate (eq. 1), physics.md §7.1.
// SPDX-License-Identifier: MIT
#include "combustion/injection.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "core/units.h"

namespace {

using idisim::combustion::InjectedFraction;
using idisim::combustion::InjectionEvent;
using idisim::combustion::InjectionRateShape;
using idisim::combustion::MakeInjectionEvent;

// Composite Simpson rule of the rate shape over [a, b] with n (even) intervals.
double Simpson(const InjectionEvent& e, double a, double b, int n) {
  const double h = (b - a) / n;
  double s = InjectionRateShape(e, a) + InjectionRateShape(e, b);
  for (int i = 1; i < n; ++i) s += (i % 2 ? 4.0 : 2.0) * InjectionRateShape(e, a + i * h);
  return s * h / 3.0;
}

InjectionEvent Event(double start, double scale, double n) {
  InjectionEvent e;
  e.start_rad = start;
  e.scale_rad = scale;
  e.shape_n = n;
  e.log_gamma_n = idisim::combustion::LogGammaStirling(n);
  return e;
}

}  // namespace

TEST_CASE("LogGammaStirling agrees with std::lgamma", "[combustion][injection]") {
  for (double n : {1.5, 3.6, 7.0, 12.0, 1.01, 2.0}) {
    INFO("n = " << n);
    CHECK(idisim::combustion::LogGammaStirling(n) == Approx(std::lgamma(n)).margin(1e-10));
  }
  // Γ(3.6) = 3.7170 (physics.md §7.1).
  CHECK(std::exp(idisim::combustion::LogGammaStirling(3.6)) == Approx(3.7170).margin(1e-4));
}

TEST_CASE("Injection rate shape integrates to one", "[combustion][injection]") {
  for (double n : {3.6, 2.0, 5.0}) {
    const auto e = Event(-0.2, idisim::units::DegToRad(2.13), n);
    INFO("n = " << n);
    const double total = Simpson(e, e.start_rad, e.start_rad + 30.0 * e.scale_rad, 60000);
    CHECK(total == Approx(1.0).margin(1e-6));
    CHECK(InjectionRateShape(e, e.start_rad - 1e-3) == 0.0);
    CHECK(InjectionRateShape(e, e.start_rad) == 0.0);
  }
}

TEST_CASE("InjectedFraction equals the cumulative integral of the rate",
          "[combustion][injection]") {
  const auto e = Event(0.3, 0.04, 3.6);
  // Points on both sides of t = n + 1 (series and continued-fraction branches of P(n, t)).
  for (double t : {0.5, 1.0, 2.6, 3.27, 4.5, 4.7, 6.14, 9.4, 15.0}) {
    INFO("t = " << t);
    const double phi = e.start_rad + t * e.scale_rad;
    const double integral = Simpson(e, e.start_rad, phi, 20000);
    CHECK(InjectedFraction(e, phi) == Approx(integral).margin(1e-8));
  }
  CHECK(InjectedFraction(e, e.start_rad - 0.1) == 0.0);
  CHECK(InjectedFraction(e, e.start_rad + 60.0 * e.scale_rad) == Approx(1.0).margin(1e-12));
}

TEST_CASE("Gamma(3.6) quantiles and peak match physics.md 7.1", "[combustion][injection]") {
  const double beta = 0.037;
  const auto e = Event(0.0, beta, 3.6);
  // Quantiles rounded to 0.01β.
  CHECK(idisim::combustion::GammaQuantile(3.6, 0.50) == Approx(3.27).margin(0.005));
  CHECK(idisim::combustion::GammaQuantile(3.6, 0.90) == Approx(6.14).margin(0.005));
  CHECK(idisim::combustion::GammaQuantile(3.6, 0.95) == Approx(7.18).margin(0.005));
  CHECK(idisim::combustion::GammaQuantile(3.6, 0.99) == Approx(9.40).margin(0.005));
  CHECK(InjectedFraction(e, 3.27 * beta) == Approx(0.50).margin(0.002));
  CHECK(InjectedFraction(e, 6.14 * beta) == Approx(0.90).margin(0.001));
  CHECK(InjectedFraction(e, 9.40 * beta) == Approx(0.99).margin(0.0002));
  // Peak rate at (n − 1)β = 2.6β.
  const double peak = 2.6 * beta;
  CHECK(InjectionRateShape(e, peak) > InjectionRateShape(e, peak - 0.01 * beta));
  CHECK(InjectionRateShape(e, peak) > InjectionRateShape(e, peak + 0.01 * beta));
}

TEST_CASE("MakeInjectionEvent delivers 99 % at start + duration", "[combustion][injection]") {
  using idisim::units::DegToRad;
  for (double dur_deg : {20.0, 26.0, 8.0}) {
    INFO("duration = " << dur_deg << " deg");
    const double start = DegToRad(-38.0 + 13.5);
    const auto e = MakeInjectionEvent(start, DegToRad(dur_deg), 3.6);
    CHECK(e.start_rad == start);
    CHECK(InjectedFraction(e, start + DegToRad(dur_deg)) == Approx(0.99).margin(1e-9));
    CHECK(e.scale_rad == Approx(DegToRad(dur_deg) / 9.40).epsilon(6e-4));
    CHECK(e.log_gamma_n == Approx(std::lgamma(3.6)).margin(1e-10));
  }
}
