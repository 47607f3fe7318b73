// Transient simulator: load acceptance, stall, recovery-period definition, scenario errors.
#include "transient/transient.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/errors.h"
#include "io/scenario_json.h"
#include "support/temp_dir.h"

namespace {

std::string Nominal() {
  return std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/scenarios/nominal.json";
}

idisim::transient::TransientResult Run(const std::vector<std::string>& sets) {
  const auto ls = idisim::io::LoadScenario(Nominal(), "", sets);
  idisim::transient::TransientOptions opt;
  opt.progress = false;
  return idisim::transient::RunTransient(ls.model.model, *ls.model.hardware, ls.scenario, opt);
}

}  // namespace

TEST_CASE("a load step lowers speed and moves the rack toward more fuel", "[transient]") {
  const auto r = Run({"/max_time_s=3"});
  REQUIRE(r.cycles.size() > 10);
  REQUIRE(!r.settle_cycles.empty());
  const auto& before = r.settle_cycles.back();
  const auto& after = r.cycles.back();
  CHECK(after.speed_rad_s < before.speed_rad_s);
  CHECK(after.rack_m > before.rack_m);
  CHECK(after.fuel_kg > before.fuel_kg);
  CHECK(after.sleeve_m < before.sleeve_m);  // falling speed → flyweights in
  CHECK(r.speed_droop > 0.005);
  CHECK_FALSE(r.stalled);
  // Before the change the engine sits at the initial load: brake torque ≈ load torque.
  CHECK(before.engine_torque_nm == Approx(before.load_torque_nm).epsilon(0.05));
  CHECK(before.load_torque_nm == Approx(0.15 * r.full_load_torque_nm).epsilon(0.02));
}

TEST_CASE("the settled engine balances load and engine torque", "[transient]") {
  const auto r = Run({});
  REQUIRE(r.converged);
  const auto& last = r.cycles.back();
  CHECK(last.engine_torque_nm == Approx(last.load_torque_nm).epsilon(0.01));
  CHECK(std::fabs(last.mean_accel_rad_s2) < 0.05);
  // Linear load: final load fraction = final speed / initial speed.
  CHECK(r.final_load_fraction == Approx(r.final_speed_rad_s / r.initial_speed_rad_s).epsilon(1e-3));
}

TEST_CASE("a stall under an impossible rigid load ends cleanly", "[transient]") {
  const auto r = Run({"/load/type=\"rigid\"", "/load/final_fraction=1.8", "/max_time_s=20"});
  CHECK(r.stalled);
  CHECK_FALSE(r.converged);
  CHECK(r.stop_reason.find("stalled") != std::string::npos);
  CHECK(std::isnan(r.recovery_period_s));
  for (const auto& c : r.cycles) CHECK(std::isfinite(c.speed_rad_s));
}

TEST_CASE("recovery period follows the documented definition", "[transient]") {
  using idisim::transient::CycleRecord;
  std::vector<CycleRecord> c;
  // Speed falls from 100 to 80, then recovers to 90: 98 % of (90 − 80) is made up at 89.8.
  const double speeds[] = {100, 90, 80, 85, 89, 89.9, 90, 90};
  for (int i = 0; i < 8; ++i) {
    CycleRecord r;
    r.t_start_s = i;
    r.t_end_s = i + 1;
    r.speed_rad_s = speeds[i];
    c.push_back(r);
  }
  // Crossing between cycle 4 (mid 4.5, 89) and cycle 5 (mid 5.5, 89.9).
  CHECK(idisim::transient::RecoveryPeriod(c, 100) == Approx(4.5 + (89.8 - 89) / 0.9));
  // Monotone fall 100 → 90: 98 % of the change is reached at 90.2.
  const double mono[] = {100, 95, 92, 90.5, 90.1, 90, 90, 90};
  for (int i = 0; i < 8; ++i) c[i].speed_rad_s = mono[i];
  CHECK(idisim::transient::RecoveryPeriod(c, 100) == Approx(3.5 + (90.2 - 90.5) / (90.1 - 90.5)));
}

TEST_CASE("bad scenario input gets a clear error", "[transient][io]") {
  namespace fs = std::filesystem;
  using Catch::Contains;
  REQUIRE_THROWS_WITH(idisim::io::LoadScenario(Nominal(), "", {"/load/type=\"sideways\""}),
                      Contains("/load/type"));
  REQUIRE_THROWS_WITH(idisim::io::LoadScenario(Nominal(), "", {"/speed_rpm=-5"}),
                      Contains("/speed_rpm"));
  REQUIRE_THROWS_WITH(idisim::io::LoadScenario(Nominal(), "", {"/no_such_key=1"}),
                      Contains("/no_such_key"));
  // --set reaches the model when the scenario has no such key, checked like the model file.
  REQUIRE_THROWS_WITH(idisim::io::LoadScenario(Nominal(), "", {"/geometry/bore_mm=-1"}),
                      Contains("/geometry/bore_mm"));
  REQUIRE_NOTHROW(idisim::io::LoadScenario(Nominal(), "", {"/geometry/compression_ratio=18"}));
  const fs::path f = idisim::test::ScratchPath("bad_scenario.json");
  std::ofstream(f)
      << R"({"name": "x", "model": "../engine.json", "speed_rpm": 1500, "load": {"type": "linear", "initial_fraction": 0.15, "final_fraction": 1, "schedule_s": 0.2}, "inertia_kg_m2": 1.5, "max_time_s": 8, "stop": {"stall_speed_rpm": 300, "speed_tolerance": 0.0002, "governor_tolerance": 0.001, "converged_cycles": 3}, "settle": {"thermo_cycles_max": 30, "dynamic_cycles": 2}, "extra": 1})";
  REQUIRE_THROWS_WITH(idisim::io::LoadScenario(f.string(), "", {}), Contains("unknown key /extra"));
  REQUIRE_THROWS_WITH(idisim::io::LoadScenario(f.string(), "", {}), Contains(f.string()));
}

TEST_CASE("a run that ends on the time limit reports no recovery period", "[transient]") {
  const auto r = Run({"/max_time_s=2"});
  REQUIRE(r.time_limit);
  REQUIRE_FALSE(r.converged);
  CHECK(std::isnan(r.recovery_period_s));
  bool warned = false;
  for (const auto& w : r.warnings)
    warned = warned || w.find("no recovery period") != std::string::npos;
  CHECK(warned);
  // The converged nominal run has one.
  const auto full = Run({});
  REQUIRE(full.converged);
  CHECK(std::isfinite(full.recovery_period_s));
}
