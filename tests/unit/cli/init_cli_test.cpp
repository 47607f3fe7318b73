// End-to-end checks of `idisim init`: the files it writes load with the project's own loaders and
// run (simulate, analyze, calibrate), a transient (transient, study, fit-targets) says what the
// steady model lacks, and bad arguments write nothing.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>

#include "io/measurements.h"
#include "io/model_json.h"
#include "io/recipe_json.h"
#include "support/cli.h"

namespace {

namespace fs = std::filesystem;
using Catch::Contains;
using idisim::test::FreshDir;
using idisim::test::RunCli;

const std::string kIdiArgs =
    "init --template idi --bore-mm 90 --stroke-mm 100 --con-rod-mm 170 --compression-ratio 21 "
    "--speed-rpm 1800 --name test-idi";
const std::string kDiArgs =
    "init --template di --bore-mm 95.123 --stroke-mm 110 --con-rod-mm 180 --compression-ratio 18 "
    "--speed-rpm 2000 --fuel-mg 20 --name test-di";

}  // namespace

TEST_CASE("init writes files that load and simulate for both templates", "[cli][init]") {
  for (const auto& [args, idi] : {std::pair{kIdiArgs, true}, std::pair{kDiArgs, false}}) {
    const fs::path out = FreshDir(idi ? "init_idi" : "init_di");
    std::string err;
    REQUIRE(RunCli(args + " --out " + out.string(), &err) == 0);
    for (const char* f : {"engine.json", "README.md", "calibration.json", "measurements/set.json",
                          "measurements/example.csv"})
      CHECK(fs::is_regular_file(out / f));
    const idisim::io::LoadedModel m = idisim::io::LoadModel((out / "engine.json").string());
    CHECK(m.model.HasPrechamber() == idi);
    CHECK_FALSE(m.hardware.has_value());  // a steady model: no transient hardware
    const auto& g = m.model.cylinder.geometry;
    CHECK(g.bore_m == Approx(idi ? 0.090 : 0.095123));  // as given, not rounded
    CHECK(g.stroke_m == Approx(idi ? 0.100 : 0.110));
    CHECK(g.con_rod_m == Approx(idi ? 0.170 : 0.180));
    CHECK(g.compression_ratio == Approx(idi ? 21 : 18));
    if (!idi) CHECK(m.model.config.operating.fuel_kg == Approx(20e-6));
    const auto set = idisim::io::LoadMeasurementSet((out / "measurements/set.json").string());
    REQUIRE(set.points.size() == 1);
    CHECK(set.points[0].name == "example");
    const auto recipe = idisim::io::LoadRecipe((out / "calibration.json").string());
    CHECK(recipe.model_path == (out / "engine.json").lexically_normal().string());
    CHECK(RunCli("simulate " + (out / "engine.json").string() + " --no-plot --out " +
                     (out / "sim").string(),
                 &err) == 0);
    CHECK(fs::is_regular_file(out / "sim/summary.json"));
    CHECK(RunCli("analyze " + (out / "measurements/set.json").string() + " --model " +
                     (out / "engine.json").string() + " --out " + (out / "analyze").string(),
                 &err) == 0);
    // A transient needs what the steady model lacks, and says so.
    CHECK(RunCli("transient models/ricardo-e6/scenarios/nominal.json --model " +
                     (out / "engine.json").string() + " --out " + (out / "tr").string(),
                 &err) == 2);
    CHECK_THAT(err, Contains("/governor: missing; the transient needs a governor"));
    CHECK_FALSE(fs::exists(out / "tr"));
    // So do a transient study and a transient target fit.
    CHECK(RunCli("study models/ricardo-e6/studies/publication.json -j 1 --model " +
                     (out / "engine.json").string() + " --out " + (out / "st").string(),
                 &err) == 2);
    CHECK_THAT(err, Contains("/fuel_pump: missing; the transient needs a fuel-pump map"));
    CHECK_FALSE(fs::exists(out / "st"));
    CHECK(RunCli("fit-targets calibration/ricardo-e6/governor.json --model " +
                     (out / "engine.json").string() + " --out " + (out / "fit").string(),
                 &err) == 2);
    CHECK_THAT(err, Contains("/mechanics: missing; the transient needs the crank-train masses"));
    CHECK_FALSE(fs::exists(out / "fit"));
  }
}

TEST_CASE("init takes a boosted engine's boundary, full-load fuel and IVC-pressure bounds",
          "[cli][init]") {
  // The 6-cylinder turbocharged DI of docs/validation.md at its rated point.
  const fs::path out = FreshDir("init_boost");
  std::string err;
  REQUIRE(RunCli("init --template di --bore-mm 108 --stroke-mm 130 --con-rod-mm 209.7 "
                 "--compression-ratio 16 --speed-rpm 1500 --fuel-mg 100.6 --p-intake-bar 1.727 "
                 "--T-intake-K 304 --p-exhaust-bar 1.9 --out " +
                     out.string(),
                 &err) == 0);
  const idisim::io::LoadedModel m = idisim::io::LoadModel((out / "engine.json").string());
  const auto& b = m.model.config.boundary;
  CHECK(b.p_intake_pa == Approx(1.727e5));
  CHECK(b.t_intake_k == Approx(304.0));
  CHECK(b.p_exhaust_pa == Approx(1.9e5));
  // Full load scaled with the swept volume and the charge density (× 1.654), then raised to the
  // operating point's fuel, which is above it.
  CHECK(m.model.config.injection.full_load_fuel_kg == Approx(100.6e-6));
  // The recipe's IVC-pressure bounds scaled with the boost: 0.7–1.4 bar × 1.727/1.013.
  std::ifstream rin(out / "calibration.json");
  nlohmann::json r;
  rin >> r;
  CHECK(r["per_point"]["ivc_pressure_bar"]["lower"].get<double>() == Approx(1.19));
  CHECK(r["per_point"]["ivc_pressure_bar"]["upper"].get<double>() == Approx(2.39));
  std::ifstream readme(out / "README.md");
  const std::string text((std::istreambuf_iterator<char>(readme)), {});
  CHECK_THAT(text, Contains("--p-intake-bar 1.727") && Contains("(--p-exhaust-bar)"));
  // The model runs lean at its point (no rich-mixture warning) and breaks no invariant.
  REQUIRE(RunCli("simulate " + (out / "engine.json").string() + " --no-plot --out " +
                     (out / "sim").string(),
                 &err) == 0);
  CHECK_THAT(err, !Contains("richer than stoichiometric"));
  // A boundary outside the model file's range is refused before anything is written.
  const fs::path bad = FreshDir("init_boost_bad");
  fs::remove_all(bad);
  CHECK(RunCli("init --template di --bore-mm 108 --stroke-mm 130 --con-rod-mm 209.7 "
               "--compression-ratio 16 --speed-rpm 1500 --p-intake-bar 0 --out " +
                   bad.string(),
               &err) == 2);
  CHECK_THAT(err, Contains("--p-intake-bar = 0: violated constraint within"));
  CHECK_FALSE(fs::exists(bad));
}

TEST_CASE(
    "init to an as-run-checked calibration of a boosted DI engine with the documented commands",
    "[cli][init]") {
  // issue 29's path for a user's own engine (docs/init.md), on synthetic traces of a turbocharged
  // 6-cylinder DI: init with the test cell's boundary; two traces of a "true" engine (other
  // combustion and heat-transfer constants, unpegged by 0.4 bar, TDC 0.3 deg off, noise and
  // cycle scatter) replace the example point; calibrate fits one, validate runs the calibrated
  // file as simulate runs it on both (the other held out) and meets the targets.
  const fs::path out = FreshDir("init_to_validate");
  std::string err;
  REQUIRE(RunCli("init --template di --bore-mm 108 --stroke-mm 130 --con-rod-mm 209.7 "
                 "--compression-ratio 16 --speed-rpm 1500 --fuel-mg 100.6 --p-intake-bar 1.727 "
                 "--T-intake-K 304 --p-exhaust-bar 1.9 --name six --out " +
                     out.string(),
                 &err) == 0);
  const std::string truth =
      " --set /combustion/main/K1=0.07 --set /heat_transfer/main/a=0.42 "
      "--set /combustion/main/act_K=8000 --noise-bar 0.03 --cycle-scatter-pct 1 "
      "--peg-offset-bar 0.4 --tdc-offset-deg 0.3";
  const fs::path meas = out / "measurements";
  for (const auto& [name, fuel, seed] :
       {std::tuple{"full", "100.6", "11"}, std::tuple{"part", "70", "12"}})
    REQUIRE(RunCli("synthesize " + (out / "engine.json").string() + " --speed-rpm 1500 --fuel-mg " +
                       fuel + truth + " --seed " + seed + " --name " + name + " --out " +
                       (meas / (std::string(name) + ".csv")).string(),
                   &err) == 0);
  // The set of init with its example point replaced by the two traces' points; fit on "full".
  nlohmann::json set, full, part, recipe;
  std::ifstream(meas / "set.json") >> set;
  std::ifstream(meas / "full.set.json") >> full;
  std::ifstream(meas / "part.set.json") >> part;
  set["points"] = {full["points"][0], part["points"][0]};
  std::ofstream(meas / "set.json") << set.dump(2);
  std::ifstream(out / "calibration.json") >> recipe;
  recipe["points"] = {"full"};
  std::ofstream(out / "calibration.json") << recipe.dump(2);
  REQUIRE(RunCli("calibrate " + (out / "calibration.json").string() + " --no-plot --out " +
                     (out / "cal").string(),
                 &err) == 0);
  CHECK_THAT(err, Contains("status ok"));
  nlohmann::json rep;
  std::ifstream(out / "cal/report.json") >> rep;
  CHECK(rep["status"] == "ok");
  REQUIRE(RunCli("validate " + (out / "cal/calibrated.json").string() + " " +
                     (meas / "set.json").string() + " --no-plot --out " + (out / "val").string(),
                 &err) == 0);
  CHECK_THAT(err, Contains("2 of 2 fired points meet the targets"));
  nlohmann::json val;
  std::ifstream(out / "val/validation.json") >> val;
  INFO(val.dump().substr(0, 1500));
  REQUIRE(val["operating_points"].size() == 2);
  CHECK(val["operating_points"][0]["role"] == "fitted");
  CHECK(val["operating_points"][1]["role"] == "not in the calibration");
  CHECK(val["points_meeting_targets"] == 2);
}

TEST_CASE("init passes on the warnings of its first run", "[cli][init]") {
  // 300 mg in a 1.2 l cylinder: far richer than stoichiometric; simulate's warnings, on stderr
  // and in README.md, and none for the template's own fuel.
  const fs::path out = FreshDir("init_rich");
  std::string err;
  REQUIRE(RunCli("init --template di --bore-mm 108 --stroke-mm 130 --con-rod-mm 216 "
                 "--compression-ratio 17 --speed-rpm 1500 --fuel-mg 300 --out " +
                     out.string(),
                 &err) == 0);
  CHECK_THAT(err, Contains("idisim init: warning: fuel-air equivalence ratio"));
  std::ifstream readme(out / "README.md");
  const std::string text((std::istreambuf_iterator<char>(readme)), {});
  CHECK_THAT(text, Contains("**Warnings of that run**") && Contains("richer than stoichiometric"));
  const fs::path ok = FreshDir("init_not_rich");
  REQUIRE(RunCli(kDiArgs + " --out " + ok.string(), &err) == 0);
  CHECK_THAT(err, !Contains("warning"));
}

TEST_CASE("a calibration runs on the files of init", "[cli][init]") {
  const fs::path out = FreshDir("init_calibrate");
  std::string err;
  REQUIRE(RunCli(kDiArgs + " --out " + out.string(), &err) == 0);
  REQUIRE(RunCli("calibrate " + (out / "calibration.json").string() +
                     " --set /solver/max_iterations=5 --out " + (out / "cal").string(),
                 &err) == 0);
  const auto m = idisim::io::LoadModel((out / "cal/calibrated.json").string());
  CHECK_FALSE(m.hardware.has_value());
}

TEST_CASE("init refuses bad arguments and a non-empty directory and writes nothing",
          "[cli][init]") {
  const fs::path out = FreshDir("init_bad");
  std::string err;
  const std::string ok_geometry = "--bore-mm 90 --stroke-mm 100 --compression-ratio 21 ";
  CHECK(RunCli("init --template idi --bore-mm -90 --stroke-mm 100 --con-rod-mm 170 "
               "--compression-ratio 21 --speed-rpm 1800 --out " +
                   out.string(),
               &err) == 2);
  CHECK_THAT(err, Contains("--bore-mm = -90: violated constraint bore-mm > 0"));
  CHECK(RunCli("init --template idi " + ok_geometry + "--con-rod-mm 110 --speed-rpm 1800 --out " +
                   out.string(),
               &err) == 2);
  CHECK_THAT(err, Contains("--con-rod-mm = 110 with --stroke-mm 100: violated constraint 2.5 <= "
                           "con-rod / crank radius <= 6 (got 2.2"));
  CHECK(RunCli("init --template idi " + ok_geometry + "--con-rod-mm 170 --speed-rpm 9000 --out " +
                   out.string(),
               &err) == 2);
  CHECK_THAT(err, Contains("mean piston speed"));
  CHECK(RunCli("init --template xdi " + ok_geometry + "--con-rod-mm 170 --speed-rpm 1800 --out " +
                   out.string(),
               &err) == 2);
  CHECK(RunCli("init --template di --bore-mm 90 --stroke-mm 100 --con-rod-mm 170 "
               "--compression-ratio 8 --speed-rpm 1800 --out " +
                   out.string(),
               &err) == 2);
  CHECK_THAT(err, Contains("--compression-ratio = 8: violated constraint"));
  CHECK_FALSE(fs::exists(out));
  // A non-empty directory only with --force.
  fs::create_directories(out);
  std::ofstream(out / "mine.txt") << "keep\n";
  CHECK(RunCli(kIdiArgs + " --out " + out.string(), &err) == 2);
  CHECK_THAT(err, Contains("is not empty; give another one, or --force"));
  CHECK_FALSE(fs::exists(out / "engine.json"));
  CHECK(RunCli(kIdiArgs + " --force --out " + out.string(), &err) == 0);
  CHECK(fs::is_regular_file(out / "engine.json"));
  CHECK(fs::is_regular_file(out / "mine.txt"));
}
