// A format-2 model document as format 1 had it, for the conversion tests: no /format_version, no
// law names, and (if asked) the never-used /mechanics/total_inertia_kg_m2 first in its block.
// SPDX-License-Identifier: MIT
#pragma once

#include "io/model_json.h"

namespace idisim::test {

/// A model document with the combustion law of format 1 (the publication's "whitehouse_way",
/// the only one format 1 had) in both chambers, with the constants the E-6 shipped with before
/// issue 12, and without a provenance block: what a format-1 file converts to.
inline io::Json WithPublicationCombustion(io::Json j) {
  const double k1[2] = {0.03, 0.012}, k2[2] = {1e8, 1e7};
  const char* chambers[2] = {"main", "prechamber"};
  for (int c = 0; c < 2; ++c)
    if (j.at("combustion").contains(chambers[c]))
      j["combustion"][chambers[c]] = {{"model", "whitehouse_way"},
                                      {"K1", k1[c]},
                                      {"K2", k2[c]},
                                      {"act_K", 12000},
                                      {"x", 0.4},
                                      {"y", 0.4}};
  j.erase("provenance");
  return j;
}

inline io::Json AsFormat1(io::Json j, bool with_total_inertia = false) {
  j.erase("format_version");
  for (const char* p : {"/heat_transfer/main", "/heat_transfer/prechamber", "/combustion/main",
                        "/combustion/prechamber", "/friction"}) {
    const io::Json::json_pointer ptr(p);
    if (j.contains(ptr)) j.at(ptr).erase("model");
  }
  if (with_total_inertia && j.contains("mechanics")) {
    io::Json mech = io::Json::object();
    mech["total_inertia_kg_m2"] = 1.5;
    for (auto it = j.at("mechanics").begin(); it != j.at("mechanics").end(); ++it)
      mech[it.key()] = it.value();
    j["mechanics"] = mech;
  }
  return j;
}

}  // namespace idisim::test
