// Model files: JSON loading with strict validation, --set overrides, and the inverse mapping.
// SPDX-License-Identifier: MIT
//
// A model file holds every scalar of engine::VisitFields() at its JSON pointer, in the unit its key
// name carries (bore_mm, speed_rpm, ...): value_SI = value_file · scale + offset. Loading is strict
// (style guide §4): unknown keys, missing keys, wrong types, out-of-range values and violated
// cross-field rules are all idisim::ConfigError, with messages of the form
//   models/x.json: /geometry/bore_mm = -86: violated constraint bore_mm > 0
// The only free-form parts are the optional top-level objects "provenance" and "uncertainty", which
// the calibration writes and which are carried through unchanged. See docs/model_file.md.
#pragma once

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/engine_params.h"

namespace idisim::io {

/// The JSON type of all idisim files: keeps the key order of the file (stable output, diffs).
using Json = nlohmann::ordered_json;

/// A finite number as itself, anything else (NaN for "not computed", ±inf) as JSON null.
inline Json NumberOrNull(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

/// A model as loaded from a file.
struct LoadedModel {
  engine::EngineParams<double> params;
  Json provenance;   ///< top-level "provenance" object, null if absent (opaque)
  Json uncertainty;  ///< top-level "uncertainty" object, null if absent (opaque)
  std::string path;  ///< the file it came from ("" if not from a file)
};

/// Reads and parses a JSON file. Throws ConfigError naming the file (missing/unreadable file;
/// syntax error with line, column and the offending line; duplicate keys).
Json LoadJsonFile(const std::string& path);

/// Applies command-line overrides "/json/pointer=value" in order. The value is parsed as a JSON
/// literal when it parses (numbers, true/false, null, "quoted strings", arrays), else it is taken
/// as a plain string. The pointer must already exist in `j`, and the new value must be of the same
/// kind (number, string, boolean, array, object). Errors are ConfigError naming the --set item;
/// `file_label` names the document in "no such key" messages.
void ApplyOverrides(Json& j, const std::vector<std::string>& sets,
                    const std::string& file_label = "the model file");

/// Strict conversion of a parsed model document to SI parameters. `file_label` prefixes every
/// error message. For combustion_system "di" the IDI-only keys must be absent; the prechamber
/// volume is then 0, the prechamber wall temperature, Annand and Whitehouse–Way constants copy the
/// main-chamber values and the remaining prechamber scalars are 1.0 (unused).
LoadedModel ModelFromJson(const Json& j, const std::string& file_label);

/// Where --set values came from: pointer → the --set item (the last one per pointer, which is
/// the value that applies).
using SetOrigins = std::map<std::string, std::string>;
SetOrigins OriginsOf(const std::vector<std::string>& sets);

/// " (value from --set ITEM)" when `pointer` is, or lies under, a pointer of `origins`; "" else.
std::string OriginNote(const std::string& pointer, const SetOrigins* origins);

/// ModelFromJson for a document that --set items were applied to: a problem with one of their
/// values carries its OriginNote.
LoadedModel ModelFromJson(const Json& j, const std::string& file_label, const SetOrigins* origins);

/// LoadJsonFile + ApplyOverrides + ModelFromJson; `path` is the label of every message.
LoadedModel LoadModel(const std::string& path, const std::vector<std::string>& sets = {});

/// Inverse mapping: a document that ModelFromJson reads back to the same parameters. Values are
/// written with the shortest decimal that maps back to the same SI double, in the key order of
/// VisitFields. IDI-only keys are omitted for DI models.
Json ModelToJson(const engine::EngineParams<double>& m);
/// As above, plus the provenance and uncertainty blocks when they are not null.
Json ModelToJson(const LoadedModel& m);

/// SI value of a file value of field `f`: v · scale + offset.
double ToSi(double file_value, const engine::FieldInfo& f);
/// File value of an SI value: the shortest decimal v with ToSi(v) == si if there is one, else
/// (si − offset)/scale.
double ToFileUnits(double si, const engine::FieldInfo& f);

/// The registry entry of a scalar field by JSON pointer (e.g. for calibration recipes).
std::optional<engine::FieldInfo> FindField(const std::string& pointer);

/// Markdown table of every key of a model file (pointer, meaning, conversion, valid range, value in
/// `example`, flags), generated from VisitFields, for docs/model_file.md.
std::string ModelFieldsMarkdown(const engine::EngineParams<double>& example);

}  // namespace idisim::io
