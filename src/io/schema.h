// JSON Schemas (draft 2020-12) of idisim's input files, generated from the loaders' own field
// registries and key lists (docs/schema/README.md): `idisim schema KIND`, docs/schema/*.json.
// SPDX-License-Identifier: MIT
//
// Each loader builds the schema of its file kind from the tables it checks files against: the
// model's from the field registry and the explicit keys (model_json.cpp); the formats on the
// document layer (scenario, targets recipe, multi-cylinder file, calibration recipe, study,
// measurement set) from their rows (io/document.h). A key added to a loader thus appears in the
// schema. A schema says less than the loader (cross-field rules, files
// on disk, conditional sections are the loader's): a file that fails the schema fails the loader,
// not necessarily the other way round.
#pragma once

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/field.h"
#include "io/document.h"
#include "io/json.h"

namespace idisim::io {

/// The file kinds with a schema, in the order of docs/schema/README.md ("model", "multi-model",
/// "measurement-set", "recipe", "scenario", "study", "targets-recipe").
const std::vector<std::string>& SchemaKinds();

/// The complete schema of a file kind ($schema, $id, title, description). Throws ConfigError for
/// an unknown kind, naming the kinds.
Json JsonSchemaFor(const std::string& kind);

/// The key rows of a kind read by the document layer (io/document.h). Throws ConfigError for
/// another kind, naming the kinds that have them.
std::vector<KeyRow> KeyRowsFor(const std::string& kind);
/// The same as the Markdown table docs/ shows (`idisim schema KIND --keys`).
std::string KeyTableFor(const std::string& kind);

/// The file name of a kind's schema in docs/schema ("model.schema.json").
std::string SchemaFileName(const std::string& kind);

namespace schema {

/// {"type": "object", "properties": {k: {} ...}, "required": [...], "additionalProperties": false}:
/// an object that holds only `keys` (any value, until the caller refines a property).
Json ClosedObject(const std::vector<std::string>& keys,
                  const std::vector<std::string>& required = {});
inline Json ClosedObject(std::initializer_list<const char*> keys,
                         std::initializer_list<const char*> required = {}) {
  return ClosedObject(std::vector<std::string>(keys.begin(), keys.end()),
                      std::vector<std::string>(required.begin(), required.end()));
}

/// A number with the range and doc of a registry row (file units).
Json Number(const FieldInfo& f);
/// A number in [lo, hi] (either may be ±inf: no bound), with a description.
Json Number(double lo, double hi, const std::string& doc = "", bool lo_open = false,
            bool hi_open = false);
/// An integer in [lo, hi].
Json Integer(long long lo, long long hi, const std::string& doc = "");
/// A string, one of `values` (any string when empty).
Json String(const std::vector<std::string>& values = {}, const std::string& doc = "");

/// The schema bodies, each defined next to the loader whose tables it reads (without $schema,
/// $id and title, which JsonSchemaFor adds).
Json ModelFileBody();                      // model_json.cpp
Json MultiModelBody();                     // multi_model_json.cpp
Json MeasurementSetBody();                 // measurement_set_json.cpp
std::vector<KeyRow> MeasurementSetKeys();  // measurement_set_json.cpp
Json RecipeBody();                         // recipe_json.cpp
std::vector<KeyRow> RecipeKeys();          // recipe_json.cpp
Json ScenarioBody();                       // scenario_json.cpp
std::vector<KeyRow> ScenarioKeys();        // scenario_json.cpp
Json StudyBody();                          // study_json.cpp
std::vector<KeyRow> StudyKeys();           // study_json.cpp
Json TargetsRecipeBody();                  // governor_recipe_json.cpp
std::vector<KeyRow> TargetsRecipeKeys();   // governor_recipe_json.cpp

}  // namespace schema

}  // namespace idisim::io
