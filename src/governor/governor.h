// Mechanical-hydraulic governor, indirect acting with unity feedback: flyweight sensing element
// (eq. 15), servomechanism (eq. 16), servo → rack linkage with end stops. Fuel-pump map in
// governor/pump_map.h (included).
// SPDX-License-Identifier: MIT
//
// Sensing element, time basis (ω_g = i ω the governor shaft speed):
//   m_gov z̈ + f ż + (k − b_gov i² ω²) z = a_gov i² ω² − k ψ0                              (15)
// from the sleeve force balance: centrifugal (a_gov + b_gov z) ω_g² out, spring k (ψ0 + z) in.
// z = 0 is the inner (low-speed) stop, where the flyweights are at radius r0; ψ0 is the spring
// compression there (the speed setting). On a crank-angle basis divide every rate by ω
// (d/dφ = ω⁻¹ d/dt); the spec's crank-angle form of (15) omits the m_gov ε z' term.
// Servomechanism (16), time basis:  D ẏ_s + B y_s = z_s,  z_s = (z − z0)/z0,  y_s = (y − y0)/y0,
// i.e. a first-order lag with time constant D/B and static gain 1/B: a proportional governor
// with a final speed droop. Servo travel y ∈ [y_min, y_max] (end stops: y is held and ẏ = 0
// while the demand pushes outwards). Rack: linear in y and falling as y rises, so that falling
// speed → z falls → y falls → rack rises (more fuel):
//   h = h(y_min) + (h(y_max) − h(y_min)) (y − y_min)/(y_max − y_min),  clamped to [h_min, h_max].
// Static stability of the sleeve: k > b_gov i² ω² (otherwise the flyweights fly out to the stop).
// Ref: Rakopoulos, Giakoumis et al. (1997/98) eqs. (15), (16); physics.md §6.
// @tparam T double or ceres::Jet.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <string>

#include "core/scalar.h"
#include "core/units.h"
#include "governor/pump_map.h"

namespace idisim::governor {

/// Governor constants (SI). Defaults: DefaultGovernorParams(); provenance in
/// docs/models/governor.md.
template <typename T>
struct GovernorParams {
  // Sensing element (15)
  T sleeve_mass_kg;      ///< m_gov [kg], > 0: sleeve + flyweights referred to the sleeve. 0.3 [E]
  T damping_n_s_m;       ///< f [N s/m], ≥ 0: sleeve damping. 23.0 [D] (ζ = 0.5 at 1500 rpm)
  T spring_rate_n_m;     ///< k [N/m], > 0: speeder spring. 3000 [D]/[E]
  T centrifugal_a_kg_m;  ///< a_gov [kg m] (N per (rad/s)²), ≥ 0: n m_fw r0 κ. 0.006 [D]
  T centrifugal_b_kg;    ///< b_gov [kg] (N per m per (rad/s)²), ≥ 0: n m_fw κ². 0.2 [D]
  T drive_ratio;         ///< i [-], > 0: governor shaft / crankshaft speed. 0.5 [B]
  T preload_m;           ///< ψ0 [m], spring compression at z = 0 (speed setting). 9.3932e-3 [D]
                         ///< = PreloadForSpeed(1500 rpm, z0)
  T sleeve_min_m;        ///< z_min [m]: inner stop. 0 [E]
  T sleeve_max_m;        ///< z_max [m], > z_min: outer stop (r0 + κ z_max = 45 mm). 0.015 [E]
  // Servomechanism (16)
  T sleeve_ref_m;  ///< z0 [m], > 0: reference sleeve position of (16). 0.005 [E]
  T servo_ref_m;   ///< y0 [m], in (y_min, y_max]: servo position at z = z0. 0.0075 [E]
  T servo_d_s;     ///< D [s], > 0. 0.0296 [D] (D/B = 0.08 s, physics.md §6.2 [S])
  T servo_b;       ///< B [-], > 0: inverse static gain, sets the droop. 0.37 [D]
  T servo_min_m;   ///< y_min [m]: servo end stop. 0 [B]
  T servo_max_m;   ///< y_max [m], > y_min: servo end stop. 0.015 [B] (spec: 0–15 mm)
  // Linkage to the rack
  T rack_at_servo_min_m;  ///< h(y_min) [m]: rack at y_min (full fuel). 0.013 [E]
  T rack_at_servo_max_m;  ///< h(y_max) [m], < h(y_min): rack at y_max (no fuel). 0.001 [E]
  T rack_min_m;           ///< h_min [m]: rack stop (stop/no-fuel side). 0 [E]
  T rack_max_m;  ///< h_max [m], > h_min: full-load (smoke) stop. 0.013 [E] (32.7 mg at 1500 rpm)

  template <typename U>
  GovernorParams<U> Cast() const {
    return {U(sleeve_mass_kg),
            U(damping_n_s_m),
            U(spring_rate_n_m),
            U(centrifugal_a_kg_m),
            U(centrifugal_b_kg),
            U(drive_ratio),
            U(preload_m),
            U(sleeve_min_m),
            U(sleeve_max_m),
            U(sleeve_ref_m),
            U(servo_ref_m),
            U(servo_d_s),
            U(servo_b),
            U(servo_min_m),
            U(servo_max_m),
            U(rack_at_servo_min_m),
            U(rack_at_servo_max_m),
            U(rack_min_m),
            U(rack_max_m)};
  }
};

/// Centrifugal-force coefficients of n flyweights of mass m_fw [kg] at radius r0 [m] (at z = 0),
/// whose radius grows as r = r0 + κ z with sleeve travel (κ = bell-crank ratio dr/dz [-]).
/// By virtual work the sleeve force is κ n m_fw (r0 + κ z) ω_g² = (a + b z) ω_g²:
/// a = n m_fw r0 κ [kg m], b = n m_fw κ² [kg].
template <typename T>
struct FlyweightCoefficients {
  T a_kg_m;
  T b_kg;
};

template <typename T>
FlyweightCoefficients<T> FlyweightCoefficientsOf(int n, const T& m_fw_kg, const T& r0_m,
                                                 const T& kappa) {
  return {double(n) * m_fw_kg * r0_m * kappa, double(n) * m_fw_kg * kappa * kappa};
}

/// Governor shaft speed squared (i ω)² [rad²/s²].
template <typename T, typename W>
W GovernorSpeedSquared(const GovernorParams<T>& p, const W& omega) {
  const W wg = W(p.drive_ratio) * omega;
  return wg * wg;
}

/// Static stability margin k − b_gov i² ω² [N/m]; > 0 means the sleeve equilibrium is stable.
template <typename T, typename W>
W StaticStabilityMargin(const GovernorParams<T>& p, const W& omega) {
  return W(p.spring_rate_n_m) - W(p.centrifugal_b_kg) * GovernorSpeedSquared(p, omega);
}

/// Crankshaft speed above which k < b_gov i² ω² (no stable sleeve equilibrium) [rad/s]:
/// sqrt(k/b_gov)/i (∞ when b_gov = 0).
template <typename T>
T MaxStaticallyStableSpeed(const GovernorParams<T>& p) {
  using std::sqrt;
  if (!(Value(p.centrifugal_b_kg) > 0.0)) return T(HUGE_VAL);
  return sqrt(p.spring_rate_n_m / p.centrifugal_b_kg) / p.drive_ratio;
}

/// Equilibrium of (15) without stops [m]: z_eq = (a i² ω² − k ψ0)/(k − b i² ω²).
/// Precondition: StaticStabilityMargin(p, ω) > 0 (else the value is the unstable equilibrium).
template <typename T, typename W>
W EquilibriumSleeve(const GovernorParams<T>& p, const W& omega) {
  const W wg2 = GovernorSpeedSquared(p, omega);
  return (W(p.centrifugal_a_kg_m) * wg2 - W(p.spring_rate_n_m) * W(p.preload_m)) /
         StaticStabilityMargin(p, omega);
}

/// Preload ψ0 [m] that puts the equilibrium at z_at_set [m] for speed ω_set [rad/s]:
/// ψ0 = ((a + b z) i² ω² − k z)/k.
template <typename T>
T PreloadForSpeed(const GovernorParams<T>& p, const T& omega_set, const T& z_at_set) {
  const T wg2 = GovernorSpeedSquared(p, omega_set);
  return ((p.centrifugal_a_kg_m + p.centrifugal_b_kg * z_at_set) * wg2 -
          p.spring_rate_n_m * z_at_set) /
         p.spring_rate_n_m;
}

// ---------------------------------------------------------------------------------------------
// Servo and rack

template <typename T>
T ClampTo(const T& x, const T& lo, const T& hi) {
  if (Value(x) < Value(lo)) return lo;
  if (Value(x) > Value(hi)) return hi;
  return x;
}

/// Rack position h(y) [m] for servo travel y [m] (y clamped to its stops, h to the rack stops).
template <typename T>
T RackPosition(const GovernorParams<T>& p, const T& y) {
  const T yc = ClampTo(y, p.servo_min_m, p.servo_max_m);
  const T h = p.rack_at_servo_min_m + (p.rack_at_servo_max_m - p.rack_at_servo_min_m) *
                                          (yc - p.servo_min_m) / (p.servo_max_m - p.servo_min_m);
  return ClampTo(h, p.rack_min_m, p.rack_max_m);
}

/// Servo travel y [m] of the linkage for rack h [m] (inverse of the linear map; not clamped).
template <typename T>
T ServoForRack(const GovernorParams<T>& p, const T& h) {
  return p.servo_min_m + (h - p.rack_at_servo_min_m) * (p.servo_max_m - p.servo_min_m) /
                             (p.rack_at_servo_max_m - p.rack_at_servo_min_m);
}

/// Servo rate dy/dt [m/s] of (16) at sleeve z and servo y (both clamped to their stops):
/// dy/dt = (y0/D)(z_s − B y_s); zero while at a stop and pushing outwards.
template <typename T>
T ServoRate(const GovernorParams<T>& p, const T& z, const T& y) {
  const T zc = ClampTo(z, p.sleeve_min_m, p.sleeve_max_m);
  const T yc = ClampTo(y, p.servo_min_m, p.servo_max_m);
  const T zs = (zc - p.sleeve_ref_m) / p.sleeve_ref_m;
  const T ys = (yc - p.servo_ref_m) / p.servo_ref_m;
  const T ydot = p.servo_ref_m * (zs - p.servo_b * ys) / p.servo_d_s;
  if (Value(yc) <= Value(p.servo_min_m) && Value(ydot) < 0.0) return T(0.0);
  if (Value(yc) >= Value(p.servo_max_m) && Value(ydot) > 0.0) return T(0.0);
  return ydot;
}

// ---------------------------------------------------------------------------------------------
// State and derivative for the integrator

/// Governor state: sleeve position and velocity, servo-piston travel.
template <typename T>
struct GovernorState {
  T z;     ///< sleeve position z [m]
  T zdot;  ///< sleeve velocity ż [m/s]
  T y;     ///< servo-piston travel y [m]
};

/// Time derivative of GovernorState.
template <typename T>
struct GovernorRates {
  T dz_dt;     ///< ż [m/s]
  T dzdot_dt;  ///< z̈ [m/s²]
  T dy_dt;     ///< ẏ [m/s]
};

/// Sleeve acceleration from (15) [m/s²], no stops.
template <typename T>
T SleeveAcceleration(const GovernorParams<T>& p, const T& z, const T& zdot, const T& omega) {
  const T wg2 = GovernorSpeedSquared(p, omega);
  return (p.centrifugal_a_kg_m * wg2 - p.spring_rate_n_m * p.preload_m -
          StaticStabilityMargin(p, omega) * z - p.damping_n_s_m * zdot) /
         p.sleeve_mass_kg;
}

/// d/dt of the governor state at crankshaft speed ω [rad/s] (time basis; divide by ω for d/dφ).
/// Sleeve stops: at a stop, ż is not allowed outwards and z̈ pushing outwards is zeroed (an
/// inelastic stop; ClampGovernorState removes a residual outward velocity after each step).
/// Servo stops as ServoRate.
template <typename T>
GovernorRates<T> GovernorDerivative(const GovernorParams<T>& p, const GovernorState<T>& s,
                                    const T& omega) {
  const T zc = ClampTo(s.z, p.sleeve_min_m, p.sleeve_max_m);
  GovernorRates<T> r;
  r.dz_dt = s.zdot;
  r.dzdot_dt = SleeveAcceleration(p, zc, s.zdot, omega);
  if (Value(zc) <= Value(p.sleeve_min_m)) {
    if (Value(r.dz_dt) < 0.0) r.dz_dt = T(0.0);
    if (Value(s.zdot) <= 0.0 && Value(r.dzdot_dt) < 0.0) r.dzdot_dt = T(0.0);
  } else if (Value(zc) >= Value(p.sleeve_max_m)) {
    if (Value(r.dz_dt) > 0.0) r.dz_dt = T(0.0);
    if (Value(s.zdot) >= 0.0 && Value(r.dzdot_dt) > 0.0) r.dzdot_dt = T(0.0);
  }
  r.dy_dt = ServoRate(p, zc, s.y);
  return r;
}

/// Projects a state onto the stops (call after every integrator step): z and y clamped; at a
/// sleeve stop the outward velocity is removed (inelastic impact).
template <typename T>
GovernorState<T> ClampGovernorState(const GovernorParams<T>& p, const GovernorState<T>& s) {
  GovernorState<T> c = s;
  if (Value(s.z) <= Value(p.sleeve_min_m)) {
    c.z = p.sleeve_min_m;
    if (Value(c.zdot) < 0.0) c.zdot = T(0.0);
  } else if (Value(s.z) >= Value(p.sleeve_max_m)) {
    c.z = p.sleeve_max_m;
    if (Value(c.zdot) > 0.0) c.zdot = T(0.0);
  }
  c.y = ClampTo(s.y, p.servo_min_m, p.servo_max_m);
  return c;
}

/// One step of (15)–(16) over dt by Heun's method, ω linear from omega0 to omega1 over the step,
/// stops applied at the end.
template <typename T>
GovernorState<T> GovernorHeunStep(const GovernorParams<T>& p, const GovernorState<T>& s,
                                  const T& omega0, const T& omega1, const T& dt) {
  const auto r1 = GovernorDerivative(p, s, omega0);
  const GovernorState<T> s2{s.z + dt * r1.dz_dt, s.zdot + dt * r1.dzdot_dt, s.y + dt * r1.dy_dt};
  const auto r2 = GovernorDerivative(p, s2, omega1);
  GovernorState<T> out = s;
  out.z += 0.5 * dt * (r1.dz_dt + r2.dz_dt);
  out.zdot += 0.5 * dt * (r1.dzdot_dt + r2.dzdot_dt);
  out.y += 0.5 * dt * (r1.dy_dt + r2.dy_dt);
  return ClampGovernorState(p, out);
}

/// Upper bound of the fastest rate [1/s] of (15)–(16) at ω: the sleeve's eigenvalues satisfy
/// |λ| ≤ f/m + √(|k − b_gov i² ω²|/m); the servo's is B/D.
template <typename T>
double GovernorFastestRate(const GovernorParams<T>& p, double omega) {
  const double m = Value(p.sleeve_mass_kg);
  const double sleeve = Value(p.damping_n_s_m) / m +
                        std::sqrt(std::abs(Value(StaticStabilityMargin(p, T(omega)))) / m);
  return sleeve + Value(p.servo_b) / Value(p.servo_d_s);
}

/// Largest rate × step of one Heun substep in GovernorStep. Heun is stable on the negative real
/// axis up to 2 (an overdamped sleeve's fast root is about −f/m) and to about 1.7 near the
/// imaginary axis; 1 keeps both inside with a margin.
inline constexpr double kGovernorMaxRateStep = 1.0;

/// (15)–(16) over dt, ω linear from omega0 to omega1: Heun substeps, as many as keep rate × substep
/// ≤ kGovernorMaxRateStep (one for the shipped governors at every speed, so their results are
/// those of a single GovernorHeunStep; a stiff sleeve, heavy damping or a light sleeve, gets more
/// instead of diverging). At most `max_substeps` (beyond, the step diverges and the run says so).
template <typename T>
GovernorState<T> GovernorStep(const GovernorParams<T>& p, const GovernorState<T>& s, double omega0,
                              double omega1, double dt, int max_substeps = 1000) {
  const double rate = GovernorFastestRate(p, std::max(omega0, omega1));
  const double want = std::ceil(dt * rate / kGovernorMaxRateStep);
  const int n = !(want > 1.0) ? 1 : (want >= max_substeps ? max_substeps : static_cast<int>(want));
  if (n == 1) return GovernorHeunStep(p, s, T(omega0), T(omega1), T(dt));
  GovernorState<T> out = s;
  for (int k = 0; k < n; ++k) {
    const double a = omega0 + (omega1 - omega0) * k / n;
    const double b = omega0 + (omega1 - omega0) * (k + 1) / n;
    out = GovernorHeunStep(p, out, T(a), T(b), T(dt / n));
  }
  return out;
}

/// Steady state of the whole governor at constant ω, with stops.
template <typename T>
struct GovernorSteadyState {
  GovernorState<T> state;  ///< z (clamped equilibrium), ż = 0, y (clamped)
  T rack_m;                ///< h [m]
  bool stable;             ///< k > b_gov i² ω² (if false z is at the outer stop)
};

template <typename T>
GovernorSteadyState<T> SteadyState(const GovernorParams<T>& p, const T& omega) {
  GovernorSteadyState<T> ss;
  ss.stable = Value(StaticStabilityMargin(p, omega)) > 0.0;
  const T z = ss.stable ? ClampTo(EquilibriumSleeve(p, omega), p.sleeve_min_m, p.sleeve_max_m)
                        : p.sleeve_max_m;
  const T zs = (z - p.sleeve_ref_m) / p.sleeve_ref_m;
  const T y = ClampTo(p.servo_ref_m * (1.0 + zs / p.servo_b), p.servo_min_m, p.servo_max_m);
  ss.state = {z, T(0.0), y};
  ss.rack_m = RackPosition(p, y);
  return ss;
}

/// Preload ψ0 [m] for which the steady rack at speed ω [rad/s] is h [m] (no stop reached):
/// h → y (linkage) → z = z0 (1 + B y_s) → PreloadForSpeed. Use to initialise a transient at a
/// known steady operating point.
template <typename T>
T PreloadForRack(const GovernorParams<T>& p, const T& omega, const T& h) {
  const T y = ServoForRack(p, h);
  const T ys = (y - p.servo_ref_m) / p.servo_ref_m;
  const T z = p.sleeve_ref_m * (1.0 + p.servo_b * ys);
  return PreloadForSpeed(p, omega, z);
}

/// Default constants: two 0.1 kg flyweights at r0 = 30 mm with κ = 1 (physics.md §6.2), i = 0.5,
/// k = 3 kN/m, m_gov = 0.3 kg, ζ = 0.5 at 1500 rpm, z0 = 5 mm at 1500 rpm, servo 0–15 mm with
/// y0 = 7.5 mm, D/B = 0.08 s, B = 0.37 (full rack travel over ≈ 7.5 % speed, ≈ 5 % droop
/// between no load and full load), rack 13 mm (the full-load stop, 9 % above the full-load fuel)
/// → 1 mm (no delivery) over the servo travel: 0.8 mm of rack per mm of servo.
template <typename T>
GovernorParams<T> DefaultGovernorParams() {
  GovernorParams<T> p;
  const FlyweightCoefficients<double> fw = FlyweightCoefficientsOf(2, 0.1, 0.030, 1.0);
  p.sleeve_mass_kg = T(0.3);
  p.damping_n_s_m = T(23.0);
  p.spring_rate_n_m = T(3000.0);
  p.centrifugal_a_kg_m = T(fw.a_kg_m);
  p.centrifugal_b_kg = T(fw.b_kg);
  p.drive_ratio = T(0.5);
  p.sleeve_min_m = T(0.0);
  p.sleeve_max_m = T(0.015);
  p.sleeve_ref_m = T(0.005);
  p.servo_ref_m = T(0.0075);
  p.servo_b = T(0.37);
  p.servo_d_s = T(0.08 * 0.37);
  p.servo_min_m = T(0.0);
  p.servo_max_m = T(0.015);
  p.rack_at_servo_min_m = T(0.013);
  p.rack_at_servo_max_m = T(0.001);
  p.rack_min_m = T(0.0);
  p.rack_max_m = T(0.013);
  p.preload_m = T(0.0);
  p.preload_m = PreloadForSpeed(p, T(units::RpmToRadS(1500.0)), p.sleeve_ref_m);
  return p;
}

/// Checks every field's domain; the message names field, value and violated constraint.
inline std::optional<std::string> Validate(const GovernorParams<double>& p) {
  std::ostringstream m;
  auto bad = [&m](const char* name, double v, const char* constraint) {
    m << name << " = " << v << ": violated constraint " << constraint;
    return true;
  };
  auto fin = [](double v) { return std::isfinite(v); };
  const bool failed =
      (!(fin(p.sleeve_mass_kg) && p.sleeve_mass_kg > 0) &&
       bad("sleeve_mass_kg", p.sleeve_mass_kg, "sleeve_mass_kg > 0")) ||
      (!(fin(p.damping_n_s_m) && p.damping_n_s_m >= 0) &&
       bad("damping_n_s_m", p.damping_n_s_m, "damping_n_s_m >= 0")) ||
      (!(fin(p.spring_rate_n_m) && p.spring_rate_n_m > 0) &&
       bad("spring_rate_n_m", p.spring_rate_n_m, "spring_rate_n_m > 0")) ||
      (!(fin(p.centrifugal_a_kg_m) && p.centrifugal_a_kg_m >= 0) &&
       bad("centrifugal_a_kg_m", p.centrifugal_a_kg_m, "centrifugal_a_kg_m >= 0")) ||
      (!(fin(p.centrifugal_b_kg) && p.centrifugal_b_kg >= 0) &&
       bad("centrifugal_b_kg", p.centrifugal_b_kg, "centrifugal_b_kg >= 0")) ||
      (!(fin(p.drive_ratio) && p.drive_ratio > 0) &&
       bad("drive_ratio", p.drive_ratio, "drive_ratio > 0")) ||
      (!fin(p.preload_m) && bad("preload_m", p.preload_m, "finite")) ||
      (!(fin(p.sleeve_min_m) && fin(p.sleeve_max_m) && p.sleeve_max_m > p.sleeve_min_m) &&
       bad("sleeve_max_m", p.sleeve_max_m, "sleeve_max_m > sleeve_min_m")) ||
      (!(fin(p.sleeve_ref_m) && p.sleeve_ref_m > 0) &&
       bad("sleeve_ref_m", p.sleeve_ref_m, "sleeve_ref_m > 0")) ||
      (!(fin(p.servo_d_s) && p.servo_d_s > 0) && bad("servo_d_s", p.servo_d_s, "servo_d_s > 0")) ||
      (!(fin(p.servo_b) && p.servo_b > 0) && bad("servo_b", p.servo_b, "servo_b > 0")) ||
      (!(fin(p.servo_min_m) && fin(p.servo_max_m) && p.servo_max_m > p.servo_min_m) &&
       bad("servo_max_m", p.servo_max_m, "servo_max_m > servo_min_m")) ||
      (!(fin(p.servo_ref_m) && p.servo_ref_m > 0 && p.servo_ref_m > p.servo_min_m &&
         p.servo_ref_m <= p.servo_max_m) &&
       bad("servo_ref_m", p.servo_ref_m,
           "0 < servo_ref_m, servo_min_m < servo_ref_m <= servo_max_m")) ||
      (!(fin(p.rack_at_servo_min_m) && fin(p.rack_at_servo_max_m) &&
         p.rack_at_servo_min_m > p.rack_at_servo_max_m) &&
       bad("rack_at_servo_max_m", p.rack_at_servo_max_m,
           "rack_at_servo_max_m < rack_at_servo_min_m (falling speed must raise the rack)")) ||
      (!(fin(p.rack_min_m) && fin(p.rack_max_m) && p.rack_max_m > p.rack_min_m) &&
       bad("rack_max_m", p.rack_max_m, "rack_max_m > rack_min_m"));
  if (!failed) return std::nullopt;
  return m.str();
}

}  // namespace idisim::governor
