// Number formatting for messages, descriptions and --set items.
// SPDX-License-Identifier: MIT
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace idisim::io {

/// printf("%.<digits>g") of v (17 digits round-trip a double exactly).
inline std::string FormatG(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

/// v rounded to `digits` significant digits (e.g. 1500.0000000000002 → 1500 for an echo of an
/// input that went through a unit conversion).
inline double RoundSignificant(double v, int digits) {
  return std::strtod(FormatG(v, digits).c_str(), nullptr);
}

}  // namespace idisim::io
