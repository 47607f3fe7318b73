// Calibration recipes: free parameters, nuisances, window, weights, loss, solver, stages (the
// in-memory form; io/recipe_json.h reads the JSON files, calibration/*/ *.json, and every key is
// described in docs/calibration.md).
// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calibration/types.h"
#include "core/field.h"

namespace idisim::calibration {

/// Optional Gaussian prior; the mean defaults to the initial value.
struct PriorSpec {
  bool enabled = false;
  std::optional<double> mean;
  double sigma = 0;
};

/// What one value of a parameter covers: one operating point, one measurement session (the points
/// of a set with the same `session` label) or the whole engine (every point).
enum class Scope { kPoint, kSession, kEngine };
const char* ScopeName(Scope s);

/// One free model parameter (possibly shared by several pointers, possibly one per point or
/// session).
struct FreeSpec {
  std::string name;                   ///< label (defaults to the first pointer)
  std::vector<std::string> pointers;  ///< fields that take this value (file units of the first)
  std::vector<FieldInfo> fields;
  std::optional<double> initial;  ///< file units; default: the model's value
  double lower = 0, upper = 0;    ///< file units
  PriorSpec prior;
  Scale scale = Scale::kLinear;
  Scope scope = Scope::kEngine;  ///< engine (default), session or point ("per_point": true)
  bool per_point = false;        ///< scope != kEngine (kept for the callers that ask)
  /// Fixed configuration freed through the gas exchange (FieldInfo::calibratable_as_run; only
  /// with Recipe::ivc_state kModel). It overrides a measured point's own value of the field.
  bool config = false;
  std::string json_pointer;  ///< where it is in the recipe, for messages ("/free/3")
};

/// Nuisance parameters (of the measurement, not the model).
enum class Nuisance : int {
  kPegBar = 0,       ///< peg_offset_bar: added to the measured main-chamber pressure
  kPegPreBar = 1,    ///< peg_offset_pre_bar: added to the measured prechamber pressure
  kTdcDeg = 2,       ///< tdc_offset_deg: the measured trace is read at φ + δ
  kIvcTempK = 3,     ///< ivc_temperature_K: main-chamber temperature at IVC
  kIvcPressBar = 4,  ///< ivc_pressure_bar: main-chamber pressure at IVC
  kCount = 5,
};
const char* NuisanceName(Nuisance n);
/// The nuisance of that name (the inverse of NuisanceName), nullopt for any other string.
std::optional<Nuisance> NuisanceByName(const std::string& name);

struct NuisanceSpec {
  bool enabled = false;
  Scope scope = Scope::kPoint;    ///< TDC offset: kSession by default (one encoder set-up)
  std::optional<double> initial;  ///< default: 0 (offsets) or the reference steady run (IVC)
  std::optional<double> lower, upper;
  PriorSpec prior;
};

/// Which points a stage (or the fit) uses.
struct PointSelector {
  enum Kind { kAll, kMotored, kFired, kNames } kind = kAll;
  std::vector<std::string> names;
  std::string json_pointer;
};

struct StageSpec {
  std::string name;
  bool all_free = true;           ///< "free": "all"
  std::vector<std::string> free;  ///< names of free parameters and nuisances
  PointSelector points;
  std::optional<int> max_iterations;
  /// The stage sees only the samples up to this crank angle (e.g. −30°: the compression, so that
  /// the IVC state and pegging are fitted on the part of the trace the combustion does not touch,
  /// as they are for held-out points). Unset: the recipe's window.
  std::optional<double> window_end_rad;
  std::string json_pointer;
};

struct PredictSpec {
  std::vector<std::string> points;
  /// Nuisances refitted on held-out points (everything else fixed); only those of the point's
  /// own scope, or of a session without fitted points, are refitted.
  std::vector<Nuisance> free;
  /// The refit uses the samples up to this crank angle (default −30°: the compression), so that
  /// nothing of the combustion the prediction is judged on is fitted.
  double window_end_rad = -0.5235987755982988;
};

/// The verdict of a fit: each gate that fails makes the calibration fail (exit 3, no calibrated
/// file unless --allow-failed).
struct GateSpec {
  bool ignition = true;                    ///< every fitted fired point ignites
  double min_combustion_efficiency = 0.9;  ///< at EVO, fitted fired points (0: off)
  double max_rms_bar = 1.0;                ///< RMS of a fitted point as run (0: off)
  /// |fitted IVC pressure − the model's own| / the model's own [%], fitted points, when the IVC
  /// pressure is a nuisance (0: off)
  double max_ivc_pressure_departure_pct = 2.0;
  /// |release ratio − 1| of a fitted fired point as run (PointMetrics::release_ratio; 0: off)
  double max_energy_closure_error = 0.0;
  bool parameter_at_bound = true;             ///< no fitted parameter or nuisance at a bound
  double max_compression_ratio_change = 1.0;  ///< |CR − the base model's| when CR is free (0: off)
  double max_prior_sigma = 0;  ///< fail when a value is this many σ from its prior (0: warn only)
  /// A stage that stopped without convergence (Ceres NO_CONVERGENCE: max_iterations or the time
  /// limit reached) fails the verdict; off, it is a warning.
  bool require_convergence = true;
  /// Warn when a free model parameter's σ exceeds this share of its value (0: off); a σ below
  /// 1e-6 of the value is always warned about (not a meaningful uncertainty).
  double max_relative_sigma = 0.5;
};

/// Early stop of a multi-start search: the cost of a stopping iterate lies within this share of
/// the earlier start's cost at the end of the same stage.
inline constexpr double kStopCostShare = 0.05;

/// Multi-start global search: the staged fit from `starts` points of a design over the free
/// parameters' bounds (start 0 is the recipe's own initial values).
struct MultiStartSpec {
  int starts = 1;
  std::string design = "sobol";  ///< "sobol" or "lhs"
  unsigned long long seed = 1;
  int threads = 0;  ///< 0: all cores
  /// Early stop: a start stops when every parameter (nuisances too) lies within stop_tolerance of
  /// its bound span of where an earlier, completed start ended the same stage (calibration.cpp,
  /// StartRegistry; docs/calibration.md).
  bool stop_early = true;
  double stop_tolerance = 0.01;
};

/// Where a point's closed cycle starts: kReference, the state at IVC of a steady run made once per
/// stage (its pressure and temperature from the IVC nuisances where they are free); kModel, the IVC
/// state of the model's own full-cycle steady run at the current parameters at every evaluation,
/// so that the fit is the calibrated file as `simulate` runs it (its sensitivities by central
/// differences of the steady run; breathing and injection fields may then be free).
enum class IvcState { kReference, kModel };

enum class LossType { kTrivial, kHuber, kCauchy, kSoftL1 };
enum class Derivatives { kAutomatic, kAutomaticDynamic, kNumeric };

struct SolverSpec {
  int max_iterations = 100;
  double function_tolerance = 1e-8;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;
  std::string linear_solver = "DENSE_QR";
  std::string trust_region = "levenberg_marquardt";
  int num_threads = 1;
  double max_time_s = 3600;
  /// After the last stage: refresh the reference IVC state (steady run with the fitted values)
  /// and solve the last stage again, this many times.
  int reference_updates = 1;
};

struct Recipe {
  std::string path;      ///< recipe file ("" when built in code)
  std::string label;     ///< prefix of messages (the path)
  std::string dir;       ///< directory relative paths are resolved against
  std::string document;  ///< the recipe after --set overrides, as JSON text (provenance)
  std::vector<std::string> overrides;
  std::string description;
  std::string model_path;           ///< resolved
  std::string measurements_path;    ///< resolved ("" when the set is given in code)
  std::vector<std::string> points;  ///< subset of the set used at all (empty: all)
  std::vector<FreeSpec> free;
  std::array<NuisanceSpec, static_cast<int>(Nuisance::kCount)> nuisance;
  bool window_start_ivc = true, window_end_evo = true;
  double window_start_rad = 0, window_end_rad = 0;
  double weight_main = 1, weight_pre = 1;
  std::map<std::string, double> weight_points;
  bool absolute_sigma = false;
  bool sigma_constant = false;
  double sigma_constant_pa = 0.1e5;
  double sigma_floor_pa = 0.001e5;
  LossType loss = LossType::kTrivial;
  double loss_scale = 1.0;
  SolverSpec solver;
  Derivatives derivatives = Derivatives::kAutomatic;
  IvcState ivc_state = IvcState::kReference;
  std::vector<StageSpec> stages;  ///< empty: one stage, everything free, all points
  PredictSpec predict;
  GateSpec gates;
  MultiStartSpec multistart;
  int cross_validate_folds = 0;  ///< K-fold cross-validation of the fitted points (0: none)
  bool plots = true;
  /// Validation only (idisim validate): every point is predicted with the model fixed; session
  /// nuisances of a known session take these values ({nuisance name, session} → file units).
  bool validate_only = false;
  /// Fixed fields whose model value replaces a point's measured one (validation of a calibration
  /// that freed them: its file carries the fitted breathing, as simulate runs it).
  std::vector<std::string> model_fields_over_points;
  std::map<std::pair<std::string, std::string>, double> session_values;
};

}  // namespace idisim::calibration
