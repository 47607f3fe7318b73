// Steady-state target fitting (fit-targets): the steady quantities against the run's summary,
// recovery of a known constant from figures of a run at that constant, and recipe loading.
// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "calibration/governor_fit.h"
#include "core/errors.h"
#include "engine/steady.h"
#include "io/governor_recipe_json.h"
#include "io/model_json.h"
#include "support/temp_dir.h"

namespace {

namespace cal = idisim::calibration;
using Catch::Matchers::Contains;

std::string E6Path() { return std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json"; }

/// Writes a recipe next to the test binary and returns its path.
std::string WriteRecipe(const std::string& name, const std::string& text) {
  const auto dir = idisim::test::ScratchPath("target_fit");
  std::filesystem::create_directories(dir);
  const auto path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

std::string Recipe(const std::string& points, const std::string& targets) {
  return R"({"model": ")" + E6Path() + R"(", "points": )" + points +
         R"(, "free": [{"pointer": "/combustion/prechamber/K1", "lower": 0.001, "upper": 0.1}],
            "targets": )" +
         targets + "}";
}

const char* kPoints =
    R"({"full": {"speed_rpm": 1500, "fuel_mg": 30},
        "late": {"speed_rpm": 1500, "fuel_mg": 30,
                 "set": {"/injection/static_timing_deg_btdc": 30}}})";

}  // namespace

TEST_CASE("steady quantities are the run's summary figures in file units", "[calibration][fit]") {
  const auto m = idisim::io::LoadModel(E6Path()).model;
  const auto r = idisim::engine::RunSteady(m);
  const auto& s = r.summary;
  const double deg = 180.0 / 3.14159265358979323846;
  CHECK(cal::SteadyQuantity(r, m, "pmax_main_bar") == Approx(s.pmax_main_pa / 1e5));
  CHECK(cal::SteadyQuantity(r, m, "imep_net_bar") == Approx(s.imep_net_pa / 1e5));
  CHECK(cal::SteadyQuantity(r, m, "ca50_deg") == Approx(s.ca50_rad * deg));
  CHECK(cal::SteadyQuantity(r, m, "burn_duration_10_90_deg") ==
        Approx((s.ca90_rad - s.ca10_rad) * deg));
  CHECK(cal::SteadyQuantity(r, m, "max_dp_dtheta_bar_deg") ==
        Approx(s.max_dp_dtheta_pa_rad / 1e5 / deg));
  // Ignition delay: CA5 after the dynamic start of injection, static −38° + ω·delay; the
  // Livengood–Wu ignition after the same start.
  const double soi_deg = -38.0 + 1500.0 * 6.0 * m.config.injection.delay_s;
  CHECK(cal::SteadyQuantity(r, m, "ignition_delay_deg") == Approx(s.ca5_rad * deg - soi_deg));
  CHECK(cal::SteadyQuantity(r, m, "ignition_lw_delay_deg") ==
        Approx(s.ignition_rad * deg - soi_deg));
  CHECK(s.soi_dynamic_rad * deg == Approx(soi_deg));
  CHECK(cal::SteadyQuantity(r, m, "max_hrr_step_j_deg") == Approx(s.max_hrr_step_j_rad / deg));
  // Ordered burn angles within the cycle; the pressure rises.
  CHECK(s.ca5_rad < s.ca10_rad);
  CHECK(s.ca10_rad < s.ca50_rad);
  CHECK(s.ca50_rad < s.ca90_rad);
  CHECK(s.max_dp_dtheta_pa_rad > 0);
  // Every name the recipe may use is defined on a fired run (a DI model has no prechamber).
  for (const auto& name : cal::SteadyQuantityNames()) {
    INFO(name);
    CHECK(std::isfinite(cal::SteadyQuantity(r, m, name)));
  }
  CHECK(std::isnan(cal::SteadyQuantity(r, m, "no_such_quantity")));
}

TEST_CASE("fit-targets recovers a constant from the steady figures of a run at that constant",
          "[calibration][fit]") {
  // Figures of the E-6 at K1_pre = 0.0065 (p_max at full load, CA50 at full load and at a
  // retarded timing as a ratio); the fit starts from K1_pre = 0.004.
  auto base = idisim::io::LoadModel(E6Path()).model;
  cal::GovernorFitProblem problem;
  problem.model = base;
  cal::SteadyPoint full{"full", 1500, 30, {}};
  cal::SteadyPoint late{"late", 1500, 30, {{"/injection/static_timing_deg_btdc", 30.0}}};
  auto truth = problem;
  cal::SetGovernorFitValue(&truth, "/combustion/prechamber/K1", 0.0065);
  const auto m_full = cal::PointModel(truth, full), m_late = cal::PointModel(truth, late);
  const auto r_full = idisim::engine::RunSteady(m_full), r_late = idisim::engine::RunSteady(m_late);
  CHECK(m_late.config.injection.static_timing_rad == Approx(-30.0 * 3.14159265358979323846 / 180));

  cal::GovernorRecipe rec;
  rec.path = "test";
  rec.points = {full, late};
  rec.free = {{"/combustion/prechamber/K1", 0.004, 0.001, 0.1}};
  auto target = [](const char* point, const char* q, double v, double tol, const char* rel = "") {
    cal::GovernorTarget t;
    t.point = point;
    t.name = q;
    t.relative_to = rel;
    t.value = v;
    t.tolerance = tol;
    return t;
  };
  rec.targets = {
      target("full", "pmax_main_bar", cal::SteadyQuantity(r_full, m_full, "pmax_main_bar"), 1.0),
      target("full", "ca50_deg", cal::SteadyQuantity(r_full, m_full, "ca50_deg"), 0.5),
      target("late", "imep_net_bar",
             cal::SteadyQuantity(r_late, m_late, "imep_net_bar") /
                 cal::SteadyQuantity(r_full, m_full, "imep_net_bar"),
             0.01, "full")};
  rec.max_iterations = 30;
  rec.relative_step = 1e-4;
  const auto out = cal::FitGovernor(rec, problem);
  INFO(out.full_report);
  CHECK(out.failure.empty());
  CHECK(out.values[0] == Approx(0.0065).epsilon(2e-3));
  CHECK(out.final_cost < 1e-6);
  CHECK(out.initial_cost > 1.0);
  // Each target was reached; the fitted problem carries the value.
  for (std::size_t k = 0; k < rec.targets.size(); ++k)
    CHECK(out.outputs[k] == Approx(rec.targets[k].value).epsilon(1e-3));
  CHECK(cal::GovernorFitValue(out.fitted, "/combustion/prechamber/K1") == Approx(out.values[0]));
}

TEST_CASE("a target-fit recipe with steady points loads, and its errors name the pointer",
          "[calibration][fit]") {
  const auto ok = idisim::io::LoadGovernorRecipe(
      WriteRecipe("ok.json", Recipe(kPoints,
                                    R"([{"point": "full", "quantity": "pmax_main_bar", "value": 80,
                               "tolerance": 10, "source": "physics.md 12"},
                              {"point": "late", "relative_to": "full", "quantity": "imep_net_bar",
                               "value": 0.8, "tolerance": 0.1}])")),
      {});
  CHECK(ok.scenario.empty());
  CHECK(ok.model == E6Path());
  REQUIRE(ok.points.size() == 2);
  CHECK(ok.points[1].values.size() == 1);
  REQUIRE(ok.targets.size() == 2);
  CHECK(ok.targets[0].Label() == "full:pmax_main_bar");
  CHECK(ok.targets[0].source == "physics.md 12");
  CHECK(ok.targets[1].Label() == "late:imep_net_bar/full");

  auto fails = [](const std::string& name, const std::string& text, const std::string& message) {
    const auto path = WriteRecipe(name, text);
    INFO(text);
    CHECK_THROWS_WITH(idisim::io::LoadGovernorRecipe(path, {}),
                      Contains(path) && Contains(message));
  };
  fails("q.json", Recipe(kPoints, R"([{"point": "full", "quantity": "pmax", "value": 1,
                                       "tolerance": 1}])"),
        "/targets/0/quantity = \"pmax\": unknown steady quantity (imep_net_bar, pmax_main_bar");
  fails("p.json", Recipe(kPoints, R"([{"point": "half", "quantity": "pmax_main_bar", "value": 1,
                                       "tolerance": 1}])"),
        "/targets/0/point = \"half\": no such point in /points");
  fails("r.json", Recipe(kPoints, R"([{"point": "full", "relative_to": "x",
                                       "quantity": "pmax_main_bar", "value": 1, "tolerance": 1}])"),
        "/targets/0/relative_to = \"x\": no such point");
  fails("t.json", Recipe(kPoints, R"([{"quantity": "speed_droop_pct", "value": 8.5,
                                       "tolerance": 0.7}])"),
        "/targets/0: a transient target needs /scenario");
  fails("tol.json", Recipe(kPoints, R"([{"point": "full", "quantity": "pmax_main_bar",
                                         "value": 1, "tolerance": 0}])"),
        "/targets/0/tolerance = 0: violated constraint tolerance > 0");
  fails("set.json",
        Recipe(R"({"full": {"speed_rpm": 1500, "fuel_mg": 30, "set": {"/injection/x": 1}}})",
               R"([{"point": "full", "quantity": "pmax_main_bar", "value": 1, "tolerance": 1}])"),
        "/points/full/set/~1injection~1x: no such model value \"/injection/x\"");
  fails("dup.json", Recipe(kPoints, R"([{"point": "full", "quantity": "pmax_main_bar", "value": 1,
                                         "tolerance": 1},
                                        {"point": "full", "quantity": "pmax_main_bar", "value": 2,
                                         "tolerance": 1}])"),
        "/targets/1: target full:pmax_main_bar is given twice");
  fails("empty.json", Recipe(kPoints, R"([{"point": "", "quantity": "pmax_main_bar", "value": 1,
                                           "tolerance": 1}])"),
        "/targets/0/point = \"\": violated constraint point is not empty");
  fails("range.json",
        Recipe(R"({"full": {"speed_rpm": 1500, "fuel_mg": -3}})",
               R"([{"point": "full", "quantity": "pmax_main_bar", "value": 1, "tolerance": 1}])"),
        "/points/full/fuel_mg = -3: violated constraint fuel_mg >= 0");
  fails("missing.json",
        Recipe(R"({"full": {"speed_rpm": 1500}})",
               R"([{"point": "full", "quantity": "pmax_main_bar", "value": 1, "tolerance": 1}])"),
        "missing key /points/full/fuel_mg");
  fails("array.json", "[1, 2]", "the top level is array: expected an object");
  fails("number.json", "3", "the top level is number: expected an object");
  fails("nomodel.json",
        R"({"free": [{"pointer": "/combustion/prechamber/K1", "lower": 0.001, "upper": 0.1}],
            "targets": [{"point": "full", "quantity": "pmax_main_bar", "value": 1,
                         "tolerance": 1}]})",
        "missing key /scenario or /model");
}

TEST_CASE(
    "fit-targets multi-start: every start reported, the lowest cost taken, the same on 1 or "
    "2 threads",
    "[calibration][fit][multistart]") {
  auto base = idisim::io::LoadModel(E6Path()).model;
  cal::GovernorFitProblem problem;
  problem.model = base;
  cal::SteadyPoint full{"full", 1500, 30, {}};
  auto truth = problem;
  cal::SetGovernorFitValue(&truth, "/combustion/prechamber/K1", 0.0065);
  const auto m_full = cal::PointModel(truth, full);
  const auto r_full = idisim::engine::RunSteady(m_full);
  cal::GovernorRecipe rec;
  rec.path = "test";
  rec.points = {full};
  rec.free = {{"/combustion/prechamber/K1", 0.004, 0.001, 0.1}};
  rec.free[0].log_scale = true;
  cal::GovernorTarget t;
  t.point = "full";
  t.name = "ca50_deg";
  t.value = cal::SteadyQuantity(r_full, m_full, "ca50_deg");
  t.tolerance = 0.5;
  rec.targets = {t};
  rec.relative_step = 1e-4;
  rec.multistart.starts = 3;
  rec.multistart.threads = 1;
  const auto one = cal::FitTargets(rec, problem);
  rec.multistart.threads = 2;
  const auto two = cal::FitTargets(rec, problem);
  REQUIRE(one.starts.size() == 3);
  REQUIRE(two.starts.size() == 3);
  // Start 0 is the recipe's own; the others are Sobol points of log K1 between the bounds
  // (0.5 and 0.75 of the way for the first two points of the sequence).
  CHECK(one.starts[0].initial[0] == 0.004);
  CHECK(one.starts[1].initial[0] == Approx(std::sqrt(0.001 * 0.1)).epsilon(1e-12));
  CHECK(one.starts[2].initial[0] ==
        Approx(std::exp(std::log(0.001) + 0.75 * std::log(100.0))).epsilon(1e-12));
  for (int s = 0; s < 3; ++s) {
    INFO("start " << s);
    CHECK(one.starts[s].values == two.starts[s].values);
    CHECK(one.starts[s].final_cost == two.starts[s].final_cost);
    CHECK(one.starts[s].final_cost >= one.final_cost);
  }
  CHECK(one.best_start == two.best_start);
  CHECK(one.values == two.values);
  CHECK(one.final_cost == one.starts[one.best_start].final_cost);
  CHECK(one.values[0] == Approx(0.0065).epsilon(5e-3));
  // The result is the plain fit from the best start's initial value.
  auto from_best = rec;
  from_best.multistart.starts = 1;
  from_best.free[0].initial = one.starts[one.best_start].initial[0];
  from_best.progress = false;
  CHECK(cal::FitGovernor(from_best, problem).values == one.values);
}

TEST_CASE("fit-targets multistart and scale keys are validated with the pointer named",
          "[calibration][fit]") {
  auto load = [](const std::string& free_extra, const std::string& top_extra) {
    return idisim::io::LoadGovernorRecipe(
        WriteRecipe("ms.json", R"({"model": ")" + E6Path() + R"(", "points": )" + kPoints +
                                   R"(, "free": [{"pointer": "/combustion/prechamber/K1",
                                   "lower": 0.001, "upper": 0.1)" +
                                   free_extra + R"(}], "targets": [{"point": "full",
                                   "quantity": "pmax_main_bar", "value": 80, "tolerance": 10}])" +
                                   top_extra + "}"),
        {});
  };
  const auto ok =
      load(R"(, "scale": "log")",
           R"(, "multistart": {"starts": 4, "design": "lhs", "seed": 3, "threads": 2})");
  CHECK(ok.free[0].log_scale);
  CHECK(ok.multistart.starts == 4);
  CHECK(ok.multistart.design == "lhs");
  CHECK(ok.multistart.seed == 3);
  CHECK(ok.multistart.threads == 2);
  CHECK_FALSE(load("", "").free[0].log_scale);
  CHECK(load("", "").multistart.starts == 1);
  CHECK_THROWS_WITH(load(R"(, "scale": "ln")", ""), Contains("/free/0/scale"));
  CHECK_THROWS_WITH(load("", R"(, "multistart": {"starts": 0})"), Contains("/multistart/starts"));
  CHECK_THROWS_WITH(load("", R"(, "multistart": {"design": "grid"})"),
                    Contains("/multistart/design"));
  CHECK_THROWS_WITH(load("", R"(, "multistart": {"start": 2})"),
                    Contains("unknown key /multistart/start"));
}
