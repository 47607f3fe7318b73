// scripts/benchmark.sh runs every benchmark of docs/performance.md and writes benchmark.json.
// Not a timed test: it checks that each figure is there and positive, never how large it is.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli.h"

namespace fs = std::filesystem;

TEST_CASE("benchmark script reports cycles per second, real-time factors and wall times",
          "[cli][benchmark]") {
  const fs::path out = idisim::test::FreshDir("benchmark_script");
  const std::string cmd = std::string("IDISIM_BIN=") + IDISIM_BINARY + " bash " +
                          IDISIM_SOURCE_DIR + "/scripts/benchmark.sh " + out.string() + " 1 > " +
                          (out.string() + ".log") + " 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  nlohmann::json j;
  std::ifstream(out / "benchmark.json") >> j;
  CHECK(j["repetitions"] == 1);
  REQUIRE(j["figures"].size() == 8);
  for (const auto& f : j["figures"]) {
    INFO(f["figure"].get<std::string>());
    CHECK(f["best"].get<double>() > 0);
    CHECK(f["worst"].get<double>() > 0);
    CHECK_FALSE(f["command"].get<std::string>().empty());
  }
  CHECK(j["figures"][2]["figure"].get<std::string>().find("error-controlled steps") !=
        std::string::npos);
  CHECK(j["figures"][2]["command"].get<std::string>().find("step_tolerance") != std::string::npos);
  CHECK(j["figures"][3]["figure"].get<std::string>().find("real-time factor") == 0);
  CHECK(j["figures"][5]["figure"].get<std::string>().find("calibration wall time") == 0);
  CHECK(j["figures"][6]["figure"].get<std::string>().find("16 starts") != std::string::npos);
  for (const auto& e : fs::directory_iterator(out)) {  // only the report; no scratch left
    INFO(e.path().string());
    CHECK(e.path().filename() == "benchmark.json");
  }
}
