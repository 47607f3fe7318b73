// Calibration recipes (see recipe.h; the JSON reader is io/recipe_json.cpp).
// SPDX-License-Identifier: MIT
#include "calibration/recipe.h"

namespace idisim::calibration {

const char* NuisanceName(Nuisance n) {
  switch (n) {
    case Nuisance::kPegBar:
      return "peg_offset_bar";
    case Nuisance::kPegPreBar:
      return "peg_offset_pre_bar";
    case Nuisance::kTdcDeg:
      return "tdc_offset_deg";
    case Nuisance::kIvcTempK:
      return "ivc_temperature_K";
    case Nuisance::kIvcPressBar:
      return "ivc_pressure_bar";
    default:
      return "?";
  }
}

std::optional<Nuisance> NuisanceByName(const std::string& name) {
  for (int i = 0; i < static_cast<int>(Nuisance::kCount); ++i)
    if (name == NuisanceName(static_cast<Nuisance>(i))) return static_cast<Nuisance>(i);
  return std::nullopt;
}

const char* ScopeName(Scope s) {
  switch (s) {
    case Scope::kPoint:
      return "point";
    case Scope::kSession:
      return "session";
    default:
      return "engine";
  }
}

}  // namespace idisim::calibration
