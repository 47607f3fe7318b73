// Calibration outputs: the calibrated model file (with provenance and uncertainty), the report and
// the per-point plot data. Pure functions returning documents; the CLI writes them.
// SPDX-License-Identifier: MIT
#pragma once

#include <cstdio>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calibration/calibration.h"
#include "engine/measurement.h"
#include "io/model_json.h"

namespace idisim::io {

/// An input file of the run, for the provenance record.
struct InputFile {
  std::string role;  ///< "model", "recipe", "measurement_set", "trace"
  std::string path;
  std::string sha256;
};

/// Appends every trace file the set's points were read from (each once, in the order read) with
/// its SHA-256.
void AppendTraceInputs(const engine::MeasurementSet& set, std::vector<InputFile>* inputs);
/// The inputs' paths (e.g. for OutputStage::ProtectInputs).
std::vector<std::string> PathsOf(const std::vector<InputFile>& inputs);

/// The operating range a calibrated model was fitted on: /provenance/operating_range as
/// CalibratedModelJson writes it ({"speed_rpm": [lo, hi], "fuel_mg": [lo, hi]}).
struct OperatingRange {
  double speed_lo_rpm, speed_hi_rpm, fuel_lo_mg, fuel_hi_mg;
};

/// Reads the operating range from a model file's provenance: nullopt if the provenance has none;
/// ConfigError naming `file`, the pointer and the rule if it is there but malformed (checked when
/// the model is loaded, not after a run).
std::optional<OperatingRange> ReadOperatingRange(const Json& provenance, const std::string& file);

/// The model document: ModelToJson of the fitted parameters (with the transient hardware of the
/// `base` model, carried through) plus "provenance" and "uncertainty". No date or timing: the
/// same inputs give the same bytes.
Json CalibratedModelJson(const calibration::CalibrationResult& r, const LoadedModel& base,
                         const calibration::Recipe& recipe, const engine::MeasurementSet& set,
                         const std::vector<InputFile>& inputs);

/// report.json. `plot_files[i]` is the PNG of r.points[i] relative to the output directory ("" if
/// none).
Json ReportJson(const calibration::CalibrationResult& r, const calibration::Recipe& recipe,
                const std::vector<std::string>& plot_files);

/// The figures of one operating point as report.json lists them (also idisim validate's).
Json PointMetricsJson(const calibration::PointMetrics& p);

/// One line per point on `out`: RMS, the IMEP error at the trace's own TDC (and at the fitted TDC
/// where an offset was applied), p_max and CA50 errors.
void PrintPointLines(std::FILE* out, const char* tool,
                     const std::vector<calibration::PointMetrics>& points);

/// Plot data of one point: CSV with theta_deg, p_measured_bar, p_model_bar, residual_bar (and the
/// prechamber columns when used).
std::string PointCsv(const calibration::PointMetrics& p);
/// gnuplot script drawing `csv_name` into `png_name` (measured vs fitted, and the residual).
/// `role` ("fitted", "held out", ...) goes into the title; empty: "held out" for a predicted
/// point of a calibration, nothing for a fitted one.
std::string PointPlotScript(const calibration::PointMetrics& p, const std::string& csv_name,
                            const std::string& png_name, const std::string& role = "");
/// A file-name-safe version of a point name.
std::string SafeFileName(const std::string& name);
/// `base`, or `base_2`, `base_3`, … when `used` already holds it: a name not given before (the
/// names given are counted in `used`), e.g. for the files of points with the same safe name.
std::string UniqueName(const std::string& base, std::map<std::string, int>* used);

}  // namespace idisim::io
