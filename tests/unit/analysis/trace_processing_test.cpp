// Pre-processing of measured cycles (analysis/trace_processing.h) against constructions whose
// answer is known: a polytropic trace shifted by a known offset, cycles with a known mean and
// spread, angle grids in a file's frame.
// SPDX-License-Identifier: MIT
#include "analysis/trace_processing.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "core/units.h"
#include "geometry/slider_crank.h"

namespace a = idisim::analysis;

TEST_CASE("trace processing: the polytropic peg finds the offset of an exact polytrope",
          "[analysis][trace processing]") {
  a::PolytropicPeg g;
  g.stroke_m = 0.085;
  g.con_rod_m = 0.1365;
  g.compression_ratio = 20.5;
  g.exponent = 1.34;
  const idisim::geometry::CylinderGeometry<double> geo{0.104, g.stroke_m, g.con_rod_m,
                                                       g.compression_ratio, 0.0};
  std::vector<double> th, p;
  for (double d = -360; d < 360; d += 0.2) {
    th.push_back(d);
    const double v = idisim::geometry::MainVolume(geo, idisim::units::DegToRad(d));
    p.push_back(1.1e5 * std::pow(v / geo.ClearanceVolume(), -g.exponent) / std::pow(20.5, -1.34) -
                0.37e5);  // a trace 0.37 bar low
  }
  double off = 0;
  REQUIRE(a::FixedExponentPegOffset(th, p, g, &off));
  CHECK(off == Approx(0.37e5).epsilon(1e-9));
  // A window where the volume hardly changes (around TDC) is refused, as is an empty one.
  g.window_lo_deg = -1;
  g.window_hi_deg = 1;
  CHECK_FALSE(a::FixedExponentPegOffset(th, p, g, &off));
  g.window_lo_deg = 400;
  g.window_hi_deg = 410;
  CHECK_FALSE(a::FixedExponentPegOffset(th, p, g, &off));
}

TEST_CASE("trace processing: angles move into the firing-TDC frame in order",
          "[analysis][trace processing]") {
  std::vector<double> th;
  for (int j = 0; j < 3600; ++j) th.push_back(-360 + 0.2 * j);
  std::vector<std::size_t> order;
  // The file's TDC 1.2° late: θ = θ_file − 1.2 wraps −360…−358.8 to the end.
  const std::vector<double> t = a::TdcFrameAngles(th, 1.2, &order);
  REQUIRE(t.size() == th.size());
  CHECK(t.front() == Approx(-360.0).margin(1e-9));
  CHECK(t.back() == Approx(359.8).margin(1e-9));
  for (std::size_t j = 0; j < t.size(); ++j) {
    const double back = t[j] + 1.2;  // the file angle it came from, modulo 720
    const double d = std::remainder(back - th[order[j]], 720.0);
    REQUIRE(std::fabs(d) < 1e-9);
  }
  CHECK(a::StepsOf(t).Uniform());
  CHECK(a::CoversCycle(t));
  const std::vector<double> half(th.begin(), th.begin() + 1800);
  CHECK_FALSE(a::CoversCycle(half));
  std::vector<double> uneven = th;
  uneven[10] += 0.05;
  CHECK_FALSE(a::StepsOf(uneven).Uniform());
}

TEST_CASE("trace processing: the mean over cycles, its standard deviation and the sigma floor",
          "[analysis][trace processing]") {
  const a::Cycles c{{1.0, 10.0, 5.0}, {3.0, 10.0, 9.0}};
  const a::CycleMean m = a::MeanOverCycles(c, 0.5);
  CHECK(m.mean == std::vector<double>{2.0, 10.0, 7.0});
  CHECK(m.std_dev[0] == Approx(std::sqrt(2.0)));
  CHECK(m.std_dev[1] == 0.0);
  CHECK(m.sigma[1] == 0.5);  // the floor
  CHECK(m.sigma[2] == Approx(std::sqrt(8.0)));
  const a::CycleMean one = a::MeanOverCycles({{4.0, 6.0}}, 0.25);
  CHECK(one.sigma == std::vector<double>{0.25, 0.25});
  CHECK(one.std_dev == std::vector<double>{0.0, 0.0});
  int count = 0;
  CHECK(a::WindowMean({-10, -5, 0, 5}, {1, 2, 3, 4}, -5, 0, &count) == Approx(2.5));
  CHECK(count == 2);
}
