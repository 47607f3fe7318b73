// Transient scenario loading.
// SPDX-License-Identifier: MIT
#include "io/scenario_json.h"

#include <filesystem>
#include <optional>

#include "core/errors.h"
#include "core/field.h"
#include "core/units.h"
#include "io/document.h"
#include "io/multi_model_json.h"
#include "io/schema.h"
#include "io/text.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;
using Pointer = Json::json_pointer;

/// A scenario file: the scenario's keys and the model overrides it may carry.
struct ScenarioFile {
  transient::Scenario scenario;
  std::optional<Json> model_overrides;

  template <typename Archive>
  void Serialize(Archive* a) {
    scenario.Serialize(a);
    a->Visit(Key("model_overrides")
                 .Doc("{\"/json/pointer\": value}: applied to the model before "
                      "the --set items"),
             &model_overrides);
  }
};

/// The rules across keys, checked on the finished struct.
void CheckScenario(const transient::Scenario& s, DocumentProblems* pr) {
  if (!(s.stall_speed_rad_s < s.speed_rad_s)) {
    const auto rpm = [](double w) { return FormatG(ToFileUnits(w, units::kRadSPerRpm, 0), 12); };
    pr->Add("/stop/stall_speed_rpm",
            "/stop/stall_speed_rpm = " + rpm(s.stall_speed_rad_s) +
                ": violated constraint stall_speed_rpm < /speed_rpm = " + rpm(s.speed_rad_s));
  }
  if (s.published)
    for (const auto& [figure, w] : *s.published)
      if (!(w.low <= w.high))
        pr->Add("/published/" + EscapeToken(figure) + "/high",
                "/published/" + figure + "/high = " + FormatG(w.high, 12) +
                    ": violated constraint high >= low = " + FormatG(w.low, 12));
}

/// The transient constants c_fr and c_comb live in the model (/friction/c_fr, /combustion/c_comb:
/// one home, which every run reads); a scenario that still gives them is told where they went, and
/// the keys are taken out so that the reader does not call them unknown as well.
void RefuseMovedKeys(Json* j, DocumentProblems* pr) {
  const auto it = j->find("transient");
  if (it == j->end() || !it->is_object()) return;
  const std::pair<const char*, const char*> moved[] = {{"c_fr", "/friction/c_fr"},
                                                       {"c_comb", "/combustion/c_comb"}};
  for (const auto& [key, home] : moved) {
    if (!it->contains(key)) continue;
    pr->Add(std::string("/transient/") + key,
            std::string("/transient/") + key + ": the scenario no longer has this key; it is the " +
                "model's " + home + " (give it in the model file, in /model_overrides or as " +
                "--set " + home + "=VALUE)");
    it->erase(key);
  }
  if (it->empty()) j->erase(it);
}

}  // namespace

LoadedScenario LoadScenario(const std::string& path, const std::string& model_override,
                            const std::vector<std::string>& sets,
                            const std::string& cylinder_model) {
  Json j = LoadJsonFile(path);
  RefuseOtherFileKind(j, path, "scenario");
  if (!j.is_object()) throw ConfigError(path + ": expected a JSON object at the top level");
  // Split the overrides: scenario keys first (an omitted key with a default is one), the rest
  // goes to the model.
  WriteDefaultsOfSets<ScenarioFile>(&j, sets);
  std::vector<std::string> scen_sets, model_sets;
  for (const std::string& item : sets) {
    const auto eq = item.find('=');
    const std::string ptr = eq == std::string::npos ? item : item.substr(0, eq);
    bool in_scenario = false;
    try {
      in_scenario = !ptr.empty() && ptr[0] == '/' && j.contains(Pointer(ptr));
    } catch (const Json::exception&) {
      in_scenario = false;
    }
    (in_scenario ? scen_sets : model_sets).push_back(item);
  }
  ApplyOverrides(j, scen_sets, path);

  const SetOrigins origins = OriginsOf(scen_sets);
  DocumentProblems problems(path, &origins);
  RefuseMovedKeys(&j, &problems);
  ScenarioFile file;
  ReadDocument(j, &file, &problems);
  if (problems.Empty()) CheckScenario(file.scenario, &problems);
  if (model_override.empty() && file.scenario.model_path.empty())
    problems.Add("/model",
                 "/model = \"\": violated constraint model is not empty (or give --model)");
  problems.ThrowIfAny();

  LoadedScenario out;
  out.scenario = file.scenario;
  transient::Scenario& s = out.scenario;
  std::string model = s.model_path;

  // The model path is relative to the scenario file.
  if (!model_override.empty()) {
    model = model_override;
  } else if (!fs::path(model).is_absolute()) {
    model = (fs::path(path).parent_path() / model).lexically_normal().string();
  }
  s.model_path = model;
  // The scenario's own model overrides first, then the command line's.
  std::vector<std::string> all_sets;
  if (file.model_overrides)
    all_sets = OverrideItems(*file.model_overrides, path + ": /model_overrides");
  all_sets.insert(all_sets.end(), model_sets.begin(), model_sets.end());
  Json mj = LoadJsonFile(model);
  try {
    if (IsMultiCylinderDocument(mj)) {
      LoadedMultiModel mm = MultiModelFromJson(mj, model, fs::path(model).parent_path().string(),
                                               all_sets, cylinder_model);
      mm.base.path = model;
      out.model = std::move(mm.base);
      out.multi = std::move(mm.config);
      out.multi_cylinder = true;
      out.cylinder_model_path = mm.cylinder_model_path;
      out.cylinder_provenance = mm.cylinder_provenance;
    } else {
      if (!cylinder_model.empty())
        throw ConfigError("--cylinder-model " + cylinder_model + ": the model " + model +
                          " is not a multi-cylinder model");
      out.model = LoadModel(model, all_sets, /*require_hardware=*/true);
    }
  } catch (const ConfigError& e) {
    // A --set key that neither file has: say that both were searched.
    std::string msg = e.what();
    const std::string missing = ": no such key in " + model;
    const auto at = msg.find(missing);
    if (at == std::string::npos) throw;
    msg.replace(at, missing.size(),
                ": no such key in the scenario " + path + " nor in its model " + model);
    throw ConfigError(msg);
  }
  out.model_sets = all_sets;
  out.scenario_json = j;
  return out;
}

Json schema::ScenarioBody() {
  Json root = SchemaWriter::Of<ScenarioFile>();
  Json& overrides = root["properties"]["model_overrides"];
  overrides["type"] = "object";
  overrides["propertyNames"]["pattern"] = "^/";
  return root;
}

std::vector<KeyRow> schema::ScenarioKeys() { return KeyTableWriter::RowsOf<ScenarioFile>(); }

}  // namespace idisim::io
