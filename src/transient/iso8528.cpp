// ISO 8528-5 grading of a load acceptance (see iso8528.h).
// SPDX-License-Identifier: MIT
#include "transient/iso8528.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace idisim::transient {

double RecoveryIntoBand(const std::vector<CycleRecord>& c, double reference, double band_fraction) {
  if (c.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double target = c.back().speed_rad_s;
  const double half = 0.5 * band_fraction * reference;
  auto t_mid = [&](std::size_t i) { return 0.5 * (c[i].t_start_s + c[i].t_end_s); };
  auto deviation = [&](std::size_t i) { return std::fabs(c[i].speed_rad_s - target); };
  std::size_t last_out = c.size();
  for (std::size_t i = c.size(); i-- > 0;)
    if (deviation(i) > half) {
      last_out = i;
      break;
    }
  if (last_out == c.size()) return 0.0;  // never outside the band
  // Entered between the mid-times of last_out and the next cycle (inside by construction: the
  // last cycle defines the band's centre).
  const double a = deviation(last_out), b = deviation(last_out + 1);
  return t_mid(last_out) + (t_mid(last_out + 1) - t_mid(last_out)) * (a - half) / (a - b);
}

Iso8528Grade GradeIso8528(const TransientResult& r, double initial_fraction,
                          double final_fraction) {
  Iso8528Grade g;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  g.dip_pct = g.rise_pct = g.steady_change_pct = kNaN;
  g.recovery_s.fill(kNaN);
  if (final_fraction == initial_fraction) {
    g.reason = "the load does not change";
    return g;
  }
  if (r.stalled || r.diverged || r.cannot_start) {
    g.reason = r.stalled    ? "the engine stalled"
               : r.diverged ? "the run diverged"
                            : "the run could not start (no positive full-load torque)";
    return g;
  }
  if (!r.converged || r.cycles.size() < 2) {
    g.reason = "the run ended before its equilibrium: no final speed to recover to";
    return g;
  }
  const double ref = r.initial_speed_rad_s;
  g.graded = true;
  g.load_increase = final_fraction > initial_fraction;
  double lo = r.cycles.front().speed_rad_s, hi = lo;
  for (const CycleRecord& c : r.cycles) {
    lo = std::min(lo, c.speed_rad_s);
    hi = std::max(hi, c.speed_rad_s);
  }
  if (g.load_increase)
    g.dip_pct = 100.0 * std::min(0.0, (lo - ref) / ref);
  else
    g.rise_pct = 100.0 * std::max(0.0, (hi - ref) / ref);
  g.steady_change_pct = 100.0 * (r.final_speed_rad_s - ref) / ref;
  g.class_reached = "below G1";
  for (std::size_t k = 0; k < kIso8528Classes.size(); ++k) {
    const Iso8528Class& c = kIso8528Classes[k];
    g.recovery_s[k] = RecoveryIntoBand(r.cycles, ref, c.band_pct / 100.0);
    const bool transient = g.load_increase ? -g.dip_pct <= c.dip_pct : g.rise_pct <= c.rise_pct;
    g.meets[k] = transient && g.recovery_s[k] <= c.recovery_s &&
                 std::fabs(g.steady_change_pct) <= c.droop_pct;
  }
  // The strictest class met, provided every looser one is met too (limits nest).
  for (std::size_t k = 0; k < kIso8528Classes.size() && g.meets[k]; ++k)
    g.class_reached = kIso8528Classes[k].name;
  return g;
}

}  // namespace idisim::transient
