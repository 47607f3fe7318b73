// Calibration recipes: strict loading on the document layer (see recipe_json.h).
// SPDX-License-Identifier: MIT
#include "io/recipe_json.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <set>
#include <variant>

#include "core/errors.h"
#include "core/units.h"
#include "io/document.h"
#include "io/model_json.h"
#include "io/schema.h"
#include "io/text.h"

namespace idisim::io {

using namespace calibration;

namespace {

namespace fs = std::filesystem;

using document_detail::Num;

// The documents of a recipe (io/document.h). A block's defaults are the calibration spec's own
// member values (Default(current)), so each default is written once, in calibration/recipe.h.

using Names = std::vector<std::string>;
/// A value that is a keyword ("all", "ivc", ...) or something else.
template <typename T>
using KeywordOr = std::variant<std::string, T>;

struct PriorDoc {
  std::optional<double> mean;
  double sigma = 0;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("mean").Doc("prior mean, file units (default: the initial value)"), &mean);
    a->Visit(Key("sigma").Above(0).Doc("prior standard deviation, file units"), &sigma);
  }
};

struct FreeDoc {
  std::variant<std::string, Names> pointer;
  std::optional<std::string> name, scope;
  std::optional<double> initial, lower, upper;
  std::optional<PriorDoc> prior;
  std::string scale = "linear";
  std::optional<bool> per_point;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("pointer").NonEmpty().Doc(
                 "model-file pointer, or several sharing one value (same kind and unit)"),
             &pointer);
    a->Visit(Key("name").NonEmpty().Doc("label (default: the first pointer)"), &name);
    a->Visit(Key("initial").Doc("starting value, file units (default: the model's)"), &initial);
    a->Visit(Key("lower").Doc("lower bound (default: the field's range where it is closed)"),
             &lower);
    a->Visit(Key("upper").Doc("upper bound (default: the field's range where it is closed)"),
             &upper);
    a->Visit(Key("prior").Doc("Gaussian prior {mean, sigma}"), &prior);
    a->Visit(Key("scale")
                 .Choices({"linear", "log"})
                 .DefaultText(scale)
                 .Doc("how the solver sees the value (log: lower > 0)"),
             &scale);
    a->Visit(Key("per_point").Doc("one value per point (the older form of scope \"point\")"),
             &per_point);
    a->Visit(Key("scope")
                 .Choices({"point", "session", "engine"})
                 .Doc("one value per point, per session or for the engine (default)"),
             &scope);
  }
};

struct NuisanceDoc {
  std::optional<bool> enabled;
  std::optional<std::string> scope;
  std::optional<double> initial, lower, upper;
  std::optional<PriorDoc> prior;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("enabled").Doc("fit it (default: true)"), &enabled);
    a->Visit(Key("scope")
                 .Choices({"point", "session", "engine"})
                 .Doc("one value per point (default; TDC: per session), per session or for all"),
             &scope);
    a->Visit(Key("initial").Doc("starting value (default: 0, or the reference run's IVC state)"),
             &initial);
    a->Visit(Key("lower").Doc("lower bound"), &lower);
    a->Visit(Key("upper").Doc("upper bound"), &upper);
    a->Visit(Key("prior").Doc("Gaussian prior {mean, sigma}"), &prior);
  }
};

/// A nuisance: true/false, or its settings.
using NuisanceEntry = std::optional<std::variant<bool, NuisanceDoc>>;

struct NuisancesDoc {
  std::array<NuisanceEntry, static_cast<int>(Nuisance::kCount)> n;
  template <typename A>
  void Serialize(A* a) {
    for (int i = 0; i < static_cast<int>(Nuisance::kCount); ++i)
      a->Visit(Key(NuisanceName(static_cast<Nuisance>(i)))
                   .Doc("nuisance: true, false or "
                        "{enabled, scope, initial, lower, "
                        "upper, prior}"),
               &n[static_cast<std::size_t>(i)]);
  }
};

struct WindowDoc {
  std::optional<KeywordOr<double>> start_deg, end_deg;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("start_deg")
                 .Choices({"ivc"})
                 .Doc("start of the residual window: \"ivc\" "
                      "(default) or a crank angle [deg]"),
             &start_deg);
    a->Visit(Key("end_deg").Choices({"evo"}).Doc("end of the residual window: \"evo\" (default) "
                                                 "or a crank angle [deg]"),
             &end_deg);
  }
};

struct WeightsDoc {
  std::optional<double> main, prechamber;
  NamedList<double> points;
  std::optional<bool> absolute;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("main").AtLeast(0).Doc("weight of the main-chamber residuals (default 1)"), &main);
    a->Visit(Key("prechamber").AtLeast(0).Doc("weight of the prechamber residuals (default 1)"),
             &prechamber);
    a->Visit(Key("points").AtLeast(0).Default(0).Doc("weight per point {name: weight}"), &points);
    a->Visit(Key("absolute").Doc("sigma as given, not rescaled by the fit (default false)"),
             &absolute);
  }
};

struct SigmaDoc {
  std::optional<std::string> source;
  std::optional<double> constant_bar, floor_bar;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("source")
                 .Choices({"measured", "constant"})
                 .Doc("per-sample sigma from the measured cycles (default) or constant"),
             &source);
    a->Visit(Key("constant_bar").Above(0).Doc("the constant sigma [bar] (default 0.1)"),
             &constant_bar);
    a->Visit(Key("floor_bar").AtLeast(0).Doc("lower limit of a measured sigma [bar] (0.001)"),
             &floor_bar);
  }
};

const std::initializer_list<const char*> kLosses = {"trivial", "huber", "cauchy", "soft_l1"};

struct LossDoc {
  std::string type;
  std::optional<double> scale;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("type").Choices(kLosses).Doc("robust loss"), &type);
    a->Visit(Key("scale").Above(0).Doc("its scale (default 1)"), &scale);
  }
};

struct SolverDoc {
  SolverSpec s;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("max_iterations")
                 .Range(1, 100000)
                 .Default(s.max_iterations)
                 .Doc("Ceres iterations per stage"),
             &s.max_iterations);
    a->Visit(Key("function_tolerance").Above(0).Default(s.function_tolerance),
             &s.function_tolerance);
    a->Visit(Key("gradient_tolerance").Above(0).Default(s.gradient_tolerance),
             &s.gradient_tolerance);
    a->Visit(Key("parameter_tolerance").Above(0).Default(s.parameter_tolerance),
             &s.parameter_tolerance);
    a->Visit(Key("linear_solver")
                 .Choices({"DENSE_QR", "DENSE_NORMAL_CHOLESKY"})
                 .DefaultText(s.linear_solver),
             &s.linear_solver);
    a->Visit(
        Key("trust_region").Choices({"levenberg_marquardt", "dogleg"}).DefaultText(s.trust_region),
        &s.trust_region);
    a->Visit(Key("num_threads").Range(1, 256).Default(s.num_threads).Doc("Ceres threads per stage"),
             &s.num_threads);
    a->Visit(Key("max_time_s").Above(0).Default(s.max_time_s).Doc("wall-time limit per stage [s]"),
             &s.max_time_s);
    a->Visit(Key("reference_updates")
                 .Range(0, 10)
                 .Default(s.reference_updates)
                 .Doc("refits with the reference steady run updated"),
             &s.reference_updates);
  }
};

struct StageDoc {
  std::optional<std::string> name;
  KeywordOr<Names> free;
  std::optional<KeywordOr<Names>> points;
  std::optional<int> max_iterations;
  std::optional<double> window_end_deg;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("name").Doc("label (default: stage N)"), &name);
    a->Visit(Key("free").Choices({"all"}).NonEmpty().Doc(
                 "\"all\", or the names of free parameters and enabled nuisances"),
             &free);
    a->Visit(Key("points")
                 .Choices({"all", "motored", "fired"})
                 .NonEmpty()
                 .Doc("the points of the stage: a kind or names (default all)"),
             &points);
    a->Visit(Key("max_iterations").Range(1, 100000).Doc("iterations of this stage"),
             &max_iterations);
    a->Visit(Key("window_end_deg")
                 .Above(-180)
                 .AtMost(180)
                 .Doc("the stage sees the samples up to this crank angle [deg]"),
             &window_end_deg);
  }
};

struct PredictDoc {
  Names points;
  std::optional<Names> free;
  std::optional<double> window_end_deg;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("points").Doc("held-out points to predict"), &points);
    a->Visit(Key("free").Doc("nuisances refitted on them (default peg offsets, TDC, IVC pressure)"),
             &free);
    a->Visit(Key("window_end_deg")
                 .Above(-180)
                 .AtMost(180)
                 .Doc("the refit sees the samples up to this crank angle [deg] (default -30)"),
             &window_end_deg);
  }
};

struct GatesDoc {
  GateSpec g;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("ignition").Default(g.ignition).Doc("every fitted fired point ignites"),
             &g.ignition);
    a->Visit(Key("min_combustion_efficiency")
                 .Range(0, 1)
                 .Default(g.min_combustion_efficiency)
                 .Doc("at EVO, fitted fired points (0: off)"),
             &g.min_combustion_efficiency);
    a->Visit(Key("max_rms_bar")
                 .AtLeast(0)
                 .Default(g.max_rms_bar)
                 .Doc("RMS of a fitted point as run [bar] (0: off)"),
             &g.max_rms_bar);
    a->Visit(
        Key("parameter_at_bound").Default(g.parameter_at_bound).Doc("no fitted value at a bound"),
        &g.parameter_at_bound);
    a->Visit(Key("max_compression_ratio_change")
                 .AtLeast(0)
                 .Default(g.max_compression_ratio_change)
                 .Doc("|CR - the base model's| when CR is free (0: off)"),
             &g.max_compression_ratio_change);
    a->Visit(Key("max_prior_sigma")
                 .AtLeast(0)
                 .Default(g.max_prior_sigma)
                 .Doc("fail beyond this many sigma from a prior (0: warn only)"),
             &g.max_prior_sigma);
    a->Visit(Key("max_ivc_pressure_departure_pct")
                 .AtLeast(0)
                 .Default(g.max_ivc_pressure_departure_pct)
                 .Doc("fitted IVC pressure against the model's own [%] (0: off)"),
             &g.max_ivc_pressure_departure_pct);
    a->Visit(Key("max_energy_closure_error")
                 .AtLeast(0)
                 .Default(g.max_energy_closure_error)
                 .Doc("|release ratio - 1| of a fitted fired point as run (0: off)"),
             &g.max_energy_closure_error);
    a->Visit(Key("require_convergence")
                 .Default(g.require_convergence)
                 .Doc("a stage without convergence fails the verdict"),
             &g.require_convergence);
    a->Visit(Key("max_relative_sigma")
                 .AtLeast(0)
                 .Default(g.max_relative_sigma)
                 .Doc("warn when a sigma exceeds this share of its value (0: off)"),
             &g.max_relative_sigma);
  }
};

struct MultiStartDoc {
  MultiStartSpec m;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("starts").Range(1, 4096).Default(m.starts).Doc("starts (0: the recipe's values)"),
             &m.starts);
    a->Visit(Key("design")
                 .Choices({"sobol", "lhs"})
                 .DefaultText(m.design)
                 .Doc("design of the other starts over the bounds"),
             &m.design);
    a->Visit(Key("seed")
                 .Range(0, 2147483647)
                 .Default(static_cast<double>(m.seed))
                 .Doc("seed of the Latin hypercube"),
             &m.seed);
    a->Visit(Key("threads").Range(0, 256).Default(m.threads).Doc("threads (0: all cores)"),
             &m.threads);
    a->Visit(Key("stop_early")
                 .Default(m.stop_early)
                 .Doc("stop a start heading for the minimum of an earlier, completed start"),
             &m.stop_early);
    a->Visit(Key("stop_tolerance")
                 .Range(1e-6, 0.5)
                 .Default(m.stop_tolerance)
                 .Doc("early stop: every parameter within this share of its bound span "
                      "(ln v on a log scale) of the earlier start's end of the same stage"),
             &m.stop_tolerance);
  }
};

struct CrossValidateDoc {
  int folds = 0;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("folds").Range(2, 1000).Doc("folds of the K-fold cross-validation"), &folds);
  }
};

struct RecipeDoc {
  std::optional<std::string> description;
  std::string model, measurements;
  std::optional<Names> points;
  std::vector<FreeDoc> free;
  std::optional<NuisancesDoc> nuisances, per_point;
  std::optional<WindowDoc> window;
  std::optional<WeightsDoc> weights;
  std::optional<SigmaDoc> sigma;
  std::optional<KeywordOr<LossDoc>> loss;
  SolverDoc solver;
  std::string derivatives = "automatic", ivc_state = "reference";
  std::optional<std::vector<StageDoc>> stages;
  std::optional<PredictDoc> predict;
  GatesDoc gates;
  MultiStartDoc multistart;
  std::optional<CrossValidateDoc> cross_validate;
  bool plots = true;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("description").Doc("what the recipe fits and why"), &description);
    a->Visit(Key("model").NonEmpty().Doc("engine model file, relative to the recipe"), &model);
    a->Visit(Key("measurements").NonEmpty().Doc("measurement set, relative to the recipe"),
             &measurements);
    a->Visit(Key("points").NonEmpty().Doc("the points fitted (default: all of the set)"), &points);
    a->Visit(Key("free").Doc("the model parameters the fit frees"), &free);
    a->Visit(Key("nuisances").Doc("the nuisances of the traces, by name"), &nuisances);
    a->Visit(Key("per_point").Doc("the older name of /nuisances"), &per_point);
    a->Visit(Key("window").Doc("the crank-angle window of the residuals"), &window);
    a->Visit(Key("weights").Doc("weights of the chambers and points"), &weights);
    a->Visit(Key("sigma").Doc("the residuals' standard deviation"), &sigma);
    a->Visit(Key("loss").Choices(kLosses).Doc("robust loss: a name, or {type, scale}"), &loss);
    a->Visit(Key("solver").Default(0), &solver);
    a->Visit(Key("derivatives")
                 .Choices({"automatic", "numeric", "automatic_dynamic"})
                 .DefaultText(derivatives)
                 .Doc("how the Jacobian is computed"),
             &derivatives);
    a->Visit(Key("ivc_state")
                 .Choices({"reference", "model"})
                 .DefaultText(ivc_state)
                 .Doc("the closed cycle's IVC state: a reference run per stage, or the model's own "
                      "gas exchange at every evaluation (as run)"),
             &ivc_state);
    a->Visit(Key("stages").NonEmpty().Doc("fit stages in order (default: one, all free)"), &stages);
    a->Visit(Key("predict").Doc("held-out points predicted with the fitted values"), &predict);
    a->Visit(Key("gates").Default(0), &gates);
    a->Visit(Key("multistart").Default(0), &multistart);
    a->Visit(Key("cross_validate").Doc("K-fold cross-validation over the fitted points"),
             &cross_validate);
    a->Visit(Key("plots").Default(plots).Doc("draw the plots"), &plots);
  }
};

Scope ScopeOf(const std::string& s) {
  return s == "point" ? Scope::kPoint : s == "session" ? Scope::kSession : Scope::kEngine;
}

/// Adds "<ptr>: <what>" (or "<ptr> = <value>: ..." when `what` starts with "= ").
struct RuleProblems {
  DocumentProblems* pr;
  void operator()(const std::string& ptr, const std::string& what) const {
    const bool value = what.rfind("= ", 0) == 0;
    pr->Add(ptr, (ptr.empty() ? "/" : ptr) + (value ? " " : ": ") + what);
  }
};

/// A free parameter of /free, or nullopt after a problem.
std::optional<FreeSpec> FreeFrom(const FreeDoc& d, const std::string& ptr, bool as_run,
                                 const RuleProblems& fail) {
  FreeSpec f;
  f.json_pointer = ptr;
  const bool single = std::holds_alternative<std::string>(d.pointer);
  f.pointers = single ? Names{std::get<std::string>(d.pointer)} : std::get<Names>(d.pointer);
  for (std::size_t i = 0; i < f.pointers.size(); ++i) {
    const std::string& p = f.pointers[i];
    const std::string where = single ? ptr + "/pointer" : ptr + "/pointer/" + std::to_string(i);
    const auto fi = FindField(p);
    if (!fi) {
      fail(where, "no such model parameter \"" + p + "\" (see docs/model_file.md)");
      return std::nullopt;
    }
    if (!fi->calibratable && !(as_run && fi->calibratable_as_run)) {
      fail(where, "\"" + p +
                      "\" is fixed configuration, not a calibratable parameter "
                      "(calibratable fields are marked in docs/model_file.md" +
                      std::string(fi->calibratable_as_run
                                      ? "; this one only with \"ivc_state\": \"model\")"
                                      : ")"));
      return std::nullopt;
    }
    if (!fi->calibratable) f.config = true;
    if (i > 0 && f.config != !fi->calibratable) {
      fail(where, "\"" + p + "\" is " +
                      (fi->calibratable ? "calibratable" : "fixed configuration") + " and \"" +
                      f.pointers[0] + "\" is not; a shared parameter needs fields of one kind");
      return std::nullopt;
    }
    if (i > 0 && (fi->scale != f.fields[0].scale || fi->offset != f.fields[0].offset)) {
      fail(where, "\"" + p + "\" has other file units than \"" + f.pointers[0] +
                      "\"; a shared parameter needs fields of the same unit");
      return std::nullopt;
    }
    f.fields.push_back(*fi);
  }
  f.name = d.name.value_or(f.pointers[0]);
  f.scale = d.scale == "log" ? Scale::kLog : Scale::kLinear;
  if (d.per_point.value_or(false)) f.scope = Scope::kPoint;
  if (d.scope) {
    if (d.per_point) {
      fail(ptr + "/per_point", "give either \"scope\" or \"per_point\", not both");
      return std::nullopt;
    }
    f.scope = ScopeOf(*d.scope);
  }
  f.per_point = f.scope != Scope::kEngine;
  const FieldInfo& fi = f.fields[0];
  // Bounds: default to the valid range of the field when that bound is inclusive and finite.
  bool bounds_ok = true;
  auto bound = [&](const char* key, const std::optional<double>& given, double range,
                   bool inclusive) -> double {
    if (given) return *given;
    if (std::isfinite(range) && !inclusive) {
      fail(ptr, std::string("needs \"") + key + "\": the valid range of " + f.pointers[0] + " is " +
                    RangeText(fi) + " (open at " + Num(range) + ")");
      bounds_ok = false;
    }
    return range;
  };
  f.lower = bound("lower", d.lower, fi.min, fi.min_inclusive);
  f.upper = bound("upper", d.upper, fi.max, fi.max_inclusive);
  if (!bounds_ok) return std::nullopt;
  if (!(f.lower < f.upper)) {
    fail(ptr, "bounds inverted or empty: lower " + Num(f.lower) + " >= upper " + Num(f.upper));
    return std::nullopt;
  }
  if (std::isfinite(f.lower) && !InRange(f.lower, fi)) {
    fail(ptr + "/lower", "= " + Num(f.lower) + ": outside the valid range " + RangeText(fi) +
                             " of " + f.pointers[0]);
    return std::nullopt;
  }
  if (std::isfinite(f.upper) && !InRange(f.upper, fi)) {
    fail(ptr + "/upper", "= " + Num(f.upper) + ": outside the valid range " + RangeText(fi) +
                             " of " + f.pointers[0]);
    return std::nullopt;
  }
  if (f.scale == Scale::kLog && !(f.lower > 0)) {
    fail(ptr + "/scale", "\"log\" needs lower > 0 (lower = " + Num(f.lower) + ")");
    return std::nullopt;
  }
  if (d.initial) {
    f.initial = *d.initial;
    if (*f.initial < f.lower || *f.initial > f.upper) {
      fail(ptr + "/initial", "= " + Num(*f.initial) + ": outside the bounds [" + Num(f.lower) +
                                 ", " + Num(f.upper) + "]");
      return std::nullopt;
    }
  }
  if (d.prior) f.prior = PriorSpec{true, d.prior->mean, d.prior->sigma};
  return f;
}

NuisanceSpec DefaultNuisance(Nuisance n) {
  NuisanceSpec s;
  s.enabled = true;
  // A TDC offset belongs to the encoder set-up of a session, not to a trace.
  s.scope = n == Nuisance::kTdcDeg ? Scope::kSession : Scope::kPoint;
  switch (n) {
    case Nuisance::kPegBar:
    case Nuisance::kPegPreBar:
      s.lower = -5;
      s.upper = 5;
      break;
    case Nuisance::kTdcDeg:
      s.lower = -3;
      s.upper = 3;
      break;
    case Nuisance::kIvcTempK:
      s.lower = 250;
      s.upper = 700;
      break;
    case Nuisance::kIvcPressBar:
      s.lower = 0.2;
      s.upper = 10;
      break;
    default:
      break;
  }
  return s;
}

NuisanceSpec NuisanceFrom(const std::variant<bool, NuisanceDoc>& e, const std::string& ptr,
                          Nuisance n, const RuleProblems& fail) {
  NuisanceSpec s = DefaultNuisance(n);
  if (const bool* on = std::get_if<bool>(&e)) {
    s.enabled = *on;
    return s;
  }
  const NuisanceDoc& d = std::get<NuisanceDoc>(e);
  if (d.enabled) s.enabled = *d.enabled;
  if (d.scope) s.scope = ScopeOf(*d.scope);
  if (d.initial) s.initial = d.initial;
  if (d.lower) s.lower = d.lower;
  if (d.upper) s.upper = d.upper;
  if (d.prior) s.prior = PriorSpec{true, d.prior->mean, d.prior->sigma};
  if (!(*s.lower < *s.upper))
    fail(ptr, "bounds inverted or empty: lower " + Num(*s.lower) + " >= upper " + Num(*s.upper));
  else if ((n == Nuisance::kIvcTempK || n == Nuisance::kIvcPressBar) && !(*s.lower > 0))
    fail(ptr + "/lower", "= " + Num(*s.lower) + ": must be > 0");
  else if (s.initial && (*s.initial < *s.lower || *s.initial > *s.upper))
    fail(ptr + "/initial", "= " + Num(*s.initial) + ": outside the bounds [" + Num(*s.lower) +
                               ", " + Num(*s.upper) + "]");
  return s;
}

PointSelector PointsFrom(const KeywordOr<Names>& v, const std::string& ptr) {
  PointSelector s;
  s.json_pointer = ptr;
  if (const auto* k = std::get_if<std::string>(&v)) {
    s.kind = *k == "all"       ? PointSelector::kAll
             : *k == "motored" ? PointSelector::kMotored
                               : PointSelector::kFired;
  } else {
    s.kind = PointSelector::kNames;
    s.names = std::get<Names>(v);
  }
  return s;
}

std::string Resolve(const std::string& dir, const std::string& p) {
  if (p.empty() || fs::path(p).is_absolute() || dir.empty()) return p;
  return (fs::path(dir) / p).lexically_normal().string();
}

/// The free parameters and the nuisances, with their rules.
void AssembleFree(const RecipeDoc& d, Recipe* out, const RuleProblems& fail) {
  Recipe& rc = *out;
  const bool as_run = rc.ivc_state == IvcState::kModel;
  std::set<std::string> names, pointers;
  for (std::size_t i = 0; i < d.free.size(); ++i) {
    const std::string ptr = "/free/" + std::to_string(i);
    std::optional<FreeSpec> parsed = FreeFrom(d.free[i], ptr, as_run, fail);
    if (!parsed) continue;
    FreeSpec& f = *parsed;
    if (!names.insert(f.name).second) fail(ptr, "duplicate parameter name \"" + f.name + "\"");
    for (const auto& p : f.pointers)
      if (!pointers.insert(p).second) fail(ptr, "\"" + p + "\" is freed twice");
    if (NuisanceByName(f.name)) fail(ptr + "/name", "\"" + f.name + "\" is a nuisance name");
    rc.free.push_back(std::move(f));
  }

  // Nuisances: "nuisances" (the name since they have scopes) or "per_point" (the older name).
  for (int i = 0; i < static_cast<int>(Nuisance::kCount); ++i)
    rc.nuisance[i] = DefaultNuisance(static_cast<Nuisance>(i));
  if (d.nuisances && d.per_point)
    fail("/per_point", "give either \"nuisances\" or its older name \"per_point\", not both");
  const std::optional<NuisancesDoc>& nd = d.nuisances ? d.nuisances : d.per_point;
  const std::string nbase = d.nuisances ? "/nuisances" : "/per_point";
  if (nd) {
    for (int i = 0; i < static_cast<int>(Nuisance::kCount); ++i) {
      const NuisanceEntry& e = nd->n[static_cast<std::size_t>(i)];
      const auto n = static_cast<Nuisance>(i);
      if (e) rc.nuisance[i] = NuisanceFrom(*e, nbase + "/" + NuisanceName(n), n, fail);
    }
  }
  if (d.free.empty()) {
    bool any = false;
    for (const auto& n : rc.nuisance) any = any || n.enabled;
    if (!any) fail("/free", "nothing to fit: no free parameter and no nuisance");
  }
}

/// The window, the weights, sigma, the loss and the solver.
void AssembleResidual(const RecipeDoc& d, Recipe* out, const RuleProblems& fail) {
  Recipe& rc = *out;
  if (d.window) {
    if (d.window->start_deg && std::holds_alternative<double>(*d.window->start_deg)) {
      rc.window_start_ivc = false;
      rc.window_start_rad = units::DegToRad(std::get<double>(*d.window->start_deg));
    }
    if (d.window->end_deg && std::holds_alternative<double>(*d.window->end_deg)) {
      rc.window_end_evo = false;
      rc.window_end_rad = units::DegToRad(std::get<double>(*d.window->end_deg));
    }
    if (!rc.window_start_ivc && !rc.window_end_evo && !(rc.window_start_rad < rc.window_end_rad))
      fail("/window", "start_deg must be below end_deg");
  }

  // Weights and sigma.
  if (d.weights) {
    rc.weight_main = d.weights->main.value_or(rc.weight_main);
    rc.weight_pre = d.weights->prechamber.value_or(rc.weight_pre);
    rc.absolute_sigma = d.weights->absolute.value_or(rc.absolute_sigma);
    for (const auto& [name, w] : d.weights->points) rc.weight_points[name] = w;
    if (rc.weight_main == 0 && rc.weight_pre == 0)
      fail("/weights", "main and prechamber weights are both 0");
  }
  if (d.sigma) {
    if (d.sigma->source) rc.sigma_constant = *d.sigma->source == "constant";
    if (d.sigma->constant_bar) rc.sigma_constant_pa = *d.sigma->constant_bar * 1e5;
    if (d.sigma->floor_bar) rc.sigma_floor_pa = *d.sigma->floor_bar * 1e5;
  }

  // Loss, solver, derivatives, plots.
  if (d.loss) {
    const std::string type = std::holds_alternative<std::string>(*d.loss)
                                 ? std::get<std::string>(*d.loss)
                                 : std::get<LossDoc>(*d.loss).type;
    if (const auto* l = std::get_if<LossDoc>(&*d.loss)) rc.loss_scale = l->scale.value_or(1.0);
    rc.loss = type == "trivial"  ? LossType::kTrivial
              : type == "huber"  ? LossType::kHuber
              : type == "cauchy" ? LossType::kCauchy
                                 : LossType::kSoftL1;
  }
  rc.solver = d.solver.s;
  rc.derivatives = d.derivatives == "automatic" ? Derivatives::kAutomatic
                   : d.derivatives == "numeric" ? Derivatives::kNumeric
                                                : Derivatives::kAutomaticDynamic;
  rc.plots = d.plots;
}

/// The stages and the held-out points, whose names must be free parameters or nuisances.
void AssembleStages(const RecipeDoc& d, Recipe* out, const RuleProblems& fail) {
  Recipe& rc = *out;
  auto known = [&](const std::string& n) {
    for (const FreeSpec& f : rc.free)
      if (f.name == n) return true;
    const auto nu = NuisanceByName(n);
    return nu.has_value() && rc.nuisance[static_cast<int>(*nu)].enabled;
  };
  for (std::size_t i = 0; d.stages && i < d.stages->size(); ++i) {
    const StageDoc& s = (*d.stages)[i];
    const std::string ptr = "/stages/" + std::to_string(i);
    StageSpec st;
    st.json_pointer = ptr;
    st.name = s.name.value_or("stage " + std::to_string(i + 1));
    if (const auto* list = std::get_if<Names>(&s.free)) {
      st.all_free = false;
      st.free = *list;
      for (std::size_t k = 0; k < st.free.size(); ++k)
        if (!known(st.free[k]))
          fail(ptr + "/free/" + std::to_string(k),
               "\"" + st.free[k] +
                   "\" is neither a free parameter name of /free nor an enabled nuisance");
    }
    if (s.points) st.points = PointsFrom(*s.points, ptr + "/points");
    st.max_iterations = s.max_iterations;
    if (s.window_end_deg) st.window_end_rad = units::DegToRad(*s.window_end_deg);
    rc.stages.push_back(std::move(st));
  }

  // Held-out points refit by default their pegging and IVC pressure, on the compression only; the
  // TDC offset only for a session without fitted points (else it comes from the fit).
  rc.predict.free = {Nuisance::kPegBar, Nuisance::kPegPreBar, Nuisance::kTdcDeg,
                     Nuisance::kIvcPressBar};
  if (d.predict) {
    rc.predict.points = d.predict->points;
    if (d.predict->window_end_deg)
      rc.predict.window_end_rad = units::DegToRad(*d.predict->window_end_deg);
    if (d.predict->free) {
      rc.predict.free.clear();
      const Names& fr = *d.predict->free;
      for (std::size_t k = 0; k < fr.size(); ++k) {
        const auto nu = NuisanceByName(fr[k]);
        if (!nu) {
          fail("/predict/free/" + std::to_string(k),
               "\"" + fr[k] +
                   "\" is not a nuisance (peg_offset_bar, peg_offset_pre_bar, tdc_offset_deg, "
                   "ivc_temperature_K, ivc_pressure_bar)");
          continue;
        }
        rc.predict.free.push_back(*nu);
      }
    }
  }
}

/// The rules across the recipe's keys, on the finished document, into `rc`.
void Assemble(const RecipeDoc& d, Recipe* out, DocumentProblems* pr) {
  Recipe& rc = *out;
  const RuleProblems fail{pr};
  rc.description = d.description.value_or("");
  rc.model_path = Resolve(rc.dir, d.model);
  rc.measurements_path = Resolve(rc.dir, d.measurements);
  if (d.points) rc.points = *d.points;
  rc.ivc_state = d.ivc_state == "model" ? IvcState::kModel : IvcState::kReference;
  AssembleFree(d, out, fail);
  AssembleResidual(d, out, fail);
  AssembleStages(d, out, fail);
  rc.gates = d.gates.g;
  rc.multistart = d.multistart.m;
  if (d.cross_validate) rc.cross_validate_folds = d.cross_validate->folds;
}

/// The recipe of `doc`; problems name the --set item of `origins` a value came from.
Recipe ReadRecipe(const Json& doc, const std::string& label, const std::string& dir,
                  const SetOrigins* origins) {
  RefuseOtherFileKind(doc, label, "calibration recipe");
  Recipe rc;
  rc.label = label;
  rc.dir = dir;
  rc.document = doc.dump();
  DocumentProblems pr(label, origins);
  if (!doc.is_object()) {
    pr.Add("", "/: expected an object, got " + JsonKind(doc));
    pr.ThrowIfAny();
  }
  RecipeDoc d;
  ReadDocument(doc, &d, &pr);
  pr.ThrowIfAny();
  Assemble(d, &rc, &pr);
  pr.ThrowIfAny();
  return rc;
}

}  // namespace

Recipe RecipeFromJson(const Json& doc, const std::string& label, const std::string& dir) {
  return ReadRecipe(doc, label, dir, nullptr);
}

Recipe LoadRecipe(const std::string& path, const std::vector<std::string>& sets) {
  Json doc = LoadJsonFile(path);
  WriteDefaultsOfSets<RecipeDoc>(&doc, sets);
  ApplyOverrides(doc, sets, path);
  const std::string dir = fs::path(path).parent_path().string();
  const SetOrigins origins = OriginsOf(sets);
  Recipe rc = ReadRecipe(doc, path, dir.empty() ? "." : dir, &origins);
  rc.path = path;
  rc.overrides = sets;
  auto require_file = [&](const char* ptr, const std::string& file) {
    std::error_code ec;
    if (fs::is_regular_file(file, ec)) return;
    throw ConfigError(path + ": " + ptr + ": " +
                      (fs::exists(file, ec)
                           ? "\"" + file + "\" is not a regular file (a directory, FIFO or device)"
                           : "no such file \"" + file + "\" (paths are relative to the recipe)"));
  };
  require_file("/model", rc.model_path);
  require_file("/measurements", rc.measurements_path);
  return rc;
}

Json schema::RecipeBody() { return SchemaWriter::Of<RecipeDoc>(); }

std::vector<KeyRow> schema::RecipeKeys() { return KeyTableWriter::RowsOf<RecipeDoc>(); }

}  // namespace idisim::io
