// Calibration that predicts (issue 13): nuisance scopes (a session TDC offset shared by the points
// of a session and carried to its held-out points), the verdict gates, the multi-start search and
// K-fold cross-validation, on in-process synthetic E-6 traces with known offsets.
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "calibration/calibration.h"
#include "calibration/recipe.h"
#include "core/errors.h"
#include "io/model_json.h"
#include "io/recipe_json.h"
#include "support/e6_params.h"
#include "support/synthetic_points.h"

namespace {

using idisim::calibration::Calibrate;
using idisim::calibration::CalibrationOptions;
using idisim::calibration::CalibrationResult;
using idisim::io::Json;
using idisim::io::RecipeFromJson;

using idisim::test::FastE6;

idisim::engine::EngineModel Truth() {
  auto t = FastE6();
  idisim::test::PreWw(t).k1_per_deg *= 1.3;
  idisim::test::MainAnnand(t).a = 0.42;
  return t;
}

/// One session: every trace with the same TDC shift (+0.5°, a whole sample) and its own sensor
/// offset; noise-free, or with white noise of `noise_bar`.
idisim::engine::MeasurementSet SessionSet(double noise_bar = 0) {
  const auto truth = Truth();
  idisim::engine::MeasurementSet set;
  set.name = "synthetic";
  idisim::test::SyntheticOptions so;
  so.step_deg = 0.5;
  so.tdc_shift_deg = 0.5;
  const std::pair<const char*, double> pts[] = {
      {"motored", 0.0}, {"12mg", 12e-6}, {"20mg", 20e-6}, {"30mg", 30e-6}};
  double offset = 0.3;
  so.noise_bar = noise_bar;
  for (const auto& [name, fuel] : pts) {
    so.sensor_offset_bar = offset;
    ++so.seed;
    offset -= 0.2;
    set.points.push_back(idisim::test::SyntheticPoint(truth, name, fuel, so));
    set.points.back().session = "bench-1";
  }
  return set;
}

CalibrationResult Fit(const idisim::engine::MeasurementSet& set, const std::string& recipe) {
  auto rc = RecipeFromJson(Json::parse(recipe), "test-recipe", "");
  CalibrationOptions o;
  o.progress = nullptr;
  return Calibrate(rc, FastE6(), set, o);
}

const idisim::calibration::ParameterResult* Param(const CalibrationResult& r,
                                                  const std::string& name) {
  for (const auto& p : r.parameters)
    if (p.name == name) return &p;
  return nullptr;
}

const idisim::calibration::PointMetrics& Point(const CalibrationResult& r, const std::string& n) {
  for (const auto& p : r.points)
    if (p.name == n) return p;
  FAIL("no point " << n);
  return r.points.front();
}

const char* kFree = R"(
    {"pointer": "/combustion/prechamber/K1", "lower": 0.001, "upper": 1, "scale": "log"},
    {"pointer": "/heat_transfer/main/a", "lower": 0.1, "upper": 1.5})";

}  // namespace

TEST_CASE("a session TDC offset is one value and its held-out points are predicted with it",
          "[calibration][predict]") {
  const auto set = SessionSet();
  const auto r = Fit(set, std::string(R"({"model": "m", "measurements": "s", "free": [)") + kFree +
                              R"(], "predict": {"points": ["20mg"]}})");
  REQUIRE(r.stages.back().usable);
  // One TDC offset for the session, covering the held-out point too; none per point.
  const auto* tdc = Param(r, "tdc_offset_deg@session:bench-1");
  REQUIRE(tdc != nullptr);
  CHECK(tdc->scope == idisim::calibration::Scope::kSession);
  CHECK(tdc->points.size() == 4);
  CHECK(tdc->value == Approx(0.5).margin(5e-3));
  CHECK(Param(r, "tdc_offset_deg@20mg") == nullptr);
  // The held-out point: its peg refitted on the compression (−offset = +0.1 bar), the session's
  // TDC applied without refit, and the prediction as good as the fit.
  const auto* peg = Param(r, "peg_offset_bar@20mg");
  REQUIRE(peg != nullptr);
  CHECK(peg->predicted_point);
  CHECK(peg->value == Approx(0.1).margin(5e-3));
  const auto& p = Point(r, "20mg");
  CHECK(p.predicted);
  CHECK(p.tdc_offset_deg == Approx(tdc->value).margin(1e-12));
  CHECK(p.rms_bar < 0.02);
  CHECK(std::fabs(p.imep_error_pct) < 0.5);
  // At the trace's own TDC the 0.5° shift shows as an IMEP error of its own (about 15 %/deg at
  // light load, less at 20 mg): the two figures are not the same figure.
  CHECK(std::fabs(p.imep_error_own_tdc_pct - p.imep_error_pct) > 1.0);
  CHECK(r.status == "ok");
}

TEST_CASE("a point-scope TDC offset gives one value per trace", "[calibration][predict]") {
  const auto set = SessionSet();
  const auto r = Fit(set, std::string(R"({"model": "m", "measurements": "s", "free": [)") + kFree +
                              R"(], "nuisances": {"tdc_offset_deg": {"scope": "point"}}})");
  for (const char* n : {"motored", "12mg", "20mg", "30mg"}) {
    const auto* p = Param(r, std::string("tdc_offset_deg@") + n);
    REQUIRE(p != nullptr);
    CHECK(p->value == Approx(0.5).margin(5e-3));
  }
  CHECK(Param(r, "tdc_offset_deg@session:bench-1") == nullptr);
}

TEST_CASE("gates: a fit that does not ignite or leaves CR far from the geometry fails",
          "[calibration][predict][gates]") {
  auto set = SessionSet();
  set.points.erase(set.points.begin() + 1, set.points.begin() + 3);  // motored and 30 mg
  SECTION("no ignition, K1 at its bound") {
    const auto r = Fit(set, R"({"model": "m", "measurements": "s", "free": [
        {"pointer": ["/combustion/prechamber/K1", "/combustion/main/K1"], "name": "K1",
         "initial": 1e-7, "lower": 1e-8, "upper": 1e-7, "scale": "log"}],
        "solver": {"max_iterations": 5}})");
    CHECK(r.status == "failed");
    std::string all;
    for (const auto& f : r.failures) all += f + "\n";
    INFO(all);
    CHECK(all.find("\"30mg\" does not ignite") != std::string::npos);
    CHECK(all.find("K1 = ") != std::string::npos);
    CHECK(all.find("gates/parameter_at_bound") != std::string::npos);
  }
  SECTION("compression ratio more than 1 from the model's") {
    const auto r = Fit(set, R"({"model": "m", "measurements": "s", "free": [
        {"pointer": "/geometry/compression_ratio", "initial": 19, "lower": 18, "upper": 19.5}],
        "solver": {"max_iterations": 10}})");
    CHECK(r.status == "failed");
    std::string all;
    for (const auto& f : r.failures) all += f + "\n";
    INFO(all);
    CHECK(all.find("gates/max_compression_ratio_change") != std::string::npos);
  }
  SECTION("the gates can be switched off") {
    const auto r = Fit(set, R"({"model": "m", "measurements": "s", "free": [
        {"pointer": "/geometry/compression_ratio", "initial": 19, "lower": 18, "upper": 19.5}],
        "gates": {"max_compression_ratio_change": 0, "parameter_at_bound": false,
                  "max_rms_bar": 0, "max_ivc_pressure_departure_pct": 0,
                  "require_convergence": false},
        "solver": {"max_iterations": 10}})");
    CHECK(r.failures.empty());
    CHECK(r.status == "ok");
  }
}

TEST_CASE("gates: a stage stopped at max_iterations fails the verdict, or warns when allowed",
          "[calibration][predict][gates]") {
  auto set = SessionSet();
  set.points.erase(set.points.begin() + 1, set.points.begin() + 3);
  const std::string free = std::string(R"({"model": "m", "measurements": "s", "free": [)") + kFree +
                           R"(], "solver": {"max_iterations": 1})";
  const auto r = Fit(set, free + "}");
  REQUIRE(!r.stages.empty());
  CHECK(r.stages.back().termination == "NO_CONVERGENCE");
  CHECK(r.status == "failed");
  std::string all;
  for (const auto& f : r.failures) all += f + "\n";
  INFO(all);
  CHECK(all.find("stopped without convergence after 1 iterations") != std::string::npos);
  CHECK(all.find("(gates/require_convergence)") != std::string::npos);
  const auto off = Fit(set, free + R"(, "gates": {"require_convergence": false}})");
  std::string warnings;
  for (const auto& w : off.warnings) warnings += w + "\n";
  INFO(warnings);
  for (const auto& f : off.failures)  // other gates may fail after one iteration; not this one
    CHECK(f.find("require_convergence") == std::string::npos);
  CHECK(warnings.find("(gates/require_convergence is off)") != std::string::npos);
}

TEST_CASE("gates: a sigma above the recipe's share of its value is warned about",
          "[calibration][predict][gates]") {
  auto set = SessionSet();
  set.points.erase(set.points.begin() + 1, set.points.begin() + 3);
  const std::string free =
      std::string(R"({"model": "m", "measurements": "s", "free": [)") + kFree + "]";
  auto sigma_warnings = [&](const std::string& gates) {
    const auto r = Fit(set, free + gates + "}");
    int n = 0;
    for (const auto& w : r.warnings) n += w.find("these traces do not determine it") != w.npos;
    return n;
  };
  CHECK(sigma_warnings("") == 0);  // the defaults (50 %): every constant well determined
  // A limit of 1e-9 of the value: every free model parameter is above it.
  CHECK(sigma_warnings(R"(, "gates": {"max_relative_sigma": 1e-9})") > 0);
}

TEST_CASE("a value more than 3 sigma from its prior is flagged", "[calibration][predict]") {
  const auto set = SessionSet();
  const auto r = Fit(set, R"({"model": "m", "measurements": "s", "free": [
      {"pointer": "/heat_transfer/main/a", "lower": 0.1, "upper": 1.5,
       "prior": {"mean": 0.30, "sigma": 0.01}}]})");
  const auto* a = Param(r, "/heat_transfer/main/a");
  REQUIRE(a != nullptr);
  REQUIRE(a->prior_z.has_value());
  CHECK(std::fabs(*a->prior_z) > 3);
  CHECK(std::find(a->flags.begin(), a->flags.end(), "prior_3_sigma") != a->flags.end());
  bool warned = false;
  for (const auto& w : r.warnings) warned = warned || w.find("sigma from its prior") != w.npos;
  CHECK(warned);
}

TEST_CASE("multi-start: every start is reported and the result is the same on 1 or 2 threads",
          "[calibration][predict][multistart]") {
  auto set = SessionSet();
  set.points.erase(set.points.begin() + 1, set.points.begin() + 3);
  const std::string recipe =
      std::string(R"({"model": "m", "measurements": "s", "free": [)") + kFree +
      R"(], "multistart": {"starts": 4, "threads": THREADS}, "solver": {"max_iterations": 30}})";
  auto with = [&](const char* t) {
    std::string s = recipe;
    s.replace(s.find("THREADS"), 7, t);
    return Fit(set, s);
  };
  const auto r1 = with("1"), r2 = with("2");
  REQUIRE(r1.starts.size() == 4);
  REQUIRE(r2.starts.size() == 4);
  CHECK(r1.best_start == r2.best_start);
  CHECK(r1.final_cost == r2.final_cost);  // bit for bit
  for (int i = 0; i < 4; ++i) {
    CHECK(r1.starts[i].final_cost == r2.starts[i].final_cost);
    CHECK(r1.starts[i].initial == r2.starts[i].initial);
  }
  // The starts spread over the bounds (K1 log-uniform), none twice.
  for (int i = 1; i < 4; ++i) {
    CHECK(r1.starts[i].initial[0] >= 0.001);
    CHECK(r1.starts[i].initial[0] <= 1);
    CHECK(r1.starts[i].initial[0] != r1.starts[i - 1].initial[0]);
  }
  // The best is the lowest cost of the starts that ran to their end.
  for (const auto& s : r1.starts)
    if (!s.stopped) CHECK(r1.final_cost <= s.final_cost);
}

TEST_CASE(
    "multi-start early stop: starts heading for an earlier start's minimum stop, in start order "
    "whatever the threads, and the best fit is the one without the stop",
    "[calibration][predict][multistart]") {
  // Noisy traces: the minimum's cost is the noise's, and every start reaches it.
  auto set = SessionSet(0.05);
  set.points.erase(set.points.begin() + 1, set.points.begin() + 3);
  const std::string recipe = std::string(R"({"model": "m", "measurements": "s", "free": [
          {"pointer": "/combustion/prechamber/K1", "lower": 0.005, "upper": 0.05, "scale": "log"},
          {"pointer": "/heat_transfer/main/a", "lower": 0.2, "upper": 0.8}],
          "multistart": {"starts": 6, "threads": THREADS, "stop_early": STOP},
          "solver": {"max_iterations": 100, "reference_updates": 0}})");
  auto with = [&](const char* t, const char* stop) {
    std::string s = recipe;
    s.replace(s.find("THREADS"), 7, t);
    s.replace(s.find("STOP"), 4, stop);
    return Fit(set, s);
  };
  const auto full = with("2", "false"), r1 = with("1", "true"), r2 = with("2", "true");
  REQUIRE(full.starts.size() == 6);
  REQUIRE(r1.starts.size() == 6);
  REQUIRE(r2.starts.size() == 6);
  // Without the stop every start runs to its end; these all reach one minimum, so with it the
  // later starts stop on an earlier one (start 0 never stops).
  for (const auto& s : full.starts) CHECK_FALSE(s.stopped);
  CHECK_FALSE(r1.starts[0].stopped);
  int stopped = 0;
  for (int i = 0; i < 6; ++i) {
    const auto& a = r1.starts[i];
    const auto& b = r2.starts[i];
    REQUIRE(a.stopped.has_value() == b.stopped.has_value());
    // Bit for bit on 1 or 2 threads: who stops, where, on whose minimum, at which values.
    CHECK(a.status == b.status);
    CHECK(a.values == b.values);
    CHECK(a.final_cost == b.final_cost);
    if (!a.stopped) continue;
    ++stopped;
    CHECK(a.status == "stopped");
    CHECK(a.stopped->joins == b.stopped->joins);
    CHECK(a.stopped->stage == b.stopped->stage);
    CHECK(a.stopped->iteration == b.stopped->iteration);
    REQUIRE(a.stopped->joins >= 0);
    REQUIRE(a.stopped->joins < i);
    const auto& j = r1.starts[a.stopped->joins];
    CHECK_FALSE(j.stopped);
    // Within 1 % of the span of ln K1 (0.005-0.05) and of a (0.2-0.8) of where that start ended,
    // at a cost within 5 % of its.
    CHECK(std::fabs(std::log(a.values[0] / j.values[0])) <= 0.01 * std::log(10.0) + 1e-12);
    CHECK(std::fabs(a.values[1] - j.values[1]) <= 0.01 * 0.6 + 1e-12);
    CHECK(std::fabs(a.final_cost - j.final_cost) <= 0.05 * j.final_cost);
  }
  CHECK(stopped >= 3);
  // The best is a start that ran to its end, and the minimum of the run without the stop as the
  // earliest start that reached it ended: its model values within the rule's 1 % of the span and
  // its cost within 5 % of that run's best (here start 0 at 1071.5 against start 4 at 1069.5).
  CHECK_FALSE(r1.starts[r1.best_start].stopped);
  CHECK(r1.final_cost == full.starts[r1.best_start].final_cost);
  CHECK(std::fabs(r1.final_cost - full.final_cost) <= 0.05 * full.final_cost);
  const auto& b = full.starts[full.best_start].values;
  const auto& v = r1.starts[r1.best_start].values;
  CHECK(std::fabs(std::log(v[0] / b[0])) <= 0.01 * std::log(10.0));
  CHECK(std::fabs(v[1] - b[1]) <= 0.01 * 0.6);
}

TEST_CASE("cross-validation predicts every fired fitted point once", "[calibration][predict][cv]") {
  const auto set = SessionSet();
  const auto r = Fit(set, std::string(R"({"model": "m", "measurements": "s", "free": [)") + kFree +
                              R"(], "cross_validate": {"folds": 3}})");
  REQUIRE(r.folds.size() == 3);
  std::vector<std::string> seen;
  for (const auto& f : r.folds) {
    REQUIRE(f.points.size() == 1);
    CHECK(f.points[0].predicted);
    CHECK(f.points[0].rms_bar < 0.05);  // noise-free data, a model of the right form
    seen.push_back(f.points[0].name);
  }
  std::sort(seen.begin(), seen.end());
  CHECK(seen == std::vector<std::string>{"12mg", "20mg", "30mg"});
}

TEST_CASE("the new recipe keys are validated with the pointer named", "[calibration][recipe]") {
  auto load = [](const std::string& extra) {
    return RecipeFromJson(
        Json::parse(std::string(R"({"model": "m", "measurements": "s", "free": [)") + kFree + "]" +
                    extra + "}"),
        "r.json", "");
  };
  CHECK(load("").nuisance[2].scope == idisim::calibration::Scope::kSession);  // TDC
  CHECK(load("").nuisance[0].scope == idisim::calibration::Scope::kPoint);    // peg
  CHECK_THROWS_WITH(load(R"(, "nuisances": {"tdc_offset_deg": {"scope": "day"}})"),
                    Catch::Contains("r.json: /nuisances/tdc_offset_deg/scope"));
  CHECK_THROWS_WITH(load(R"(, "nuisances": {}, "per_point": {})"), Catch::Contains("not both"));
  CHECK_THROWS_WITH(load(R"(, "gates": {"min_combustion_efficiency": 2})"),
                    Catch::Contains("/gates/min_combustion_efficiency"));
  CHECK_THROWS_WITH(load(R"(, "gates": {"ignite": true})"), Catch::Contains("unknown key"));
  CHECK_THROWS_WITH(load(R"(, "multistart": {"starts": 0})"),
                    Catch::Contains("/multistart/starts"));
  CHECK_THROWS_WITH(load(R"(, "multistart": {"design": "grid"})"),
                    Catch::Contains("/multistart/design"));
  CHECK_THROWS_WITH(load(R"(, "cross_validate": {"folds": 1})"),
                    Catch::Contains("/cross_validate/folds"));
  CHECK_THROWS_WITH(load(R"(, "predict": {"points": ["a"], "window_end_deg": 200})"),
                    Catch::Contains("/predict/window_end_deg"));
  const auto rc = load(R"(, "gates": {"max_rms_bar": 0.3}, "multistart": {"starts": 8,
      "design": "lhs", "seed": 5}, "cross_validate": {"folds": 2})");
  CHECK(rc.gates.max_rms_bar == 0.3);
  CHECK(rc.multistart.starts == 8);
  CHECK(rc.multistart.design == "lhs");
  CHECK(rc.cross_validate_folds == 2);
}

TEST_CASE(
    "a stage with window_end_deg fits the charge on the compression: a wrong combustion constant "
    "does not leak into the pegging",
    "[calibration][predict][stages]") {
  // The truth has K1_pre × 1.3 and Annand a 0.42; the recipe starts Annand and the session's TDC
  // offset at the truth and leaves K1_pre at the model's (wrong) value, none free in the stage.
  // Fitted on the compression alone (IVC to −30°) the peg offsets of both chambers are the sensor
  // offsets (peg = −offset: −0.3 … +0.3 bar); fitted on the whole trace the wrong burn rate pulls
  // them away.
  const auto set = SessionSet();
  auto fit = [&](const std::string& stage_window) {
    return Fit(set, std::string(R"({"model": "m", "measurements": "s", "free": [
        {"pointer": "/combustion/prechamber/K1", "lower": 0.001, "upper": 1, "scale": "log"},
        {"pointer": "/heat_transfer/main/a", "initial": 0.42, "lower": 0.1, "upper": 1.5}],
        "nuisances": {"tdc_offset_deg": {"initial": 0.5}, "ivc_pressure_bar": {"lower": 0.7, "upper": 1.4}},
        "solver": {"reference_updates": 0},
        "stages": [{"name": "charge", "free": ["peg_offset_bar", "peg_offset_pre_bar", "ivc_pressure_bar"])") +
                        stage_window + "}]}");
  };
  const auto compression = fit(R"(, "window_end_deg": -30)");
  const auto whole = fit("");
  const std::pair<const char*, double> pegs[] = {
      {"motored", -0.3}, {"12mg", -0.1}, {"20mg", 0.1}, {"30mg", 0.3}};
  double worst_whole = 0;
  for (const auto& [name, truth] : pegs) {
    for (const char* peg : {"peg_offset_bar@", "peg_offset_pre_bar@"}) {
      const auto* c = Param(compression, std::string(peg) + name);
      const auto* w = Param(whole, std::string(peg) + name);
      REQUIRE(c != nullptr);
      REQUIRE(w != nullptr);
      INFO(peg << name << ": compression " << c->value << ", whole trace " << w->value);
      CHECK(c->value == Approx(truth).margin(1e-3));
      worst_whole = std::max(worst_whole, std::fabs(w->value - truth));
    }
  }
  CHECK(worst_whole > 0.1);
  // The stage's window holds only while it solves: the points' costs reported afterwards are
  // over the whole trace with its weights restored, far above the windowed stage's cost, and the
  // residual count of the final problem is that of the window alone.
  double whole_cost = 0;
  int samples = 0;
  for (const auto& p : compression.points) {
    whole_cost += p.cost;
    samples += p.num_samples;
  }
  CHECK(whole_cost > 100 * compression.final_cost);
  CHECK(compression.num_residuals < samples);
  CHECK(whole.num_residuals == 2 * samples);  // both chambers' traces over the whole window
  CHECK(Point(compression, "30mg").rms_bar > 0.1);
  // An end that leaves no compression to fit (before IVC: it would wrap a cycle on and cut
  // nothing) is refused naming the key.
  CHECK_THROWS_WITH(fit(R"(, "window_end_deg": -170)"),
                    Catch::Contains("/stages/0/window_end_deg") && Catch::Contains("samples"));
}

TEST_CASE("a stage's window_end_deg is validated with the pointer named", "[calibration][recipe]") {
  auto load = [](const std::string& stage) {
    return RecipeFromJson(
        Json::parse(std::string(R"({"model": "m", "measurements": "s", "free": [)") + kFree +
                    R"(], "stages": [)" + stage + "]}"),
        "r.json", "");
  };
  CHECK(load(R"({"free": "all", "window_end_deg": -30})").stages[0].window_end_rad ==
        Approx(-30 * M_PI / 180));
  CHECK_FALSE(load(R"({"free": "all"})").stages[0].window_end_rad.has_value());
  CHECK_THROWS_WITH(load(R"({"free": "all", "window_end_deg": 200})"),
                    Catch::Contains("r.json: /stages/0/window_end_deg = 200: violated constraint "
                                    "window_end_deg <= 180"));
  CHECK_THROWS_WITH(load(R"({"free": "all", "window_end_deg": "tdc"})"),
                    Catch::Contains("/stages/0/window_end_deg"));
}
