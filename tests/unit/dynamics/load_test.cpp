// Tests of dynamics/load.h: the three load laws of (11) and the load-change schedule.
// SPDX-License-Identifier: MIT
#include "dynamics/load.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "core/units.h"

namespace {
namespace dyn = idisim::dynamics;
using dyn::LoadParams;
using dyn::LoadType;
using dyn::RampShape;
const double kW0 = idisim::units::RpmToRadS(1500.0);

LoadParams<double> Load(LoadType t, double schedule = 0.0, RampShape shape = RampShape::kLinear) {
  LoadParams<double> l = dyn::DefaultLoadParams<double>();
  l.type = t;
  l.change_start_s = 1.0;
  l.schedule_s = schedule;
  l.ramp = shape;
  return l;
}
}  // namespace

TEST_CASE("Load laws: every type absorbs f T_full at w0, and scales as w^s", "[dynamics][load]") {
  const double tfull = 24.0;
  for (LoadType t : {LoadType::kRigid, LoadType::kLinear, LoadType::kQuadratic}) {
    const auto l = Load(t);
    CHECK(dyn::LoadTorque(l, kW0, 0.0) == Approx(0.15 * tfull).epsilon(1e-14));
    CHECK(dyn::LoadTorque(l, kW0, 5.0) == Approx(0.75 * tfull).epsilon(1e-14));
  }
  CHECK(dyn::LoadTorque(Load(LoadType::kRigid), 2 * kW0, 0.0) == Approx(0.15 * tfull));
  CHECK(dyn::LoadTorque(Load(LoadType::kLinear), 2 * kW0, 0.0) == Approx(0.30 * tfull));
  CHECK(dyn::LoadTorque(Load(LoadType::kQuadratic), 2 * kW0, 0.0) == Approx(0.60 * tfull));
  // Coefficients of (11).
  const auto lin = dyn::LoadLawAt(Load(LoadType::kLinear), 0.0);
  CHECK(lin.s == 1);
  CHECK(lin.tau_nm == 0.0);
  CHECK(lin.k == Approx(0.15 * tfull / kW0).epsilon(1e-14));
  const auto quad = dyn::LoadLawAt(Load(LoadType::kQuadratic), 0.0);
  CHECK(quad.s == 2);
  CHECK(quad.k == Approx(0.15 * tfull / (kW0 * kW0)).epsilon(1e-14));
  const auto rig = dyn::LoadLawAt(Load(LoadType::kRigid), 0.0);
  CHECK(rig.s == 0);
  CHECK(rig.k == 0.0);
  CHECK(rig.tau_nm == Approx(0.15 * tfull).epsilon(1e-14));
  // Quadratic keeps opposing rotation for ω < 0.
  CHECK(dyn::LoadTorque(Load(LoadType::kQuadratic), -kW0, 0.0) == Approx(-0.15 * tfull));
}

TEST_CASE("Load slope dT/dw matches finite differences", "[dynamics][load]") {
  for (LoadType t : {LoadType::kRigid, LoadType::kLinear, LoadType::kQuadratic}) {
    const auto l = Load(t);
    const double d = 1e-3;
    const double fd =
        (dyn::LoadTorque(l, kW0 + d, 2.0) - dyn::LoadTorque(l, kW0 - d, 2.0)) / (2 * d);
    CHECK(dyn::LoadTorqueSlope(l, kW0, 2.0) == Approx(fd).epsilon(1e-8).margin(1e-12));
  }
}

TEST_CASE("Load schedule: step, linear ramp and smooth ramp", "[dynamics][load]") {
  // Step at t_c = 1 s: the new level applies from t_c on.
  const auto step = Load(LoadType::kRigid, 0.0);
  CHECK(dyn::LoadFraction(step, 0.999999) == 0.15);
  CHECK(dyn::LoadFraction(step, 1.0) == 0.75);
  CHECK(dyn::LoadFraction(step, 100.0) == 0.75);
  // Linear ramp over 2 s.
  const auto ramp = Load(LoadType::kRigid, 2.0);
  CHECK(dyn::LoadFraction(ramp, 0.5) == 0.15);
  CHECK(dyn::LoadFraction(ramp, 1.0) == Approx(0.15).epsilon(1e-15));
  CHECK(dyn::LoadFraction(ramp, 1.5) == Approx(0.15 + 0.25 * 0.6).epsilon(1e-14));
  CHECK(dyn::LoadFraction(ramp, 2.0) == Approx(0.45).epsilon(1e-14));
  CHECK(dyn::LoadFraction(ramp, 3.0) == 0.75);
  CHECK(dyn::LoadFraction(ramp, 7.0) == 0.75);
  // Smoothstep: same ends and midpoint, zero slope at both ends, monotone.
  const auto smooth = Load(LoadType::kRigid, 2.0, RampShape::kSmoothStep);
  CHECK(dyn::LoadFraction(smooth, 2.0) == Approx(0.45).epsilon(1e-14));
  CHECK(dyn::LoadFraction(smooth, 1.0 + 1e-4) - 0.15 < 1e-7);
  CHECK(0.75 - dyn::LoadFraction(smooth, 3.0 - 1e-4) < 1e-7);
  double prev = 0.15;
  for (double t = 1.0; t <= 3.0; t += 0.01) {
    const double f = dyn::LoadFraction(smooth, t);
    CHECK(f >= prev - 1e-15);
    prev = f;
  }
  // A load decrease ramps down just the same.
  auto down = ramp;
  down.initial_fraction = 1.0;
  down.final_fraction = 0.0;
  CHECK(dyn::LoadFraction(down, 2.0) == Approx(0.5).epsilon(1e-14));
  // The torque follows the level.
  CHECK(dyn::LoadTorque(ramp, kW0, 2.0) == Approx(0.45 * 24.0).epsilon(1e-14));
}

TEST_CASE("LoadParams validation names the field", "[dynamics][load]") {
  CHECK_FALSE(dyn::Validate(dyn::DefaultLoadParams<double>()).has_value());
  auto l = dyn::DefaultLoadParams<double>();
  l.schedule_s = -1;
  REQUIRE(dyn::Validate(l).has_value());
  CHECK_THAT(*dyn::Validate(l), Catch::Contains("schedule_s"));
  l = dyn::DefaultLoadParams<double>();
  l.reference_speed_rad_s = 0;
  CHECK_THAT(*dyn::Validate(l), Catch::Contains("reference_speed_rad_s"));
  l = dyn::DefaultLoadParams<double>();
  l.final_fraction = -0.1;
  CHECK_THAT(*dyn::Validate(l), Catch::Contains("final_fraction"));
}
