// `idisim validate`: predicts measured operating points with a calibrated model, refitting nothing
// of the engine or of a session the calibration knows; writes the figures and plots, never a
// model file. See docs/calibration.md ("Validation").
// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "calibration/calibration.h"
#include "calibration/recipe.h"
#include "cli/commands.h"
#include "core/errors.h"
#include "core/units.h"
#include "io/analysis_overlay.h"
#include "io/calibration_report.h"
#include "io/files.h"
#include "io/html_report.h"
#include "io/measurements.h"
#include "io/model_json.h"
#include "io/outputs.h"
#include "io/recipe_json.h"
#include "io/text.h"
#include "io/version.h"

namespace idisim::cli {
namespace {

namespace fs = std::filesystem;
using io::Json;

Json Num(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

/// The recipe of a validation: the calibration's own (its window, weights, σ, nuisance set-up) when
/// the calibrated file records it, with the model fixed and every point predicted.
calibration::Recipe ValidationRecipe(const io::LoadedModel& model, const std::string& model_path,
                                     const std::string& set_path) {
  calibration::Recipe r;
  const Json& prov = model.provenance;
  if (prov.is_object() && prov.contains("recipe") && prov.at("recipe").is_object()) {
    r = io::RecipeFromJson(prov.at("recipe"), model_path + ": /provenance/recipe", ".");
  } else {
    r = io::RecipeFromJson(
        Json{{"model", model_path}, {"measurements", set_path}, {"free", Json::array()}},
        model_path + " (no recipe in its provenance: defaults)", ".");
  }
  r.path.clear();
  r.model_path = model_path;
  r.measurements_path = set_path;
  // Breathing the calibration fitted is the file's, not the set's (as simulate runs the file).
  for (const auto& f : r.free)
    if (f.config)
      for (const auto& ptr : f.pointers) r.model_fields_over_points.push_back(ptr);
  r.free.clear();
  r.stages.clear();
  r.weight_points.clear();
  r.points.clear();
  r.predict.points.clear();
  r.predict.free.clear();
  r.multistart = {};
  r.cross_validate_folds = 0;
  r.validate_only = true;
  // The values of the sessions (and the engine) the calibration fitted.
  if (prov.is_object() && prov.contains("session_nuisances")) {
    const Json& sn = prov.at("session_nuisances");
    const std::string at = model_path + ": /provenance/session_nuisances";
    if (!sn.is_array()) throw ConfigError(at + ": expected an array");
    for (std::size_t i = 0; i < sn.size(); ++i) {
      const Json& e = sn[i];
      const std::string p = at + "/" + std::to_string(i);
      if (!e.is_object() || !e.contains("nuisance") || !e.at("nuisance").is_string() ||
          !e.contains("session") || !e.at("session").is_string() || !e.contains("value") ||
          !e.at("value").is_number())
        throw ConfigError(p +
                          ": expected {\"nuisance\": name, \"session\": label, \"value\": "
                          "number, ...}");
      r.session_values[{e.at("nuisance").get<std::string>(), e.at("session").get<std::string>()}] =
          e.at("value").get<double>();
    }
  }
  return r;
}

// The prediction recipe of the calibrated file on the set: its nuisances, the --free ones refitted,
// the --points (every point of the set by default).
calibration::Recipe PredictionRecipe(const ValidateArgs* o, const io::LoadedModel& model,
                                     const engine::MeasurementSet& set) {
  calibration::Recipe recipe = ValidationRecipe(model, o->model, o->set);
  recipe.overrides = o->model_sets;
  recipe.predict.window_end_rad = units::DegToRad(o->window_end_deg);
  for (const auto& f : o->free) {
    const auto n = calibration::NuisanceByName(f);
    if (!n)
      throw ConfigError("--free " + f +
                        ": not a nuisance (peg_offset_bar, peg_offset_pre_bar, tdc_offset_deg, "
                        "ivc_temperature_K, ivc_pressure_bar)");
    if (!recipe.nuisance[static_cast<int>(*n)].enabled)
      throw ConfigError("--free " + f + ": the calibration of " + o->model +
                        " does not use this nuisance (disabled in its recipe)");
    recipe.predict.free.push_back(*n);
  }
  std::vector<std::string> points = o->points;
  for (const auto& name : points) {  // named here, before the recipe machinery names its pointer
    bool found = false;
    std::string names;
    for (const auto& p : set.points) {
      found = found || p.name == name;
      names += (names.empty() ? "" : ", ") + p.name;
    }
    if (!found)
      throw ConfigError("--points " + name + ": no operating point \"" + name + "\" in " + o->set +
                        " (points: " + names + ")");
  }
  if (points.empty())
    for (const auto& p : set.points) points.push_back(p.name);
  recipe.points = points;
  recipe.predict.points = points;
  return recipe;
}

// validation.json /nuisances: each nuisance's value and where it came from.
Json NuisancesJson(const ValidateArgs* o, const calibration::CalibrationResult& r) {
  Json nus = Json::array();
  for (const auto& p : r.parameters)
    nus.push_back(
        {{"name", p.name},
         {"nuisance", p.quantity},
         {"scope", calibration::ScopeName(p.scope)},
         {"value", Num(p.value)},
         {"source", p.from_calibration ? "calibration (this session)"
                    : std::find(o->free.begin(), o->free.end(), p.quantity) != o->free.end()
                        ? "refitted on the compression"
                        : "default (not refitted)"},
         {"points", p.points}});
  return nus;
}

// Which points the calibration fitted and which it held out (its provenance).
struct PointRoles {
  std::set<std::string> fitted_names, held_names;
  const char* operator()(const std::string& name) const {
    return fitted_names.count(name) ? "fitted"
           : held_names.count(name) ? "held out"
                                    : "not in the calibration";
  }
};
PointRoles RolesOf(const Json& prov) {
  PointRoles roles;
  std::set<std::string>& fitted_names = roles.fitted_names;
  std::set<std::string>& held_names = roles.held_names;
  for (const auto& [key, names] :
       {std::pair<const char*, std::set<std::string>*>{"fitted_points", &fitted_names},
        {"held_out_points", &held_names}})
    if (prov.is_object() && prov.contains(key) && prov.at(key).is_array())
      for (const auto& n : prov.at(key))
        if (n.is_string()) names->insert(n.get<std::string>());
  return roles;
}

Json DefinitionsJson() {
  return Json{
      {"operating_points",
       "each point as run: the model's own gas exchange and IVC state, the session's TDC offset, "
       "only the pegging fitted by least squares on the samples up to refit_window_end_deg; "
       "with_refit: the same with the --free nuisances refitted on the compression"},
      {"role", "fitted or held out by the calibration (its provenance), or not in the calibration"},
      {"imep_error_pct",
       "net IMEP of a full-cycle steady run of the model at the point's operating data vs the "
       "net IMEP of the whole measured trace at the session's TDC offset (the target's figure)"},
      {"imep_error_own_tdc_pct", "the same against the trace at its own TDC (offset 0)"},
      {"rms_bar, pmax_error_bar, ca50_error_deg",
       "as in calibrate's report.json, with the measured trace read at the session's TDC "
       "offset of the calibration (0 for a session it does not know, unless refitted)"}};
}

// report.html: the same figures and plots, one self-contained page.
std::string ValidateHtml(const ValidateArgs* o, const Json& report, const Json& pts,
                         const Json& nus, int met, int fired,
                         const std::vector<io::InputFile>& inputs,
                         const calibration::CalibrationResult& r, bool plots,
                         const std::string& dir) {
  std::vector<std::vector<std::string>> rows;
  io::HtmlReport h("idisim validate: " + o->model + " on " + o->set);
  h.Status(std::to_string(met) + " of " + std::to_string(fired) +
               " fired points meet the targets (nothing of the engine or a known session "
               "refitted)",
           fired > 0 && met == fired);
  h.Heading("Inputs");
  std::vector<io::HtmlReport::KeyValue> kv{
      {"model", o->model},
      {"measurement set", o->set},
      {"refitted (on the compression, to " + io::FormatG(o->window_end_deg, 6) + " deg)",
       o->free.empty() ? "nothing" : report["refitted"].dump()}};
  for (const auto& b : io::BuildRows()) kv.push_back(b);
  h.KeyValues(kv);
  h.Inputs(inputs);
  h.Heading("Prediction per operating point, as run");
  for (const auto& p : pts)
    rows.push_back({io::CellText(p["name"]), io::CellText(p["role"]), io::CellText(p["session"]),
                    io::CellText(p["rms_bar"]), io::CellText(p["imep_error_pct"]),
                    io::CellText(p["imep_error_own_tdc_pct"]), io::CellText(p["pmax_error_bar"]),
                    io::CellText(p["pmax_angle_error_deg"]), io::CellText(p["ca50_error_deg"]),
                    io::CellText(p["combustion_efficiency_evo"]), io::CellText(p["tdc_offset_deg"]),
                    io::CellText(p["meets_targets"])});
  h.Table({"point", "role", "session", "RMS [bar]", "IMEP error at the session TDC [%]",
           "IMEP error at own TDC [%]", "p_max error [bar]", "p_max angle error [deg]",
           "CA50 error [deg]", "combustion efficiency at EVO", "TDC offset applied [deg]",
           "meets targets"},
          rows,
          "targets: RMS <= " + io::CellText(report["targets"]["rms_bar"]) +
              " bar, |IMEP error| <= " + io::CellText(report["targets"]["abs_imep_error_pct"]) +
              " %, |p_max error| <= " + io::CellText(report["targets"]["abs_pmax_error_bar"]) +
              " bar, |CA50 error| <= " + io::CellText(report["targets"]["abs_ca50_error_deg"]) +
              " deg");
  io::MeasuredAndModelTable(&h, pts);
  h.Heading("Nuisances");
  rows.clear();
  for (const auto& n : nus)
    rows.push_back({io::CellText(n["name"]), io::CellText(n["scope"]), io::CellText(n["value"]),
                    io::CellText(n["source"])});
  h.Table({"nuisance", "scope", "value", "source"}, rows);
  h.Heading("Warnings");
  h.Warnings(r.warnings);
  h.Heading("Plots");
  if (!plots) h.Note("no plots: the run was made with --no-plot");
  for (const auto& p : pts)
    if (p["plot"].is_string()) {
      const std::string base = p["plot"].get<std::string>();
      h.Image(dir + base, p["name"].get<std::string>() + ": measured and predicted pressure");
      const std::string hr = base.substr(0, base.size() - 4) + "_heat_release.png";
      if (std::filesystem::exists(dir + hr))
        h.Image(dir + hr, p["name"].get<std::string>() + ": apparent heat release");
    }
  return h.ToString();
}

// Point i as run (and with the --free nuisances refitted): its entry of validation.json, its row of
// validation.csv and its plots; counts the fired points and those meeting the targets.
Json PointEntry(const ValidateArgs* o, const calibration::CalibrationResult& r, std::size_t i,
                const PointRoles& role, const engine::MeasurementSet& set, bool plots,
                const std::string& dir, std::map<std::string, int>* used, int* met, int* fired,
                std::string* csv) {
  auto fmt = [](double x) {
    if (!std::isfinite(x)) return std::string("");
    char b[32];
    std::snprintf(b, sizeof b, "%.6g", x);
    return std::string(b);
  };
  const calibration::PointMetrics& p = r.as_run[i];
  Json jp = io::PointMetricsJson(p);
  jp.erase("used_for");
  jp["role"] = role(p.name);
  if (!o->free.empty() && i < r.points.size()) {
    Json jr = io::PointMetricsJson(r.points[i]);
    jr.erase("used_for");
    jp["with_refit"] = jr;
  }
  const bool ok = !p.motored && p.rms_bar <= o->target_rms_bar &&
                  std::fabs(p.imep_error_pct) <= o->target_imep_pct &&
                  std::fabs(p.pmax_error_bar) <= o->target_pmax_bar &&
                  std::fabs(p.ca50_error_deg) <= o->target_ca50_deg;
  if (!p.motored) {
    ++*fired;
    *met += ok ? 1 : 0;
  }
  jp["meets_targets"] = p.motored ? Json(nullptr) : Json(ok);
  const std::string base = io::UniqueName(io::SafeFileName(p.name), used);
  jp["plot"] = nullptr;
  if (plots) {
    io::EnsureDirectory(dir + "plots");
    io::WriteFileAtomic(dir + "plots/" + base + ".csv", io::PointCsv(p));
    const std::string w = io::WritePlot(
        dir + "plots", base + ".gp",
        io::PointPlotScript(p, base + ".csv", base + ".png", role(p.name)), base + ".png");
    if (w.empty()) jp["plot"] = "plots/" + base + ".png";
    for (const auto& mp : set.points)
      if (mp.name == p.name && !p.motored && p.feasible) {
        const auto ov = io::OverlayOf(p, r.fitted, mp);
        io::WriteFileAtomic(dir + "plots/" + base + "_heat_release.csv", io::OverlayCsv(ov));
        io::WritePlot(dir + "plots", base + "_heat_release.gp",
                      io::OverlayPlotScript(p.name + ": apparent heat release",
                                            base + "_heat_release.csv", base + "_heat_release.png"),
                      base + "_heat_release.png");
        io::AddOverlayToReport(ov, &jp);
      }
  }
  *csv += p.name + "," + role(p.name) + "," + p.session + "," + fmt(p.rms_bar) + "," +
          fmt(p.imep_measured_tdc0_bar) + "," + fmt(p.imep_model_bar) + "," +
          fmt(p.imep_error_own_tdc_pct) + "," + fmt(p.imep_error_pct) + "," +
          fmt(p.pmax_measured_bar) + "," + fmt(p.pmax_model_bar) + "," + fmt(p.pmax_error_bar) +
          "," + fmt(p.pmax_angle_error_deg) + "," + fmt(p.ca50_measured_deg) + "," +
          fmt(p.ca50_model_deg) + "," + fmt(p.ca50_error_deg) + "," +
          fmt(p.combustion_efficiency_evo) + "," + fmt(p.tdc_offset_deg) + "," +
          (p.motored ? ""
           : ok      ? "true"
                     : "false") +
          "\n";
  return jp;
}

}  // namespace

int RunValidate(const ValidateArgs& args, CommandResult* result) {
  const ValidateArgs* o = &args;
  // Everything read and checked before the prediction, the prediction before any file.
  if (!(o->window_end_deg > -180 && o->window_end_deg <= 180))
    throw ConfigError("--refit-window-end-deg " + std::to_string(o->window_end_deg) +
                      ": must lie in (-180, 180]");
  for (const auto& [opt, v] : {std::pair{"--target-rms-bar", o->target_rms_bar},
                               std::pair{"--target-imep-pct", o->target_imep_pct},
                               std::pair{"--target-pmax-bar", o->target_pmax_bar},
                               std::pair{"--target-ca50-deg", o->target_ca50_deg}})
    if (!(std::isfinite(v) && v > 0))
      throw ConfigError(std::string(opt) + " " + io::FormatG(v, 6) +
                        ": violated constraint > 0 (a target is a bound on an error's size)");
  io::LoadedModel model = io::LoadModel(o->model, o->model_sets);
  const engine::MeasurementSet set = io::LoadMeasurementSet(o->set, o->set_sets);
  const calibration::Recipe recipe = PredictionRecipe(o, model, set);
  const std::vector<std::string>& points = recipe.points;
  std::fprintf(stderr, "idisim validate: %s on %s (%zu points), refitted: %s\n", o->model.c_str(),
               o->set.c_str(), points.size(), o->free.empty() ? "nothing" : "the --free nuisances");

  std::vector<io::InputFile> inputs;
  inputs.push_back({"model", o->model, io::Sha256File(o->model)});
  inputs.push_back({"measurement_set", o->set, io::Sha256File(o->set)});
  io::AppendTraceInputs(set, &inputs);

  io::OutputStage stage(o->out);
  stage.ProtectInputs(io::PathsOf(inputs));
  calibration::CalibrationOptions copt;
  copt.progress = nullptr;  // a prediction is quick; its warnings are printed below
  const calibration::CalibrationResult r = calibration::Calibrate(recipe, model.model, set, copt);
  for (const auto& w : r.warnings)
    std::fprintf(stderr, "idisim validate: warning: %s\n", w.c_str());
  const std::string dir = stage.dir();
  const bool plots = !o->no_plot && recipe.plots;

  Json report;
  report["tool"] = "idisim validate";
  report["idisim_version"] = IDISIM_VERSION;
  report["git_revision"] = io::GitRevision();
  Json in = Json::array();
  for (const auto& f : inputs)
    in.push_back({{"role", f.role}, {"path", f.path}, {"sha256", f.sha256}});
  report["inputs"] = in;
  report["model_overrides"] = o->model_sets;
  report["refitted"] = o->free;
  report["refit_window_end_deg"] = o->window_end_deg;
  report["targets"] = {{"rms_bar", o->target_rms_bar},
                       {"abs_imep_error_pct", o->target_imep_pct},
                       {"abs_pmax_error_bar", o->target_pmax_bar},
                       {"abs_ca50_error_deg", o->target_ca50_deg}};
  const Json nus = NuisancesJson(o, r);
  report["nuisances"] = nus;
  std::string csv =
      "point,role,session,rms_bar,imep_measured_own_tdc_bar,imep_model_bar,imep_error_own_tdc_pct,"
      "imep_error_pct,"
      "pmax_measured_bar,pmax_model_bar,pmax_error_bar,pmax_angle_error_deg,ca50_measured_deg,"
      "ca50_model_deg,ca50_error_deg,combustion_efficiency_evo,tdc_offset_deg,meets_targets\n";
  const PointRoles role = RolesOf(model.provenance);
  Json pts = Json::array();
  std::map<std::string, int> used;
  int met = 0, fired = 0;
  // The headline is each point as run (the model's own gas exchange, only the peg from the
  // compression); the figures with the --free nuisances refitted follow as "with_refit".
  for (std::size_t i = 0; i < r.as_run.size(); ++i)
    pts.push_back(PointEntry(o, r, i, role, set, plots, dir, &used, &met, &fired, &csv));
  report["operating_points"] = pts;
  report["points_meeting_targets"] = met;
  report["fired_points"] = fired;
  report["warnings"] = r.warnings;
  report["definitions"] = DefinitionsJson();
  io::WriteFileAtomic(dir + "report.html",
                      ValidateHtml(o, report, pts, nus, met, fired, inputs, r, plots, dir));
  io::WriteFileAtomic(dir + "validation.json", report.dump(2) + "\n");
  io::WriteFileAtomic(dir + "validation.csv", csv);
  stage.Commit();
  io::PrintPointLines(stderr, "idisim validate", r.as_run);
  if (!o->free.empty()) io::PrintPointLines(stderr, "idisim validate", r.points);
  std::fprintf(stderr,
               "idisim validate: %d of %d fired points meet the targets (RMS <= %g bar, |IMEP "
               "error| <= %g %%, |p_max error| <= %g bar, |CA50 error| <= %g deg); wrote "
               "%svalidation.json, validation.csv, report.html\n",
               met, fired, o->target_rms_bar, o->target_imep_pct, o->target_pmax_bar,
               o->target_ca50_deg, stage.final_dir().c_str());
  if (result) {
    result->exit_code = 0;
    result->out = o->out;
    result->documents.emplace("validation.json", report);
  }
  return 0;
}

Runner RegisterValidate(CLI::App& app) {
  auto o = std::make_shared<ValidateArgs>();
  auto* cmd = app.add_subcommand(
      "validate", "predict measured points with a calibrated model (nothing of it refitted)");
  cmd->add_option("model", o->model, "calibrated model file (idisim calibrate's calibrated.json)")
      ->required();
  cmd->add_option("set", o->set, "measurement set (JSON)")->required();
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_option("--points", o->points, "operating points to predict (default: all of the set)")
      ->delimiter(',');
  cmd->add_option("--free", o->free,
                  "nuisances refitted per point or for a session the calibration does not know, "
                  "on the compression only (e.g. peg_offset_bar,tdc_offset_deg; default: none)")
      ->delimiter(',');
  cmd->add_option("--refit-window-end-deg", o->window_end_deg,
                  "the refit of --free uses the samples up to this crank angle (default -30)");
  cmd->add_option("--set", o->model_sets,
                  "override a value of the model: /json/pointer=value (repeatable)");
  cmd->add_option("--set-measurements", o->set_sets,
                  "override a value of the measurement set: /json/pointer=value (repeatable)");
  cmd->add_option("--target-rms-bar", o->target_rms_bar, "target RMS (default 0.5 bar)");
  cmd->add_option("--target-imep-pct", o->target_imep_pct,
                  "target |IMEP error| at the session's TDC (default 2 %; the error at the "
                  "trace's own TDC is reported too)");
  cmd->add_option("--target-pmax-bar", o->target_pmax_bar, "target |p_max error| (default 1.5)");
  cmd->add_option("--target-ca50-deg", o->target_ca50_deg, "target |CA50 error| (default 1 deg)");
  cmd->add_flag("--no-plot", o->no_plot, "do not write plots");
  return [o]() -> int { return RunValidate(*o); };
}

}  // namespace idisim::cli
