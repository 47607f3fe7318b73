// End-to-end checks of `idisim transient` on the four-cylinder engine: per-cylinder outputs, the
// faulty-injector pointer, and bad input that leaves no output.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::test::FreshDir;
using idisim::test::RunCli;

namespace {

std::string Scenario(const std::string& name) {
  return std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6-4cyl/scenarios/" + name;
}

}  // namespace

TEST_CASE("four-cylinder transient writes per-cylinder columns and final values",
          "[cli][multicyl]") {
  const fs::path out = FreshDir("transient_faulty");
  std::string err;
  REQUIRE(RunCli("transient " + Scenario("healthy_80_linear.json") +
                     " --set /cylinders/2/static_injection_deg_btdc=-5 --set /max_time_s=0.6"
                     " --no-plot --out " +
                     out.string(),
                 &err) == 0);
  std::ifstream csv(out / "cycles.csv");
  std::string header;
  std::getline(csv, header);
  for (const char* col :
       {"total_fuel_mg", "p_intake_manifold_bar", "p_exhaust_manifold_bar", "cyl1_fuel_mg",
        "cyl3_bmep_bar", "cyl3_brake_efficiency", "cyl4_pmax_main_bar", "cyl4_pmax_pre_bar",
        "combustion_efficiency_evo_lowest"}) {
    INFO(col);
    CHECK(header.find(col) != std::string::npos);
  }
  std::ifstream f(out / "summary.json");
  const auto j = nlohmann::json::parse(f);
  REQUIRE(j["cylinders"].size() == 4);
  CHECK(j["cylinder_count"] == 4);
  CHECK(j["cylinders"][2]["static_injection_deg_btdc"].get<double>() == Approx(-5.0));
  CHECK(j["cylinders"][2]["differs_from_base"] == true);
  CHECK(j["cylinders"][0]["differs_from_base"] == false);
  // The faulty cylinder does less work than the healthy ones.
  CHECK(j["cylinders"][2]["final_bmep_bar"].get<double>() <
        j["cylinders"][0]["final_bmep_bar"].get<double>());
  CHECK(j["final_total_fuel_mg"].get<double>() ==
        Approx(4 * j["final_fuel_mg"].get<double>()).epsilon(1e-9));
  CHECK(j["provenance"]["model_overrides_applied"].size() == 1);
  // A cycle that burns less than 0.97 of its fuel by EVO is reported with its cylinder (injection
  // 5 deg after TDC: the retarded cylinder fires late and leaves some 15 % unburned at EVO).
  bool named = false;
  for (const auto& w : j["warnings"])
    named = named || (w.get<std::string>().find("cylinder 3") != std::string::npos &&
                      w.get<std::string>().find("burn incompletely") != std::string::npos);
  CHECK(named);
  CHECK_THAT(err, Catch::Contains("burn incompletely"));
}

TEST_CASE("four-cylinder transient: the plot script names columns that cycles.csv has",
          "[cli][multicyl]") {
  // By name, not position (issue 26 item 4): a column added to cycles.csv cannot move a curve.
  const fs::path out = FreshDir("transient_multi_named_columns");
  std::string err;
  REQUIRE(RunCli("transient " + Scenario("healthy_80_linear.json") +
                     " --set /cylinders/2/static_injection_deg_btdc=10 --set /max_time_s=0.3"
                     " --out " +
                     out.string(),
                 &err) == 0);
  std::ifstream csv(out / "cycles.csv");
  std::string header;
  std::getline(csv, header);
  std::ifstream gp(out / "transient.gp");
  const std::string script((std::istreambuf_iterator<char>(gp)), {});
  CHECK_FALSE(std::regex_search(script, std::regex("using [0-9]")));
  int named = 0;
  const std::regex col("using \"cycle\":\"([A-Za-z0-9_]+)\"");
  for (auto it = std::sregex_iterator(script.begin(), script.end(), col);
       it != std::sregex_iterator(); ++it, ++named) {
    const std::string name = (*it)[1];
    INFO(name);
    CHECK(("," + header + ",").find("," + name + ",") != std::string::npos);
  }
  CHECK(named == 7 + 4 * 4);  // engine panels and four per-cylinder panels
  CHECK(script.find("cyl4_pmax_main_bar") != std::string::npos);
}

TEST_CASE("bad four-cylinder input stops with an error and writes nothing", "[cli][multicyl]") {
  std::string err;
  const fs::path out = FreshDir("transient_bad");
  CHECK(RunCli("transient " + Scenario("nominal.json") +
                   " --set /cylinders/4/static_injection_deg_btdc=10 --out " + out.string(),
               &err) == 2);
  CHECK(err.find("/cylinders/4") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  CHECK(RunCli("transient " + Scenario("nominal.json") +
                   " --set /manifolds/exhaust/restriction_cd=1.5 --out " + out.string(),
               &err) == 2);
  CHECK(err.find("/manifolds/exhaust/restriction_cd = 1.5") != std::string::npos);
  CHECK(err.find("(value from --set /manifolds/exhaust/restriction_cd=1.5)") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  CHECK(RunCli("transient " + Scenario("nominal.json") +
                   " --set /cylinders/2/static_injection_deg_btdc=500 --set /geometry/bore_mm=-5 "
                   "--out " +
                   out.string(),
               &err) == 2);
  CHECK(err.find("(value from --set /cylinders/2/static_injection_deg_btdc=500)") !=
        std::string::npos);
  CHECK(err.find("bore_mm > 0 (value from --set /geometry/bore_mm=-5)") != std::string::npos);
  // Set twice: the message names the setting that applies (the last one).
  CHECK(RunCli("transient " + Scenario("nominal.json") +
                   " --set /geometry/bore_mm=100 --set /geometry/bore_mm=-5 --out " + out.string(),
               &err) == 2);
  CHECK(err.find("(value from --set /geometry/bore_mm=-5)") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  CHECK(RunCli("transient " + Scenario("nominal.json") +
                   " --speed-signal 60-2 --speed-signal-cycles -1 --out " + out.string(),
               &err) == 2);
  CHECK(err.find("--speed-signal-cycles -1: violated constraint") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
}

TEST_CASE(
    "transient with a cylinder model takes the cylinder constants from a single-cylinder file",
    "[cli][multicyl]") {
  const std::string e6 = std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json";
  const fs::path out = FreshDir("transient_cylmodel");
  std::string err;
  REQUIRE(RunCli("transient " + Scenario("nominal.json") + " --cylinder-model " + e6 +
                     " --set /max_time_s=0.2 --no-plot --out " + out.string(),
                 &err) == 0);
  std::ifstream f(out / "summary.json");
  const auto j = nlohmann::json::parse(f);
  CHECK(j["provenance"]["cylinder_model"]["file"] == e6);
  CHECK(j["provenance"]["cylinder_model"]["sha256"].get<std::string>().size() == 64);
  // Only for multi-cylinder models.
  const fs::path bad = FreshDir("transient_cylmodel_bad");
  CHECK(RunCli("transient " + std::string(IDISIM_SOURCE_DIR) +
                   "/models/ricardo-e6/scenarios/nominal.json --cylinder-model " + e6 + " --out " +
                   bad.string(),
               &err) == 2);
  CHECK(err.find("not a multi-cylinder model") != std::string::npos);
  CHECK_FALSE(fs::exists(bad));
}
