// The schema of calibration recipes (schema::RecipeBody, io/schema.h), from the recipe loader.
// SPDX-License-Identifier: MIT
//
// recipe_json.cpp checks each object of a recipe against a key list written inline at the check.
// Rather than copy those lists, this asks the loader: it hands RecipeFromJson a small valid recipe
// with one unknown key in the object of interest and reads the loader's answer, "unknown key
// <pointer>/<key> (allowed: a, b, c)". A change of the loader's lists thus changes the schema (and
// the test that compares docs/schema with the generated schemas fails until they are rewritten).
#include <string>
#include <vector>

#include "core/errors.h"
#include "io/recipe_json.h"
#include "io/schema.h"

namespace idisim::io::schema {
namespace {

constexpr const char* kProbeKey = "idisim_schema_probe";

/// A minimal recipe the loader accepts up to its first model-dependent check.
Json MinimalRecipe() {
  Json r = Json::object();
  r["model"] = "model.json";
  r["measurements"] = "set.json";
  r["free"] =
      Json::array({Json{{"pointer", "/combustion/main/K1"}, {"lower", 0.01}, {"upper", 1}}});
  return r;
}

/// The keys the loader allows in the object at `pointer` of `doc` (which must hold that object).
std::vector<std::string> AllowedKeys(Json doc, const std::string& pointer) {
  doc[Json::json_pointer(pointer + "/" + kProbeKey)] = 0;
  const std::string marker = "unknown key " + pointer + "/" + kProbeKey + " (allowed: ";
  std::string message = "no error";
  try {
    RecipeFromJson(doc, "probe", ".");
  } catch (const ConfigError& e) {
    message = e.what();
    const std::size_t at = message.find(marker);
    const std::size_t end = message.find(')', at);
    if (at != std::string::npos && end != std::string::npos) {
      std::vector<std::string> keys;
      const std::string list = message.substr(at + marker.size(), end - at - marker.size());
      for (std::size_t pos = 0; pos <= list.size();) {
        const std::size_t comma = list.find(", ", pos);
        keys.push_back(
            list.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos));
        if (comma == std::string::npos) break;
        pos = comma + 2;
      }
      return keys;
    }
  }
  throw Error("idisim schema recipe: the recipe loader did not list the keys of " +
              (pointer.empty() ? std::string("/") : pointer) + " (" + message +
              "); src/io/recipe_schema.cpp needs updating");
}

/// A closed object of the keys the loader allows at `pointer` of `doc`.
Json Probed(const Json& doc, const std::string& pointer) {
  return ClosedObject(AllowedKeys(doc, pointer));
}

}  // namespace

Json RecipeBody() {
  const Json base = MinimalRecipe();
  auto with = [&](const std::string& pointer, const Json& value) {
    Json d = base;
    d[Json::json_pointer(pointer)] = value;
    return d;
  };
  Json root = Probed(base, "");
  for (const char* k : {"model", "measurements", "free"}) root["required"].push_back(k);
  Json& top = root["properties"];
  for (const char* k : {"description", "model", "measurements"})
    if (top.contains(k)) top[k] = String();
  // /free/i, and its prior.
  Json free = Probed(base, "/free/0");
  free["required"] = Json::array({"pointer"});
  if (free["properties"].contains("prior")) {
    const Json d = with("/free/0/prior", Json{{"sigma", 1}});
    free["properties"]["prior"] = Probed(d, "/free/0/prior");
    free["properties"]["prior"]["required"] = Json::array({"sigma"});
  }
  top["free"] = Json{{"type", "array"}, {"items", free}};
  // The nuisances ("nuisances", or its older name "per_point"): each true/false or an object.
  for (const char* key : {"nuisances", "per_point"}) {
    if (!top.contains(key)) continue;
    const std::string base_ptr = std::string("/") + key;
    Json pp = Probed(with(base_ptr, Json::object()), base_ptr);
    for (auto it = pp["properties"].begin(); it != pp["properties"].end(); ++it) {
      const std::string p = base_ptr + "/" + it.key();
      Json nuisance = Probed(with(p, Json::object()), p);
      if (nuisance["properties"].contains("prior")) {
        nuisance["properties"]["prior"] =
            Probed(with(p + "/prior", Json{{"sigma", 1}}), p + "/prior");
        nuisance["properties"]["prior"]["required"] = Json::array({"sigma"});
      }
      *it = Json{{"anyOf", {Json{{"type", "boolean"}}, nuisance}}};
    }
    top[key] = pp;
  }
  for (const char* k : {"window", "weights", "sigma", "solver", "predict", "gates", "multistart",
                        "cross_validate"}) {
    if (!top.contains(k)) continue;
    const std::string p = std::string("/") + k;
    Json doc = with(p, Json::object());
    if (std::string(k) == "predict") doc[Json::json_pointer(p + "/points")] = Json::array({"a"});
    top[k] = Probed(doc, p);
  }
  if (top.contains("predict")) top["predict"]["required"] = Json::array({"points"});
  if (top.contains("cross_validate")) top["cross_validate"]["required"] = Json::array({"folds"});
  if (top.contains("loss")) {
    Json loss = Probed(with("/loss", Json{{"type", "huber"}}), "/loss");
    loss["required"] = Json::array({"type"});
    top["loss"] = Json{{"anyOf", {Json{{"type", "string"}}, loss}}};
  }
  if (top.contains("stages")) {
    Json stage = Probed(with("/stages", Json::array({Json{{"free", "all"}}})), "/stages/0");
    stage["required"] = Json::array({"free"});
    top["stages"] = Json{{"type", "array"}, {"items", stage}};
  }
  return root;
}

}  // namespace idisim::io::schema
