// Multi-cylinder model files: a single-cylinder model document (every key of docs/model_file.md,
// the values every cylinder shares) plus the objects "multi_cylinder", "manifolds" and
// "cylinders" (per-cylinder values). Strict like the single-cylinder loader.
// SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <vector>

#include "io/model_json.h"
#include "multicyl/config.h"

namespace idisim::io {

struct LoadedMultiModel {
  LoadedModel base;  ///< the shared (per-cylinder base) values
  multicyl::EngineConfig config;
};

/// True when the document is a multi-cylinder model (it has a top-level "cylinders").
bool IsMultiCylinderDocument(const Json& j);

/// Strict conversion; errors name `file_label`, the JSON pointer and the rule.
LoadedMultiModel MultiModelFromJson(const Json& j, const std::string& file_label);

/// The same for a document that --set items were applied to: a problem with one of their values
/// says so, "(value from --set /ptr=value)", as for single-cylinder models.
LoadedMultiModel MultiModelFromJson(const Json& j, const std::string& file_label,
                                    const SetOrigins* origins);

/// LoadJsonFile + ApplyOverrides (e.g. /cylinders/2/static_injection_deg_btdc=10) + the above.
LoadedMultiModel LoadMultiModel(const std::string& path, const std::vector<std::string>& sets = {});

/// The cross-field rules that involve the cylinder's values (each manifold at least one
/// cylinder's maximum volume; every static injection after IVC; at least one cylinder equal to the
/// shared injection values, the healthy reference). Problems are appended as messages prefixed by
/// `label`. Run again when the cylinder values are replaced (`transient --cylinder-model`).
void CheckMultiModel(const engine::EngineParams<double>& base, const multicyl::EngineConfig& c,
                     const std::string& label, std::vector<std::string>* problems);

/// Inverse mapping (canonical file form).
Json MultiModelToJson(const LoadedMultiModel& m);

/// Markdown table of the multi-cylinder keys for docs/model_file.md.
std::string MultiModelFieldsMarkdown();

}  // namespace idisim::io
