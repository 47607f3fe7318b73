// The calibration: Ceres problem assembly from a recipe, a model and a measurement set; staged
// solves with bounds, priors and a robust loss; covariance (dense SVD); identifiability; per-point
// figures of merit. See docs/calibration.md.
// SPDX-License-Identifier: MIT
#pragma once

#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "calibration/recipe.h"
#include "engine/measurement.h"
#include "engine/model.h"

namespace idisim::calibration {

struct CalibrationOptions {
  std::FILE* progress = stderr;  ///< per-iteration progress (nullptr: silent)
};

/// One fitted scalar (model parameter or per-point nuisance), file units.
struct ParameterResult {
  /// Free-parameter name or nuisance name, with "@<point>" (scope point) or "@session:<session>"
  /// (scope session) appended.
  std::string name;
  std::string quantity;               ///< free-parameter name or nuisance name (without the point)
  std::vector<std::string> pointers;  ///< model pointers (empty for nuisances)
  std::string point;                  ///< operating point (scope point only, else "")
  Scope scope = Scope::kEngine;
  std::string session;              ///< scope session: the session label
  std::vector<std::string> points;  ///< the operating points this value applies to
  bool nuisance = false;
  double initial = 0, value = 0, lower = 0, upper = 0;
  std::optional<double> std_error;  ///< from the covariance of the final stage
  bool free_in_final_stage = false;
  bool at_bound = false;
  bool predicted_point = false;   ///< of held-out points only (refitted with everything else fixed)
  bool from_calibration = false;  ///< validation: a session value of the calibration, fixed
  std::optional<double> prior_z;  ///< (value − prior mean)/σ where a prior is given
  std::vector<std::string> flags;  ///< "at_bound", "prior_3_sigma"
};

struct StageResult {
  std::string name;
  std::vector<std::string> points, free;
  std::string termination;  ///< CONVERGENCE, NO_CONVERGENCE, FAILURE, ...
  std::string message;
  int iterations = 0;
  double initial_cost = 0, final_cost = 0, wall_s = 0;
  int num_residuals = 0, num_free = 0;
  bool usable = false;
};

/// Figures of merit of one operating point (NaN where not defined, e.g. CA50 when motored).
struct PointMetrics {
  std::string name;
  std::string session;
  bool predicted = false;  ///< held out of the fit
  bool motored = false;
  bool feasible = true;
  int num_samples = 0;
  double rms_bar = 0, rms_pre_bar = 0;
  double imep_measured_bar = 0, imep_model_bar = 0, imep_error_bar = 0, imep_error_pct = 0;
  double imep_measured_tdc0_bar = 0;  ///< measured IMEP at the trace's own TDC (offset 0)
  /// Model IMEP against the measured IMEP at the trace's own TDC: the error a user quotes.
  double imep_error_own_tdc_bar = 0, imep_error_own_tdc_pct = 0;
  double tdc_offset_deg = 0;  ///< the TDC offset applied (fitted or the session's)
  /// Gross IMEP (−180…180°, the compression and expansion strokes; the TDC offset applied): the
  /// model's full-cycle steady run against the trace. It leaves out the pumping loop, whose
  /// measured pressures a piezo sensor's thermal drift can distort.
  double imep_gross_model_bar = 0, imep_gross_measured_bar = 0, imep_gross_error_pct = 0;
  double pmax_measured_bar = 0, pmax_model_bar = 0, pmax_error_bar = 0;
  double pmax_angle_measured_deg = 0, pmax_angle_model_deg = 0, pmax_angle_error_deg = 0;
  double ca50_measured_deg = 0, ca50_model_deg = 0, ca50_error_deg = 0;
  /// Of the full-cycle steady run of the fitted model (NaN when motored), and its warning ("" when
  /// the cycle ignites and burns at least 0.97 of its fuel by EVO).
  double combustion_efficiency_evo = std::numeric_limits<double>::quiet_NaN();
  std::string combustion_warning;
  /// Energy closure. release_ratio: the trace's apparent heat release over the window against
  /// the model's on the same samples (single-zone, γ 1.35: the analysis' bias and the wall heat
  /// cancel like for like); 1 when the trace shows the heat the model releases from the fuel the
  /// set gives. energy_closure: that times the model's combustion efficiency at EVO, the fuel
  /// energy the trace shows per unit of m_f LHV (to hold against a measured combustion
  /// efficiency). NaN when motored.
  double release_ratio = std::numeric_limits<double>::quiet_NaN();
  double energy_closure = std::numeric_limits<double>::quiet_NaN();
  /// Where the set gives an exhaust analysis: the combustion efficiency it gives by the carbon
  /// balance (analysis::ExhaustCombustionEfficiency) and energy_closure over it, 1 when the trace
  /// shows m_f LHV η_c; NaN without one or when motored.
  double exhaust_combustion_efficiency = std::numeric_limits<double>::quiet_NaN();
  double energy_closure_exhaust = std::numeric_limits<double>::quiet_NaN();
  double cost = 0;  ///< ½ Σ r² of this point at the solution (no loss)
  /// The IVC pressure the closed cycle started from (fitted nuisance, or the model's own) and the
  /// model's own (the full-cycle steady run of the calibrated file at this point) [bar]; their
  /// relative difference [%] (the IVC-pressure diagnostic, gates/max_ivc_pressure_departure_pct).
  double p_ivc_bar = std::numeric_limits<double>::quiet_NaN();
  double p_ivc_model_bar = std::numeric_limits<double>::quiet_NaN();
  double p_ivc_departure_pct = std::numeric_limits<double>::quiet_NaN();
  /// As run: the calibrated file as `simulate` runs it (its own gas exchange and IVC state; the
  /// session's TDC offset), with only the pegging (a sensor property) fitted, by least squares on
  /// the compression (samples up to predict.window_end_deg). Figures as above.
  bool as_run = false;
  double peg_offset_bar = 0, peg_offset_pre_bar = 0;  ///< the pegs applied [bar]
  // Traces at the samples, for the plots.
  std::vector<double> theta_deg, p_measured_bar, p_model_bar, p_pre_measured_bar, p_pre_model_bar;
};

struct FlatDirection {
  double relative_singular_value = 0;  ///< σ_k / σ_max of the column-scaled Jacobian
  std::vector<std::pair<std::string, double>> components;  ///< dominant entries of the vector
};

/// One start of a multi-start search.
struct StartResult {
  int index = 0;
  std::vector<double> initial;  ///< file units, order of Recipe::free
  std::vector<double> values;   ///< fitted, file units
  double final_cost = 0;
  bool usable = false;
  /// "ok", "failed" (a gate), "unusable" (a stage failed) or "stopped" (early stop: heading for
  /// the minimum of an earlier start; `values` and `final_cost` are where it stopped)
  std::string status;
  bool distinct = false;  ///< another minimum: parameters > 3 σ of the best from the best's
  double prediction_rms_bar = 0;  ///< RMS of its model traces − the best's, fitted points
  struct Stop {
    int joins = -1;     ///< the earlier start whose minimum it was heading for
    std::string stage;  ///< the stage it stopped in
    int iteration = 0;  ///< the Ceres iteration of that stage
  };
  std::optional<Stop> stopped;
};

/// One fold of a cross-validation: the points held out and their figures (predicted).
struct FoldResult {
  int fold = 0;
  std::vector<std::string> held_out;
  double final_cost = 0;
  std::string status;
  std::vector<PointMetrics> points;  ///< the held-out points of this fold, as run
};

struct CalibrationResult {
  engine::EngineModel fitted;  ///< the input model with the fitted values
  std::vector<ParameterResult> parameters;
  // Covariance of the parameters free in the final stage (order of corr_names).
  bool covariance_ok = false;
  std::string covariance_message;
  std::vector<std::string> corr_names;
  std::vector<std::vector<double>> correlation;
  bool sigma_scaled = true;        ///< covariance multiplied by the residual variance s²
  double residual_variance = 1.0;  ///< s² = 2 cost / (m − n)
  int num_residuals = 0, num_free = 0;
  double final_cost = 0;
  std::vector<StageResult> stages;
  std::vector<PointMetrics> points;
  /// The same points as run (PointMetrics::as_run), in the order of `points`: the figures the
  /// verdict gates on and the headline of the reports.
  std::vector<PointMetrics> as_run;
  // Identifiability.
  std::vector<std::string> at_bound;
  std::vector<std::tuple<std::string, std::string, double>> high_correlations;
  std::vector<FlatDirection> flat_directions;
  std::vector<double> singular_values;  ///< relative, descending
  std::vector<std::string> warnings;    ///< human-readable, also printed on progress
  /// The verdict: "ok" or "failed" (a gate of Recipe::gates failed, or a stage); the reasons.
  std::string status = "ok";
  std::vector<std::string> failures;
  // Multi-start search (one entry per start; empty for a single start).
  std::vector<StartResult> starts;
  int best_start = 0;
  std::vector<FoldResult> folds;  ///< cross-validation (empty without)
  double wall_s = 0;
};

/// Runs the calibration: the staged fit (from every start of Recipe::multistart, on threads, the
/// best kept), the held-out predictions, the gates, and the folds of Recipe::cross_validate_folds.
/// With Recipe::validate_only, only the predictions. Everything (recipe against model and set) is
/// validated before any solve; errors are ConfigError (recipe, naming its file and pointer) or
/// DataError (traces). Same inputs, same result, whatever the number of threads.
CalibrationResult Calibrate(const Recipe& recipe, const engine::EngineModel& model,
                            const engine::MeasurementSet& set,
                            const CalibrationOptions& options = {});

/// Residuals and Jacobian of one point's cost function at the recipe's initial values, with the
/// recipe's derivative method (tests and benchmarks). Row-major rows × cols; columns are the
/// point's parameter blocks in `names` order (stored values: ln v for log-scale parameters).
struct PointJacobian {
  bool ok = false;
  int rows = 0, cols = 0;
  std::vector<std::string> names;
  std::vector<double> residuals, jacobian;
  double seconds_per_evaluation = 0;  ///< residuals + Jacobian, mean over the repetitions
  double seconds_per_residual = 0;    ///< residuals only
};
PointJacobian EvaluatePointJacobian(const Recipe& recipe, const engine::EngineModel& model,
                                    const engine::MeasurementSet& set, const std::string& point,
                                    int repetitions = 1);

/// Single-zone apparent heat release (γ constant) of a pressure trace on angles φ [rad] with
/// main-chamber volumes V [m³]: cumulative Q(φ) [J]. dQ = γ/(γ−1) p dV + 1/(γ−1) V dp.
std::vector<double> ApparentHeatRelease(const std::vector<double>& p_pa,
                                        const std::vector<double>& v_m3, double gamma = 1.35);
/// CA50 [rad] of a cumulative heat release: where Q reaches Q_min + ½(Q_max − Q_min), Q_min the
/// minimum before the maximum. NaN when the release is not positive.
double Ca50(const std::vector<double>& phi, const std::vector<double>& q);

/// Net indicated mean effective pressure [Pa] of a measured trace over one whole cycle (the
/// sample at θ is at crank angle θ − tdc_offset). NaN if the trace spans less than a cycle.
double TraceImep(const engine::MeasuredPoint& m, const geometry::CylinderGeometry<double>& g,
                 double tdc_offset_rad);
/// Gross IMEP [Pa] of a measured trace: ∫ p dV over −180…180° of the shifted angle θ −
/// tdc_offset. NaN if the trace does not cover that range.
double TraceImepGross(const engine::MeasuredPoint& m, const geometry::CylinderGeometry<double>& g,
                      double tdc_offset_rad);

}  // namespace idisim::calibration
