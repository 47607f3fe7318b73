// End-to-end check of `idisim fit-governor --model`: the fit runs on the given model and the
// fitted model keeps that model's provenance plus a record of the fit.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli.h"

namespace fs = std::filesystem;

TEST_CASE("fit-governor on a given model writes a fitted model with provenance",
          "[cli][governor]") {
  const std::string src = IDISIM_SOURCE_DIR;
  const fs::path dir = idisim::test::ScratchPath("fitgov_cli");
  fs::remove_all(dir);
  fs::create_directories(dir);
  // A model with a provenance block of its own (as a calibration writes it).
  nlohmann::ordered_json m;
  std::ifstream(src + "/models/ricardo-e6/engine.json") >> m;
  m["provenance"] = {{"tool", "test"}, {"note", "stands for a calibration"}};
  const fs::path model = dir / "calibrated.json";
  std::ofstream(model) << m.dump(2);
  const fs::path out = dir / "out";
  const std::string cmd = std::string(IDISIM_BINARY) + " fit-governor " + src +
                          "/calibration/ricardo-e6/governor.json --set /solver/max_iterations=1"
                          " --starts 1 --model " +
                          model.string() + " --out " + out.string() + " 2> " +
                          (dir / "err.txt").string();
  REQUIRE(std::system(cmd.c_str()) == 0);
  nlohmann::json fitted;
  std::ifstream(out / "engine.json") >> fitted;
  CHECK(fitted["provenance"]["tool"] == "test");
  REQUIRE(fitted["provenance"].contains("governor_fit"));
  CHECK(fitted["provenance"]["governor_fit"]["fitted"].contains("/governor/servo_B"));
  CHECK(fitted["governor"]["servo_B"] ==
        fitted["provenance"]["governor_fit"]["fitted"]["/governor/servo_B"]);
  nlohmann::json report;
  std::ifstream(out / "governor_fit.json") >> report;
  CHECK(report["iterations"].get<int>() <= 2);  // Ceres counts the initial evaluation
  // Each target says whether it is within value ± tolerance, on stderr too. The shipped
  // constants (the 8-start fit, docs/transient.md) give droop 8.29 % and the equilibrium at 59.2
  // with the E-6 combustion of issue 25, inside the published windows that are the recipe's
  // tolerances.
  std::ifstream err_in(dir / "err.txt");
  const std::string err((std::istreambuf_iterator<char>(err_in)), std::istreambuf_iterator<char>());
  CHECK(report["status"] == "ok");
  CHECK(report["targets"]["speed_droop_pct"]["achieved"].get<double>() ==
        Approx(8.288).margin(0.01));
  CHECK(report["targets"]["equilibrium_cycle"]["achieved"].get<double>() ==
        Approx(59.22).margin(0.1));
  for (const auto& [name, t] : report["targets"].items()) {
    INFO(name);
    CHECK(err.find(name) != std::string::npos);
    CHECK(t["within_tolerance"] == true);
  }
  CHECK(err.find("OUTSIDE") == std::string::npos);
  CHECK(err.find("within") != std::string::npos);
  // The same target outside its tolerance is flagged: the droop with a tolerance of 0.01.
  {
    const fs::path narrow = dir / "narrow";
    std::string narrow_err;
    REQUIRE(idisim::test::RunCli("fit-governor calibration/ricardo-e6/governor.json --set "
                                 "/solver/max_iterations=1 --set "
                                 "/targets/speed_droop_pct/tolerance=0.01 --starts 1 --out " +
                                     narrow.string(),
                                 &narrow_err) == 0);
    nlohmann::json nr;
    std::ifstream(narrow / "governor_fit.json") >> nr;
    // One iteration does not land within 0.01 of 8.5 % (8.152 before it); the flag and the word
    // on stderr follow the figure either way.
    const double achieved = nr["targets"]["speed_droop_pct"]["achieved"].get<double>();
    const bool within = std::fabs(achieved - 8.5) <= 0.01;
    CHECK(nr["targets"]["speed_droop_pct"]["within_tolerance"] == within);
    CHECK((narrow_err.find("OUTSIDE") != std::string::npos) == !within);
    CHECK_FALSE(within);
  }
  // The achieved figures are those of an ordinary transient run with the written model.
  std::string run_err;
  const fs::path run = dir / "run";
  REQUIRE(
      idisim::test::RunCli("transient models/ricardo-e6/scenarios/nominal.json --no-plot --model " +
                               (out / "engine.json").string() + " --out " + run.string(),
                           &run_err) == 0);
  nlohmann::json s;
  std::ifstream(run / "summary.json") >> s;
  CHECK(s["speed_droop_pct"].get<double>() ==
        Approx(report["targets"]["speed_droop_pct"]["achieved"].get<double>()).epsilon(1e-12));
  CHECK(s["final_fuel_mg"].get<double>() ==
        Approx(report["targets"]["final_fuel_mg"]["achieved"].get<double>()).epsilon(1e-12));
}

TEST_CASE("fit-governor: bad recipes are named errors, a failed fit exits 3 without a model",
          "[cli][governor]") {
  const std::string recipe =
      std::string(IDISIM_SOURCE_DIR) + "/calibration/ricardo-e6/governor.json";
  struct Case {
    std::string set, must_contain;
  };
  const Case cases[] = {
      {"/targets/final_fuel_mg/value=\\\"27\\\"", "/targets/final_fuel_mg/value"},
      {"/solver/max_iterations=-1",
       "/solver/max_iterations = -1: violated constraint max_iterations >= 1"},
      {"/solver/relative_step=0", "/solver/relative_step = 0: violated constraint"},
      {"/free/1/pointer=\\\"/governor/servo_B\\\"", "violated constraint each value free once"},
      {"/free/0/lower=-1", "violated constraint within the model range of /governor/servo_B"},
  };
  int i = 0;
  for (const auto& c : cases) {
    INFO(c.set);
    const fs::path out = idisim::test::FreshDir("fitgov_bad" + std::to_string(i++));
    std::string err;
    CHECK(idisim::test::RunCli(
              "fit-governor " + recipe + " --set " + c.set + " --out " + out.string(), &err) == 2);
    CHECK(err.find(c.must_contain) != std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
  // An initial value outside its bounds is found before anything is made.
  {
    const fs::path out = idisim::test::FreshDir("fitgov_bad_initial");
    std::string err;
    CHECK(idisim::test::RunCli(
              "fit-governor " + recipe + " --set /free/0/initial=1e9 --out " + out.string(),
              &err) == 2);
    CHECK(
        err.find(
            "initial value 1000000000: violated constraint lower <= initial <= upper (0.02, 5)") !=
        std::string::npos);
    CHECK_FALSE(fs::exists(out));
  }
  // Every simulation diverges (a bore of at most 5 mm): the fit has no result, and a model file
  // of an earlier run in the same directory does not survive.
  const fs::path out = idisim::test::FreshDir("fitgov_failed");
  fs::create_directories(out);
  std::ofstream(out / "engine.json") << "{\"old\": 1}";
  std::string err;
  CHECK(idisim::test::RunCli("fit-governor " + recipe +
                                 " --set /free/0/pointer=/geometry/bore_mm"
                                 " --set /solver/max_iterations=1 --starts 1 --out " +
                                 out.string(),
                             &err) == 3);
  CHECK(err.find("failed") != std::string::npos);
  CHECK_FALSE(fs::exists(out / "engine.json"));
  nlohmann::json report;
  std::ifstream(out / "governor_fit.json") >> report;
  CHECK(report["status"] == "failed");
  CHECK(report["failure"].get<std::string>().find("undefined") != std::string::npos);
}

TEST_CASE("fit-targets on steady points writes the fitted model and a report with the sources",
          "[cli][fit]") {
  const std::string src = IDISIM_SOURCE_DIR;
  const fs::path dir = idisim::test::ScratchPath("fittargets_cli");
  fs::remove_all(dir);
  const fs::path out = dir / "out";
  std::string err;
  // The shipped E-6 recipe, one iteration: the report names every target with its source.
  REQUIRE(idisim::test::RunCli("fit-targets " + src +
                                   "/calibration/ricardo-e6/published.json"
                                   " --set /solver/max_iterations=1 --out " +
                                   out.string(),
                               &err) == 0);
  nlohmann::json report;
  std::ifstream(out / "target_fit.json") >> report;
  CHECK(report["status"] == "ok");
  CHECK_FALSE(fs::exists(out / "governor_fit.json"));
  nlohmann::json recipe;
  std::ifstream(src + "/calibration/ricardo-e6/published.json") >> recipe;
  REQUIRE(report["targets"].size() == recipe["targets"].size());
  for (const auto& [label, t] : report["targets"].items()) {
    INFO(label);
    CHECK(t.contains("source"));
    CHECK(t["achieved"].is_number());
    CHECK(err.find(label) != std::string::npos);
  }
  nlohmann::json fitted;
  std::ifstream(out / "engine.json") >> fitted;
  REQUIRE(fitted["provenance"].contains("target_fit"));
  for (const auto& [ptr, v] : report["fitted"].items()) {
    INFO(ptr);
    CHECK(fitted["provenance"]["target_fit"]["fitted"][ptr] == v);
  }
  // The figure a target reports is the figure simulate gives with the written model.
  const fs::path sim = dir / "sim";
  REQUIRE(idisim::test::RunCli("simulate " + (out / "engine.json").string() +
                                   " --speed-rpm 1500 --fuel-mg 30 --no-plot --out " + sim.string(),
                               &err) == 0);
  nlohmann::json s;
  std::ifstream(sim / "summary.json") >> s;
  CHECK(s["pmax_main_bar"].get<double>() ==
        Approx(report["targets"]["full_load:pmax_main_bar"]["achieved"].get<double>())
            .epsilon(1e-12));
  CHECK(s["ca50_deg"].get<double>() ==
        Approx(report["targets"]["full_load:ca50_deg"]["achieved"].get<double>()).epsilon(1e-12));
}

TEST_CASE("fit-targets --starts reports every start and writes the best", "[cli][fit]") {
  const std::string src = IDISIM_SOURCE_DIR;
  const fs::path out = idisim::test::FreshDir("fittargets_starts");
  std::string err;
  REQUIRE(idisim::test::RunCli("fit-targets " + src +
                                   "/calibration/ricardo-e6/published.json"
                                   " --set /solver/max_iterations=1 --starts 2 -j 2 --out " +
                                   out.string(),
                               &err) == 0);
  CHECK(err.find("2 starts (sobol) on 2 thread(s)") != std::string::npos);
  CHECK(err.find("2/2 done") != std::string::npos);
  nlohmann::json report;
  std::ifstream(out / "target_fit.json") >> report;
  REQUIRE(report.contains("multistart"));
  const auto& ms = report["multistart"];
  REQUIRE(ms["runs"].size() == 2);
  const int best = ms["best_start"].get<int>();
  REQUIRE((best == 0 || best == 1));
  CHECK(report["fitted"] == ms["runs"][best]["fitted"]);
  CHECK(report["final_cost"] == ms["runs"][best]["final_cost"]);
  CHECK(ms["runs"][best]["final_cost"].get<double>() <=
        ms["runs"][1 - best]["final_cost"].get<double>());
  // Start 0 starts from the recipe's values, start 1 elsewhere.
  nlohmann::json recipe;
  std::ifstream(src + "/calibration/ricardo-e6/published.json") >> recipe;
  const std::string p0 = recipe["free"][0]["pointer"];
  CHECK(ms["runs"][0]["initial"][p0] == recipe["free"][0]["initial"]);
  CHECK(ms["runs"][1]["initial"][p0] != recipe["free"][0]["initial"]);
  // --starts is checked like a recipe value: exit 2, the option named, nothing written.
  const fs::path out0 = idisim::test::FreshDir("fittargets_starts0");
  CHECK(idisim::test::RunCli("fit-targets " + src +
                                 "/calibration/ricardo-e6/published.json --starts 0 --out " +
                                 out0.string(),
                             &err) == 2);
  CHECK(err.find("--starts") != std::string::npos);
  CHECK_FALSE(fs::exists(out0));
}

TEST_CASE("fit-targets: a pointer that the recipe's model does not have is a named error",
          "[cli][fit]") {
  // The E-6's Annand main chamber has no C2_m_s_K (a key of Woschni): exit 2, nothing written.
  const std::string src = IDISIM_SOURCE_DIR;
  const fs::path out = idisim::test::ScratchPath("fittargets_badptr");
  fs::remove_all(out);
  std::string err;
  CHECK(idisim::test::RunCli("fit-targets " + src +
                                 "/calibration/ricardo-e6/published.json --model " + src +
                                 "/models/ricardo-e6/engine.json" +
                                 " --set /free/0/pointer='\"/heat_transfer/main/C2_m_s_K\"'" +
                                 " --set /free/0/initial=0.003 --set /free/0/lower=0.001" +
                                 " --set /free/0/upper=0.01 --out " + out.string(),
                             &err) == 2);
  CHECK_THAT(err, Catch::Contains("published.json: /free/0/pointer = "
                                  "\"/heat_transfer/main/C2_m_s_K\": not a value of the model"));
  CHECK_FALSE(fs::exists(out));
}
