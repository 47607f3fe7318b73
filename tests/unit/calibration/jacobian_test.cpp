// The three derivative paths of a point's residual agree: fixed-size Jets ("automatic"),
// DynamicAutoDiffCostFunction ("automatic_dynamic") and central differences ("numeric").
// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <string>

#include "calibration/calibration.h"
#include "calibration/recipe.h"
#include "io/measurements.h"
#include "io/model_json.h"
#include "io/recipe_json.h"
#include "support/e6_params.h"
#include "support/synthetic_points.h"

namespace {

using idisim::calibration::EvaluatePointJacobian;
using idisim::calibration::PointJacobian;
using idisim::io::Json;

// A fired point with both chambers, evaluated away from the optimum (TDC offset 0.3° initially,
// model defaults against a different truth), so every column is non-trivial.
PointJacobian Jacobian(const std::string& derivatives) {
  auto model = idisim::test::E6Params();
  auto truth =
      idisim::test::FastE6();  // the same engine on uniform trace rows (synthetic_points.h)
  idisim::test::PreWw(truth).k1_per_deg = 0.016;
  idisim::test::MainAnnand(truth).a = 0.4;
  idisim::engine::MeasurementSet set;
  idisim::test::SyntheticOptions so;
  so.sensor_offset_bar = 0.2;
  so.tdc_shift_deg = 0.5;
  set.points.push_back(idisim::test::SyntheticPoint(truth, "20mg", 20e-6, so));
  Json doc = Json::parse(R"({
    "model": "in-memory", "measurements": "in-memory",
    "free": [
      {"pointer": "/combustion/prechamber/K1", "lower": 0.001, "upper": 1, "scale": "log"},
      {"pointer": "/combustion/prechamber/K2", "lower": 1e4, "upper": 1e10, "scale": "log"},
      {"pointer": ["/combustion/main/act_K", "/combustion/prechamber/act_K"], "name": "act_K",
       "lower": 8000, "upper": 16000},
      {"pointer": "/heat_transfer/main/a", "lower": 0.1, "upper": 1.5},
      {"pointer": "/heat_transfer/prechamber/a", "lower": 0.05, "upper": 1.5},
      {"pointer": "/geometry/compression_ratio", "lower": 18, "upper": 24}
    ],
    "per_point": {"tdc_offset_deg": {"initial": 0.3}, "peg_offset_bar": {"initial": 0.1}}
  })");
  doc["derivatives"] = derivatives;
  const auto rc = idisim::io::RecipeFromJson(doc, "test-recipe", "");
  return EvaluatePointJacobian(rc, model, set, "20mg");
}

}  // namespace

TEST_CASE("automatic (fixed-size Jets) and numeric Jacobians agree", "[calibration][jacobian]") {
  const PointJacobian a = Jacobian("automatic");
  const PointJacobian n = Jacobian("numeric");
  const PointJacobian d = Jacobian("automatic_dynamic");
  REQUIRE(a.ok);
  REQUIRE(n.ok);
  REQUIRE(d.ok);
  REQUIRE(a.rows == n.rows);
  REQUIRE(a.cols == n.cols);
  REQUIRE(a.cols == 11);  // 6 model parameters + 5 nuisances (peg, peg_pre, tdc, T_ivc, p_ivc)
  for (int i = 0; i < a.rows; ++i) {
    REQUIRE(a.residuals[i] == Approx(n.residuals[i]).epsilon(1e-12));
  }
  for (int k = 0; k < a.cols; ++k) {
    double amax = 0;
    for (int i = 0; i < a.rows; ++i) amax = std::fmax(amax, std::fabs(a.jacobian[i * a.cols + k]));
    INFO("column " << a.names[k] << ", max |J| " << amax);
    REQUIRE(amax > 0);
    // Dominant entries (≥ 10 % of the column maximum): relative 1e-4.
    int dominant = 0;
    double worst = 0, worst_dyn = 0;
    for (int i = 0; i < a.rows; ++i) {
      const double ja = a.jacobian[i * a.cols + k], jn = n.jacobian[i * a.cols + k];
      const double jd = d.jacobian[i * a.cols + k];
      worst_dyn = std::fmax(worst_dyn, std::fabs(ja - jd) / amax);
      if (std::fabs(ja) < 0.1 * amax) continue;
      ++dominant;
      worst = std::fmax(worst, std::fabs(ja - jn) / std::fabs(ja));
    }
    INFO("dominant entries " << dominant << ", worst relative difference (numeric) " << worst
                             << ", (dynamic, relative to the column max) " << worst_dyn);
    CHECK(dominant > 0);
    CHECK(worst < 1e-4);
    // The two automatic paths are the same derivatives up to rounding.
    CHECK(worst_dyn < 1e-10);
  }
}

// Cost of one Jacobian of a fired point (figures of docs/performance.md):
//   build/tests/idisim_tests "[calibration-bench]"
TEST_CASE("Jacobian cost per derivative method", "[.][calibration-bench]") {
  for (const char* m : {"automatic", "automatic_dynamic", "numeric"}) {
    auto model = idisim::test::E6Params();
    (void)model;
    const std::string root = IDISIM_SOURCE_DIR;
    auto rc = idisim::io::LoadRecipe(root + "/calibration/ricardo-e6/steady.json",
                                     {std::string("/derivatives=\"") + m + "\""});
    const auto lm = idisim::io::LoadModel(rc.model_path);
    const auto set = idisim::io::LoadMeasurementSet(rc.measurements_path);
    const PointJacobian j = EvaluatePointJacobian(rc, lm.model, set, "load100", 10);
    std::printf(
        "%-18s point load100: %d residuals x %d parameters: residuals %.2f ms, "
        "residuals + Jacobian %.2f ms\n",
        m, j.rows, j.cols, 1e3 * j.seconds_per_residual, 1e3 * j.seconds_per_evaluation);
    CHECK(j.ok);
  }
}
