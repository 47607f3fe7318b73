// What a toothed wheel or an encoder on the crankshaft records: the tooth-edge times or the
// angular speed of a run, from its crank angle–time record (docs/diagnose.md, "Speed signals").
// SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <vector>

namespace idisim::transient {

/// A wheel of `teeth` equally spaced positions per revolution of which the last `missing` (the
/// gap before angle 0) carry no tooth; teeth 0: an encoder read once per crank degree.
struct Wheel {
  int teeth = 60;
  int missing = 2;
  bool encoder() const { return teeth == 0; }
};

/// The rule a wheel meets (8 <= teeth <= 1000, 0 <= missing < teeth / 2; or an encoder).
inline constexpr const char* kWheelRule = "8 <= teeth <= 1000, 0 <= missing < teeth / 2";
bool ValidWheel(const Wheel& w);

/// "60-2", "36-1", "60" (no gap) or "encoder". Throws ConfigError naming `what` and the rule
/// (8 <= teeth <= 1000, 0 <= missing < teeth / 2).
Wheel ParseWheel(const std::string& spec, const std::string& what);

/// One tooth edge: its nominal angle from the first firing TDC [rad] and the tooth's index on the
/// wheel (0 … teeth − missing − 1; the closing edge of the last revolution is tooth 0 again).
struct ToothEdge {
  double angle_rad;
  int tooth;
};

/// The edges of `wheel` over `cycles` engine cycles from angle 0, with the closing edge at
/// 4π·cycles: what a tooth-time file holds.
std::vector<ToothEdge> WheelEdges(const Wheel& wheel, int cycles);

/// A run's crank angle over time: samples (φ_k, t_k, ω_k) with φ ascending (unwrapped over
/// cycles) and t the time the run gives (the trapezoid of 1/ω in φ); between samples 1/ω is linear
/// in φ, which is what the crank step integrates.
class AngleTimeRecord {
 public:
  /// `angle_rad` in the reference cylinder's cycle frame (0 at its firing TDC); each cycle's
  /// angles may restart (a decrease adds 4π). Requires equal sizes, at least two samples.
  AngleTimeRecord(const std::vector<double>& angle_rad, const std::vector<double>& time_s,
                  const std::vector<double>& omega_rad_s);
  double first_angle() const { return a_.front(); }
  double last_angle() const { return a_.back(); }
  /// Time at angle x ∈ [first_angle, last_angle].
  double TimeAt(double x) const;
  /// Speed at angle x (1/ω linear in φ between samples, as in TimeAt: ω = 1 / (dt/dφ)).
  double SpeedAt(double x) const;

 private:
  std::size_t Interval(double x) const;
  std::vector<double> a_, t_, w_;
};

/// A speed signal cut from a record: tooth-edge times (angle, time) of a wheel or an encoder's
/// speed every degree (angle, speed), angles from the window's first firing TDC.
struct WheelSignal {
  std::vector<double> angle_rad, value;     ///< time [s] for a wheel, speed [rad/s] for an encoder
  int cycles = 0;                           ///< whole engine cycles covered
  double from_rad = 0;                      ///< where the window starts in the record's angle
  double start_time_s = 0, end_time_s = 0;  ///< the record's time at the window's ends
};

/// The last `cycles` whole engine cycles of the record (0: every whole one), each from a firing
/// TDC of the reference cylinder. Returns cycles == 0 (and no samples) when the record holds no
/// whole cycle.
WheelSignal SampleWheel(const AngleTimeRecord& record, const Wheel& wheel, int cycles);

}  // namespace idisim::transient
