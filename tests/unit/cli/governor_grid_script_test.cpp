// End-to-end check of scripts/governor_grid.sh with a two-point grid over the pump constants: the
// rebuilt jerk-pump table at the shipped constants reproduces the shipped run, a smaller
// no-delivery rack gives more droop and less final fuel, and a wrong key is refused.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "support/cli.h"

namespace fs = std::filesystem;

namespace {

int RunGrid(const fs::path& out, const std::string& grid, const fs::path& log) {
  const std::string cmd = std::string("IDISIM_BIN=") + IDISIM_BINARY + " bash " +
                          IDISIM_SOURCE_DIR + "/scripts/governor_grid.sh " + IDISIM_SOURCE_DIR +
                          "/models/ricardo-e6/engine.json " + out.string() + " '" + grid + "' > " +
                          log.string() + " 2>&1";
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace

TEST_CASE("governor grid rebuilds the pump table from the jerk form", "[cli][governor][pump]") {
  const fs::path dir = idisim::test::FreshDir("governor_grid");
  fs::create_directories(dir);
  REQUIRE(RunGrid(dir / "grid", R"({"pump/a_N": [0.1], "pump/h0_mm": [1.0, 0.6]})",
                  dir / "log.txt") == 0);
  std::ifstream in(dir / "grid" / "grid.csv");
  std::string line;
  REQUIRE(std::getline(in, line));
  const auto head = idisim::test::SplitCsvLine(line);
  REQUIRE(head.size() >= 6);
  CHECK(head[0] == "a_N");
  CHECK(head[1] == "h0_mm");
  CHECK(head[2] == "speed_droop_pct");
  CHECK(head[5] == "final_fuel_mg");
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) rows.push_back(idisim::test::SplitCsvLine(line));
  REQUIRE(rows.size() == 2);
  for (const auto& e : fs::directory_iterator(dir / "grid")) {  // only the table; no scratch left
    INFO(e.path().string());
    CHECK(e.path().filename() == "grid.csv");
  }
  const double droop_1 = std::stod(rows[0][2]), fuel_1 = std::stod(rows[0][5]);
  const double droop_06 = std::stod(rows[1][2]), fuel_06 = std::stod(rows[1][5]);

  // a_N 0.1 and h0 1 mm are the constants of the shipped table (given to 4 decimals).
  std::string err;
  const fs::path run = dir / "direct";
  REQUIRE(idisim::test::RunCli(
              "transient models/ricardo-e6/scenarios/nominal.json --no-plot --out " + run.string(),
              &err) == 0);
  nlohmann::json s;
  std::ifstream(run / "summary.json") >> s;
  CHECK(droop_1 == Approx(s["speed_droop_pct"].get<double>()).epsilon(1e-3));
  CHECK(fuel_1 == Approx(s["final_fuel_mg"].get<double>()).epsilon(1e-4));

  // More rack travel per mg: the governor must move further, so more droop and a lower final
  // speed, whose (linear) load needs less fuel.
  CHECK(droop_06 > droop_1 + 0.05);
  CHECK(fuel_06 < fuel_1);
}

TEST_CASE("governor grid refuses an unknown pump key", "[cli][governor][pump]") {
  const fs::path dir = idisim::test::FreshDir("governor_grid_bad");
  fs::create_directories(dir);
  CHECK(RunGrid(dir / "grid", R"({"pump/a_n": [0.1]})", dir / "log.txt") != 0);
  std::ifstream in(dir / "log.txt");
  const std::string log((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  CHECK(log.find("unknown pump key pump/a_n") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "grid" / "grid.csv"));
}
