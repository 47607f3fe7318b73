// Fuel-injection rate law (eq. 1): gamma distribution in crank angle, n = 3.6.
// SPDX-License-Identifier: MIT
//
//   dm_f/dφ = M_tot ((φ − φ_s)/φ_d)^(n−1) exp(−(φ − φ_s)/φ_d) / (φ_d Γ(n)),  φ ≥ φ_s     (1)
// which integrates to M_tot over [φ_s, ∞). φ_d is set from the injection duration Δφ_inj (the
// angle by which 99 % is delivered): φ_d = Δφ_inj / q99(n) (q99(3.6) = 9.40). ln Γ(n) by Stirling's
// series. The cumulative mass uses the regularized lower incomplete gamma function P(n, t).
#pragma once

#include <cmath>
#include <limits>

namespace idisim::combustion {

/// ln Γ(n) by Stirling's series (with the recurrence shift to n ≥ 7 for accuracy < 1e-12).
inline double LogGammaStirling(double n) {
  double shift = 0;
  while (n < 7.0) {
    shift -= std::log(n);
    n += 1.0;
  }
  const double inv = 1.0 / n, inv2 = inv * inv;
  const double series =
      inv * (1.0 / 12 - inv2 * (1.0 / 360 - inv2 * (1.0 / 1260 - inv2 * (1.0 / 1680))));
  return shift + (n - 0.5) * std::log(n) - n + 0.5 * std::log(2.0 * 3.14159265358979323846) +
         series;
}

/// Regularized lower incomplete gamma P(n, t) (series; t small to moderate; continued fraction
/// otherwise). Ref: Numerical Recipes §6.2 (algorithm only).
inline double RegularizedGammaP(double n, double t) {
  if (t <= 0) return 0.0;
  const double lg = LogGammaStirling(n);
  if (t < n + 1.0) {
    double ap = n, sum = 1.0 / n, del = sum;
    for (int i = 0; i < 500; ++i) {
      ap += 1;
      del *= t / ap;
      sum += del;
      if (std::fabs(del) < std::fabs(sum) * 1e-15) break;
    }
    return sum * std::exp(-t + n * std::log(t) - lg);
  }
  double b = t + 1.0 - n, c = 1.0 / 1e-300, d = 1.0 / b, h = d;
  for (int i = 1; i < 500; ++i) {
    const double an = -i * (i - n);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < 1e-300) d = 1e-300;
    c = b + an / c;
    if (std::fabs(c) < 1e-300) c = 1e-300;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::fabs(del - 1.0) < 1e-15) break;
  }
  return 1.0 - std::exp(-t + n * std::log(t) - lg) * h;
}

/// Quantile q with P(n, q) = p, by bisection (used to map a duration to the scale φ_d).
inline double GammaQuantile(double n, double p) {
  double lo = 0, hi = 10.0 * n + 50.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (RegularizedGammaP(n, mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

/// Injection event for one cycle (angles in rad, mass in kg).
struct InjectionEvent {
  double start_rad = 0;     ///< φ_s, dynamic start of injection [rad]
  double scale_rad = 0.04;  ///< φ_d [rad], > 0
  double shape_n = 3.6;     ///< n [-], > 1
  double log_gamma_n = 0;   ///< ln Γ(n), cached
};

/// Builds the event from a start angle, a 99 %-duration and the shape n.
inline InjectionEvent MakeInjectionEvent(double start_rad, double duration_rad, double n) {
  InjectionEvent e;
  e.start_rad = start_rad;
  e.shape_n = n;
  // The 99 % quantile and ln Γ(n) depend on n only; cache the last n (the transient calls this
  // every cycle with the same shape).
  thread_local double cached_n = -1, cached_q99 = 0, cached_lg = 0;
  if (n != cached_n) {
    cached_n = n;
    cached_q99 = GammaQuantile(n, 0.99);
    cached_lg = LogGammaStirling(n);
  }
  e.scale_rad = duration_rad / cached_q99;
  e.log_gamma_n = cached_lg;
  return e;
}

/// Injection rate per unit total mass, d(m_f/M_tot)/dφ [1/rad] at φ (1).
inline double InjectionRateShape(const InjectionEvent& e, double phi) {
  const double t = (phi - e.start_rad) / e.scale_rad;
  if (t <= 0) return 0.0;
  // The last value of this thread is remembered (a ROS2 step evaluates at φ and φ + h, the next
  // step again at φ + h); the key is everything the value depends on.
  struct Entry {
    double t, shape_n, log_gamma_n, scale_rad, rate;
  };
  thread_local Entry last{std::numeric_limits<double>::quiet_NaN(), 0.0, 0.0, 0.0, 0.0};
  if (t != last.t || e.shape_n != last.shape_n || e.log_gamma_n != last.log_gamma_n ||
      e.scale_rad != last.scale_rad) {
    last = Entry{t, e.shape_n, e.log_gamma_n, e.scale_rad,
                 std::exp((e.shape_n - 1.0) * std::log(t) - t - e.log_gamma_n) / e.scale_rad};
  }
  return last.rate;
}

/// Fraction of M_tot injected by φ [-].
inline double InjectedFraction(const InjectionEvent& e, double phi) {
  const double t = (phi - e.start_rad) / e.scale_rad;
  return RegularizedGammaP(e.shape_n, t);
}

}  // namespace idisim::combustion
