// Same inputs, same outputs, bit for bit: each command run twice on the same input writes
// byte-identical data files. Only the fields that record when and how fast a run was (wall time,
// real-time factor, date) may differ, and they are compared after removing them.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::test::FreshDir;
using idisim::test::RunCli;

namespace {

std::string Bytes(const fs::path& f) {
  std::ifstream in(f, std::ios::binary);
  REQUIRE(in.good());
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// The JSON file without the timing and date fields, anywhere in the document.
nlohmann::json WithoutTimings(const fs::path& f) {
  nlohmann::json j = nlohmann::json::parse(Bytes(f));
  std::function<void(nlohmann::json&)> strip = [&](nlohmann::json& v) {
    if (v.is_object()) {
      for (const char* k : {"timing", "wall_s", "steady_run_wall_s", "solver_report"}) v.erase(k);
      for (auto& [k, x] : v.items()) strip(x);
    } else if (v.is_array()) {
      for (auto& x : v) strip(x);
    }
  };
  strip(j);
  return j;
}

}  // namespace

TEST_CASE("simulate, transient and calibrate are deterministic bit for bit", "[cli][determinism]") {
  std::string err;
  const fs::path a = FreshDir("determinism_a"), b = FreshDir("determinism_b");
  for (const fs::path& d : {a, b}) {
    REQUIRE(RunCli("simulate models/ricardo-e6/engine.json --fuel-mg 24 --no-plot --out " +
                       (d / "sim").string(),
                   &err) == 0);
    REQUIRE(RunCli("transient models/ricardo-e6/scenarios/nominal.json --per-degree --no-plot "
                   "--out " +
                       (d / "tr").string(),
                   &err) == 0);
    REQUIRE(RunCli("calibrate calibration/ricardo-e6/steady.json --no-plot --out " +
                       (d / "cal").string(),
                   &err) == 0);
  }
  // report.html holds no timing either (and, with --no-plot, no picture); the calibrated file no
  // date or timing at all (issue 30 item 9: its hash is an input downstream).
  for (const char* f : {"sim/trace.csv", "tr/cycles.csv", "tr/per_degree.csv", "sim/report.html",
                        "tr/report.html", "cal/report.html", "cal/calibrated.json"}) {
    INFO(f);
    CHECK(Bytes(a / f) == Bytes(b / f));
  }
  for (const char* f :
       {"sim/summary.json", "tr/summary.json", "cal/calibrated.json", "cal/report.json"}) {
    INFO(f);
    CHECK(WithoutTimings(a / f) == WithoutTimings(b / f));
  }
}
