// Tests of engine/synthetic_trace.h: the conventions of a synthetic trace (TDC shift, offset,
// factor on the combustion rise, noise and its draw order) and the two interpolations.
// SPDX-License-Identifier: MIT
#include "engine/synthetic_trace.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <string>
#include <utility>

#include "core/cycle_angle.h"
#include "core/errors.h"
#include "core/units.h"
#include "support/e6_params.h"

namespace {

using idisim::engine::StandardNormal;
using idisim::engine::SyntheticTraceOptions;
using idisim::engine::TraceInterpolation;
using idisim::engine::TraceSynthesizer;

/// The E-6 on uniform 0.5° rows at 20 mg (fired) or motored.
const idisim::engine::SteadyResult& Run(bool fired) {
  static const auto runs = [] {
    auto m = idisim::test::FastE6();
    m.config.operating.fuel_kg = 20e-6;
    auto f = idisim::engine::RunSteady(m);
    m.config.operating.fuel_kg = 0;
    return std::make_pair(f, idisim::engine::RunSteady(m));
  }();
  return fired ? runs.first : runs.second;
}

/// The run's row at angle a [deg] (a multiple of 0.5°).
const idisim::engine::TraceRow& RowAt(const idisim::engine::SteadyResult& r, double a_deg) {
  const auto& tr = r.trace;
  const double h = tr[1].theta_rad - tr[0].theta_rad;
  const double th = idisim::WrapToCycle(idisim::units::DegToRad(a_deg), tr[0].theta_rad - 0.5 * h);
  const auto i = static_cast<std::size_t>(std::lround((th - tr[0].theta_rad) / h)) % tr.size();
  return tr[i];
}

}  // namespace

TEST_CASE("synthetic trace: on the rows' grid a sample is the row at its angle less D, plus offset",
          "[engine][synthetic]") {
  for (auto how : {TraceInterpolation::kLinear, TraceInterpolation::kCatmullRom}) {
    SyntheticTraceOptions o;
    o.step_deg = 0.5;
    o.tdc_shift_deg = 1.0;  // two rows
    o.offset_pa = -0.3e5;
    o.interpolation = how;
    const TraceSynthesizer s(Run(true), nullptr, o);
    REQUIRE(s.samples() == 1440);
    StandardNormal z(1);
    const auto c = s.Cycle(1.0, z);
    for (std::size_t j = 0; j < s.samples(); j += 7) {
      const double a = s.angles_deg()[j];
      REQUIRE(a == Approx(-360.0 + 0.5 * j).margin(1e-12));
      const auto& row = RowAt(Run(true), a - 1.0);
      INFO("a = " << a);
      CHECK(c.p_main_pa[j] == Approx(row.d.p_main - 0.3e5).epsilon(1e-9));
      CHECK(c.p_pre_pa[j] == Approx(row.d.p_pre - 0.3e5).epsilon(1e-9));
    }
  }
}

TEST_CASE("synthetic trace: the factor scales the combustion rise over the motored run",
          "[engine][synthetic]") {
  SyntheticTraceOptions o;
  o.step_deg = 0.5;
  const TraceSynthesizer with(Run(true), &Run(false), o), without(Run(true), nullptr, o);
  StandardNormal z(1);
  const auto f1 = with.Cycle(1.0, z), f0 = with.Cycle(0.0, z), f2 = with.Cycle(2.0, z);
  const auto n1 = without.Cycle(1.0, z), n2 = without.Cycle(2.0, z);
  double rise = 0;
  for (std::size_t j = 0; j < with.samples(); ++j) {
    const auto& fired = RowAt(Run(true), with.angles_deg()[j]);
    const auto& motored = RowAt(Run(false), with.angles_deg()[j]);
    CHECK(f1.p_main_pa[j] == Approx(fired.d.p_main).epsilon(1e-12));
    CHECK(f0.p_main_pa[j] == Approx(motored.d.p_main).epsilon(1e-9));
    CHECK(f2.p_pre_pa[j] == Approx(2 * fired.d.p_pre - motored.d.p_pre).epsilon(1e-9));
    CHECK(n2.p_main_pa[j] == n1.p_main_pa[j]);  // without a motored run the factor does nothing
    CHECK(n2.p_pre_pa[j] == n1.p_pre_pa[j]);
    rise = std::fmax(rise, fired.d.p_main - motored.d.p_main);
  }
  CHECK(rise > 20e5);
}

TEST_CASE("synthetic trace: noise is sigma times the deviates, two per sample, main first",
          "[engine][synthetic]") {
  for (auto seq : {StandardNormal::Sequence::kBoxMuller, StandardNormal::Sequence::kStdLibrary}) {
    SyntheticTraceOptions o;
    o.step_deg = 2.0;
    o.noise_pa = 5000;
    o.offset_pa = 1000;
    const TraceSynthesizer noisy(Run(true), nullptr, o);
    o.noise_pa = 0;
    const TraceSynthesizer clean(Run(true), nullptr, o);
    StandardNormal z(42, seq), ref(42, seq);
    const auto n = noisy.Cycle(1.0, z);
    // The clean cycle draws as many deviates: both generators are at the same place after it.
    StandardNormal z2(42, seq);
    const auto c = clean.Cycle(1.0, z2);
    CHECK(z() == z2());
    for (std::size_t j = 0; j < noisy.samples(); ++j) {
      const double zm = ref(), zp = ref();
      CHECK((n.p_main_pa[j] - c.p_main_pa[j]) / 5000 == Approx(zm).margin(1e-9));
      CHECK((n.p_pre_pa[j] - c.p_pre_pa[j]) / 5000 == Approx(zp).margin(1e-9));
    }
  }
}

TEST_CASE("synthetic trace: the normal sequences are reproducible and standard",
          "[engine][synthetic]") {
  {
    std::mt19937 g(7);
    std::normal_distribution<double> d;
    StandardNormal z(7, StandardNormal::Sequence::kStdLibrary);
    for (int i = 0; i < 100; ++i) CHECK(z() == d(g));
  }
  StandardNormal a(123), b(123), c(124);
  double sum = 0, sum2 = 0, diff = 0;
  int same = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = a();
    same += x == b();
    diff += std::fabs(x - c());
    sum += x;
    sum2 += x * x;
  }
  CHECK(same == n);
  CHECK(std::fabs(sum / n) < 0.01);
  CHECK(sum2 / n == Approx(1.0).epsilon(0.01));
  CHECK(diff > 0);
}

TEST_CASE("synthetic trace: Catmull-Rom needs uniform rows, linear takes any",
          "[engine][synthetic]") {
  auto m = idisim::test::E6Params();  // 0.5° in the combustion window, 1° outside
  m.config.operating.fuel_kg = 0;
  const auto r = idisim::engine::RunSteady(m);
  SyntheticTraceOptions o;
  o.interpolation = TraceInterpolation::kCatmullRom;
  REQUIRE_THROWS_AS(TraceSynthesizer(r, nullptr, o), idisim::Error);
  REQUIRE_THROWS_WITH(TraceSynthesizer(r, nullptr, o), Catch::Matchers::Contains("uniformly"));
  o.interpolation = TraceInterpolation::kLinear;
  o.step_deg = 0.25;
  const TraceSynthesizer s(r, nullptr, o);
  StandardNormal z(1);
  const auto c = s.Cycle(1.0, z);
  // Midway between two 1° rows the linear interpolation is their mean.
  const auto& lo = RowAt(r, -300.0);
  const auto& hi = RowAt(r, -299.0);
  CHECK(c.p_main_pa[static_cast<std::size_t>((360.0 - 299.5) / 0.25)] ==
        Approx(0.5 * (lo.d.p_main + hi.d.p_main)).epsilon(1e-12));
}
