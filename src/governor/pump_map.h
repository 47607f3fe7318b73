// Fuel-pump map: fuel delivered per injection m_f(ω, h) as a 2-D table with bilinear
// interpolation, and the default jerk-pump form of physics.md §6.3.
// SPDX-License-Identifier: MIT
//
//   m_f(ω, h) = bilinear interpolation of fuel_kg on the (speed_rad_s × rack_m) grid,
//               with ω and h clamped to the table range (no extrapolation).
//   Jerk (Bosch-type) default [E]:
//   m_f = m_f,max (h − h0)/(h_max − h0) · [1 + a_N (ω − ω_ref)/ω_ref],  clipped ≥ 0.
// Ref: physics.md §6.3. The paper's own pump map was not available.
// @tparam T double or ceres::Jet (for the query point; the table is double).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/scalar.h"
#include "core/units.h"

namespace idisim::governor {

/// Fuel-pump delivery table.
struct PumpMap {
  std::vector<double> speed_rad_s;  ///< crankshaft speed axis ω [rad/s], strictly increasing, ≥ 2
  std::vector<double> rack_m;       ///< rack axis h [m], strictly increasing, ≥ 2 points
  /// Fuel per injection (one cylinder, one cycle) [kg], ≥ 0, row-major [speed][rack]:
  /// fuel_kg[i * rack_m.size() + j] at (speed_rad_s[i], rack_m[j]).
  std::vector<double> fuel_kg;

  double At(std::size_t i_speed, std::size_t j_rack) const {
    return fuel_kg[i_speed * rack_m.size() + j_rack];
  }
};

namespace internal {
inline std::optional<std::string> CheckAxis(const std::vector<double>& a, const char* name) {
  std::ostringstream m;
  if (a.size() < 2) {
    m << name << " has " << a.size() << " points: violated constraint size >= 2";
    return m.str();
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i])) {
      m << name << "[" << i << "] = " << a[i] << ": violated constraint finite";
      return m.str();
    }
    if (i > 0 && !(a[i] > a[i - 1])) {
      m << name << "[" << i << "] = " << a[i] << " <= " << name << "[" << i - 1
        << "] = " << a[i - 1] << ": violated constraint strictly increasing";
      return m.str();
    }
  }
  return std::nullopt;
}

/// Index i with axis[i] ≤ x ≤ axis[i+1] for x inside the range, i ∈ [0, n − 2].
inline std::size_t Interval(const std::vector<double>& axis, double x) {
  const auto it = std::upper_bound(axis.begin(), axis.end(), x);
  std::size_t i = it == axis.begin() ? 0 : std::size_t(it - axis.begin()) - 1;
  return std::min(i, axis.size() - 2);
}
}  // namespace internal

/// Checks axis sizes (≥ 2), finiteness and strict monotonicity, table size and fuel ≥ 0.
inline std::optional<std::string> Validate(const PumpMap& map) {
  if (auto e = internal::CheckAxis(map.speed_rad_s, "speed_rad_s")) return e;
  if (auto e = internal::CheckAxis(map.rack_m, "rack_m")) return e;
  std::ostringstream m;
  const std::size_t n = map.speed_rad_s.size() * map.rack_m.size();
  if (map.fuel_kg.size() != n) {
    m << "fuel_kg has " << map.fuel_kg.size()
      << " values: violated constraint size == " << map.speed_rad_s.size() << " speeds x "
      << map.rack_m.size() << " racks = " << n;
    return m.str();
  }
  for (std::size_t k = 0; k < n; ++k) {
    if (!(std::isfinite(map.fuel_kg[k]) && map.fuel_kg[k] >= 0.0)) {
      m << "fuel_kg[" << k / map.rack_m.size() << "][" << k % map.rack_m.size()
        << "] = " << map.fuel_kg[k] << ": violated constraint finite and >= 0";
      return m.str();
    }
  }
  return std::nullopt;
}

/// True if (ω, h) lies inside the table (bounds included); outside, PumpFuel clamps.
inline bool InRange(const PumpMap& map, double omega_rad_s, double rack_m) {
  return omega_rad_s >= map.speed_rad_s.front() && omega_rad_s <= map.speed_rad_s.back() &&
         rack_m >= map.rack_m.front() && rack_m <= map.rack_m.back();
}

/// Fuel per injection [kg] at speed ω [rad/s] and rack h [m]: bilinear interpolation, exact at
/// the nodes; ω and h are clamped to the table range (constant continuation outside, zero
/// derivative there). Precondition: Validate(map) passed.
template <typename T>
T PumpFuel(const PumpMap& map, const T& omega_rad_s, const T& rack_m) {
  const auto clamp = [](const T& x, const std::vector<double>& a) {
    if (Value(x) <= a.front()) return T(a.front());
    if (Value(x) >= a.back()) return T(a.back());
    return x;
  };
  const T w = clamp(omega_rad_s, map.speed_rad_s);
  const T h = clamp(rack_m, map.rack_m);
  const std::size_t i = internal::Interval(map.speed_rad_s, Value(w));
  const std::size_t j = internal::Interval(map.rack_m, Value(h));
  const T u = (w - map.speed_rad_s[i]) / (map.speed_rad_s[i + 1] - map.speed_rad_s[i]);
  const T v = (h - map.rack_m[j]) / (map.rack_m[j + 1] - map.rack_m[j]);
  return (1.0 - u) * ((1.0 - v) * map.At(i, j) + v * map.At(i, j + 1)) +
         u * ((1.0 - v) * map.At(i + 1, j) + v * map.At(i + 1, j + 1));
}

/// Jerk-pump form of physics.md §6.3 evaluated analytically [kg]:
/// m_f,max (h − h0)/(h_full − h0) [1 + a_N (ω − ω_ref)/ω_ref], clipped ≥ 0, h0 = h0_frac h_full,
/// where m_f,max is the full-load fuel and h_full the rack that delivers it at ω_ref. The form
/// holds beyond h_full up to the rack stop, which must deliver more (physics.md §6.3 correction,
/// spec §4: a stop that delivers exactly the full-load fuel cannot hold a rigid 100 % load at a
/// lower speed).
inline double JerkPumpFuel(double full_load_fuel_kg, double ref_speed_rad_s, double a_n,
                           double h0_frac, double h_full_m, double omega_rad_s, double rack_m) {
  const double h0 = h0_frac * h_full_m;
  const double f = full_load_fuel_kg * (rack_m - h0) / (h_full_m - h0) *
                   (1.0 + a_n * (omega_rad_s - ref_speed_rad_s) / ref_speed_rad_s);
  return std::max(f, 0.0);
}

/// Table of the jerk-pump form on the given axes (speeds [rad/s], racks [m]). Defaults
/// (physics.md §6.3 [E]): full_load_fuel_kg = 30e-6 at ref_speed = 1500 rpm and h_full = 12 mm,
/// a_N = 0.1 (range 0.05–0.15), h0_frac = 1/12 (h0 = 1 mm, 8.3 %, range 5–10 %).
/// Put h0 on the rack axis to make the table reproduce the clipped form exactly.
inline PumpMap MakeJerkPumpMap(double full_load_fuel_kg, double ref_speed_rad_s, double a_n,
                               double h0_frac, double h_full_m, const std::vector<double>& speeds,
                               const std::vector<double>& racks) {
  PumpMap m{speeds, racks, {}};
  m.fuel_kg.reserve(speeds.size() * racks.size());
  for (double w : speeds) {
    for (double h : racks) {
      m.fuel_kg.push_back(
          JerkPumpFuel(full_load_fuel_kg, ref_speed_rad_s, a_n, h0_frac, h_full_m, w, h));
    }
  }
  return m;
}

/// Default pump map: the jerk form with the defaults above on 0–3000 rpm (250 rpm steps) ×
/// 0–13 mm rack (1 mm steps; h0 = 1 mm is a node, so bilinear interpolation is exact). The 13 mm
/// column is the full-load (smoke) stop: 30 × 12/11 = 32.7 mg at 1500 rpm, 9 % above full load.
inline PumpMap DefaultPumpMap() {
  std::vector<double> speeds, racks;
  for (int n = 0; n <= 12; ++n) speeds.push_back(units::RpmToRadS(250.0 * n));
  for (int j = 0; j <= 13; ++j) racks.push_back(1e-3 * j);
  return MakeJerkPumpMap(30e-6, units::RpmToRadS(1500.0), 0.1, 1.0 / 12.0, 0.012, speeds, racks);
}

}  // namespace idisim::governor
