// Governor-fit recipes: strict loading (see governor_recipe_json.h).
// SPDX-License-Identifier: MIT
#include "io/governor_recipe_json.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <variant>

#include "core/errors.h"
#include "io/document.h"
#include "io/key_suggest.h"
#include "io/model_json.h"
#include "io/schema.h"
#include "io/text.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The documents of a targets recipe (io/document.h): its keys, kinds, ranges and defaults.

/// A steady operating point: speed, fuel and the model values set there.
struct PointDoc {
  double speed_rpm = 0, fuel_mg = 0;
  NamedList<double> set;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("speed_rpm").Range(100, 10000).Doc("engine speed [rpm]"), &speed_rpm);
    a->Visit(Key("fuel_mg").Range(0, 1000).Doc("fuel per cycle [mg]"), &fuel_mg);
    a->Visit(Key("set").Default(0).Doc("model values of this point, {\"/pointer\": value} in the "
                                       "model file's units"),
             &set);
  }
};

/// A value the fit frees.
struct FreeDoc {
  std::string pointer;
  std::optional<double> initial;
  double lower = 0, upper = 0;
  std::string scale;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("pointer").NonEmpty().Doc("model-file pointer, e.g. /governor/servo_B"), &pointer);
    a->Visit(Key("initial").Doc("starting value, model file's units (default: the model's)"),
             &initial);
    a->Visit(Key("lower").Doc("lower bound, inside the model file's range"), &lower);
    a->Visit(Key("upper").Doc("upper bound, above lower"), &upper);
    a->Visit(Key("scale")
                 .Choices({"linear", "log"})
                 .DefaultText("linear")
                 .Doc("how multi-start draws it between the bounds (log: lower > 0)"),
             &scale);
  }
};

/// A transient target of the object form: {value, tolerance}.
struct TransientTargetDoc {
  double value = 0, tolerance = 1;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("value").Doc("target value"), &value);
    a->Visit(Key("tolerance").Above(0).Doc("residual scale (half-width of the window)"),
             &tolerance);
  }
};

/// A target of the array form: a transient quantity, or a steady one at a point.
struct TargetDoc {
  std::string quantity, source;
  std::optional<std::string> point, relative_to;
  double value = 0, tolerance = 1;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("quantity").NonEmpty().Doc("a transient target, or a steady quantity with point"),
             &quantity);
    a->Visit(Key("point").NonEmpty().Doc("operating point of /points (a steady target)"), &point);
    a->Visit(Key("relative_to")
                 .NonEmpty()
                 .Doc("steady: divided by the same quantity at this point of /points"),
             &relative_to);
    a->Visit(Key("source").DefaultText("").Doc("where value and tolerance come from"), &source);
    a->Visit(Key("value").Doc("target value"), &value);
    a->Visit(Key("tolerance").Above(0).Doc("residual scale"), &tolerance);
  }
};

struct SolverDoc {
  int max_iterations = 30;
  double relative_step = 1e-3;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("max_iterations").Range(1, 10000).Default(30).Doc("Ceres iterations per start"),
             &max_iterations);
    a->Visit(Key("relative_step")
                 .Above(0)
                 .AtMost(0.5)
                 .Default(1e-3)
                 .Doc("relative step of the central differences"),
             &relative_step);
  }
};

struct MultiStartDoc {
  calibration::TargetMultiStart m;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("starts").Range(1, 1000).Default(1).Doc("starts (start 0: the initial values)"),
             &m.starts);
    a->Visit(Key("design")
                 .Choices({"sobol", "lhs"})
                 .DefaultText("sobol")
                 .Doc("design of the other starts over the bounds"),
             &m.design);
    a->Visit(Key("seed").Range(0, 4294967295.0).Default(1).Doc("seed of the Latin hypercube"),
             &m.seed);
    a->Visit(Key("threads").Range(0, 1024).Default(0).Doc("threads (0: all cores)"), &m.threads);
  }
};

struct RecipeDoc {
  std::optional<std::string> description, scenario, model;
  std::vector<std::string> scenario_set;
  NamedList<PointDoc> points;
  std::vector<FreeDoc> free;
  std::variant<NamedList<TransientTargetDoc>, std::vector<TargetDoc>> targets;
  SolverDoc solver;
  MultiStartDoc multistart;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("description").Doc("what the recipe fits and why"), &description);
    a->Visit(Key("scenario").Doc("transient scenario file, relative to the recipe"), &scenario);
    a->Visit(Key("scenario_set").Default(0).Doc("\"/pointer=value\" items for the scenario"),
             &scenario_set);
    a->Visit(Key("model").Doc(
                 "engine model of the steady points, relative to the recipe (without /scenario)"),
             &model);
    a->Visit(Key("points").NonEmpty().Default(0).Doc("steady operating points by name"), &points);
    a->Visit(Key("free").NonEmpty().Doc("the values the fit frees"), &free);
    a->Visit(Key("targets").NonEmpty().Doc(
                 "transient targets by name, or an array of transient and steady targets"),
             &targets);
    a->Visit(Key("solver").Default(0), &solver);
    a->Visit(Key("multistart").Default(0), &multistart);
  }
};

/// Why a model value that exists cannot be a free value of a target fit, or nullptr if it can.
/// The fit sets each value on a copy of the model and runs it, so any engine constant or piece
/// of transient hardware qualifies (geometry too: calibrate frees the compression ratio); what
/// the runs set themselves or what only steers the numerics does not.
const char* NotAFitParameter(const std::string& pointer) {
  if (pointer.rfind("/operating_point/", 0) == 0)
    return "every steady point sets its own speed_rpm and fuel_mg, and the transient starts from "
           "its scenario, so the fit could not change it";
  if (pointer.rfind("/numerics/", 0) == 0)
    return "/numerics holds the integrator's settings, not engine constants (a fit would tune "
           "the discretisation to the targets)";
  return nullptr;
}

/// The steady points, with the rules on their model values.
void CheckPoints(const RecipeDoc& d, calibration::GovernorRecipe* rec, DocumentProblems* pr) {
  for (const auto& [name, pt] : d.points) {
    const std::string where = "/points/" + EscapeToken(name);
    calibration::SteadyPoint sp;
    sp.name = name;
    sp.speed_rpm = pt.speed_rpm;
    sp.fuel_mg = pt.fuel_mg;
    for (const auto& [pointer, x] : pt.set) {
      const std::string at = where + "/set/" + EscapeToken(pointer);
      const auto field = FindField(pointer);
      if (!field) {
        pr->Add(at, at + ": no such model value \"" + pointer + "\"");
      } else if (pointer.rfind("/operating_point/", 0) == 0) {
        pr->Add(at, at + ": the point's own speed_rpm and fuel_mg set the operating point (this "
                         "value would be overwritten)");
      } else if (!InRange(x, *field)) {
        pr->Add(at, at + " = " + FormatG(x, 12) + ": violated constraint within the model range " +
                        RangeText(*field));
      }
      sp.values.emplace_back(pointer, x);
    }
    rec->points.push_back(sp);
  }
}

/// The free values, each a model value that a fit may vary, once, with bounds in its range.
void CheckFree(const RecipeDoc& d, calibration::GovernorRecipe* rec, DocumentProblems* pr) {
  for (std::size_t i = 0; i < d.free.size(); ++i) {
    const FreeDoc& f = d.free[i];
    const std::string where = "/free/" + std::to_string(i);
    calibration::GovernorFree g;
    g.pointer = f.pointer;
    g.lower = f.lower;
    g.upper = f.upper;
    g.initial = f.initial.value_or(kNaN);
    g.log_scale = f.scale == "log";
    const std::string ptr = where + "/pointer = \"" + g.pointer + "\"";
    const auto field = FindField(g.pointer);
    bool once = true;
    for (const auto& other : rec->free) once = once && other.pointer != g.pointer;
    if (!field) {
      pr->Add(where + "/pointer", ptr + ": no such model value");
    } else if (const char* why = NotAFitParameter(g.pointer)) {
      pr->Add(where + "/pointer", ptr + ": not a fit parameter: " + why);
    } else if (!once) {
      pr->Add(where + "/pointer", ptr + ": violated constraint each value free once");
    } else if (!(g.lower < g.upper)) {
      pr->Add(where, where + ": violated constraint lower < upper");
    } else if (!InRange(g.lower, *field) || !InRange(g.upper, *field)) {
      // Every point the fit can reach (and the model it writes) must be a valid model.
      pr->Add(where + (InRange(g.lower, *field) ? "/upper" : "/lower"),
              where + ": bounds [" + FormatG(g.lower, 12) + ", " + FormatG(g.upper, 12) +
                  "]: violated constraint within the model range of " + g.pointer + " " +
                  RangeText(*field));
    } else if (g.log_scale && !(g.lower > 0)) {
      pr->Add(where + "/scale", where + "/scale = \"log\": violated constraint lower > 0");
    }
    rec->free.push_back(g);
  }
}

const std::vector<std::string> kTransientTargets = {"speed_droop_pct",   "min_speed_time_s",
                                                    "recovery_period_s", "settling_time_s",
                                                    "equilibrium_cycle", "final_fuel_mg"};

std::string TargetNames() {
  std::string names;
  for (const auto& n : kTransientTargets) names += (names.empty() ? "" : ", ") + n;
  return names;
}

/// The array form of /targets: transient targets need the scenario, steady ones a known point.
void CheckTargetList(const std::vector<TargetDoc>& list, calibration::GovernorRecipe* rec,
                     DocumentProblems* pr) {
  const auto& steady_names = calibration::SteadyQuantityNames();
  auto known_point = [&](const std::string& name) {
    for (const auto& p : rec->points)
      if (p.name == name) return true;
    return false;
  };
  auto listed = [](const std::vector<std::string>& names, const std::string& n) {
    return std::find(names.begin(), names.end(), n) != names.end();
  };
  for (std::size_t i = 0; i < list.size(); ++i) {
    const TargetDoc& t = list[i];
    const std::string where = "/targets/" + std::to_string(i);
    calibration::GovernorTarget g;
    g.name = t.quantity;
    g.point = t.point.value_or("");
    g.relative_to = t.relative_to.value_or("");
    g.source = t.source;
    g.value = t.value;
    g.tolerance = t.tolerance;
    if (g.point.empty()) {
      if (!listed(kTransientTargets, g.name)) {
        pr->Add(where + "/quantity", where + "/quantity = \"" + g.name +
                                         "\": unknown transient target (" + TargetNames() +
                                         "); a steady quantity needs a point");
      } else if (!g.relative_to.empty()) {
        pr->Add(where + "/relative_to", where + "/relative_to: only for a steady target");
      } else if (rec->scenario.empty()) {
        pr->Add(where, where + ": a transient target needs /scenario");
      }
    } else if (!listed(steady_names, g.name)) {
      std::string names;
      for (const auto& n : steady_names) names += (names.empty() ? "" : ", ") + n;
      pr->Add(where + "/quantity",
              where + "/quantity = \"" + g.name + "\": unknown steady quantity (" + names + ")");
    } else if (!known_point(g.point)) {
      pr->Add(where + "/point", where + "/point = \"" + g.point + "\": no such point in /points");
    } else if (!g.relative_to.empty() && !known_point(g.relative_to)) {
      pr->Add(where + "/relative_to",
              where + "/relative_to = \"" + g.relative_to + "\": no such point in /points");
    }
    for (const auto& other : rec->targets)
      if (other.Label() == g.Label())
        pr->Add(where, where + ": target " + g.Label() + " is given twice (each target once)");
    rec->targets.push_back(g);
  }
}

}  // namespace

calibration::GovernorRecipe LoadGovernorRecipe(const std::string& path,
                                               const std::vector<std::string>& sets) {
  calibration::GovernorRecipe rec;
  rec.path = path;
  Json j = LoadJsonFile(path);
  if (!j.is_object())
    throw ConfigError(path + ": the top level is " + std::string(j.type_name()) +
                      ": expected an object {model or scenario, free, targets, ...}");
  RefuseOtherFileKind(j, path, "targets recipe");
  WriteDefaultsOfSets<RecipeDoc>(&j, sets);
  ApplyOverrides(j, sets, path);
  rec.document = j.dump();

  const SetOrigins origins = OriginsOf(sets);
  DocumentProblems pr(path, &origins);
  RecipeDoc d;
  ReadDocument(j, &d, &pr);
  pr.ThrowIfAny();

  // The rules across keys, on the finished document.
  if (!d.scenario && !d.model)
    pr.Add("/scenario",
           "missing key /scenario or /model (the transient scenario, or the engine "
           "model of the steady points)");
  if (!d.scenario_set.empty() && !d.scenario)
    pr.Add("/scenario_set", "/scenario_set: only with /scenario (it changes the scenario)");
  auto resolve = [&](const std::string& file) {
    fs::path f = file;
    if (!f.is_absolute()) f = fs::path(path).parent_path() / f;
    return f.lexically_normal().string();
  };
  if (d.scenario) rec.scenario = resolve(*d.scenario);
  if (d.model) rec.model = resolve(*d.model);
  rec.scenario_sets = d.scenario_set;
  CheckPoints(d, &rec, &pr);
  CheckFree(d, &rec, &pr);
  if (const auto* list = std::get_if<std::vector<TargetDoc>>(&d.targets)) {
    CheckTargetList(*list, &rec, &pr);
  } else {
    for (const auto& [name, t] : std::get<NamedList<TransientTargetDoc>>(d.targets)) {
      calibration::GovernorTarget g;
      g.name = name;
      g.value = t.value;
      g.tolerance = t.tolerance;
      const std::string at = "/targets/" + EscapeToken(name);
      if (std::find(kTransientTargets.begin(), kTransientTargets.end(), name) ==
          kTransientTargets.end()) {
        const std::string hint = Suggest(name, kTransientTargets);
        pr.Add(at, "unknown key " + at + ": not a transient target (" + TargetNames() + ")" +
                       (hint.empty() ? "" : "; did you mean /targets/" + hint + "?"));
      }
      rec.targets.push_back(g);
    }
    if (rec.scenario.empty()) pr.Add("/targets", "/targets: transient targets need /scenario");
  }
  rec.max_iterations = d.solver.max_iterations;
  rec.relative_step = d.solver.relative_step;
  rec.multistart = d.multistart.m;
  pr.ThrowIfAny();
  return rec;
}

Json schema::TargetsRecipeBody() {
  Json root = SchemaWriter::Of<RecipeDoc>();
  // The object form's names (checked after reading, in file order).
  Json& by_name = root["properties"]["targets"]["anyOf"][0];
  by_name["propertyNames"]["enum"] = kTransientTargets;
  return root;
}

std::vector<KeyRow> schema::TargetsRecipeKeys() { return KeyTableWriter::RowsOf<RecipeDoc>(); }

}  // namespace idisim::io
