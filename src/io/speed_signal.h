// Crank-speed signal files (docs/diagnose.md): the tooth-edge times of a toothed wheel, or the
// angular speed of an encoder, as CSV with units in the header.
// SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <vector>

#include "calibration/diagnose.h"

namespace idisim::io {

/// The two headers: `tooth_angle_deg,time_s` (one row per tooth edge: its nominal angle and the
/// time it passed; missing teeth are absent rows) and `crank_angle_deg,speed_rpm` (angular speed
/// at angles). Angles of the first cylinder of the firing order, 0 at its firing TDC.
inline constexpr const char* kToothHeader = "tooth_angle_deg,time_s";
inline constexpr const char* kEncoderHeader = "crank_angle_deg,speed_rpm";

/// Reads a speed signal. Throws DataError naming the file, the line and the rule (header, not a
/// number, angles or times not ascending, a speed out of range, less than one engine cycle).
calibration::SpeedSignal LoadSpeedSignal(const std::string& path);

/// CSV text of tooth edges (angles [rad], times [s]) or of angular speeds (angles [rad], speeds
/// [rad/s]) in the file units of the two formats.
std::string ToothSignalCsv(const std::vector<double>& angle_rad, const std::vector<double>& time_s);
std::string EncoderSignalCsv(const std::vector<double>& angle_rad,
                             const std::vector<double>& speed_rad_s);

}  // namespace idisim::io
