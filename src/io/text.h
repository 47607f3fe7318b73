// Number formatting for messages, descriptions and --set items.
// SPDX-License-Identifier: MIT
#pragma once

#include <cstdio>
#include <string>

namespace idisim::io {

/// printf("%.<digits>g") of v (17 digits round-trip a double exactly).
inline std::string FormatG(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

}  // namespace idisim::io
