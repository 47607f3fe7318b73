// Transient scenario files: strict JSON loading with --set overrides that reach the model too.
// SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <vector>

#include "io/model_json.h"
#include "transient/scenario.h"

namespace idisim::io {

/// A scenario with its engine model, both after the overrides.
struct LoadedScenario {
  transient::Scenario scenario;
  LoadedModel model;
  Json scenario_json;  ///< the scenario document after overrides (for provenance)
};

/// Loads SCENARIO.json. `model_override` (if not empty) replaces the scenario's /model. Each
/// `--set /pointer=value` goes to the scenario when the pointer exists there, otherwise to the
/// engine model (where it must exist). Errors name the file, the pointer and the rule.
LoadedScenario LoadScenario(const std::string& path, const std::string& model_override,
                            const std::vector<std::string>& sets);

}  // namespace idisim::io
