// End-to-end checks of `idisim simulate`: outputs, and bad input that must leave no output.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::test::FreshDir;
using idisim::test::RunCli;

namespace {

std::string Model() { return std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json"; }

}  // namespace

TEST_CASE("simulate writes summary, trace and plot script", "[cli]") {
  const fs::path out = FreshDir("simulate_ok");
  std::string err;
  REQUIRE(RunCli("simulate " + Model() + " --no-plot --out " + out.string(), &err) == 0);
  REQUIRE(fs::exists(out / "summary.json"));
  REQUIRE(fs::exists(out / "trace.csv"));
  std::ifstream f(out / "summary.json");
  const auto j = nlohmann::json::parse(f);
  for (const char* key :
       {"imep_gross_bar", "imep_net_bar", "bmep_bar", "fmep_bar", "pmax_main_bar", "pmax_main_deg",
        "pmax_pre_bar", "pmax_pre_deg", "ca50_deg", "indicated_efficiency", "bsfc_g_kwh",
        "volumetric_efficiency", "trapped_mass_mg", "cycles_to_converge", "cycles_simulated",
        "wall_time_s", "inputs"})
    CHECK(j.contains(key));
  CHECK(j["status"] == "converged");
  CHECK(j["imep_net_bar"].get<double>() > 5.0);
  // Trace covers −360…360 with units in the header.
  std::ifstream t(out / "trace.csv");
  std::string header;
  std::getline(t, header);
  CHECK(header.rfind("theta_deg,v_main_cm3,p_main_bar,p_pre_bar", 0) == 0);
  std::string line, first, last;
  std::getline(t, first);
  while (std::getline(t, line)) last = line;
  CHECK(std::stod(first.substr(0, first.find(','))) == Approx(-360.0).margin(1.01));
  CHECK(std::stod(last.substr(0, last.find(','))) == Approx(360.0).margin(1.01));
}

TEST_CASE("simulate motored with --fuel-mg 0 has no CA50", "[cli]") {
  const fs::path out = FreshDir("simulate_motored");
  std::string err;
  REQUIRE(RunCli("simulate " + Model() + " --fuel-mg 0 --no-plot --out " + out.string(), &err) ==
          0);
  std::ifstream f(out / "summary.json");
  const auto j = nlohmann::json::parse(f);
  CHECK(j["ca50_deg"].is_null());
  CHECK(j["pmax_main_bar"].get<double>() > 40.0);
  CHECK(j["pmax_main_bar"].get<double>() < 80.0);
}

TEST_CASE("bad input gives a clear error and writes no output", "[cli]") {
  struct Case {
    std::string args, must_contain;
  };
  const fs::path tmp = fs::temp_directory_path();
  const fs::path broken = tmp / "idisim_cli_broken.json";
  std::ofstream(broken) << "{\n  \"name\": \"x\",\n  \"geometry\": {\n}\n,}";
  const Case cases[] = {
      {"simulate " + broken.string(), "line"},
      {"simulate /nonexistent/model.json", "/nonexistent/model.json"},
      {"simulate " + Model() + " --set /geometry/bore_mm=-86", "/geometry/bore_mm"},
      {"simulate " + Model() + " --set /geometry/bore_cm=7", "/geometry/bore_cm"},
      {"simulate " + Model() + " --set /geometry/bore_mm=nan", "/geometry/bore_mm"},
      {"simulate " + Model() + " --set /geometry/bore_mm=\"abc\"", "/geometry/bore_mm"},
      {"simulate " + Model() + " --speed-rpm -5", "speed_rpm"},
      {"simulate " + Model() + " --set geometry/bore_mm=70", "geometry/bore_mm"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const fs::path out = FreshDir("simulate_bad" + std::to_string(i++));
    std::string err;
    INFO(c.args);
    const int rc = RunCli(c.args + " --out " + out.string(), &err);
    CHECK(rc == 2);
    CHECK_THAT(err, Catch::Contains(c.must_contain));
    CHECK_FALSE(fs::exists(out));
  }
}
