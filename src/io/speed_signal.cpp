// Crank-speed signal files (see speed_signal.h).
// SPDX-License-Identifier: MIT
#include "io/speed_signal.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/errors.h"
#include "core/units.h"
#include "io/files.h"
#include "io/json.h"
#include "io/text.h"

namespace idisim::io {
namespace {

constexpr unsigned long long kMaxBytes = 200ull << 20;
constexpr std::size_t kMaxRows = 5'000'000;

bool ParseNumber(const std::string& s, double* x) {
  if (s.empty()) return false;
  const char* b = s.c_str();
  char* end = nullptr;
  errno = 0;
  *x = std::strtod(b, &end);
  while (*end == ' ' || *end == '\t') ++end;
  return end != b && *end == '\0' && errno != ERANGE && std::isfinite(*x);
}

std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  std::size_t a = 0;
  while (a < s.size() && (s[a] == ' ' || s[a] == '\t')) ++a;
  return s.substr(a);
}

}  // namespace

calibration::SpeedSignal LoadSpeedSignal(const std::string& path) {
  RequireRegularFile(path, "speed signal");
  RequireFileSizeAtMost(path, kMaxBytes, "speed signal");
  const std::string text = ReadFileToString(path);
  // Another of idisim's files (a model given where the signal goes) is named as such.
  const std::size_t first = text.find_first_not_of(" \t\r\n");
  if (first != std::string::npos && text[first] == '{') {
    const Json j = Json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (!j.is_discarded()) RefuseOtherFileKind(j, path, "speed signal");
  }
  const auto fail = [&](std::size_t line, const std::string& msg) -> void {
    throw DataError(path + ": line " + std::to_string(line) + ": " + msg);
  };
  std::vector<double> a, b;
  std::vector<std::size_t> lines;
  std::string header;
  std::size_t pos = 0, line = 0;
  while (pos < text.size()) {
    std::size_t e = text.find('\n', pos);
    if (e == std::string::npos) e = text.size();
    const std::string l = Trim(text.substr(pos, e - pos));
    pos = e + 1;
    ++line;
    if (line == 1) {
      header = l;
      if (header != kToothHeader && header != kEncoderHeader)
        fail(1, "header \"" + header.substr(0, 80) + "\": expected \"" + kToothHeader +
                    "\" (tooth-edge times of a toothed wheel) or \"" + kEncoderHeader +
                    "\" (angular speed of an encoder)");
      continue;
    }
    if (l.empty()) continue;
    const std::size_t comma = l.find(',');
    if (comma == std::string::npos || l.find(',', comma + 1) != std::string::npos)
      fail(line, "expected two comma-separated numbers (" + header + "), got \"" + l.substr(0, 80) +
                     "\"");
    double x = 0, y = 0;
    if (!ParseNumber(Trim(l.substr(0, comma)), &x))
      fail(line, "\"" + l.substr(0, comma) + "\" is not a finite number (" +
                     header.substr(0, header.find(',')) + ")");
    if (!ParseNumber(Trim(l.substr(comma + 1)), &y))
      fail(line, "\"" + l.substr(comma + 1) + "\" is not a finite number (" +
                     header.substr(header.find(',') + 1) + ")");
    if (a.size() >= kMaxRows) fail(line, "more than " + std::to_string(kMaxRows) + " rows");
    if (!a.empty() && !(x > a.back()))
      fail(line, header.substr(0, header.find(',')) + " = " + FormatG(x, 10) +
                     ": violated constraint angles ascending (previous row " +
                     FormatG(a.back(), 10) + ")");
    a.push_back(x);
    b.push_back(y);
    lines.push_back(line);
  }
  if (header.empty()) throw DataError(path + ": empty file (expected a header line)");
  const bool teeth = header == kToothHeader;
  calibration::SpeedSignal s;
  s.intervals = teeth;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (teeth) {
      if (k > 0 && !(b[k] > b[k - 1]))
        fail(lines[k], "time_s = " + FormatG(b[k], 12) +
                           ": violated constraint times ascending (previous row " +
                           FormatG(b[k - 1], 12) + ")");
      if (k == 0) continue;
      const double w = (a[k] - a[k - 1]) * units::kRadPerDeg / (b[k] - b[k - 1]);
      if (!(w < 20000 * units::kRadSPerRpm))
        fail(lines[k], "the speed from the previous edge is " + FormatG(w / units::kRadSPerRpm, 6) +
                           " rpm: above 20000 rpm");
      s.from_rad.push_back(a[k - 1] * units::kRadPerDeg);
      s.to_rad.push_back(a[k] * units::kRadPerDeg);
      s.speed_rad_s.push_back(w);
    } else {
      if (!(b[k] > 0 && b[k] < 20000))
        fail(lines[k],
             "speed_rpm = " + FormatG(b[k], 10) + ": violated constraint 0 < speed_rpm < 20000");
      s.from_rad.push_back(a[k] * units::kRadPerDeg);
      s.to_rad.push_back(a[k] * units::kRadPerDeg);
      s.speed_rad_s.push_back(b[k] * units::kRadSPerRpm);
    }
  }
  if (s.speed_rad_s.size() < 8)
    throw DataError(path + ": " + std::to_string(s.speed_rad_s.size()) +
                    (teeth ? " tooth intervals" : " samples") + ": at least 8");
  double span = a.back() - a.front();  // samples at angles cover their spacing beyond the last
  if (!teeth) span *= static_cast<double>(a.size()) / static_cast<double>(a.size() - 1);
  if (span < 720.0 - 1e-6)
    throw DataError(path + ": the signal covers " + FormatG(span, 6) +
                    "° of crank angle (lines 2-" + std::to_string(lines.back()) +
                    "); diagnose needs at least one engine cycle, 720°");
  return s;
}

std::string ToothSignalCsv(const std::vector<double>& angle_rad,
                           const std::vector<double>& time_s) {
  std::string out = std::string(kToothHeader) + "\n";
  char buf[96];
  for (std::size_t k = 0; k < angle_rad.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%.6f,%.9f\n", angle_rad[k] / units::kRadPerDeg, time_s[k]);
    out += buf;
  }
  return out;
}

std::string EncoderSignalCsv(const std::vector<double>& angle_rad,
                             const std::vector<double>& speed_rad_s) {
  std::string out = std::string(kEncoderHeader) + "\n";
  char buf[96];
  for (std::size_t k = 0; k < angle_rad.size(); ++k) {
    std::snprintf(buf, sizeof buf, "%.6f,%.6f\n", angle_rad[k] / units::kRadPerDeg,
                  speed_rad_s[k] / units::kRadSPerRpm);
    out += buf;
  }
  return out;
}

}  // namespace idisim::io
