// `idisim fit-targets` (alias fit-governor): fit model constants to steady and transient targets
// (Ceres).
// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "calibration/governor_fit.h"
#include "cli/commands.h"
#include "core/errors.h"
#include "io/files.h"
#include "io/governor_recipe_json.h"
#include "io/outputs.h"
#include "io/scenario_json.h"

namespace idisim::cli {
namespace {

/// Whether an achieved target quantity lies within the recipe's value ± tolerance.
bool Within(const calibration::GovernorTarget& t, double achieved) {
  return std::isfinite(achieved) && std::fabs(achieved - t.value) <= t.tolerance;
}

// `idisim fit-targets RECIPE --out DIR [--model F] [--set ...] [--starts N] [-j N]`.
struct FitTargetsArgs {
  std::string recipe, model, out;
  std::vector<std::string> sets;
  int starts = 0, threads = -1;
};

// The fit problem of the recipe (its scenario and model, or its model alone), every pointer checked
// against the model; `start` gets the model it starts from and `model_path` its file.
void FitProblemOf(const FitTargetsArgs* o, const calibration::GovernorRecipe& rec,
                  calibration::GovernorFitProblem* problem, io::LoadedModel* start,
                  std::string* model_path) {
  if (!rec.scenario.empty()) {
    const std::string override_model = !o->model.empty() ? o->model : rec.model;
    const io::LoadedScenario ls = io::LoadScenario(rec.scenario, override_model, rec.scenario_sets);
    if (ls.multi_cylinder)
      throw ConfigError(rec.path + ": /scenario: " + rec.scenario +
                        " runs a multi-cylinder model; fit-targets fits a single-cylinder one");
    *problem = {ls.scenario, ls.model.model, *ls.model.hardware};
    *start = ls.model;
    *model_path = ls.scenario.model_path;
  } else {
    *model_path = !o->model.empty() ? o->model : rec.model;
    *start = io::LoadModel(*model_path);
    problem->model = start->model;
    if (start->hardware) problem->hardware = *start->hardware;
  }
  io::RefuseOverwritingInput(o->out + "/engine.json", *model_path, "model");
  // Every pointer must be a value of this model (not only of some model: a key of another law,
  // a prechamber value of a DI model).
  auto check_pointer = [&](const std::string& where, const std::string& pointer) {
    if (std::isnan(calibration::GovernorFitValue(*problem, pointer)))
      throw ConfigError(rec.path + ": " + where + " = \"" + pointer +
                        "\": not a value of the model " + *model_path +
                        " (a key of another law, or of a prechamber it does not have)");
  };
  for (std::size_t i = 0; i < rec.free.size(); ++i)
    check_pointer("/free/" + std::to_string(i) + "/pointer", rec.free[i].pointer);
  for (const auto& pt : rec.points)
    for (const auto& [pointer, value] : pt.values)
      check_pointer("/points/" + pt.name + "/set", pointer);
}

// The fit's multi-start record (every start's initial and fitted values, targets and cost).
io::Json MultistartJson(const calibration::GovernorRecipe& rec,
                        const calibration::GovernorFitResult& r) {
  io::Json ms;
  ms["starts"] = r.starts.size();
  ms["design"] = rec.multistart.design;
  ms["best_start"] = r.best_start;
  for (std::size_t s = 0; s < r.starts.size(); ++s) {
    const auto& st = r.starts[s];
    io::Json e;
    e["start"] = s;
    for (std::size_t i = 0; i < rec.free.size(); ++i) {
      e["initial"][rec.free[i].pointer] = st.initial[i];
      e["fitted"][rec.free[i].pointer] = st.values[i];
    }
    for (std::size_t k = 0; k < rec.targets.size() && k < st.outputs.size(); ++k)
      e["achieved"][rec.targets[k].Label()] =
          std::isfinite(st.outputs[k]) ? io::Json(st.outputs[k]) : io::Json();
    e["initial_cost"] = st.initial_cost;
    e["final_cost"] = st.final_cost;
    e["iterations"] = st.iterations;
    e["simulations"] = st.simulations;
    e["termination"] = st.termination;
    e["status"] = st.failure.empty() ? "ok" : "failed";
    if (!st.failure.empty()) e["failure"] = st.failure;
    ms["runs"].push_back(e);
  }

  return ms;
}

// governor_fit.json / target_fit.json.
io::Json FitReportJson(const FitTargetsArgs* o, const calibration::GovernorRecipe& rec,
                       const calibration::GovernorFitResult& r) {
  io::Json j;
  j["recipe"] = io::Json::parse(rec.document);
  j["recipe_file"] = o->recipe;
  j["recipe_sha256"] = io::Sha256File(o->recipe);
  j["status"] = r.failure.empty() ? "ok" : "failed";
  if (!r.failure.empty()) j["failure"] = r.failure;
  j["termination"] = r.termination;
  j["solver_report"] = r.full_report;
  j["initial_cost"] = r.initial_cost;
  j["final_cost"] = r.final_cost;
  j["iterations"] = r.iterations;
  j["simulations"] = r.simulations;
  j["timing"] = {{"wall_s", r.wall_time_s}};
  for (std::size_t i = 0; i < rec.free.size(); ++i) j["fitted"][rec.free[i].pointer] = r.values[i];
  if (!r.starts.empty()) j["multistart"] = MultistartJson(rec, r);
  for (std::size_t k = 0; k < rec.targets.size(); ++k) {
    io::Json t;
    t["target"] = rec.targets[k].value;
    t["tolerance"] = rec.targets[k].tolerance;
    if (!rec.targets[k].source.empty()) t["source"] = rec.targets[k].source;
    t["initial"] =
        std::isfinite(r.initial_outputs[k]) ? io::Json(r.initial_outputs[k]) : io::Json();
    t["achieved"] = std::isfinite(r.outputs[k]) ? io::Json(r.outputs[k]) : io::Json();
    t["within_tolerance"] = Within(rec.targets[k], r.outputs[k]);
    j["targets"][rec.targets[k].Label()] = t;
  }
  return j;
}

int RunFitTargets(const std::shared_ptr<FitTargetsArgs>& o) {
  auto rec = io::LoadGovernorRecipe(o->recipe, o->sets);
  rec.model_override = o->model;
  if (o->starts > 0) rec.multistart.starts = o->starts;
  if (o->threads >= 0) rec.multistart.threads = o->threads;
  // Everything is read and checked before the (long) fit: the scenario, its model, and that the
  // output directory can be made and is not in use (outputs appear there at Commit).
  io::OutputStage stage(o->out);
  calibration::GovernorFitProblem problem;
  io::LoadedModel start;
  std::string model_path;
  FitProblemOf(o.get(), rec, &problem, &start, &model_path);
  const auto r = calibration::FitTargets(rec, problem);
  // The report: governor_fit.json for a recipe with a transient, target_fit.json otherwise.
  const std::string report = rec.scenario.empty() ? "target_fit.json" : "governor_fit.json";
  const io::Json j = FitReportJson(o.get(), rec, r);
  if (!r.failure.empty()) {
    // A report of what happened, but no model file (nor one left from an earlier run).
    stage.RemoveAtCommit({"engine.json"});
    io::WriteFileAtomic(stage.dir() + report, j.dump(2) + "\n");
    stage.Commit();
    std::fprintf(stderr, "idisim fit-targets: failed: %s; wrote %s/%s only\n", r.failure.c_str(),
                 o->out.c_str(), report.c_str());
    return 3;
  }
  // The fitted model keeps the provenance and uncertainty of the file it started from (e.g. a
  // calibration) and records the governor fit in its provenance.
  start.model = r.fitted.model;
  if (start.hardware) start.hardware = r.fitted.hardware;
  if (!start.provenance.is_object()) start.provenance = io::Json::object();
  start.provenance[rec.scenario.empty() ? "target_fit" : "governor_fit"] = {
      {"recipe_file", o->recipe},
      {"recipe_sha256", io::Sha256File(o->recipe)},
      {"fitted", j["fitted"]},
      {"targets", j["targets"]}};
  io::Json model = io::ModelToJson(start);
  // The written model must load: check it with the model loader before writing it.
  (void)io::ModelFromJson(model, o->out + "/engine.json");
  io::WriteFileAtomic(stage.dir() + "engine.json", io::JsonDocumentText(model));
  io::WriteFileAtomic(stage.dir() + report, j.dump(2) + "\n");
  stage.Commit();
  std::fprintf(stderr, "fit-targets: %s after %d iterations (%d simulations, %.1f s)\n",
               r.termination.c_str(), r.iterations, r.simulations, r.wall_time_s);
  for (std::size_t k = 0; k < rec.targets.size(); ++k)
    std::fprintf(stderr, "  %-40s target %8.3f ± %.3f   achieved %8.3f   %s\n",
                 rec.targets[k].Label().c_str(), rec.targets[k].value, rec.targets[k].tolerance,
                 r.outputs[k], Within(rec.targets[k], r.outputs[k]) ? "within" : "OUTSIDE");
  return 0;
}

}  // namespace

Runner RegisterFitGovernor(CLI::App& app) {
  auto o = std::make_shared<FitTargetsArgs>();
  auto* cmd = app.add_subcommand(
      "fit-targets",
      "fit model constants so steady runs and the transient meet published figures (alias "
      "fit-governor)");
  cmd->alias("fit-governor");
  cmd->add_option("recipe", o->recipe, "target-fit recipe (JSON)")->required();
  cmd->add_option("--set", o->sets, "override a recipe value: /pointer=value (repeatable)");
  cmd->add_option("--model", o->model,
                  "engine model to fit (replaces the recipe's /model and the scenario's /model), "
                  "e.g. a calibrated one; its provenance is carried into the output");
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_option("--starts", o->starts,
                  "multi-start: fit from this many starts (replaces /multistart/starts)")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("-j,--threads", o->threads,
                  "threads for the starts (replaces /multistart/threads; 0: all cores)")
      ->check(CLI::Range(0, 1024));
  return [o]() -> int { return RunFitTargets(o); };
}

}  // namespace idisim::cli
