// Crank speed over the cycle at a steady point (see speed_ripple.h).
// SPDX-License-Identifier: MIT
#include "multicyl/speed_ripple.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/cycle_angle.h"
#include "core/errors.h"
#include "dynamics/crank_train.h"

namespace idisim::multicyl {
namespace {

constexpr double kCycle = 4.0 * kPi;

double Wrap(double a) {  // [0, 4π)
  double w = std::fmod(a, kCycle);
  if (w < 0) w += kCycle;
  return w;
}

}  // namespace

double SpeedRipple::TimeAt(double x) const {
  const std::size_t m = angle_rad.size();
  const double c = std::floor((x - angle_rad[0]) / kCycle);
  const double y = x - c * kCycle;  // in [φ_0, φ_0 + 4π)
  std::size_t k = static_cast<std::size_t>(std::upper_bound(angle_rad.begin(), angle_rad.end(), y) -
                                           angle_rad.begin());
  k = k == 0 ? 0 : k - 1;
  const double x0 = angle_rad[k];
  const double x1 = k + 1 < m ? angle_rad[k + 1] : angle_rad[0] + kCycle;
  const double i0 = 1.0 / speed_rad_s[k], i1 = 1.0 / speed_rad_s[(k + 1) % m];
  const double d = y - x0;
  return time_s[k] + d * (i0 + 0.5 * (i1 - i0) * d / (x1 - x0)) + c * cycle_time_s;
}

double SpeedRipple::MeanSpeed(double a, double b) const {
  IDISIM_DEMAND(angle_rad.size() >= 2 && b >= a);
  if (b == a) {  // the speed at a: linear between samples
    const double t0 = TimeAt(a - 1e-7), t1 = TimeAt(a + 1e-7);
    return 2e-7 / (t1 - t0);
  }
  return (b - a) / (TimeAt(b) - TimeAt(a));
}

SpeedRipple SteadySpeedRipple(MultiCylinderEngine* e, double mean_speed_rad_s, double fuel_kg,
                              int cycles, double inertia_kg_m2) {
  IDISIM_DEMAND(cycles >= 1 && mean_speed_rad_s > 0 && inertia_kg_m2 > 0);
  const double w = mean_speed_rad_s;
  SpeedRipple r;
  if (cycles > 1) r.steady = RunFixedSpeed(e, w, fuel_kg, cycles - 1, -1.0);  // never "converged"
  const int n = e->cylinders(), ns = e->substeps();
  const double h = e->base_step_rad(), dt = h / w;
  const auto fuel = [&](int, double) { return fuel_kg; };
  struct Sample {
    double angle, j;
    std::vector<double> torque;
  };
  std::vector<Sample> s;
  s.reserve(static_cast<std::size_t>(e->steps_per_cycle() * ns));
  e->BeginCycle();
  do {
    const double phi = e->Angle(e->step());
    e->ThermoStep(w, dt, fuel);
    for (int j = 0; j < ns; ++j) {
      Sample x;
      x.angle = Wrap(phi + j * h / ns);
      x.j = inertia_kg_m2 - e->Inertia(j, w).t_eps;
      x.torque.resize(n);
      for (int i = 0; i < n; ++i) x.torque[i] = e->CylinderGasTorque(i, j);
      s.push_back(std::move(x));
    }
  } while (!e->FinishStep());
  std::sort(s.begin(), s.end(), [](const Sample& a, const Sample& b) { return a.angle < b.angle; });

  // The steady figures of the cycle just run.
  r.steady.cycles += 1;
  CycleTotals(*e, w, &r.steady);

  const std::size_t m = s.size();
  r.angle_rad.resize(m);
  r.cylinder_torque_nm.assign(n, std::vector<double>(m));
  std::vector<double> total(m), jt(m);
  for (std::size_t k = 0; k < m; ++k) {
    r.angle_rad[k] = s[k].angle;
    jt[k] = s[k].j;
    for (int i = 0; i < n; ++i) {
      r.cylinder_torque_nm[i][k] = s[k].torque[i];
      total[k] += s[k].torque[i];
    }
  }
  // Work of the torque's departure from its mean, from the first sample (the grid is uniform).
  const double mean = std::accumulate(total.begin(), total.end(), 0.0) / static_cast<double>(m);
  std::vector<double> wk(m, 0.0);
  for (std::size_t k = 1; k < m; ++k)
    wk[k] = wk[k - 1] +
            0.5 * (total[k - 1] + total[k] - 2 * mean) * (r.angle_rad[k] - r.angle_rad[k - 1]);
  // E0 for the time-mean speed (a fixed number of updates: smooth in the parameters).
  double jm = std::accumulate(jt.begin(), jt.end(), 0.0) / static_cast<double>(m);
  double e0 = 0.5 * jm * w * w;
  r.speed_rad_s.assign(m, 0.0);
  bool feasible = true;  // the speed stays above zero over the cycle
  for (int it = 0; it < 8 && feasible; ++it) {
    for (std::size_t k = 0; k < m; ++k) {
      const double ek = e0 + wk[k];
      r.speed_rad_s[k] = ek > 0 ? std::sqrt(2.0 * ek / jt[k]) : 0.0;
    }
    double t = 0;
    for (std::size_t k = 0; k < m; ++k) {
      const std::size_t k1 = (k + 1) % m;
      double d = r.angle_rad[k1] - r.angle_rad[k];
      if (d <= 0) d += kCycle;
      t += 0.5 * (1.0 / r.speed_rad_s[k] + 1.0 / r.speed_rad_s[k1]) * d;
    }
    const double wt = kCycle / t;
    feasible = std::isfinite(wt) && wt > 0;
    if (feasible) e0 *= (w / wt) * (w / wt);
  }
  for (std::size_t k = 0; k < m; ++k) {
    const double ek = e0 + wk[k];
    feasible = feasible && ek > 0;
    r.speed_rad_s[k] = std::sqrt(2.0 * ek / jt[k]);
  }
  if (!feasible)  // the crankshaft would stop within the cycle: no steady point
    std::fill(r.speed_rad_s.begin(), r.speed_rad_s.end(), std::numeric_limits<double>::quiet_NaN());
  r.mean_speed_rad_s = w;
  // Time at every sample from the first, with 1/ω linear between samples.
  r.time_s.assign(m, 0.0);
  for (std::size_t k = 1; k <= m; ++k) {
    const double d =
        k < m ? r.angle_rad[k] - r.angle_rad[k - 1] : r.angle_rad[0] + kCycle - r.angle_rad[m - 1];
    const double t = 0.5 * (1.0 / r.speed_rad_s[k - 1] + 1.0 / r.speed_rad_s[k % m]) * d;
    if (k < m)
      r.time_s[k] = r.time_s[k - 1] + t;
    else
      r.cycle_time_s = r.time_s[m - 1] + t;
  }
  return r;
}

}  // namespace idisim::multicyl
