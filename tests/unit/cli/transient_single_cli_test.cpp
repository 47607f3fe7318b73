// End-to-end checks of `idisim transient` on the single-cylinder E-6: the summary keys and the
// cycles.csv columns that the transient issue names, the equilibrium definition, --model and
// --per-degree, a stall as a result, and bad input that leaves no output.
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "engine/integrate.h"
#include "io/model_json.h"
#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::test::FreshDir;
using idisim::test::RunCli;

namespace {

const std::string kScenario =
    std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/scenarios/nominal.json";

nlohmann::json Summary(const fs::path& out) {
  std::ifstream f(out / "summary.json");
  return nlohmann::json::parse(f);
}

std::vector<std::string> CsvHeader(const fs::path& file, int* rows) {
  std::ifstream f(file);
  std::string line;
  std::getline(f, line);
  std::vector<std::string> cols;
  std::stringstream ss(line);
  for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  *rows = 0;
  while (std::getline(f, line))
    if (!line.empty()) ++*rows;
  return cols;
}

}  // namespace

TEST_CASE("the nominal transient writes the documented summary and per-cycle columns",
          "[cli][transient]") {
  const fs::path out = FreshDir("transient_single_nominal");
  std::string err;
  REQUIRE(RunCli("transient " + kScenario + " --no-plot --per-degree --out " + out.string(),
                 &err) == 0);
  const auto j = Summary(out);
  for (const char* key :
       {"speed_droop_pct", "recovery_period_s", "recovery_period_definition", "min_speed_rpm",
        "min_speed_cycle", "final_speed_rpm", "final_fuel_mg", "final_load_pct", "cycles",
        "equilibrium_cycle", "equilibrium_time_s", "equilibrium_definition", "converged", "stalled",
        "timing", "simulated_time_s", "provenance"}) {
    INFO(key);
    CHECK(j.contains(key));
  }
  REQUIRE(j["converged"] == true);
  CHECK(j["stalled"] == false);
  // The ISO 8528-5 grade of a converged load increase (iso8528_test.cpp tests the figures).
  const auto& iso = j["iso8528_5"];
  CHECK(iso["graded"] == true);
  CHECK(iso["load_change"] == "increase");
  CHECK(iso["frequency_dip_pct"].get<double>() == Approx(-j["speed_droop_pct"].get<double>()));
  CHECK(iso["classes"].size() == 3);
  CHECK(err.find("ISO 8528-5 class " + iso["class"].get<std::string>()) != std::string::npos);
  // The scenario's published windows (spec 7), each compared with the run's figure.
  const auto& pub = j["published_windows"];
  REQUIRE(pub.size() == 4);
  for (const auto& w : pub) {
    INFO(w.dump());
    const double v = j[w["figure"].get<std::string>()].get<double>();
    CHECK(w["value"].get<double>() == v);
    CHECK(w["within"] == (w["low"].get<double>() <= v && v <= w["high"].get<double>()));
  }
  CHECK(pub[0]["figure"] == "speed_droop_pct");
  CHECK(j["published_case"] == true);  // no override: the case as published
  CHECK_THAT(err, Catch::Contains("published windows met"));
  const int cycles = j["cycles"].get<int>();
  const int cc = j["scenario_document"]["stop"]["converged_cycles"].get<int>();
  // The equilibrium is the first cycle of the converged run that stopped the simulation.
  CHECK(j["equilibrium_cycle"].get<int>() == cycles - cc + 1);
  CHECK(j["equilibrium_time_s"].get<double>() < j["simulated_time_s"].get<double>());
  CHECK(j["provenance"]["model_sha256"].get<std::string>().size() == 64);
  CHECK(err.find("equilibrium at cycle " + std::to_string(cycles - cc + 1)) != std::string::npos);

  int rows = 0;
  const auto cols = CsvHeader(out / "cycles.csv", &rows);
  for (const char* col :
       {"cycle", "time_s", "speed_rpm", "fuel_mg", "engine_torque_Nm", "load_torque_Nm", "bmep_bar",
        "sleeve_z_mm", "servo_y_mm", "rack_mm", "mean_accel_rad_s2", "bsfc_g_kWh", "pmax_main_bar",
        "pmax_pre_bar", "k1_factor", "fmep_bar"}) {
    INFO(col);
    CHECK(std::find(cols.begin(), cols.end(), col) != cols.end());
  }
  // One row per transient cycle plus the dynamic-equilibrium cycles before the load change.
  const int settle = j["scenario_document"]["settle"]["dynamic_cycles"].get<int>();
  CHECK(rows == cycles + settle);
  // One per-degree row per integration step of every transient cycle (none for the settle cycles).
  const auto model =
      idisim::io::LoadModel(std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json");
  const int steps = static_cast<int>(idisim::engine::CycleGrid(model.model.config).size()) - 1;
  int deg_rows = 0;
  CsvHeader(out / "per_degree.csv", &deg_rows);
  CHECK(deg_rows == cycles * steps);
}

TEST_CASE("transient --model swaps the engine file and --set reaches its values",
          "[cli][transient]") {
  const std::string model = std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json";
  const fs::path a = FreshDir("transient_single_model_a");
  const fs::path b = FreshDir("transient_single_model_b");
  std::string err;
  REQUIRE(RunCli("transient " + kScenario + " --model " + model +
                     " --set /max_time_s=1 --no-plot --out " + a.string(),
                 &err) == 0);
  REQUIRE(RunCli("transient " + kScenario + " --model " + model +
                     " --set /max_time_s=1 --set /governor/servo_B=0.6 --no-plot --out " +
                     b.string(),
                 &err) == 0);
  const auto ja = Summary(a), jb = Summary(b);
  CHECK(ja["provenance"]["model_file"] == model);
  CHECK(ja["converged"] == false);
  CHECK(ja["equilibrium_cycle"].is_null());
  // More servo gain constant B = less rack per speed error: a deeper speed dip.
  CHECK(jb["speed_droop_pct"].get<double>() > ja["speed_droop_pct"].get<double>());
}

TEST_CASE("a stalled transient is a result and bad input writes nothing", "[cli][transient]") {
  const fs::path stall = FreshDir("transient_single_stall");
  std::string err;
  REQUIRE(RunCli("transient " + kScenario +
                     " --set /load/type=\"rigid\" --set /load/final_fraction=1.8 "
                     "--set /max_time_s=20 --no-plot --out " +
                     stall.string(),
                 &err) == 0);
  const auto j = Summary(stall);
  CHECK(j["stalled"] == true);
  CHECK(j["converged"] == false);
  CHECK(j["recovery_period_s"].is_null());
  CHECK(j["iso8528_5"]["graded"] == false);
  CHECK(j["iso8528_5"]["reason"] == "the engine stalled");

  const fs::path bad = FreshDir("transient_single_bad");
  CHECK(RunCli("transient " + kScenario + " --set /load/type=\"bogus\" --out " + bad.string(),
               &err) == 2);
  CHECK(err.find("/load/type") != std::string::npos);
  CHECK_FALSE(fs::exists(bad));
  CHECK(RunCli("transient " + kScenario + " --set /inertia_kg_m2=-1 --out " + bad.string(), &err) ==
        2);
  CHECK(err.find("/inertia_kg_m2") != std::string::npos);
  CHECK_FALSE(fs::exists(bad));
  // A key in neither file: both are named, with a suggestion.
  CHECK(RunCli("transient " + kScenario + " --set /governor/servo_b=1 --out " + bad.string(),
               &err) == 2);
  CHECK(err.find("no such key in the scenario") != std::string::npos);
  CHECK(err.find("nor in its model") != std::string::npos);
  CHECK(err.find("did you mean /governor/servo_B?") != std::string::npos);
  CHECK_FALSE(fs::exists(bad));
}

TEST_CASE("a stall floor at or above the start speed is refused", "[cli][transient]") {
  const fs::path bad = FreshDir("transient_single_floor");
  std::string err;
  CHECK(RunCli("transient " + kScenario + " --set /stop/stall_speed_rpm=1500 --out " + bad.string(),
               &err) == 2);
  CHECK(err.find("/stop/stall_speed_rpm = 1500: violated constraint stall_speed_rpm < "
                 "/speed_rpm = 1500") != std::string::npos);
  CHECK_FALSE(fs::exists(bad));
}

TEST_CASE("published windows: an empty window is refused, a figure outside or unknown is said",
          "[cli][transient]") {
  const fs::path bad = FreshDir("transient_published_bad");
  std::string err;
  CHECK(RunCli("transient " + kScenario + " --set /published/final_fuel_mg/low=30 --out " +
                   bad.string(),
               &err) == 2);
  CHECK_THAT(err, Catch::Contains("/published/final_fuel_mg/high = 29: violated constraint high "
                                  ">= low = 30"));
  CHECK_FALSE(fs::exists(bad));
  // A window the run misses, and one naming a figure the summary does not have (short runs).
  const fs::path out = FreshDir("transient_published_outside");
  const fs::path scen = out.parent_path() / "transient_published_scenario.json";
  nlohmann::json s;
  std::ifstream(kScenario) >> s;
  s["model"] = std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json";
  s["max_time_s"] = 0.5;
  s["published"] = {{"final_fuel_mg", {{"low", 1}, {"high", 2}, {"source", "a test"}}},
                    {"speed_droop", {{"low", 1}, {"high", 2}, {"source", "misspelled"}}}};
  std::ofstream(scen) << s.dump(2);
  REQUIRE(RunCli("transient " + scen.string() + " --no-plot --out " + out.string(), &err) == 0);
  CHECK_THAT(err, Catch::Contains("0 of 2 published windows met; outside: final_fuel_mg, "
                                  "speed_droop"));
  CHECK_THAT(err, Catch::Contains("/published/speed_droop: the summary has no number speed_droop "
                                  "(no such figure)"));
  const auto j = Summary(out);
  CHECK(j["published_windows"][1]["value"].is_null());
  const fs::path over = FreshDir("transient_published_override");
  REQUIRE(RunCli("transient " + scen.string() + " --no-plot --set /load/final_fraction=0.9 --out " +
                     over.string(),
                 &err) == 0);
  CHECK(Summary(over)["published_case"] == false);
  CHECK_THAT(err, Catch::Contains("the run has overrides, so it is not the published case"));
  CHECK(j["published_windows"][1]["within"] == false);
}

TEST_CASE("a diverged transient exits 3 with a summary of nulls and no NaN row",
          "[cli][transient]") {
  // A 5-degree step is far too coarse for the combustion: the steady start diverges.
  const fs::path out = FreshDir("transient_single_diverged");
  std::string err;
  REQUIRE(RunCli("transient " + kScenario +
                     " --set /numerics/step_deg=5 --set /numerics/coarse_step_deg=5 --out " +
                     out.string(),
                 &err) == 3);
  CHECK(err.find("diverged") != std::string::npos);
  const auto j = Summary(out);
  CHECK(j["diverged"] == true);
  CHECK(j["converged"] == false);
  CHECK(j["stalled"] == false);
  CHECK(j["cycles"] == 0);
  for (const char* k : {"speed_droop_pct", "recovery_period_s", "min_speed_rpm", "min_speed_cycle",
                        "final_speed_rpm", "final_fuel_mg", "final_load_pct", "full_load_torque_Nm",
                        "equilibrium_cycle"}) {
    INFO(k);
    CHECK(j[k].is_null());
  }
  int rows = -1;
  CsvHeader(out / "cycles.csv", &rows);
  CHECK(rows == 0);
  CHECK_FALSE(fs::exists(out / "transient.png"));
}

TEST_CASE("an engine that does not fire at full load cannot start a load acceptance: exit 3",
          "[cli][transient]") {
  // Injection at 20 deg ATDC: the charge does not ignite, the full-load brake torque is negative
  // (the friction), so the load fractions have no scale. Said as such, not as a divergence.
  const fs::path out = FreshDir("transient_single_no_fire");
  std::string err;
  REQUIRE(RunCli("transient " + kScenario +
                     " --set /injection/static_timing_deg_btdc=-20 --no-plot --out " + out.string(),
                 &err) == 3);
  CHECK(err.find("no load acceptance: the brake torque at the full-load fuel") !=
        std::string::npos);
  const auto j = Summary(out);
  CHECK(j["cannot_start"] == true);
  CHECK(j["diverged"] == false);
  CHECK(j["cycles"] == 0);
  CHECK(j["full_load_torque_Nm"].get<double>() < 0);
  CHECK(j["stop_reason"].get<std::string>().find("does not fire") != std::string::npos);
  CHECK(j["iso8528_5"]["graded"] == false);
  int rows = -1;
  CsvHeader(out / "cycles.csv", &rows);
  CHECK(rows == 0);
}

TEST_CASE("a re-run into the same directory leaves no file of the earlier run",
          "[cli][transient]") {
  const fs::path out = FreshDir("transient_single_rerun");
  std::string err;
  REQUIRE(RunCli("transient " + kScenario + " --per-degree --no-plot --out " + out.string(),
                 &err) == 0);
  REQUIRE(fs::exists(out / "per_degree.csv"));
  // Stand-ins for the plot of an earlier run with plots on.
  std::ofstream(out / "transient.png") << "old";
  std::ofstream(out / "transient.gp") << "old";
  REQUIRE(RunCli("transient " + kScenario + " --no-plot --out " + out.string(), &err) == 0);
  CHECK_FALSE(fs::exists(out / "per_degree.csv"));
  CHECK_FALSE(fs::exists(out / "transient.png"));
  CHECK_FALSE(fs::exists(out / "transient.gp"));
  CHECK(fs::exists(out / "cycles.csv"));
}

TEST_CASE("transient checks the output directory before it runs", "[cli][transient]") {
  const fs::path dir = FreshDir("transient_single_outfile");
  fs::create_directories(dir);
  std::ofstream(dir / "a_file") << "x";
  std::string err;
  CHECK(RunCli("transient " + kScenario + " --out " + (dir / "a_file").string(), &err) == 2);
  CHECK(err.find("a_file: exists and is not a directory") != std::string::npos);
  CHECK(err.find("real-time factor") == std::string::npos);  // no run happened
}

TEST_CASE("a DI engine's transient leaves the prechamber column empty", "[cli][transient]") {
  const fs::path out = FreshDir("transient_single_di");
  std::string err;
  REQUIRE(RunCli("transient " + kScenario + " --model " + IDISIM_SOURCE_DIR +
                     "/models/di-example/engine.json --no-plot --set /max_time_s=0.5 --out " +
                     out.string(),
                 &err) == 0);
  std::ifstream f(out / "cycles.csv");
  std::string head, row;
  REQUIRE(std::getline(f, head));
  REQUIRE(std::getline(f, row));

  const auto cols = idisim::test::SplitCsvLine(head), cells = idisim::test::SplitCsvLine(row);
  REQUIRE(cols.size() == cells.size());
  const auto at = [&](const std::string& name) {
    return cells[std::find(cols.begin(), cols.end(), name) - cols.begin()];
  };
  CHECK(std::stod(at("pmax_main_bar")) > 20);
  CHECK(at("pmax_pre_bar").empty());
}

TEST_CASE("a governor that cannot be integrated is a diverged run with exit 3",
          "[cli][transient]") {
  // A 1 mg sleeve: its fastest rate f/m = 6e8 1/s needs more governor substeps than allowed, the
  // governor state becomes non-finite; the run names the part and reports divergence (issue 17:
  // this used to run on with NaN fuel and end as a stall with exit 0).
  const fs::path out = FreshDir("transient_governor_diverged");
  std::string err;
  CHECK(RunCli("transient " + kScenario + " --no-plot --set /governor/sleeve_mass_kg=1e-6 --out " +
                   out.string(),
               &err) == 3);
  INFO(err);
  CHECK(err.find("diverged (non-finite governor state)") != std::string::npos);
  const auto s = Summary(out);
  CHECK(s["diverged"] == true);
  CHECK(s["stalled"] == false);
  CHECK(s["stop_reason"] == "diverged (non-finite governor state)");
}

TEST_CASE("a heavily damped governor is integrated in substeps and runs without NaN",
          "[cli][transient]") {
  // Damping 1e4 N s/m (inside the documented range): f dt/m = 3.7 per coarse crank step.
  const fs::path out = FreshDir("transient_governor_damped");
  std::string err;
  CHECK(RunCli("transient " + kScenario + " --no-plot --set /governor/damping_N_s_m=1e4 --out " +
                   out.string(),
               &err) == 0);
  INFO(err);
  const auto s = Summary(out);
  CHECK(s["diverged"] == false);
  CHECK(s["stalled"] == false);
  std::ifstream f(out / "cycles.csv");
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  CHECK(all.find("nan") == std::string::npos);
  CHECK(all.find(",,") == std::string::npos);  // NaN cells are written empty
}
