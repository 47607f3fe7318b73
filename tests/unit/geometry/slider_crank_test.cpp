// Tests of geometry/slider_crank.h (eqs. A1–A3) with the Ricardo E-6 geometry (physics.md §0, §10).
// SPDX-License-Identifier: MIT
#include "geometry/slider_crank.h"

#include <catch2/catch.hpp>
#include <cmath>

#include "core/units.h"

namespace {

using idisim::kPi;
using idisim::geometry::CylinderGeometry;

const CylinderGeometry<double> kE6{0.0762, 0.1112, 0.2405, 21.29, 11.5e-6};
constexpr double kCm3 = 1e-6;

}  // namespace

TEST_CASE("E-6 derived volumes match physics.md section 0", "[geometry]") {
  CHECK(kE6.PistonArea() * 1e4 == Approx(45.60).margin(0.005));
  CHECK(kE6.SweptVolume() / kCm3 == Approx(507.1).margin(0.05));
  CHECK(kE6.ClearanceVolume() / kCm3 == Approx(24.99).margin(0.005));
  CHECK(kE6.MainDeadVolume() / kCm3 == Approx(13.49).margin(0.005));
  CHECK(kE6.Lambda() == Approx(0.2312).margin(5e-5));
  // Compression ratio is recovered from the volumes.
  CHECK((kE6.SweptVolume() + kE6.ClearanceVolume()) / kE6.ClearanceVolume() ==
        Approx(21.29).epsilon(1e-12));
}

TEST_CASE("Main volume at TDC and BDC", "[geometry]") {
  CHECK(idisim::geometry::MainVolume(kE6, 0.0) == Approx(kE6.MainDeadVolume()).epsilon(1e-14));
  CHECK(idisim::geometry::MainVolume(kE6, kPi) ==
        Approx(kE6.MainDeadVolume() + kE6.SweptVolume()).epsilon(1e-13));
  CHECK(idisim::geometry::PistonTravel(kE6, kPi) == Approx(kE6.stroke_m).epsilon(1e-13));
  // Second TDC of the 4-stroke cycle.
  CHECK(idisim::geometry::MainVolume(kE6, 2 * kPi) == Approx(kE6.MainDeadVolume()).epsilon(1e-12));
}

TEST_CASE("Volume is symmetric about TDC and between TDC and BDC is not", "[geometry]") {
  for (double deg = 5; deg < 360; deg += 17) {
    const double phi = idisim::units::DegToRad(deg);
    INFO("phi = " << deg << " deg");
    CHECK(idisim::geometry::MainVolume(kE6, phi) ==
          Approx(idisim::geometry::MainVolume(kE6, -phi)).epsilon(1e-14));
  }
  // Finite rod: the piston is lower than half stroke at 90° (x(90°) > S/2).
  CHECK(idisim::geometry::PistonTravel(kE6, kPi / 2) > 0.5 * kE6.stroke_m * 1.05);
}

TEST_CASE("dV/dphi equals the central finite difference of V (A2)", "[geometry]") {
  const double d = 1e-6;
  for (double deg = -350; deg <= 350; deg += 23) {
    const double phi = idisim::units::DegToRad(deg);
    INFO("phi = " << deg << " deg");
    const double fd =
        (idisim::geometry::MainVolume(kE6, phi + d) - idisim::geometry::MainVolume(kE6, phi - d)) /
        (2 * d);
    CHECK(idisim::geometry::MainVolumeRate(kE6, phi) == Approx(fd).epsilon(1e-7).margin(1e-14));
  }
}

TEST_CASE("R2 equals the phi-derivative of R1 (A3)", "[geometry]") {
  const double d = 1e-5;
  for (double deg = -350; deg <= 350; deg += 19) {
    const double phi = idisim::units::DegToRad(deg);
    INFO("phi = " << deg << " deg");
    const double fd = (idisim::geometry::KinematicR1(kE6, phi + d) -
                       idisim::geometry::KinematicR1(kE6, phi - d)) /
                      (2 * d);
    CHECK(idisim::geometry::KinematicR2(kE6, phi) == Approx(fd).epsilon(1e-7).margin(1e-9));
  }
}

TEST_CASE("Peak piston acceleration at 1500 rpm is r w^2 (1 + lambda) = 1689 m/s^2", "[geometry]") {
  const double w = idisim::units::RpmToRadS(1500.0);
  const double r = kE6.CrankRadius();
  double amax = 0;
  for (int i = 0; i < 7200; ++i) {
    const double phi = 2 * kPi * i / 7200.0;
    amax = std::fmax(amax, r * w * w * idisim::geometry::KinematicR2(kE6, phi));
  }
  CHECK(amax == Approx(1689.0).margin(1.0));  // physics.md §10
  CHECK(idisim::geometry::KinematicR2(kE6, 0.0) == Approx(1.0 + kE6.Lambda()).epsilon(1e-14));
}

TEST_CASE("Mean piston speed and main-chamber areas", "[geometry]") {
  const double w = idisim::units::RpmToRadS(1500.0);
  CHECK(idisim::geometry::MeanPistonSpeed(kE6, w) == Approx(5.56).margin(0.005));
  double head, piston, liner;
  idisim::geometry::MainChamberAreas(kE6, 0.0, &head, &piston, &liner);
  // At TDC the liner strip is the dead-volume disc height: π D V_dead/A_p.
  CHECK(liner == Approx(kPi * kE6.bore_m * kE6.MainDeadVolume() / kE6.PistonArea()).epsilon(1e-13));
  idisim::geometry::MainChamberAreas(kE6, kPi, &head, &piston, &liner);
  CHECK(liner == Approx(kPi * kE6.bore_m * (kE6.stroke_m + kE6.MainDeadVolume() / kE6.PistonArea()))
                     .epsilon(1e-13));
}
