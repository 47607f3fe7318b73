// Multi-cylinder model files (see multi_model_json.h).
// SPDX-License-Identifier: MIT
#include "io/multi_model_json.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <variant>

#include "core/errors.h"
#include "core/units.h"
#include "engine/integrate.h"
#include "io/document.h"
#include "io/schema.h"
#include "io/text.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;
using Pointer = Json::json_pointer;

/// A multi-cylinder model file: its own keys, the arrangement (multicyl::EngineConfig's rows)
/// and the opaque blocks.
struct MultiModelDoc {
  int format_version = 0;
  std::string name, description;
  std::optional<std::variant<std::string, Json>> cylinder_model;
  std::optional<Json> overrides, provenance, uncertainty;
  multicyl::EngineConfig config;

  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("format_version").Doc("model-file format version (2)"), &format_version);
    a->Visit(Key("name").NonEmpty().Doc("name of the engine"), &name);
    a->Visit(Key("description").Doc("description of the engine"), &description);
    a->Visit(Key("cylinder_model")
                 .Doc("the cylinder model every cylinder shares: a single-cylinder model file "
                      "with the transient hardware (relative to this file), or that model inline "
                      "(required unless --cylinder-model names one)"),
             &cylinder_model);
    a->Visit(Key("overrides")
                 .Doc("values of the cylinder model that differ for this engine, "
                      "{\"/json/pointer\": value}"),
             &overrides);
    config.Serialize(a);
    a->Visit(Key("provenance").Doc("where the values come from (opaque)"), &provenance);
    a->Visit(Key("uncertainty").Doc("uncertainty of calibrated values (opaque)"), &uncertainty);
  }
};

/// At most this many cylinders.
constexpr std::size_t kMaxCylinders = 16;

/// The rules across this file's keys, on the finished document.
void CheckMultiDocument(const MultiModelDoc& d, const std::string& cylinder_model,
                        DocumentProblems* pr) {
  if (d.format_version != kModelFormatVersion)
    pr->Add("/format_version",
            "/format_version = " + std::to_string(d.format_version) +
                ": violated constraint format_version = " + std::to_string(kModelFormatVersion));
  const auto& c = d.config;
  if (c.cylinders.size() > kMaxCylinders)
    pr->Add("/cylinders", "/cylinders: " + std::to_string(c.cylinders.size()) +
                              " entries: violated constraint at most " +
                              std::to_string(kMaxCylinders) + " cylinders");
  std::vector<int> sorted = c.firing_order;
  std::sort(sorted.begin(), sorted.end());
  bool perm = sorted.size() == c.cylinders.size();
  for (std::size_t i = 0; perm && i < sorted.size(); ++i) perm = sorted[i] == int(i) + 1;
  if (!perm) {
    std::string order;
    for (int k : c.firing_order) order += (order.empty() ? "" : ",") + std::to_string(k);
    pr->Add("/multi_cylinder/firing_order",
            "/multi_cylinder/firing_order = [" + order +
                "]: violated constraint: a permutation of the cylinder numbers 1.." +
                std::to_string(c.cylinders.size()) + " (one per entry of /cylinders)");
  }
  if (cylinder_model.empty() && !d.cylinder_model)
    pr->Add("/cylinder_model",
            "missing key /cylinder_model (the cylinder model every cylinder "
            "shares: a model file, or the model inline)");
  if (d.cylinder_model) {
    const Json* inline_model = std::get_if<Json>(&*d.cylinder_model);
    if (inline_model != nullptr && !inline_model->is_object())
      pr->Add("/cylinder_model",
              "/cylinder_model: expected a file name or an object, got " + JsonGot(*inline_model));
  }
}

/// The pointers of a flattened document, with array elements folded into their array.
std::map<std::string, Json> Leaves(const Json& doc) {
  std::map<std::string, Json> out;
  const Json flat = doc.flatten();
  for (auto it = flat.begin(); it != flat.end(); ++it) {
    std::string p = it.key();
    // The first numeric token starts an array: keep the array as one value.
    std::size_t pos = 0;
    std::string root;
    while (pos != std::string::npos) {
      const std::size_t next = p.find('/', pos + 1);
      const std::string tok =
          p.substr(pos + 1, next == std::string::npos ? std::string::npos : next - pos - 1);
      if (!tok.empty() && std::all_of(tok.begin(), tok.end(), ::isdigit)) break;
      root = p.substr(0, next);
      pos = next;
    }
    out[root] = doc.at(Pointer(root));
  }
  return out;
}

}  // namespace

bool IsMultiCylinderDocument(const Json& j) { return j.is_object() && j.contains("cylinders"); }

LoadedMultiModel MultiModelFromJson(const Json& j_in, const std::string& label,
                                    const std::string& dir, const std::vector<std::string>& sets,
                                    const std::string& cylinder_model) {
  if (!IsMultiCylinderDocument(j_in)) {
    RefuseOtherFileKind(j_in, label, "multi-cylinder model");
    throw ConfigError(label + ": not a multi-cylinder model (no top-level \"cylinders\" array)");
  }
  if (!j_in.contains("format_version"))
    throw ConfigError(label +
                      ": a format 1 multi-cylinder model file (no /format_version); this idisim "
                      "reads format " +
                      std::to_string(kModelFormatVersion) +
                      ": convert it with: idisim convert-model " + label +
                      " [--cylinder-model CYLINDER.json] --out NEW.json (docs/model_file.md, "
                      "\"Format versions\")");
  // --set items: to this document when it has the pointer, else to the cylinder model.
  std::vector<std::string> own_sets, cyl_sets;
  for (const std::string& item : sets) {
    const std::string ptr = item.substr(0, item.find('='));
    bool here = false;
    try {
      here = !ptr.empty() && ptr[0] == '/' && j_in.contains(Pointer(ptr));
    } catch (const Json::exception&) {
      here = false;
    }
    (here ? own_sets : cyl_sets).push_back(item);
  }
  Json j = j_in;
  ApplyOverrides(j, own_sets, label);
  const SetOrigins own_origins = OriginsOf(own_sets);
  DocumentProblems pr(label, &own_origins);
  MultiModelDoc d;
  ReadDocument(j, &d, &pr);
  if (pr.Empty()) CheckMultiDocument(d, cylinder_model, &pr);
  LoadedMultiModel out;
  out.document = j;
  out.config = d.config;
  const multicyl::EngineConfig& c = out.config;

  // The cylinder model: a file (relative to this one) or inline, then /overrides, then --set.
  Json cyl_doc;
  std::string cyl_label;
  if (!cylinder_model.empty()) {
    out.cylinder_model_path = cylinder_model;
  } else if (d.cylinder_model) {
    if (const auto* file = std::get_if<std::string>(&*d.cylinder_model)) {
      const fs::path p(*file);
      out.cylinder_model_path =
          p.is_absolute() ? p.string() : (fs::path(dir) / p).lexically_normal().string();
    } else if (std::get<Json>(*d.cylinder_model).is_object()) {
      cyl_doc = std::get<Json>(*d.cylinder_model);
      cyl_label = label + " /cylinder_model";
    }
  }
  if (cyl_doc.is_null() && out.cylinder_model_path.empty()) pr.ThrowIfAny();
  if (!out.cylinder_model_path.empty()) {
    cyl_doc = LoadJsonFile(out.cylinder_model_path);
    cyl_label = out.cylinder_model_path + " (cylinder model of " + label + ")";
  }
  SetOrigins origins;
  std::vector<std::string> override_items;
  if (d.overrides) {
    override_items = OverrideItems(*d.overrides, label + ": /overrides");
    for (const auto& [p, item] : OriginsOf(override_items)) origins[p] = "/overrides of " + label;
  }
  InsertOptionalKeys(cyl_doc, override_items);
  InsertOptionalKeys(cyl_doc, cyl_sets);
  ApplyOverrides(cyl_doc, override_items, cyl_label, label + ": /overrides entry ");
  ApplyOverrides(cyl_doc, cyl_sets, label + " nor in its cylinder model " + cyl_label);
  for (const auto& [p, item] : OriginsOf(cyl_sets)) origins[p] = item;
  try {
    out.base = ModelFromJson(cyl_doc, cyl_label, &origins, /*require_hardware=*/true);
  } catch (const ConfigError& e) {
    pr.AddLine(e.what());  // reported with the problems of this file
    pr.ThrowIfAny();
  }
  out.cylinder_provenance = out.base.provenance;
  out.base.model.config.name = d.name;
  out.base.model.config.description = d.description;
  out.base.provenance = d.provenance.value_or(Json());
  out.base.uncertainty = d.uncertainty.value_or(Json());
  if (pr.Empty()) {
    std::vector<std::string> rules;
    CheckMultiModel(out.base.model, c, label, &rules);
    for (const std::string& line : rules) pr.AddLine(line);
  }
  pr.ThrowIfAny();
  return out;
}

void CheckMultiModel(const engine::EngineModel& model, const multicyl::EngineConfig& c,
                     const std::string& label, std::vector<std::string>* problems) {
  const engine::ModelConfig& base = model.config;
  // The cylinder–manifold exchange is sequential (each cylinder sees the manifold frozen over its
  // step), which is stable when the manifold's capacity exceeds the cylinder's:
  // V_manifold >= V_max of one cylinder (docs/multicylinder.md).
  const auto& g = model.cylinder.geometry;
  const double v_max = g.SweptVolume() * g.compression_ratio / (g.compression_ratio - 1.0);
  for (const char* which : {"intake", "exhaust"}) {
    const auto& mp = std::string(which) == "intake" ? c.intake : c.exhaust;
    if (mp.volume_m3 < v_max)
      problems->push_back(
          label + ": /manifolds/" + which + "/volume_L = " + FormatG(mp.volume_m3 * 1e3, 6) +
          ": violated constraint volume_L >= V_max of one cylinder = " + FormatG(v_max * 1e3, 4) +
          " L (stability of the sequential exchange)");
  }
  // Every static injection lies in the cycle after IVC (an earlier event would be lost at the
  // restart of the cycle).
  const double ivc = engine::IvcAngle(base);
  for (int i = 0; i < c.CylinderCount(); ++i)
    if (!(c.cylinders[i].static_timing_rad > ivc))
      problems->push_back(label + ": /cylinders/" + std::to_string(i) +
                          "/static_injection_deg_btdc = " +
                          FormatG(-c.cylinders[i].static_timing_rad / units::kRadPerDeg, 6) +
                          ": violated constraint: injection after IVC (" +
                          FormatG(-ivc / units::kRadPerDeg, 6) + " deg BTDC)");
  // The shared injection values define the healthy reference engine (the load scale); at least
  // one cylinder must have them, or the reference is an engine that is not there.
  bool any_healthy = false;
  for (const auto& o : c.cylinders)
    any_healthy =
        any_healthy || (o.static_timing_rad == base.injection.static_timing_rad &&
                        o.delay_s == base.injection.delay_s && o.fuel_delivery_factor == 1.0);
  if (!any_healthy && !c.cylinders.empty())
    problems->push_back(
        label + ": /injection/static_timing_deg_btdc = " +
        FormatG(-base.injection.static_timing_rad / units::kRadPerDeg, 6) +
        ", /injection/delay_ms = " + FormatG(base.injection.delay_s * 1e3, 6) +
        ": violated constraint: at least one entry of /cylinders has these values and "
        "fuel_delivery_factor 1 (the healthy reference of the load scale); change the "
        "per-cylinder values under /cylinders/<i>/ instead");
}

LoadedMultiModel LoadMultiModel(const std::string& path, const std::vector<std::string>& sets,
                                const std::string& cylinder_model) {
  const Json j = LoadJsonFile(path);
  LoadedMultiModel m =
      MultiModelFromJson(j, path, fs::path(path).parent_path().string(), sets, cylinder_model);
  m.base.path = path;
  return m;
}

Json MultiCylinderObjects(const multicyl::EngineConfig& c) { return DocumentWriter::Of(c); }

Json MultiModelToJson(const LoadedMultiModel& m) {
  Json out = Json::object();
  out["format_version"] = kModelFormatVersion;
  out["name"] = m.base.model.config.name;
  out["description"] = m.base.model.config.description;
  for (const char* k : {"cylinder_model", "overrides"})
    if (m.document.contains(k)) out[k] = m.document.at(k);
  const Json objects = MultiCylinderObjects(m.config);
  for (auto it = objects.begin(); it != objects.end(); ++it) out[it.key()] = it.value();
  for (const char* k : {"provenance", "uncertainty"})
    if (m.document.contains(k)) out[k] = m.document.at(k);
  return out;
}

Json ConvertMultiModelFormat1(const Json& v1, const std::string& label, const Json* reference,
                              const std::string& reference_as, std::vector<std::string>* notes) {
  if (!IsMultiCylinderDocument(v1)) throw ConfigError(label + ": not a multi-cylinder model");
  if (v1.contains("format_version"))
    throw ConfigError(label + ": /format_version = " + v1.at("format_version").dump() +
                      ": not a format 1 file (format 1 files have no /format_version)");
  auto note = [&](const std::string& s) {
    if (notes) notes->push_back(s);
  };
  Json shared = v1;
  for (const char* k : {"cylinders", "multi_cylinder", "manifolds", "provenance", "uncertainty"})
    shared.erase(k);
  Json cyl = ConvertModelFormat1(shared, label, notes);
  Json out = Json::object();
  out["format_version"] = kModelFormatVersion;
  out["name"] = v1.contains("name") ? v1.at("name") : Json("");
  out["description"] = v1.contains("description") ? v1.at("description") : Json("");
  if (!reference) {
    out["cylinder_model"] = cyl;
    note("the shared values became the inline /cylinder_model");
  } else {
    if (!reference->is_object() || !reference->contains("format_version"))
      throw ConfigError(reference_as + ": the cylinder model must be a format-2 model file");
    out["cylinder_model"] = reference_as;
    Json ov = Json::object();
    const auto mine = Leaves(cyl);
    const auto theirs = Leaves(*reference);
    for (const auto& [p, v] : mine) {
      if (p == "/name" || p == "/description" || p == "/format_version") continue;
      const auto t = theirs.find(p);
      if (t == theirs.end())
        throw ConfigError(label + ": " + p + " is not a key of " + reference_as +
                          ": it cannot be expressed as an override of it");
      if (t->second != v) {
        ov[p] = v;
        note("override " + p + " = " + v.dump() + " (" + reference_as + ": " + t->second.dump() +
             ")");
      }
    }
    for (const auto& [p, v] : theirs)
      if (!mine.count(p) && p.rfind("/provenance", 0) != 0 && p.rfind("/uncertainty", 0) != 0)
        note(p + " comes from " + reference_as + " (" + v.dump() + ")");
    out["overrides"] = ov;
  }
  for (const char* k : {"multi_cylinder", "manifolds", "cylinders", "provenance", "uncertainty"})
    if (v1.contains(k)) out[k] = v1.at(k);
  return out;
}

std::string MultiModelFieldsMarkdown() { return KeyTableWriter::Of<MultiModelDoc>(); }

Json schema::MultiModelBody() {
  Json root = SchemaWriter::Of<MultiModelDoc>();
  Json& top = root["properties"];
  top["format_version"]["const"] = kModelFormatVersion;
  top["cylinders"]["maxItems"] = kMaxCylinders;
  top["overrides"]["type"] = "object";
  top["overrides"]["propertyNames"]["pattern"] = "^/";
  for (const char* k : {"provenance", "uncertainty"}) top[k]["type"] = "object";
  // An inline cylinder model is a model file (model.schema.json).
  top["cylinder_model"] =
      Json{{"type", {"string", "object"}}, {"description", top["cylinder_model"]["description"]}};
  return root;
}

}  // namespace idisim::io
