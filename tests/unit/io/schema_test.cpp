// The JSON Schemas of docs/schema are the generated ones (idisim schema), and the generator reads
// the loaders' own tables (io/schema.h).
#include "io/schema.h"

#include <catch2/catch.hpp>
#include <fstream>
#include <iterator>
#include <string>

#include "core/errors.h"

namespace {

using idisim::io::Json;
const std::string kRoot = IDISIM_SOURCE_DIR;

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

TEST_CASE("docs/schema holds the generated schema of every file kind", "[io][schema]") {
  for (const std::string& kind : idisim::io::SchemaKinds()) {
    INFO("docs/schema/" << idisim::io::SchemaFileName(kind)
                        << " is stale or missing: rewrite it with "
                           "build/src/idisim schema --out docs/schema");
    const std::string shipped =
        ReadText(kRoot + "/docs/schema/" + idisim::io::SchemaFileName(kind));
    CHECK(shipped == idisim::io::JsonSchemaFor(kind).dump(2) + "\n");
  }
}

TEST_CASE("the schemas come from the loaders' tables", "[io][schema]") {
  const Json model = idisim::io::JsonSchemaFor("model");
  CHECK(model.at("$schema") == "https://json-schema.org/draft/2020-12/schema");
  // A registry row: its range and unit doc.
  const Json& bore = model.at("properties").at("geometry").at("properties").at("bore_mm");
  CHECK(bore.at("exclusiveMinimum") == 0);
  CHECK(bore.at("maximum") == 1000);
  // Each law's keys under its own "model".
  const Json& ht = model.at("properties").at("heat_transfer").at("properties").at("main");
  CHECK(ht.at("unevaluatedProperties") == false);
  CHECK(ht.at("allOf").size() >= 2);  // annand, woschni
  // The transient hardware is optional, as a whole.
  for (const Json& r : model.at("required")) CHECK(r != "governor");
  CHECK(model.at("dependentRequired").at("governor").size() == 2);
  // The recipe's keys are the loader's own list (asked of the loader).
  const Json recipe = idisim::io::JsonSchemaFor("recipe");
  for (const char* k : {"model", "measurements", "free", "per_point", "solver", "stages"})
    CHECK(recipe.at("properties").contains(k));
  CHECK(recipe.at("properties").at("solver").at("properties").contains("max_iterations"));
  // The measurement set's rows; a point's section keys may come from /defaults (none required).
  const Json set = idisim::io::JsonSchemaFor("measurement-set");
  const Json& operating = set.at("$defs").at("operating");
  CHECK(operating.at("properties").at("T_intake_K").at("maximum") == 600);
  CHECK_FALSE(operating.contains("required"));
  CHECK(operating.at("properties").at("exhaust").at("required").size() == 4);
  CHECK(set.at("properties").at("defaults").at("properties").at("operating").at("$ref") ==
        "#/$defs/operating");
  CHECK(set.at("$defs").at("processing").at("properties").at("pegging").at("type") ==
        Json::array({"object", "null"}));
  REQUIRE_THROWS_WITH(idisim::io::JsonSchemaFor("modle"),
                      Catch::Contains("unknown schema kind \"modle\" (kinds: model, multi-model"));
}
