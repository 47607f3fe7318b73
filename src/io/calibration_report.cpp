// Calibration outputs.
// SPDX-License-Identifier: MIT
#include "io/calibration_report.h"

#include <ceres/version.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>

#include "core/errors.h"
#include "core/units.h"
#include "io/files.h"
#include "io/outputs.h"
#include "io/text.h"
#include "io/version.h"

namespace idisim::io {

using namespace calibration;

namespace {

Json Num(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }
Json Opt(const std::optional<double>& x) {
  return x && std::isfinite(*x) ? Json(*x) : Json(nullptr);
}

Json StageJson(const StageResult& s) {
  Json j;
  j["name"] = s.name;
  j["points"] = s.points;
  j["free"] = s.free;
  j["termination"] = s.termination;
  j["message"] = s.message;
  j["iterations"] = s.iterations;
  j["initial_cost"] = Num(s.initial_cost);
  j["final_cost"] = Num(s.final_cost);
  j["timing"] = {{"wall_s", s.wall_s}};
  j["residuals"] = s.num_residuals;
  j["free_parameters"] = s.num_free;
  j["usable"] = s.usable;
  return j;
}

Json ParameterJson(const ParameterResult& p) {
  Json j;
  j["name"] = p.name;
  if (!p.nuisance) {
    if (p.pointers.size() == 1)
      j["pointer"] = p.pointers[0];
    else
      j["pointers"] = p.pointers;
  } else {
    j["nuisance"] = p.quantity;
  }
  j["scope"] = ScopeName(p.scope);
  if (!p.point.empty()) j["point"] = p.point;
  if (!p.session.empty()) j["session"] = p.session;
  if (p.scope != Scope::kPoint) j["points"] = p.points;
  j["value"] = Num(p.value);
  j["std_error"] = Opt(p.std_error);
  j["initial"] = Num(p.initial);
  j["lower"] = Num(p.lower);
  j["upper"] = Num(p.upper);
  j["at_bound"] = p.at_bound;
  j["free_in_final_stage"] = p.free_in_final_stage;
  if (p.predicted_point) j["held_out_point"] = true;
  if (p.from_calibration) j["from_calibration"] = true;
  if (p.prior_z) j["prior_z"] = Num(*p.prior_z);
  j["flags"] = p.flags;
  return j;
}

Json CorrelationJson(const CalibrationResult& r) {
  Json j;
  j["names"] = r.corr_names;
  Json m = Json::array();
  for (const auto& row : r.correlation) {
    Json jr = Json::array();
    for (double c : row) jr.push_back(std::round(c * 1e6) / 1e6);
    m.push_back(jr);
  }
  j["matrix"] = m;
  return j;
}

// The covariance in full (the correlation above is rounded): Σ_ij = ρ_ij σ_i σ_j in file units,
// the order of corr_names, so that an ensemble (`idisim study`) can draw the parameters.
Json CovarianceJson(const CalibrationResult& r) {
  std::vector<double> se;
  Json pointers = Json::array();
  for (const auto& n : r.corr_names) {
    double s = std::numeric_limits<double>::quiet_NaN();
    Json ptr = nullptr;
    for (const auto& p : r.parameters)
      if (p.name == n) {
        if (p.std_error) s = *p.std_error;
        if (!p.nuisance) ptr = p.pointers.size() == 1 ? Json(p.pointers[0]) : Json(p.pointers);
      }
    se.push_back(s);
    pointers.push_back(ptr);
  }
  Json j;
  j["names"] = r.corr_names;
  j["pointers"] = pointers;
  j["unit"] =
      "file units of each parameter (log-scale parameters linearised, as their std_error); "
      "sigma_i = sqrt(matrix[i][i]); nuisances (offsets per point) have no pointer";
  // Symmetric exactly (Ceres' covariance is symmetric to round-off): the mean of both triangles,
  // computed once per pair.
  const std::size_t n = r.corr_names.size();
  std::vector<std::vector<double>> c(n, std::vector<double>(n));
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t k = i; k < n; ++k)
      c[i][k] = c[k][i] = 0.5 * (r.correlation[i][k] + r.correlation[k][i]) * se[i] * se[k];
  Json m = Json::array();
  for (std::size_t i = 0; i < n; ++i) {
    Json row = Json::array();
    for (std::size_t k = 0; k < n; ++k) row.push_back(Num(c[i][k]));
    m.push_back(row);
  }
  j["matrix"] = m;
  return j;
}

}  // namespace

Json PointMetricsJson(const PointMetrics& p) {
  Json jp;
  jp["name"] = p.name;
  jp["session"] = p.session;
  jp["used_for"] = p.predicted ? "prediction (held out)" : "fit";
  jp["motored"] = p.motored;
  jp["feasible"] = p.feasible;
  jp["samples"] = p.num_samples;
  jp["rms_bar"] = Num(p.rms_bar);
  jp["rms_pre_bar"] = Num(p.rms_pre_bar);
  jp["imep_error_pct"] = Num(p.imep_error_pct);
  jp["imep_error_bar"] = Num(p.imep_error_bar);
  jp["imep_measured_bar"] = Num(p.imep_measured_bar);
  jp["imep_model_bar"] = Num(p.imep_model_bar);
  jp["imep_measured_tdc0_bar"] = Num(p.imep_measured_tdc0_bar);
  jp["pmax_error_bar"] = Num(p.pmax_error_bar);
  jp["pmax_measured_bar"] = Num(p.pmax_measured_bar);
  jp["pmax_model_bar"] = Num(p.pmax_model_bar);
  jp["pmax_angle_error_deg"] = Num(p.pmax_angle_error_deg);
  jp["pmax_angle_measured_deg"] = Num(p.pmax_angle_measured_deg);
  jp["pmax_angle_model_deg"] = Num(p.pmax_angle_model_deg);
  jp["ca50_error_deg"] = Num(p.ca50_error_deg);
  jp["ca50_measured_deg"] = Num(p.ca50_measured_deg);
  jp["ca50_model_deg"] = Num(p.ca50_model_deg);
  jp["combustion_efficiency_evo"] = Num(p.combustion_efficiency_evo);
  jp["release_ratio"] = Num(p.release_ratio);
  jp["energy_closure"] = Num(p.energy_closure);
  jp["exhaust_combustion_efficiency"] = Num(p.exhaust_combustion_efficiency);
  jp["energy_closure_exhaust"] = Num(p.energy_closure_exhaust);
  jp["incomplete_combustion"] = !p.combustion_warning.empty();
  if (!p.combustion_warning.empty()) jp["combustion_warning"] = p.combustion_warning;
  jp["imep_error_own_tdc_pct"] = Num(p.imep_error_own_tdc_pct);
  jp["imep_error_own_tdc_bar"] = Num(p.imep_error_own_tdc_bar);
  jp["imep_gross_model_bar"] = Num(p.imep_gross_model_bar);
  jp["imep_gross_measured_bar"] = Num(p.imep_gross_measured_bar);
  jp["imep_gross_error_pct"] = Num(p.imep_gross_error_pct);
  jp["tdc_offset_deg"] = Num(p.tdc_offset_deg);
  jp["peg_offset_bar"] = Num(p.peg_offset_bar);
  jp["p_ivc_bar"] = Num(p.p_ivc_bar);
  jp["p_ivc_model_bar"] = Num(p.p_ivc_model_bar);
  jp["p_ivc_departure_pct"] = Num(p.p_ivc_departure_pct);
  jp["cost"] = Num(p.cost);
  return jp;
}

namespace {

/// Root mean square of the as-run figures over the fitted and the held-out points.
Json AsRunSummaryJson(const CalibrationResult& r) {
  Json j = Json::object();
  for (const bool held : {false, true}) {
    double rms = 0, imep = 0, pmax = 0, ca50 = 0;
    int n = 0, n_fired = 0;
    for (const auto& p : r.as_run) {
      if (p.predicted != held) continue;
      ++n;
      rms += p.rms_bar * p.rms_bar;
      if (p.motored) continue;
      ++n_fired;
      imep += p.imep_error_pct * p.imep_error_pct;
      pmax += p.pmax_error_bar * p.pmax_error_bar;
      ca50 += std::isfinite(p.ca50_error_deg) ? p.ca50_error_deg * p.ca50_error_deg : 0.0;
    }
    if (n == 0) continue;
    auto root = [](double s, int k) { return k ? std::sqrt(s / k) : 0.0; };
    j[held ? "held_out" : "fitted"] = {{"points", n},
                                       {"rms_bar_rms", Num(root(rms, n))},
                                       {"imep_error_pct_rms", Num(root(imep, n_fired))},
                                       {"pmax_error_bar_rms", Num(root(pmax, n_fired))},
                                       {"ca50_error_deg_rms", Num(root(ca50, n_fired))}};
  }
  return j;
}

Json GatesJson(const GateSpec& g) {
  return {{"ignition", g.ignition},
          {"min_combustion_efficiency", g.min_combustion_efficiency},
          {"max_rms_bar", g.max_rms_bar},
          {"parameter_at_bound", g.parameter_at_bound},
          {"max_compression_ratio_change", g.max_compression_ratio_change},
          {"max_prior_sigma", g.max_prior_sigma},
          {"max_ivc_pressure_departure_pct", g.max_ivc_pressure_departure_pct},
          {"max_energy_closure_error", g.max_energy_closure_error}};
}

Json MultiStartJson(const CalibrationResult& r, const Recipe& recipe) {
  Json j;
  j["design"] = recipe.multistart.design;
  j["starts"] = static_cast<int>(r.starts.size());
  j["best_start"] = r.best_start;
  Json names = Json::array();
  for (const auto& f : recipe.free) names.push_back(f.name);
  j["parameters"] = names;
  Json runs = Json::array();
  int distinct = 0, stopped = 0;
  for (const auto& s : r.starts) {
    Json init = Json::array(), val = Json::array();
    for (double x : s.initial) init.push_back(Num(x));
    for (double x : s.values) val.push_back(Num(x));
    Json run = {{"start", s.index},
                {"final_cost", Num(s.final_cost)},
                {"status", s.status},
                {"initial", init},
                {"values", val},
                {"distinct_minimum", s.distinct},
                {"prediction_rms_vs_best_bar", Num(s.prediction_rms_bar)}};
    if (s.stopped) {
      run["stopped"] = {{"joins_start", s.stopped->joins},
                        {"stage", s.stopped->stage},
                        {"iteration", s.stopped->iteration},
                        {"cost", Num(s.final_cost)}};
      run.erase("final_cost");
      run.erase("prediction_rms_vs_best_bar");
      ++stopped;
    }
    runs.push_back(run);
    distinct += s.distinct ? 1 : 0;
  }
  j["runs"] = runs;
  j["distinct_minima"] = distinct;
  j["stopped_early"] = stopped;
  if (recipe.multistart.stop_early)
    j["stop_rule"] =
        "a start stops at the first accepted iterate of a fitting stage whose parameters "
        "(nuisances included) all lie within " +
        FormatG(recipe.multistart.stop_tolerance, 10) +
        " of their bound span (ln v on a log scale; without two finite bounds, of max(1, |v|) of "
        "the other start's value) of where an earlier start whose fitting stages were all usable "
        "ended the same stage by convergence, at a cost within " +
        FormatG(100 * calibration::kStopCostShare, 10) +
        " % of that start's cost there; applied in start order, whatever the threads. The "
        "values of a stopped start and its stopped/cost are where it stopped (a stage's cost)";
  j["definition"] =
      "start 0: the recipe's initial values; start s: point s of the design over the free "
      "parameters' bounds (log scale: uniform in ln v). distinct_minimum: some parameter more "
      "than 3 std errors of the best fit from the best; prediction_rms_vs_best_bar: RMS of its "
      "model pressure minus the best's over the fitted points' samples";
  return j;
}

Json CrossValidationJson(const CalibrationResult& r) {
  Json j;
  j["folds"] = static_cast<int>(r.folds.size());
  Json folds = Json::array(), pts = Json::array();
  std::vector<double> rms, imep, pmax, ca50;
  for (const auto& f : r.folds) {
    folds.push_back({{"fold", f.fold},
                     {"held_out", f.held_out},
                     {"final_cost", Num(f.final_cost)},
                     {"status", f.status}});
    for (const auto& p : f.points) {
      Json jp = PointMetricsJson(p);
      jp["fold"] = f.fold;
      pts.push_back(jp);
      rms.push_back(p.rms_bar);
      imep.push_back(p.imep_error_own_tdc_pct);
      pmax.push_back(p.pmax_error_bar);
      ca50.push_back(p.ca50_error_deg);
    }
  }
  auto rmsof = [](const std::vector<double>& v) {
    double ss = 0;
    int n = 0;
    for (double x : v)
      if (std::isfinite(x)) {
        ss += x * x;
        ++n;
      }
    return n ? std::sqrt(ss / n) : std::numeric_limits<double>::quiet_NaN();
  };
  j["fold_runs"] = folds;
  j["points"] = pts;
  j["summary"] = {{"rms_bar_rms", Num(rmsof(rms))},
                  {"imep_error_own_tdc_pct_rms", Num(rmsof(imep))},
                  {"pmax_error_bar_rms", Num(rmsof(pmax))},
                  {"ca50_error_deg_rms", Num(rmsof(ca50))}};
  j["definition"] =
      "the fired fitted points dealt round-robin into the folds; each fold is fitted without its "
      "points (same recipe, same starts) and predicts them as held-out points; the summary is the "
      "root mean square over all held-out predictions";
  return j;
}

const char* kCovarianceMethod =
    "ceres::Covariance, DENSE_SVD, null_space_rank = -1, min_reciprocal_condition_number = 1e-14, "
    "loss function applied; standard errors in file units (log-scale parameters via the delta "
    "method)";

}  // namespace

void AppendTraceInputs(const engine::MeasurementSet& set, std::vector<InputFile>* inputs) {
  std::set<std::string> seen;
  for (const auto& p : set.points)
    for (const auto& f : p.source_files)
      if (seen.insert(f).second) inputs->push_back({"trace", f, Sha256File(f)});
}

std::string UniqueName(const std::string& base, std::map<std::string, int>* used) {
  int& n = (*used)[base];
  if (n++ == 0) return base;
  std::string name = base + "_" + std::to_string(n);
  while (used->count(name)) name = base + "_" + std::to_string(++n);
  (*used)[name] = 1;
  return name;
}

std::vector<std::string> PathsOf(const std::vector<InputFile>& inputs) {
  std::vector<std::string> paths;
  for (const auto& f : inputs) paths.push_back(f.path);
  return paths;
}

std::optional<OperatingRange> ReadOperatingRange(const Json& provenance, const std::string& file) {
  if (!provenance.is_object() || !provenance.contains("operating_range")) return std::nullopt;
  const Json& rg = provenance.at("operating_range");
  const std::string at = file + ": /provenance/operating_range";
  if (!rg.is_object())
    throw ConfigError(at + ": expected an object {\"speed_rpm\": [lo, hi], \"fuel_mg\": [lo, hi]}");
  double v[2][2];
  const char* keys[2] = {"speed_rpm", "fuel_mg"};
  for (int k = 0; k < 2; ++k) {
    const std::string ptr = at + "/" + keys[k];
    if (!rg.contains(keys[k]))
      throw ConfigError(ptr + ": missing (an array of two numbers [lo, hi], as calibrate writes)");
    const Json& a = rg.at(keys[k]);
    if (!a.is_array() || a.size() != 2 || !a[0].is_number() || !a[1].is_number())
      throw ConfigError(ptr + ": expected an array of two numbers [lo, hi], got " + a.dump());
    v[k][0] = a[0].get<double>();
    v[k][1] = a[1].get<double>();
    if (!std::isfinite(v[k][0]) || !std::isfinite(v[k][1]) || v[k][0] > v[k][1] || v[k][0] < 0)
      throw ConfigError(ptr + ": expected 0 <= lo <= hi, got " + a.dump());
  }
  return OperatingRange{v[0][0], v[0][1], v[1][0], v[1][1]};
}

Json CalibratedModelJson(const CalibrationResult& r, const LoadedModel& base, const Recipe& recipe,
                         const engine::MeasurementSet& set, const std::vector<InputFile>& inputs) {
  LoadedModel lm;
  lm.model = r.fitted;
  lm.hardware = base.hardware;
  // Its own identity: the base's name and description plus the recipe and the figures (no date:
  // the same inputs give the same bytes; report.json says when it ran).
  std::vector<std::string> fitted, held_out;
  double rms_fit = 0, rms_held = 0;
  for (const auto& p : r.as_run.empty() ? r.points : r.as_run) {
    (p.predicted ? held_out : fitted).push_back(p.name);
    (p.predicted ? rms_held : rms_fit) += p.rms_bar;
  }
  const std::string stem = recipe.path.empty() ? std::string("recipe")
                                               : std::filesystem::path(recipe.path).stem().string();
  lm.model.config.name = base.model.config.name + "-calibrated-" + stem;
  std::string free_names;
  for (const auto& f : recipe.free) free_names += (free_names.empty() ? "" : ", ") + f.name;
  char figs[200];
  std::snprintf(figs, sizeof figs, "as run, mean RMS %.3f bar on %zu fitted point(s)",
                fitted.empty() ? 0.0 : rms_fit / static_cast<double>(fitted.size()), fitted.size());
  std::string desc = "Calibrated by idisim calibrate " +
                     (recipe.path.empty() ? std::string("(recipe in code)") : recipe.path) +
                     " from " + base.model.config.name + " and " +
                     (set.path.empty() ? set.name : set.path) + " (free: " + free_names + "); " +
                     figs;
  if (!held_out.empty()) {
    std::snprintf(figs, sizeof figs, ", %.3f bar on %zu held-out point(s)",
                  rms_held / static_cast<double>(held_out.size()), held_out.size());
    desc += figs;
  }
  desc += "; status " + r.status + ". Base model: " + base.model.config.description;
  if (!recipe.description.empty()) desc += " Recipe: " + recipe.description;
  lm.model.config.description = desc;
  Json prov;
  prov["tool"] = "idisim calibrate";
  prov["status"] = r.status;
  prov["failures"] = r.failures;
  prov["base_model"] = {{"name", base.model.config.name}, {"path", base.path}};
  prov["fitted_points"] = fitted;
  prov["held_out_points"] = held_out;
  // The values that belong to a session or to the engine (TDC offset, ...): idisim validate
  // takes them for the points of the same session.
  Json sess = Json::array();
  for (const auto& p : r.parameters)
    if (p.nuisance && p.scope != Scope::kPoint && !p.predicted_point)
      sess.push_back({{"nuisance", p.quantity},
                      {"scope", ScopeName(p.scope)},
                      {"session", p.scope == Scope::kEngine ? std::string("*") : p.session},
                      {"value", Num(p.value)},
                      {"std_error", Opt(p.std_error)},
                      {"points", p.points}});
  prov["session_nuisances"] = sess;
  prov["idisim_version"] = IDISIM_VERSION;
  prov["git_revision"] = GitRevision();
  prov["ceres_version"] = CERES_VERSION_STRING;
  prov["recipe_file"] = recipe.path;
  prov["overrides"] = recipe.overrides;
  prov["recipe"] = recipe.document.empty() ? Json() : Json::parse(recipe.document);
  Json in = Json::array();
  for (const auto& f : inputs)
    in.push_back({{"role", f.role}, {"path", f.path}, {"sha256", f.sha256}});
  prov["inputs"] = in;
  Json pre = Json::object();
  for (const auto& p : set.points) {
    Json steps = Json::array();
    for (const auto& s : p.processing) steps.push_back({{"step", s.name}, {"detail", s.detail}});
    pre[p.name] = steps;
  }
  prov["measurement_processing"] = pre;
  // The operating range the constants were fitted on (the transient warns outside it).
  if (!set.points.empty()) {
    double s_lo = 1e300, s_hi = -1e300, f_lo = 1e300, f_hi = -1e300;
    for (const auto& p : set.points) {
      s_lo = std::min(s_lo, p.speed_rad_s);
      s_hi = std::max(s_hi, p.speed_rad_s);
      f_lo = std::min(f_lo, p.fuel_kg);
      f_hi = std::max(f_hi, p.fuel_kg);
    }
    prov["operating_range"] = {{"speed_rpm", {units::RadSToRpm(s_lo), units::RadSToRpm(s_hi)}},
                               {"fuel_mg", {f_lo / units::kKgPerMg, f_hi / units::kKgPerMg}}};
  }
  Json stages = Json::array();
  for (const auto& s : r.stages) {
    Json st = StageJson(s);
    st.erase("timing");  // timing belongs to report.json
    stages.push_back(st);
  }
  prov["solver"] = stages;
  prov["final_cost"] = Num(r.final_cost);
  prov["residuals"] = r.num_residuals;
  prov["free_parameters"] = r.num_free;
  bool per_point = false;
  for (const auto& f : recipe.free) per_point = per_point || f.per_point;
  if (per_point)
    prov["note"] = "parameters fitted per operating point carry the mean over the fitted points";
  lm.provenance = prov;

  Json unc;
  unc["method"] = kCovarianceMethod;
  unc["available"] = r.covariance_ok;
  unc["message"] = r.covariance_message;
  unc["sigma_scaled"] = r.sigma_scaled;
  unc["residual_variance"] = Num(r.residual_variance);
  Json params = Json::array();
  for (const auto& p : r.parameters)
    if (!p.nuisance) params.push_back(ParameterJson(p));
  unc["parameters"] = params;
  unc["correlation"] = CorrelationJson(r);
  if (r.covariance_ok) unc["covariance"] = CovarianceJson(r);
  lm.uncertainty = unc;
  return ModelToJson(lm);
}

Json ReportJson(const CalibrationResult& r, const Recipe& recipe,
                const std::vector<std::string>& plot_files) {
  Json j;
  j["recipe"] = recipe.path;
  j["model"] = recipe.model_path;
  j["measurements"] = recipe.measurements_path;
  j["status"] = r.status;
  j["failures"] = r.failures;
  j["gates"] = GatesJson(recipe.gates);
  Json pts = Json::array();
  for (size_t i = 0; i < r.points.size(); ++i) {
    const PointMetrics& p = r.points[i];
    Json jp = PointMetricsJson(p);
    Json nu = Json::object();
    for (const auto& q : r.parameters)
      if (q.nuisance && std::find(q.points.begin(), q.points.end(), p.name) != q.points.end())
        nu[q.quantity] = {{"value", Num(q.value)},     {"std_error", Opt(q.std_error)},
                          {"initial", Num(q.initial)}, {"scope", ScopeName(q.scope)},
                          {"at_bound", q.at_bound},    {"flags", q.flags}};
    jp["nuisances"] = nu;
    if (i < r.as_run.size()) jp["as_run"] = PointMetricsJson(r.as_run[i]);
    jp["plot"] =
        i < plot_files.size() && !plot_files[i].empty() ? Json(plot_files[i]) : Json(nullptr);
    pts.push_back(jp);
  }
  j["operating_points"] = pts;
  j["as_run_summary"] = AsRunSummaryJson(r);
  Json params = Json::array();
  for (const auto& p : r.parameters)
    if (!p.nuisance) params.push_back(ParameterJson(p));
  j["parameters"] = params;
  Json nuis = Json::array();
  for (const auto& p : r.parameters)
    if (p.nuisance) nuis.push_back(ParameterJson(p));
  j["nuisances"] = nuis;
  Json id;
  id["at_bound"] = r.at_bound;
  Json hc = Json::array();
  for (const auto& [a, b, c] : r.high_correlations)
    hc.push_back({{"a", a}, {"b", b}, {"correlation", std::round(c * 1e4) / 1e4}});
  id["high_correlations"] = hc;
  id["correlation_threshold"] = 0.95;
  Json fd = Json::array();
  for (const auto& f : r.flat_directions) {
    Json comps = Json::array();
    for (const auto& [name, v] : f.components)
      comps.push_back({{"name", name}, {"weight", std::round(v * 1e4) / 1e4}});
    fd.push_back({{"relative_singular_value", f.relative_singular_value}, {"components", comps}});
  }
  id["flat_directions"] = fd;
  id["flat_threshold"] = 1e-3;
  id["relative_singular_values"] = r.singular_values;
  id["warnings"] = r.warnings;
  j["identifiability"] = id;
  Json cov;
  cov["method"] = kCovarianceMethod;
  cov["available"] = r.covariance_ok;
  cov["message"] = r.covariance_message;
  cov["sigma_scaled"] = r.sigma_scaled;
  cov["residual_variance"] = Num(r.residual_variance);
  cov["correlation"] = CorrelationJson(r);
  j["covariance"] = cov;
  Json stages = Json::array();
  for (const auto& s : r.stages) stages.push_back(StageJson(s));
  j["stages"] = stages;
  j["final_cost"] = Num(r.final_cost);
  j["residuals"] = r.num_residuals;
  j["free_parameters"] = r.num_free;
  if (!r.starts.empty()) j["multistart"] = MultiStartJson(r, recipe);
  if (!r.folds.empty()) j["cross_validation"] = CrossValidationJson(r);
  j["timing"] = {{"wall_s", r.wall_s}};
  j["definitions"] = {
      {"as_run",
       "the point as idisim simulate runs the calibrated file: its own gas exchange and IVC "
       "state, the session's TDC offset, per-point model parameters at the file's value, and "
       "only the pegging fitted (least squares over the samples up to predict.window_end_deg); "
       "the verdict gates on these figures"},
      {"release_ratio",
       "the trace's apparent heat release over the window against the model's on the same "
       "samples (single-zone, gamma 1.35, so the analysis' bias and the wall heat cancel): 1 when "
       "the trace shows the heat the model releases from the fuel the set gives"},
      {"energy_closure",
       "release_ratio times the model's combustion efficiency at EVO: the fuel energy the trace "
       "shows per unit of m_f LHV, to hold against a measured combustion efficiency"},
      {"exhaust_combustion_efficiency",
       "the combustion efficiency of the set's exhaust analysis (operating/exhaust) by the carbon "
       "balance: 1 - (x_CO 283 kJ/mol / (LHV M_CHy) + n x_HC) / (x_CO2 + x_CO + n x_HC)"},
      {"energy_closure_exhaust",
       "energy_closure / exhaust_combustion_efficiency: 1 when the trace shows m_f LHV eta_c; "
       "gates/max_energy_closure_error holds it where the set has an exhaust analysis"},
      {"imep_gross_error_pct",
       "gross IMEP (-180..180 deg, the fitted TDC offset applied) of the full-cycle steady run "
       "against the trace's: the work of the compression and expansion strokes, without the "
       "pumping loop whose measured pressures a sensor's thermal drift distorts"},
      {"p_ivc_departure_pct",
       "(p_ivc_bar - p_ivc_model_bar) / p_ivc_model_bar: the IVC pressure the fit started the "
       "closed cycle from against the model's own (full-cycle steady run of the calibrated "
       "file)"},
      {"rms_bar",
       "RMS of p_model - (p_measured(theta + tdc_offset) + peg_offset) over the residual "
       "window samples (main chamber)"},
      {"imep_error_pct",
       "net IMEP of a full-cycle steady run of the calibrated model at the point "
       "vs the net IMEP of the whole measured trace (fitted TDC offset applied)"},
      {"imep_error_own_tdc_pct",
       "the same against the measured trace at its own TDC (offset 0): the prediction error a "
       "user quotes"},
      {"pmax_error_bar",
       "max of the closed-cycle model trace minus max of the corrected measured "
       "trace, both on the residual samples"},
      {"combustion_efficiency_evo",
       "fuel burned by EVO / fuel injected, in the full-cycle steady run of the calibrated model; "
       "incomplete_combustion when below 0.97 (below 0.05: the cycle did not ignite)"},
      {"ca50_error_deg",
       "CA50 of a single-zone apparent heat release (gamma 1.35) of the model "
       "trace minus that of the corrected measured trace, same samples"}};
  return j;
}

void PrintPointLines(std::FILE* out, const char* tool, const std::vector<PointMetrics>& points) {
  if (!points.empty())
    std::fprintf(out, "%s: %s\n", tool,
                 points.front().as_run
                     ? "as run (the calibrated file as simulate runs it; only the peg fitted, on "
                       "the compression):"
                     : "closed-cycle fit figures (IVC state and pegging as fitted):");
  for (const auto& p : points) {
    char ca50[32] = "n/a", fitted[64] = "";
    if (std::isfinite(p.ca50_error_deg))
      std::snprintf(ca50, sizeof ca50, "%+.2f deg", p.ca50_error_deg);
    if (p.tdc_offset_deg != 0)
      std::snprintf(fitted, sizeof fitted, " (%+.2f %% at TDC offset %+.2f deg)", p.imep_error_pct,
                    p.tdc_offset_deg);
    std::fprintf(out,
                 "%s: %-24s %-10s RMS %.3f bar, IMEP error at own TDC %+.2f %%%s, gross IMEP "
                 "error %+.2f %%, p_max error %+.2f bar @ %+.1f deg, CA50 error %s\n",
                 tool, p.name.c_str(),
                 std::string(tool).find("validate") != std::string::npos ? ""
                 : p.predicted                                           ? "(held out)"
                                                                         : "(fitted)",
                 p.rms_bar, p.imep_error_own_tdc_pct, fitted, p.imep_gross_error_pct,
                 p.pmax_error_bar, p.pmax_angle_error_deg, ca50);
  }
}

std::string PointCsv(const PointMetrics& p) {
  const bool pre = !p.p_pre_model_bar.empty();
  std::vector<std::string> cols = {"theta_deg", "p_measured_bar", "p_model_bar", "residual_bar"};
  if (pre) {
    cols.push_back("p_pre_measured_bar");
    cols.push_back("p_pre_model_bar");
    cols.push_back("residual_pre_bar");
  }
  CsvTable t(cols);
  for (size_t i = 0; i < p.theta_deg.size(); ++i) {
    std::vector<double> row = {p.theta_deg[i], p.p_measured_bar[i], p.p_model_bar[i],
                               p.p_model_bar[i] - p.p_measured_bar[i]};
    if (pre) {
      row.push_back(p.p_pre_measured_bar[i]);
      row.push_back(p.p_pre_model_bar[i]);
      row.push_back(p.p_pre_model_bar[i] - p.p_pre_measured_bar[i]);
    }
    t.AddRow(row);
  }
  return t.ToString();
}

std::string PointPlotScript(const PointMetrics& p, const std::string& csv_name,
                            const std::string& png_name, const std::string& role) {
  const bool pre = !p.p_pre_model_bar.empty();
  char rms[64];
  std::snprintf(rms, sizeof rms, "RMS %.3f bar", p.rms_bar);
  const std::string label = !role.empty() ? " (" + role + ")" : p.predicted ? " (held out)" : "";
  std::string title = p.name + label + ": " + rms;
  std::string s = "# gnuplot script written by idisim calibrate\n";
  s += "set datafile separator ','\n";
  s += "set terminal pngcairo size 1000,800 noenhanced\n";
  s += "set output '" + png_name + "'\n";
  s += "set multiplot layout 2,1 title " + GnuplotQuoted(title) + "\n";
  s += "set grid\nset key top right\nset ylabel 'pressure [bar]'\n";
  // Columns by their PointCsv names.
  const auto curve = [&](const char* col, const char* style, const char* what) {
    return "'" + csv_name + "' using \"theta_deg\":\"" + col + "\" with lines " + style +
           " title '" + what + "'";
  };
  s += "plot " + curve("p_measured_bar", "lw 2", "measured (pegged, TDC-corrected)") +
       ", \\\n     " + curve("p_model_bar", "lw 2 dt 2", "model");
  if (pre)
    s += ", \\\n     " + curve("p_pre_measured_bar", "lw 1", "measured prechamber") +
         ", \\\n     " + curve("p_pre_model_bar", "lw 1 dt 2", "model prechamber");
  s += "\nset xlabel 'crank angle [deg], 0 = firing TDC'\nset ylabel 'model - measured [bar]'\n";
  s += "plot " + curve("residual_bar", "lw 2", "main chamber");
  if (pre) s += ", \\\n     " + curve("residual_pre_bar", "lw 1", "prechamber");
  s += "\nunset multiplot\n";
  return s;
}

std::string SafeFileName(const std::string& name) {
  std::string s;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    s.push_back(ok ? c : '_');
  }
  if (s.empty() || s[0] == '.') s = "_" + s;
  return s;
}

}  // namespace idisim::io
