// `idisim convert-model`: format-1 files to format 2, single- and multi-cylinder.
// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/model_json.h"
#include "io/multi_model_json.h"
#include "support/cli.h"
#include "support/format1.h"

namespace {
namespace fs = std::filesystem;
using idisim::io::Json;
using idisim::test::RunCli;

const std::string kRoot = IDISIM_SOURCE_DIR;

void Write(const fs::path& p, const Json& j) { std::ofstream(p) << j.dump(2); }

}  // namespace

TEST_CASE("convert-model writes a format-2 file that loads, and refuses a format-2 input",
          "[cli][convert]") {
  const fs::path dir = idisim::test::FreshDir("convert_model");
  fs::create_directories(dir);
  // A format-1 E-6: the shipped file with format 1's combustion law, without its format-2 keys.
  const Json e6 = idisim::test::WithPublicationCombustion(
      idisim::io::LoadJsonFile(kRoot + "/models/ricardo-e6/engine.json"));
  const Json v1 = idisim::test::AsFormat1(e6);
  Write(dir / "old.json", v1);
  std::string err;
  // Loading it directly is refused with the command.
  CHECK(RunCli("simulate " + (dir / "old.json").string() + " --out " + (dir / "sim").string(),
               &err) == 2);
  CHECK(err.find("idisim convert-model") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "sim"));
  CHECK(RunCli("convert-model " + (dir / "old.json").string() + " --out " +
                   (dir / "new.json").string(),
               &err) == 0);
  CHECK(err.find("added /heat_transfer/main/model = \"annand\"") != std::string::npos);
  CHECK(idisim::io::LoadJsonFile((dir / "new.json").string()) == e6);
  // A format-2 input, or an output onto the input: exit 2, nothing written.
  CHECK(RunCli("convert-model " + (dir / "new.json").string() + " --out " +
                   (dir / "again.json").string(),
               &err) == 2);
  CHECK(err.find("not a format 1 file") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "again.json"));
  CHECK(RunCli("convert-model " + (dir / "old.json").string() + " --out " +
                   (dir / "old.json").string(),
               &err) == 2);
}

TEST_CASE("convert-model factors a four-cylinder file into a reference and its overrides",
          "[cli][convert]") {
  const fs::path dir = idisim::test::FreshDir("convert_multi");
  fs::create_directories(dir / "e6");
  fs::create_directories(dir / "four");
  const Json e6 = idisim::test::WithPublicationCombustion(
      idisim::io::LoadJsonFile(kRoot + "/models/ricardo-e6/engine.json"));
  Write(dir / "e6" / "engine.json", e6);
  // The format-1 four-cylinder file: the E-6 values with its two differences, and its own objects.
  Json v1 = idisim::test::AsFormat1(e6);
  v1["boundary"]["p_exhaust_bar"] = 1.013;
  v1["numerics"]["coarse_step_deg"] = 1.2;
  const Json four = idisim::io::LoadJsonFile(kRoot + "/models/ricardo-e6-4cyl/engine.json");
  for (const char* k : {"name", "description", "multi_cylinder", "manifolds", "cylinders"})
    v1[k] = four.at(k);
  Write(dir / "four" / "old.json", v1);
  std::string err;
  CHECK(RunCli("convert-model " + (dir / "four" / "old.json").string() + " --cylinder-model " +
                   (dir / "e6" / "engine.json").string() + " --out " +
                   (dir / "four" / "engine.json").string(),
               &err) == 0);
  INFO(err);
  const Json v2 = idisim::io::LoadJsonFile((dir / "four" / "engine.json").string());
  CHECK(v2.at("cylinder_model") == "../e6/engine.json");
  CHECK(v2.at("overrides") ==
        Json::parse(R"({"/boundary/p_exhaust_bar": 1.013, "/numerics/coarse_step_deg": 1.2})"));
  // It loads, and is the shipped file but for the reference's path.
  const auto m = idisim::io::LoadMultiModel((dir / "four" / "engine.json").string());
  CHECK(m.config.CylinderCount() == 4);
  Json shipped = four;
  shipped["cylinder_model"] = "../e6/engine.json";
  CHECK(v2 == shipped);
  // Without a reference the shared values go inline.
  CHECK(RunCli("convert-model " + (dir / "four" / "old.json").string() + " --out " +
                   (dir / "four" / "inline.json").string(),
               &err) == 0);
  const Json in = idisim::io::LoadJsonFile((dir / "four" / "inline.json").string());
  CHECK(in.at("cylinder_model").is_object());
  CHECK(
      idisim::io::LoadMultiModel((dir / "four" / "inline.json").string()).config.CylinderCount() ==
      4);
}
