// `idisim calibrate`: fits a model to measured pressure traces as a recipe says; writes the
// calibrated model file, the report and plots. See docs/calibration.md.
// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdio>
#include <ctime>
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
#include "io/analysis_overlay.h"
#include "io/calibration_report.h"
#include "io/files.h"
#include "io/html_report.h"
#include "io/measurements.h"
#include "io/model_json.h"
#include "io/outputs.h"
#include "io/recipe_json.h"

namespace idisim::cli {
namespace {

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

using io::CellText;
using io::Json;

// report.html's table of a multi-start search: every start's status, cost and, for one that
// stopped early, whose minimum it was heading for.
void MultiStartTable(io::HtmlReport* h, const Json& report) {
  if (!report.contains("multistart")) return;
  const Json& ms = report["multistart"];
  h->Heading("Multi-start search");
  std::vector<std::vector<std::string>> rows;
  for (const auto& run : ms["runs"]) {
    const bool stopped = run.contains("stopped");
    const Json none;
    rows.push_back({CellText(run["start"]), CellText(run["status"]),
                    CellText(stopped ? run["stopped"]["cost"] : run["final_cost"]),
                    stopped ? CellText(run["stopped"]["joins_start"]) : "",
                    stopped ? CellText(run["stopped"]["stage"]) + ", iteration " +
                                  CellText(run["stopped"]["iteration"])
                            : "",
                    CellText(run.value("distinct_minimum", none))});
  }
  h->Table({"start", "status", "cost (stopped: where it stopped)", "heading for start's minimum",
            "stopped in", "distinct minimum"},
           rows,
           "best: start " + CellText(ms["best_start"]) + "; " + CellText(ms["stopped_early"]) +
               " stopped early" +
               (ms.contains("stop_rule") ? " (" + ms["stop_rule"].get<std::string>() + ")" : ""));
}

// The page's parameters, per-point parameters and the correlations of the fitted ones.
void ParametersSection(const Json& report, io::HtmlReport* h) {
  std::vector<std::vector<std::string>> rows;
  h->Heading("Parameters");
  for (const auto& p : report["parameters"])
    rows.push_back({CellText(p["name"]), CellText(p["value"]), CellText(p["std_error"]),
                    CellText(p["initial"]), CellText(p["lower"]), CellText(p["upper"]),
                    CellText(p["at_bound"])});
  h->Table({"parameter", "value", "sigma (std. error)", "initial", "lower", "upper", "at bound"},
           rows, "fitted parameters (sigma from the covariance at the optimum)");
  if (!report["nuisances"].empty()) {
    rows.clear();
    for (const auto& p : report["nuisances"])
      rows.push_back({CellText(p["name"]), CellText(p.value("point", Json())), CellText(p["value"]),
                      CellText(p["std_error"]), CellText(p["at_bound"])});
    h->Table({"per-point parameter", "point", "value", "sigma", "at bound"}, rows,
             "per-point (nuisance) parameters");
  }
  const Json& cov = report["covariance"];
  if (cov.value("available", false) && cov.contains("correlation")) {
    // The model parameters' block; the per-point parameters' rows are in report.json.
    const Json& c = cov["correlation"];
    std::vector<std::size_t> idx;
    std::vector<std::string> head{""};
    for (std::size_t i = 0; i < c["names"].size(); ++i)
      for (const auto& p : report["parameters"])
        if (p["name"] == c["names"][i]) {
          idx.push_back(i);
          head.push_back(c["names"][i].get<std::string>());
        }
    rows.clear();
    for (const std::size_t i : idx) {
      std::vector<std::string> r{c["names"][i].get<std::string>()};
      for (const std::size_t k : idx) r.push_back(CellText(c["matrix"][i][k]));
      rows.push_back(r);
    }
    h->Table(head, rows,
             "correlations of the fitted parameters (with the per-point parameters: report.json, "
             "/covariance/correlation)");
  } else {
    h->Note("no covariance: " + CellText(cov.value("message", Json())));
  }
}

// The page's plots of each point (or why there are none).
void PointPlotsSection(const Json& report, const calibration::Recipe& recipe,
                       const calibration::StageResult* failed, bool no_plot, const std::string& dir,
                       io::HtmlReport* h) {
  h->Heading("Fit of each point");
  if (no_plot) {
    h->Note("no plots: the run was made with --no-plot");
  } else if (failed) {
    h->Note("no plots: the calibration failed");
  } else if (!recipe.plots) {
    h->Note("no plots: the recipe turns them off (/plots)");
  } else {
    for (const auto& p : report["operating_points"]) {
      if (!p["plot"].is_string()) {
        h->Note("plot not available: " + p["name"].get<std::string>());
        continue;
      }
      const std::string png = p["plot"].get<std::string>();
      h->Image(dir + png, png + ": " + p["name"].get<std::string>() + ", measured and fitted");
      const std::string hr = png.substr(0, png.size() - 4) + "_heat_release.png";
      if (std::filesystem::exists(dir + hr))
        h->Image(dir + hr, hr + ": " + p["name"].get<std::string>() +
                               ", apparent heat release and MFB, measured and model");
    }
  }
}

// report.html of a calibration: the verdict, the inputs, the per-point fit with its plots, the
// parameters with sigma and their correlations, identifiability warnings and the stages.
std::string CalibrationHtml(const Json& report, const calibration::Recipe& recipe,
                            const std::vector<io::InputFile>& inputs,
                            const calibration::StageResult* failed, bool no_plot,
                            const std::string& dir, const std::vector<std::string>& sets,
                            bool allow_failed) {
  io::HtmlReport h("idisim calibrate: " + recipe.path);
  std::string reasons;
  for (const auto& f : report["failures"]) reasons += "; " + f.get<std::string>();
  if (failed)
    h.Status("FAILED: stage \"" + failed->name + "\": " + failed->message +
                 " (no calibrated.json written)",
             false);
  else if (report.value("status", std::string("ok")) != "ok")
    h.Status("FAILED verdict" + reasons +
                 (allow_failed ? " (calibrated.json written: --allow-failed)"
                               : " (no calibrated.json written)"),
             false);
  else {
    std::string open_stages;
    for (const auto& st : report["stages"])
      if (st.value("termination", std::string()) == "NO_CONVERGENCE")
        open_stages += (open_stages.empty() ? "" : ", ") + st.value("name", std::string());
    h.Status(open_stages.empty()
                 ? "calibrated: every stage converged, every gate passed; calibrated.json written"
                 : "calibrated, every gate passed, but stage(s) " + open_stages +
                       " stopped without convergence (gates/require_convergence off); "
                       "calibrated.json written",
             open_stages.empty());
  }
  h.Heading("Inputs");
  std::string overrides;
  for (const auto& item : sets) overrides += (overrides.empty() ? "" : "; ") + item;
  std::vector<io::HtmlReport::KeyValue> kv{{"recipe", recipe.path},
                                           {"model", recipe.model_path},
                                           {"measurement set", recipe.measurements_path},
                                           {"overrides", overrides.empty() ? "none" : overrides}};
  for (const auto& b : io::BuildRows()) kv.push_back(b);
  h.KeyValues(kv);
  h.Inputs(inputs);
  h.Heading("Key figures");
  h.Figures(report, {{"final_cost", "final cost"},
                     {"residuals", "residuals"},
                     {"free_parameters", "free parameters"}});
  std::vector<std::vector<std::string>> rows;
  for (const auto& p : report["operating_points"])
    rows.push_back({CellText(p["name"]), CellText(p["used_for"]), CellText(p["rms_bar"]),
                    CellText(p["imep_error_own_tdc_pct"]), CellText(p["imep_error_pct"]),
                    CellText(p["pmax_error_bar"]), CellText(p["pmax_angle_error_deg"]),
                    CellText(p.value("ca50_error_deg", Json())),
                    CellText(p["combustion_efficiency_evo"])});
  h.Table({"point", "used for", "RMS [bar]", "IMEP error at own TDC [%]",
           "IMEP error at the applied TDC [%]", "p_max error [bar]", "p_max angle error [deg]",
           "CA50 error [deg]", "combustion efficiency at EVO"},
          rows, "fit per operating point");
  io::MeasuredAndModelTable(&h, report["operating_points"]);
  ParametersSection(report, &h);
  h.Heading("Warnings");
  std::vector<std::string> warnings;
  for (const auto& w : report["identifiability"]["warnings"]) warnings.push_back(w);
  for (const auto& p : report["operating_points"])
    if (p.contains("combustion_warning"))
      warnings.push_back(p["name"].get<std::string>() + ": " +
                         p["combustion_warning"].get<std::string>());
  h.Warnings(warnings);
  h.Heading("Stages");
  rows.clear();
  for (const auto& st : report["stages"])
    rows.push_back({CellText(st["name"]), CellText(st["termination"]), CellText(st["iterations"]),
                    CellText(st["initial_cost"]), CellText(st["final_cost"]),
                    CellText(st["usable"]), CellText(st["message"])});
  h.Table({"stage", "termination", "iterations", "initial cost", "final cost", "usable", "message"},
          rows);
  MultiStartTable(&h, report);
  PointPlotsSection(report, recipe, failed, no_plot, dir, &h);
  return h.ToString();
}

// Each point's pressure plot and heat-release overlay under plots/ (none when `plots` is false or
// a stage failed: the earlier run's are removed at the commit); returns the pictures drawn ("" for
// none) by point. `overlays` gets the points' heat-release overlays, `plot_warning` gnuplot's first
// complaint.
std::vector<std::string> PointPlots(const calibration::CalibrationResult& r,
                                    const engine::MeasurementSet& set, bool plots, bool failed,
                                    const std::string& dir, io::OutputStage* stage,
                                    std::vector<std::optional<io::HeatReleaseOverlay>>* overlays,
                                    std::string* plot_warning) {
  std::vector<std::string> pngs, bases;
  std::map<std::string, int> used;
  for (const auto& p : r.points) {
    const std::string base = io::UniqueName(io::SafeFileName(p.name), &used);
    bases.push_back(base);
  }
  // Apparent heat release and MFB of measured and model by the same analysis (docs/analysis.md).
  overlays->assign(r.points.size(), std::nullopt);
  for (std::size_t i = 0; i < r.points.size() && !failed; ++i)
    for (const auto& mp : set.points)
      if (mp.name == r.points[i].name) (*overlays)[i] = io::OverlayOf(r.points[i], r.fitted, mp);
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    const std::string csv = bases[i] + ".csv", gp = bases[i] + ".gp", png = bases[i] + ".png";
    const std::string hcsv = bases[i] + "_heat_release.csv", hgp = bases[i] + "_heat_release.gp",
                      hpng = bases[i] + "_heat_release.png";
    if (!plots) {
      stage->RemoveAtCommit({"plots/" + csv, "plots/" + gp, "plots/" + png, "plots/" + hcsv,
                             "plots/" + hgp, "plots/" + hpng});
      pngs.push_back("");
      continue;
    }
    io::EnsureDirectory(dir + "plots");
    io::WriteFileAtomic(dir + "plots/" + csv, io::PointCsv(r.points[i]));
    const std::string w =
        io::WritePlot(dir + "plots", gp, io::PointPlotScript(r.points[i], csv, png), png);
    if (plot_warning->empty()) *plot_warning = w;
    pngs.push_back(w.empty() ? "plots/" + png : "");
    if ((*overlays)[i]) {
      io::WriteFileAtomic(dir + "plots/" + hcsv, io::OverlayCsv(*(*overlays)[i]));
      io::WritePlot(dir + "plots", hgp,
                    io::OverlayPlotScript(r.points[i].name + ": apparent heat release", hcsv, hpng,
                                          !r.points[i].motored),
                    hpng);
    }
  }
  return pngs;
}

// The console's account of a calibration that wrote no calibrated file.
void PrintFailure(const calibration::CalibrationResult& r, const calibration::StageResult* failed,
                  const std::string& final_dir) {
  if (failed)
    std::fprintf(stderr,
                 "idisim calibrate: stage \"%s\" failed: %s; wrote %sreport.json and "
                 "report.html (no plots, no calibrated.json)\n",
                 failed->name.c_str(), failed->message.c_str(), final_dir.c_str());
  for (const auto& f : r.failures)
    std::fprintf(stderr, "idisim calibrate: FAILED: %s\n", f.c_str());
  if (!failed)
    std::fprintf(stderr,
                 "idisim calibrate: the fit failed %zu gate(s) (status failed); wrote "
                 "%sreport.json, report.html and the plots (no calibrated.json; --allow-failed "
                 "writes it)\n",
                 r.failures.size(), final_dir.c_str());
}

// The console's account of a calibration that wrote its calibrated file.
void PrintCalibrated(const calibration::CalibrationResult& r, const std::string& final_dir) {
  io::PrintPointLines(stderr, "idisim calibrate", r.as_run);
  io::PrintPointLines(stderr, "idisim calibrate", r.points);
  for (const auto& f : r.folds)
    for (const auto& p : f.points)
      std::fprintf(stderr,
                   "idisim calibrate: cross-validation fold %d: %-24s RMS %.3f bar, IMEP error "
                   "(own TDC) %+.2f %%, p_max error %+.2f bar\n",
                   f.fold, p.name.c_str(), p.rms_bar, p.imep_error_own_tdc_pct, p.pmax_error_bar);
  for (const auto& p : r.parameters) {
    if (p.nuisance) continue;
    char sigma[64] = "(held in the final stage: no sigma)";
    if (p.std_error) std::snprintf(sigma, sizeof sigma, "+- %.3g", *p.std_error);
    std::fprintf(stderr, "idisim calibrate: %-36s = %.6g %s (initial %.6g)%s\n", p.name.c_str(),
                 p.value, sigma, p.initial, p.at_bound ? "  AT BOUND" : "");
  }
  for (const auto& f : r.failures)
    std::fprintf(stderr, "idisim calibrate: FAILED (--allow-failed): %s\n", f.c_str());
  std::fprintf(stderr,
               "idisim calibrate: status %s, final cost %.6e, %.2f s; wrote %scalibrated.json, "
               "%sreport.json\n",
               r.status.c_str(), r.final_cost, r.wall_s, final_dir.c_str(), final_dir.c_str());
}

}  // namespace

int RunCalibrate(const CalibrateArgs& args, CommandResult* result) {
  const CalibrateArgs* o = &args;
  // Everything is read and validated before the fit, and the fit before any file is written.
  calibration::Recipe recipe = io::LoadRecipe(o->recipe, o->sets);
  if (o->starts > 0) recipe.multistart.starts = o->starts;
  if (o->folds == 1) throw ConfigError("--cross-validate 1: at least 2 folds (0: none)");
  if (o->folds >= 0) recipe.cross_validate_folds = o->folds;
  if (o->threads >= 0) recipe.multistart.threads = o->threads;
  const io::LoadedModel model = io::LoadModel(recipe.model_path);
  const engine::MeasurementSet set = io::LoadMeasurementSet(recipe.measurements_path);
  std::fprintf(stderr, "idisim calibrate: %s: model %s, measurements %s (%zu points)\n",
               recipe.path.c_str(), recipe.model_path.c_str(), recipe.measurements_path.c_str(),
               set.points.size());
  std::vector<io::InputFile> inputs;
  inputs.push_back({"recipe", recipe.path, io::Sha256File(recipe.path)});
  inputs.push_back({"model", recipe.model_path, io::Sha256File(recipe.model_path)});
  inputs.push_back(
      {"measurement_set", recipe.measurements_path, io::Sha256File(recipe.measurements_path)});
  io::AppendTraceInputs(set, &inputs);

  io::OutputStage stage(o->out);  // checked and locked now; outputs appear at Commit
  stage.ProtectInputs(io::PathsOf(inputs));
  for (const char* f : {"/calibrated.json", "/report.html"})
    io::RefuseOverwritingInput(o->out + f, recipe.model_path, "model");
  if (recipe.plots && !o->no_plot) {
    std::error_code ec;  // an existing non-directory "plots" in --out would block the move
    const auto st = std::filesystem::symlink_status(o->out + "/plots", ec);
    if (std::filesystem::exists(st) && !std::filesystem::is_directory(st))
      throw ConfigError(o->out + "/plots: exists and is not a directory");
  }
  const calibration::CalibrationResult r = calibration::Calibrate(recipe, model.model, set);
  const calibration::StageResult* failed = nullptr;
  for (const auto& s : r.stages)
    if (!s.usable && !failed) failed = &s;
  // A gate that fails: report.json, report.html and the plots, no calibrated.json unless
  // --allow-failed; a failed stage: the two reports only.
  const bool gate_failed = r.status != "ok" && !failed;
  const bool refuse = gate_failed && !o->allow_failed;

  // Plots only for a usable calibration; files of an earlier run that this one does not
  // produce are removed, and the report names only the pictures that exist.
  const bool plots = recipe.plots && !o->no_plot && !failed;
  // The calibrated model, built and validated (it must load back) before anything is written.
  io::Json calibrated;
  if (!failed && !refuse) {
    calibrated = io::CalibratedModelJson(r, model, recipe, set, inputs);
    io::ModelFromJson(calibrated, o->out + "/calibrated.json");
  }
  const std::string dir = stage.dir();
  std::string plot_warning;
  std::vector<std::optional<io::HeatReleaseOverlay>> overlays;
  const std::vector<std::string> pngs =
      PointPlots(r, set, plots, failed != nullptr, dir, &stage, &overlays, &plot_warning);
  if (!plot_warning.empty())
    std::fprintf(stderr, "idisim calibrate: warning: plots skipped: %s\n", plot_warning.c_str());
  io::Json report = io::ReportJson(r, recipe, pngs);
  // When it ran: in the report only (a timing field), never in the calibrated file, whose bytes
  // and hash depend on its inputs alone.
  report["timing"]["date_utc"] = UtcNow();
  for (std::size_t i = 0; i < overlays.size() && i < report["operating_points"].size(); ++i)
    if (overlays[i]) io::AddOverlayToReport(*overlays[i], &report["operating_points"][i]);
  if (failed || refuse) {
    // The report says what happened; no calibrated model is written (nor left from before).
    stage.RemoveAtCommit({"calibrated.json"});
    io::WriteFileAtomic(dir + "report.json", report.dump(2) + "\n");
    io::WriteFileAtomic(dir + "report.html", CalibrationHtml(report, recipe, inputs, failed,
                                                             o->no_plot, dir, o->sets, false));
    stage.Commit();
    if (result) {
      result->exit_code = 3;
      result->out = o->out;
      result->documents.emplace("report.json", report);
    }
    PrintFailure(r, failed, stage.final_dir());
    return 3;
  }
  io::WriteFileAtomic(dir + "calibrated.json", io::JsonDocumentText(calibrated));
  io::WriteFileAtomic(dir + "report.json", report.dump(2) + "\n");
  io::WriteFileAtomic(dir + "report.html", CalibrationHtml(report, recipe, inputs, nullptr,
                                                           o->no_plot, dir, o->sets, true));
  stage.Commit();
  if (result) {
    result->exit_code = 0;
    result->out = o->out;
    result->documents.emplace("report.json", report);
    result->documents.emplace("calibrated.json", calibrated);
  }
  PrintCalibrated(r, stage.final_dir());
  return 0;  // a failed gate reaches here only with --allow-failed (status in the provenance)
}

Runner RegisterCalibrate(CLI::App& app) {
  auto o = std::make_shared<CalibrateArgs>();
  auto* cmd = app.add_subcommand("calibrate", "fit model constants to measured pressure traces");
  cmd->add_option("recipe", o->recipe, "calibration recipe (JSON)")->required();
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_option("--set", o->sets,
                  "override a recipe value: /json/pointer=value (repeatable), e.g. "
                  "--set /solver/max_iterations=20");
  cmd->add_flag("--no-plot", o->no_plot, "do not write plots");
  cmd->add_option("--starts", o->starts,
                  "multi-start search from N starts (replaces /multistart/starts)")
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--cross-validate", o->folds,
                  "K-fold cross-validation of the fitted points (replaces /cross_validate/folds; "
                  "0: none)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("-j,--threads", o->threads,
                  "threads for the starts and folds (replaces /multistart/threads; 0: all cores)")
      ->check(CLI::Range(0, 256));
  cmd->add_flag("--allow-failed", o->allow_failed,
                "write calibrated.json even when a gate fails (its provenance says so)");
  return [o]() -> int { return RunCalibrate(*o); };
}

}  // namespace idisim::cli
