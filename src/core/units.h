// Physical constants and unit conversions (used at the edges: io/ and cli/).
// SPDX-License-Identifier: MIT
#pragma once

namespace idisim {

/// π.
constexpr double kPi = 3.14159265358979323846;
/// Universal gas constant R_u [J/(mol K)], CODATA 2018 exact value.
constexpr double kUniversalGasConstant = 8.314462618;
/// Stefan–Boltzmann constant σ [W/(m² K⁴)], CODATA 2018.
constexpr double kStefanBoltzmann = 5.670374419e-8;
/// Thermochemical reference temperature [K].
constexpr double kReferenceTemperature = 298.15;
/// Standard atmosphere [Pa].
constexpr double kStandardAtmosphere = 101325.0;

namespace units {
constexpr double kPaPerBar = 1.0e5;
constexpr double kPaPerMPa = 1.0e6;
constexpr double kMPerMm = 1.0e-3;
constexpr double kM2PerMm2 = 1.0e-6;
constexpr double kM2PerCm2 = 1.0e-4;
constexpr double kM3PerCm3 = 1.0e-6;
constexpr double kM3PerMm3 = 1.0e-9;
constexpr double kKgPerMg = 1.0e-6;
constexpr double kKgPerG = 1.0e-3;
constexpr double kJPerMJ = 1.0e6;
constexpr double kRadPerDeg = kPi / 180.0;
constexpr double kDegPerRad = 180.0 / kPi;
constexpr double kSPerMs = 1.0e-3;
/// rad/s per rpm.
constexpr double kRadSPerRpm = 2.0 * kPi / 60.0;

constexpr double DegToRad(double deg) { return deg * kRadPerDeg; }
constexpr double RadToDeg(double rad) { return rad * kDegPerRad; }
constexpr double RpmToRadS(double rpm) { return rpm * kRadSPerRpm; }
constexpr double RadSToRpm(double w) { return w / kRadSPerRpm; }
constexpr double BarToPa(double bar) { return bar * kPaPerBar; }
constexpr double PaToBar(double pa) { return pa / kPaPerBar; }
}  // namespace units
}  // namespace idisim
