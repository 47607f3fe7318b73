// Tooth edges and encoder samples of a run (see wheel_signal.h).
// SPDX-License-Identifier: MIT
#include "transient/wheel_signal.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "core/errors.h"
#include "core/units.h"

namespace idisim::transient {
namespace {

constexpr double kCycle = 4.0 * kPi;

bool ParseInt(const std::string& s, int* v) {
  if (s.empty() || s.size() > 6 || s.find_first_not_of("0123456789") != std::string::npos)
    return false;
  *v = std::atoi(s.c_str());
  return true;
}

}  // namespace

bool ValidWheel(const Wheel& w) {
  return w.encoder() ||
         (w.teeth >= 8 && w.teeth <= 1000 && w.missing >= 0 && w.missing < w.teeth / 2);
}

Wheel ParseWheel(const std::string& spec, const std::string& what) {
  if (spec == "encoder") return Wheel{0, 0};
  const std::size_t dash = spec.find('-');
  Wheel w{0, 0};
  const bool ok = ParseInt(spec.substr(0, dash), &w.teeth) &&
                  (dash == std::string::npos || ParseInt(spec.substr(dash + 1), &w.missing));
  if (!ok)
    throw ConfigError(what + " \"" + spec +
                      "\": expected TEETH-MISSING (e.g. 60-2, 36-1), TEETH or \"encoder\"");
  if (w.encoder() || !ValidWheel(w))  // "0" is no wheel: the encoder is spelled out
    throw ConfigError(what + " \"" + spec + "\": violated constraint " + kWheelRule);
  return w;
}

std::vector<ToothEdge> WheelEdges(const Wheel& wheel, int cycles) {
  IDISIM_DEMAND(!wheel.encoder() && cycles >= 1);
  const double pitch = 2 * kPi / wheel.teeth;
  std::vector<ToothEdge> e;
  e.reserve(static_cast<std::size_t>(2 * cycles * (wheel.teeth - wheel.missing) + 1));
  for (int rev = 0; rev < 2 * cycles; ++rev)
    for (int k = 0; k < wheel.teeth - wheel.missing; ++k)
      e.push_back({rev * 2 * kPi + k * pitch, k});
  e.push_back({cycles * kCycle, 0});
  return e;
}

AngleTimeRecord::AngleTimeRecord(const std::vector<double>& angle_rad,
                                 const std::vector<double>& time_s,
                                 const std::vector<double>& omega_rad_s) {
  IDISIM_DEMAND(angle_rad.size() == time_s.size() && angle_rad.size() == omega_rad_s.size() &&
                angle_rad.size() >= 2);
  a_.reserve(angle_rad.size());
  double shift = 0;
  for (std::size_t k = 0; k < angle_rad.size(); ++k) {
    if (k > 0 && angle_rad[k] + shift <= a_.back()) shift += kCycle;
    a_.push_back(angle_rad[k] + shift);
    IDISIM_DEMAND(k == 0 || a_[k] > a_[k - 1]);
  }
  t_ = time_s;
  w_ = omega_rad_s;
}

std::size_t AngleTimeRecord::Interval(double x) const {
  IDISIM_DEMAND(x >= a_.front() && x <= a_.back());
  const auto it = std::upper_bound(a_.begin(), a_.end(), x);
  const std::size_t k = static_cast<std::size_t>(it - a_.begin());
  return std::min(k == 0 ? 0 : k - 1, a_.size() - 2);
}

double AngleTimeRecord::TimeAt(double x) const {
  const std::size_t k = Interval(x);
  const double d = x - a_[k], h = a_[k + 1] - a_[k];
  const double i0 = 1.0 / w_[k], i1 = 1.0 / w_[k + 1];
  return t_[k] + d * (i0 + 0.5 * (i1 - i0) * d / h);
}

double AngleTimeRecord::SpeedAt(double x) const {
  const std::size_t k = Interval(x);
  const double s = (x - a_[k]) / (a_[k + 1] - a_[k]);
  return 1.0 / (1.0 / w_[k] + s * (1.0 / w_[k + 1] - 1.0 / w_[k]));
}

WheelSignal SampleWheel(const AngleTimeRecord& r, const Wheel& wheel, int cycles) {
  IDISIM_DEMAND(cycles >= 0);
  WheelSignal s;
  const double first = std::ceil(r.first_angle() / kCycle - 1e-12) * kCycle;
  const int whole = static_cast<int>(std::floor((r.last_angle() - first) / kCycle + 1e-12));
  if (whole < 1) return s;
  s.cycles = cycles == 0 ? whole : std::min(cycles, whole);
  // The first whole cycle's TDC lies at or after the record's start (rounding aside).
  s.from_rad = std::max(first + (whole - s.cycles) * kCycle, r.first_angle());
  const double end = std::min(s.from_rad + s.cycles * kCycle, r.last_angle());
  s.start_time_s = r.TimeAt(s.from_rad);
  s.end_time_s = r.TimeAt(end);
  if (wheel.encoder()) {
    for (int d = 0; d < 720 * s.cycles; ++d) {
      s.angle_rad.push_back(d * units::kRadPerDeg);
      s.value.push_back(r.SpeedAt(s.from_rad + d * units::kRadPerDeg));
    }
  } else {
    for (const ToothEdge& e : WheelEdges(wheel, s.cycles)) {
      s.angle_rad.push_back(e.angle_rad);
      s.value.push_back(r.TimeAt(std::min(s.from_rad + e.angle_rad, end)));
    }
  }
  return s;
}

}  // namespace idisim::transient
