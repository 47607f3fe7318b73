// Real data: calibration/tue-1d90/soi_sweep.json on the TU/e 1D90 traces (fit on 15/17/19/21 deg
// BTDC with one session TDC offset and the geometric CR, predict 16/18/20 and the load sweep with
// nothing of the engine or the session refitted). Skips when ../shared/validation is not present.
// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <string>

#include "calibration/calibration.h"
#include "calibration/recipe.h"
#include "io/measurements.h"
#include "io/model_json.h"
#include "io/recipe_json.h"

TEST_CASE("TU/e 1D90 SOI sweep: fit and held-out prediction at the session TDC",
          "[calibration][real-data][slow]") {
  const std::string data = std::string(IDISIM_SHARED_DIR) + "/validation/tue-1d90-2024-avg";
  if (!std::filesystem::is_directory(data)) {
    WARN("skipped: " << data << " is not present");
    return;
  }
  const std::string root = IDISIM_SOURCE_DIR;
  const auto rc = idisim::io::LoadRecipe(root + "/calibration/tue-1d90/soi_sweep.json");
  const auto model = idisim::io::LoadModel(rc.model_path);
  const auto set = idisim::io::LoadMeasurementSet(rc.measurements_path);
  idisim::calibration::CalibrationOptions o;
  o.progress = nullptr;
  const auto r = idisim::calibration::Calibrate(rc, model.model, set, o);
  std::string failures;
  for (const auto& f : r.failures) failures += f + "; ";
  INFO("status " << r.status << ": " << failures);
  for (const auto& s : r.stages) CHECK(s.usable);
  CHECK(r.starts.size() == 8);
  // One TDC offset for the session, inside its bounds; the compression ratio is not fitted.
  int tdc = 0;
  for (const auto& q : r.parameters) {
    CHECK(q.name != "/geometry/compression_ratio");
    if (q.quantity == "tdc_offset_deg") {
      ++tdc;
      CHECK(q.name == "tdc_offset_deg@session:tue-1d90-2024-11-25");
      CHECK(std::fabs(q.value) < 2.0);
    }
  }
  CHECK(tdc == 1);
  int held_out = 0;
  for (const auto& p : r.points) {
    INFO(p.name << ": RMS " << p.rms_bar << " bar, IMEP at own TDC " << p.imep_error_own_tdc_pct
                << " %, p_max " << p.pmax_error_bar << " bar, CA50 " << p.ca50_error_deg << " deg");
    held_out += p.predicted ? 1 : 0;
    // Recorded in docs/validation.md (fitted RMS 0.31-0.77 bar; held out 1.3-2.3 bar, p_max
    // +5.4 to +9.1 bar, CA50 -2.3 to -2.5 deg, IMEP at the trace's own TDC -9 to -31 %): these
    // bounds catch regressions, they are not the targets, which are missed.
    CHECK(p.rms_bar < (p.predicted ? 3.0 : 1.0));
    CHECK(std::fabs(p.pmax_error_bar) < (p.predicted ? 12.0 : 2.0));
    CHECK(std::fabs(p.ca50_error_deg) < (p.predicted ? 4.0 : 1.0));
    CHECK(std::fabs(p.imep_error_own_tdc_pct) < 35.0);
    // Every point burns its fuel (issue 12; 0.71 at 2 bar with the single-zone law).
    CHECK(p.combustion_efficiency_evo >= 0.97);
    CHECK(p.combustion_warning.empty());
  }
  CHECK(held_out == 6);
}
