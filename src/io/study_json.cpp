// Study files (io/study_json.h, docs/studies.md).
// SPDX-License-Identifier: MIT
#include "io/study_json.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <variant>

#include "core/errors.h"
#include "io/document.h"
#include "io/multi_model_json.h"
#include "io/schema.h"
#include "io/text.h"
#include "study/designs.h"

namespace idisim::io {

namespace fs = std::filesystem;

namespace {

std::string Got(const Json& v) {
  std::string s = v.dump();
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}

// The documents of a study file (io/document.h): keys, kinds, ranges and defaults. The values
// that depend on the base run ("base", scale and offset of a base value) and the rules across
// keys are the loader's, after reading.

/// A set of model or scenario values {"/pointer": value}: checked by SetItems.
using SetDoc = std::optional<Json>;

struct ValueRangeDoc {
  double from = 0, to = 0;
  int count = 0;
  bool log = false;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("from").Doc("first value"), &from);
    a->Visit(Key("to").Doc("last value"), &to);
    a->Visit(Key("count").Range(1, 1000000).Doc("number of values"), &count);
    a->Visit(Key("log").Default(0).Doc("spaced evenly in log (from, to > 0)"), &log);
  }
};

/// A parameter of a sweep or grid factor: a pointer and one of values, range, scale, offset.
struct ParameterDoc {
  std::string pointer;
  std::optional<std::vector<Json>> values;
  std::optional<ValueRangeDoc> range;
  std::optional<std::vector<double>> scale, offset;
  std::optional<std::vector<std::string>> labels;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("pointer").Doc("a key of the base scenario or of its model"), &pointer);
    a->Visit(Key("values").Doc("the values: numbers, strings, true/false or \"base\""), &values);
    a->Visit(Key("range").Doc("evenly spaced values {from, to, count, log}"), &range);
    a->Visit(Key("scale").Doc("factors on the base value"), &scale);
    a->Visit(Key("offset").Doc("offsets to the base value"), &offset);
    a->Visit(Key("labels").Doc("one run name per value"), &labels);
  }
};

/// A factor: one parameter, or several moved together.
using FactorDoc = std::variant<ParameterDoc, std::vector<ParameterDoc>>;

struct SampledRangeDoc {
  std::string pointer;
  double from = 0, to = 0;
  bool log = false;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("pointer").Doc("a key of the base scenario or of its model"), &pointer);
    a->Visit(Key("from").Doc("lower end"), &from);
    a->Visit(Key("to").Doc("upper end"), &to);
    a->Visit(Key("log").Default(0).Doc("sampled uniformly in log (from > 0)"), &log);
  }
};

struct SampledDoc {
  long long samples = 0;
  std::optional<long long> seed;
  std::vector<SampledRangeDoc> ranges;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("samples").Range(0, 100000000).Doc("number of runs"), &samples);
    a->Visit(Key("seed").Range(0, 9007199254740991.0).Doc("Latin hypercube: its seed (1)"), &seed);
    a->Visit(Key("ranges").NonEmpty().Doc("the parameters and their ranges"), &ranges);
  }
};

struct EnsembleDoc {
  std::optional<std::string> from;
  long long samples = 0;
  std::optional<long long> seed;
  bool linearised = true;
  std::optional<double> fd_step_sigma;
  std::optional<std::vector<std::string>> parameters;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("from").Doc("calibrated model file with /uncertainty (default: the base model)"),
             &from);
    a->Visit(Key("samples").Range(0, 10000000).Doc("draws (0, or at least 2)"), &samples);
    a->Visit(Key("seed").Range(0, 9007199254740991.0).Doc("seed of the draws (1)"), &seed);
    a->Visit(Key("linearised").Default(1).Doc("also the finite-difference runs and J Sigma J^T"),
             &linearised);
    a->Visit(Key("fd_step_sigma")
                 .Above(0)
                 .AtMost(3)
                 .Doc("central-difference step in standard errors (1)"),
             &fd_step_sigma);
    a->Visit(Key("parameters").NonEmpty().Doc("the fitted parameters drawn (default: all)"),
             &parameters);
  }
};

struct RunDoc {
  std::string name;
  std::optional<std::string> scenario;
  SetDoc set;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("name").Doc("the run's name (a directory name)"), &name);
    a->Visit(Key("scenario").Doc("transient studies: this run's scenario"), &scenario);
    a->Visit(Key("set").Doc("this run's values {\"/pointer\": value}"), &set);
  }
};

struct DesignDoc {
  std::string name;
  SetDoc set;
  std::optional<FactorDoc> sweep;
  std::optional<std::vector<FactorDoc>> grid;
  std::optional<SampledDoc> latin_hypercube, sobol;
  std::optional<EnsembleDoc> ensemble;
  std::optional<std::vector<RunDoc>> runs;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("name").Doc("the design's name (a directory name)"), &name);
    a->Visit(Key("set").Doc("values of every run of the design {\"/pointer\": value}"), &set);
    a->Visit(Key("sweep").Doc("one factor"), &sweep);
    a->Visit(Key("grid").NonEmpty().Doc("factors crossed (the last varies fastest)"), &grid);
    a->Visit(Key("latin_hypercube").Doc("a Latin-hypercube sample of ranges"), &latin_hypercube);
    a->Visit(Key("sobol").Doc("a Sobol sequence over ranges"), &sobol);
    a->Visit(Key("ensemble").Doc("draws from a calibration's covariance"), &ensemble);
    a->Visit(Key("runs").NonEmpty().Doc("runs listed by name"), &runs);
  }
};

struct BaseDoc {
  std::optional<std::string> scenario, model, cylinder_model;
  SetDoc set;
  std::optional<double> speed_rpm, fuel_mg;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("scenario").Doc("transient runs: the scenario, relative to the study"), &scenario);
    a->Visit(Key("model").Doc("steady runs: the model; transient: replaces the scenario's"),
             &model);
    a->Visit(Key("cylinder_model").Doc("multi-cylinder transients: replaces /cylinder_model"),
             &cylinder_model);
    a->Visit(Key("set").Doc("values of every run {\"/pointer\": value}"), &set);
    a->Visit(Key("speed_rpm").Doc("steady runs: the speed [rpm]"), &speed_rpm);
    a->Visit(Key("fuel_mg").Doc("steady runs: the fuel per cycle [mg]"), &fuel_mg);
  }
};

struct StudyDoc {
  int format_version = 0;
  std::string name;
  std::optional<std::string> description;
  bool run_plots = false, per_degree = false;
  std::optional<NamedList<std::vector<double>>> windows;
  BaseDoc base;
  std::vector<DesignDoc> designs;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("format_version").Doc("study-file format version (1)"), &format_version);
    a->Visit(Key("name").Doc("the study's name"), &name);
    a->Visit(Key("description").Doc("what the study is for"), &description);
    a->Visit(Key("run_plots").Default(0).Doc("each run's own plots"), &run_plots);
    a->Visit(Key("per_degree").Default(0).Doc("transients: each run's per_degree.csv"),
             &per_degree);
    a->Visit(Key("windows").NonEmpty().Doc("{\"summary figure\": [lo, hi]}: within_windows in the "
                                           "table"),
             &windows);
    a->Visit(Key("base").Doc("the base run every run starts from"), &base);
    a->Visit(Key("designs").NonEmpty().Doc("the designs, run in order"), &designs);
  }
};

double Number(const Json& v, const std::string& at) {
  if (!v.is_number()) throw ConfigError(at + ": expected a number, got " + Got(v));
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw ConfigError(at + ": expected a finite number, got " + Got(v));
  return x;
}

std::string Resolve(const std::string& file, const std::string& relative_to) {
  if (file.empty() || fs::path(file).is_absolute()) return file;
  return (fs::path(relative_to).parent_path() / file).lexically_normal().string();
}

bool ValidName(const std::string& s) {
  if (s.empty() || s.size() > 100 || s[0] == '.' || s[0] == '-') return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
          c == '+'))
      return false;
  return true;
}

// A label usable as a directory name: other characters become '_'.
std::string SafeLabel(const std::string& s) {
  std::string out;
  for (char c : s)
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
            c == '+')
               ? c
               : '_';
  if (out.empty() || out[0] == '.' || out[0] == '-') out = "v" + out;
  return out.substr(0, 100);
}

std::string ValueLabel(const Json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number()) return FormatG(v.get<double>(), 12);
  return v.dump();
}

std::optional<Json> AtPointer(const Json& doc, const std::string& pointer) {
  try {
    const Json::json_pointer p(pointer);
    if (!doc.contains(p)) return std::nullopt;
    return doc.at(p);
  } catch (const Json::exception&) {
    return std::nullopt;
  }
}

void CheckPointer(const std::string& p, const std::string& at) {
  if (p.empty() || p[0] != '/')
    throw ConfigError(at + " = \"" + p + "\": not a JSON pointer (it must start with '/')");
  try {
    (void)Json::json_pointer(p);
  } catch (const Json::exception&) {
    throw ConfigError(at + " = \"" + p + "\": not a valid JSON pointer");
  }
}

// The base run, loaded, for "base" values and to find bad base input before anything runs.
struct Base {
  StudyRunKind kind = StudyRunKind::kTransient;
  std::string scenario, model, cylinder_model;
  std::vector<std::string> sets;
  std::optional<LoadedScenario> scenario_loaded;
  std::optional<LoadedModel> model_loaded;
  std::string model_file;  // the effective (cylinder) model file, for the ensemble's "from"

  std::optional<Json> Value(const std::string& pointer) const {
    return (scenario_loaded ? ResolvedValues(*scenario_loaded, {pointer})
                            : ResolvedValues(*model_loaded, {pointer}))[0];
  }
};

// One factor of a design: values of one or more pointers moved together.
struct Factor {
  std::vector<std::string> pointers;
  std::vector<std::vector<Json>> values;  // values[k][p]: level k of pointer p
  std::vector<std::string> labels;        // per level
};

struct Ctx {
  std::string file;
  const Base* base = nullptr;
  const Json* design_set = nullptr;  // the design's "set" object (or null)

  Json BaseValue(const std::string& pointer, const std::string& at) const {
    if (design_set && design_set->contains(pointer)) return design_set->at(pointer);
    const auto v = base->Value(pointer);
    if (!v)
      throw ConfigError(at + ": " + pointer +
                        " is neither a key of the base scenario nor of its model (" +
                        base->model_file + ")");
    return *v;
  }
};

// {"pointer": P, one of "values" | "range" | "scale" | "offset", "labels"?}
Factor ParseParameter(const ParameterDoc& j, const std::string& at, const Ctx& c) {
  const std::string& p = j.pointer;
  CheckPointer(p, at + "/pointer");
  const int forms = (j.values ? 1 : 0) + (j.range ? 1 : 0) + (j.scale ? 1 : 0) + (j.offset ? 1 : 0);
  if (forms != 1)
    throw ConfigError(at + ": give exactly one of \"values\", \"range\", \"scale\", \"offset\" (" +
                      std::to_string(forms) + " given)");
  Factor f;
  f.pointers = {p};
  std::vector<Json> vals;
  std::vector<std::string> labels;
  if (j.values) {
    const std::vector<Json>& a = *j.values;
    for (std::size_t k = 0; k < a.size(); ++k) {
      const std::string ak = at + "/values/" + std::to_string(k);
      if (a[k].is_string() && a[k].get<std::string>() == "base") {
        vals.push_back(c.BaseValue(p, ak));
        labels.push_back("base");
        continue;
      }
      if (!(a[k].is_number() || a[k].is_string() || a[k].is_boolean()))
        throw ConfigError(ak + ": expected a number, a string, true/false or \"base\", got " +
                          Got(a[k]));
      if (a[k].is_number()) (void)Number(a[k], ak);
      vals.push_back(a[k]);
      labels.push_back(ValueLabel(a[k]));
    }
  } else if (j.range) {
    const std::string ar = at + "/range";
    const ValueRangeDoc& r = *j.range;
    const double a = r.from, b = r.to;
    const long n = r.count;
    if (r.log && !(a > 0 && b > 0))
      throw ConfigError(ar + ": a log range needs from > 0 and to > 0 (from " + FormatG(a, 12) +
                        ", to " + FormatG(b, 12) + ")");
    if (n == 1 && a != b)
      throw ConfigError(ar + "/count = 1: a range of one value needs from = to");
    for (long k = 0; k < n; ++k) {
      const double t = n == 1 ? 0.0 : static_cast<double>(k) / static_cast<double>(n - 1);
      double v = r.log ? std::exp(std::log(a) + t * (std::log(b) - std::log(a))) : a + t * (b - a);
      if (k == n - 1) v = b;  // the end exactly
      vals.push_back(Json(v));
      labels.push_back(FormatG(v, 12));
    }
  } else {
    const bool scale = j.scale.has_value();
    const std::string key = scale ? "scale" : "offset";
    const std::vector<double>& a = scale ? *j.scale : *j.offset;
    const Json b = c.BaseValue(p, at + "/pointer");
    if (!b.is_number())
      throw ConfigError(at + "/" + key + ": the base value of " + p + " is " + Got(b) +
                        ", not a number");
    for (double x : a) {
      vals.push_back(Json(scale ? b.get<double>() * x : b.get<double>() + x));
      labels.push_back(scale ? "x" + FormatG(x, 12) : (x >= 0 ? "+" : "") + FormatG(x, 12));
    }
  }
  if (vals.empty()) throw ConfigError(at + ": empty design (no values)");
  if (j.labels) {
    const std::vector<std::string>& l = *j.labels;
    if (l.size() != vals.size())
      throw ConfigError(at + "/labels: expected an array of " + std::to_string(vals.size()) +
                        " strings (one per value), got " + std::to_string(l.size()));
    for (std::size_t k = 0; k < l.size(); ++k) {
      if (!ValidName(l[k]))
        throw ConfigError(at + "/labels/" + std::to_string(k) + " = \"" + l[k] +
                          "\": expected a name of letters, digits, '_', '-', '.', '+' (not "
                          "starting with '.' or '-')");
      labels[k] = l[k];
    }
  } else {
    for (auto& s : labels) s = SafeLabel(s);
  }
  for (auto& v : vals) f.values.push_back({v});
  f.labels = labels;
  return f;
}

// A factor: one parameter object, or an array of them moved together (same number of values).
Factor ParseFactor(const FactorDoc& j, const std::string& at, const Ctx& c) {
  if (const auto* one = std::get_if<ParameterDoc>(&j)) return ParseParameter(*one, at, c);
  const std::vector<ParameterDoc>& list = std::get<std::vector<ParameterDoc>>(j);
  if (list.empty())
    throw ConfigError(at +
                      ": expected a parameter object {\"pointer\": ..., \"values\": [...]} or "
                      "a non-empty array of them (moved together), got []");
  Factor f;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string ai = at + "/" + std::to_string(i);
    Factor g = ParseParameter(list[i], ai, c);
    if (i == 0) {
      f = g;
      continue;
    }
    if (g.values.size() != f.values.size())
      throw ConfigError(ai + ": " + std::to_string(g.values.size()) +
                        " values, but the parameters moved together with it have " +
                        std::to_string(f.values.size()));
    if (std::find(f.pointers.begin(), f.pointers.end(), g.pointers[0]) != f.pointers.end())
      throw ConfigError(ai + "/pointer: " + g.pointers[0] + " is given twice in this design");
    f.pointers.push_back(g.pointers[0]);
    for (std::size_t k = 0; k < g.values.size(); ++k) {
      f.values[k].push_back(g.values[k][0]);
      if (list[i].labels && !list[0].labels) f.labels[k] = g.labels[k];
    }
  }
  return f;
}

struct Range {
  std::string pointer;
  double from = 0, to = 0;
  bool log = false;
  double At(double u) const {
    return log ? std::exp(std::log(from) + u * (std::log(to) - std::log(from)))
               : from + u * (to - from);
  }
};

std::vector<Range> ParseRanges(const std::vector<SampledRangeDoc>& j, const std::string& at) {
  std::vector<Range> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string ai = at + "/" + std::to_string(i);
    Range r;
    r.pointer = j[i].pointer;
    CheckPointer(r.pointer, ai + "/pointer");
    r.from = j[i].from;
    r.to = j[i].to;
    r.log = j[i].log;
    if (!(r.from < r.to))
      throw ConfigError(ai + ": violated constraint from < to (from " + FormatG(r.from, 12) +
                        ", to " + FormatG(r.to, 12) + ")");
    if (r.log && !(r.from > 0))
      throw ConfigError(ai + ": a log range needs from > 0 (from " + FormatG(r.from, 12) + ")");
    for (const auto& o : out)
      if (o.pointer == r.pointer)
        throw ConfigError(ai + "/pointer: " + r.pointer + " is given twice in this design");
    out.push_back(r);
  }
  return out;
}

std::vector<std::string> SetItems(const Json* set, const std::string& at) {
  if (!set) return {};
  const std::vector<std::string> items = OverrideItems(*set, at);
  for (auto it = set->begin(); it != set->end(); ++it) CheckPointer(it.key(), at + "/" + it.key());
  return items;
}

std::string Padded(int k, int n) {
  std::string s = std::to_string(k);
  const std::size_t w = std::to_string(n).size();
  return std::string(w > s.size() ? w - s.size() : 0, '0') + s;
}

// Fitted parameters and their covariance from a calibrated model's /uncertainty.
void ReadEnsembleSource(EnsembleSpec* e, const std::string& at, const Json& only) {
  const Json doc = LoadJsonFile(e->from);
  const std::string f = e->from + ": /uncertainty";
  if (!doc.contains("uncertainty") || !doc.at("uncertainty").is_object())
    throw ConfigError(at + "/from: " + e->from +
                      " has no /uncertainty (write it with idisim calibrate: calibrated.json)");
  const Json& u = doc.at("uncertainty");
  if (!u.contains("available") || u.at("available") != true)
    throw ConfigError(at + "/from: " + f +
                      "/available is not true: the calibration has no "
                      "covariance (" +
                      (u.contains("message") ? u.at("message").dump() : std::string("no message")) +
                      ")");
  if (!u.contains("parameters") || !u.at("parameters").is_array())
    throw ConfigError(at + "/from: " + f + "/parameters: missing or not an array");
  // The covariance (full), or the correlation with the standard errors (files before it).
  std::vector<std::string> names;
  std::vector<std::vector<double>> matrix;
  const bool full = u.contains("covariance");
  const Json& m = full ? u.at("covariance") : u.contains("correlation") ? u.at("correlation") : u;
  const std::string mk = f + (full ? "/covariance" : "/correlation");
  if (!full && !u.contains("correlation"))
    throw ConfigError(at + "/from: " + f + ": neither /covariance nor /correlation");
  if (!m.contains("names") || !m.at("names").is_array() || !m.contains("matrix") ||
      !m.at("matrix").is_array())
    throw ConfigError(at + "/from: " + mk + ": expected {\"names\": [...], \"matrix\": [[...]]}");
  for (const auto& n : m.at("names")) {
    if (!n.is_string()) throw ConfigError(at + "/from: " + mk + "/names: expected strings");
    names.push_back(n.get<std::string>());
  }
  const Json& mm = m.at("matrix");
  if (mm.size() != names.size())
    throw ConfigError(at + "/from: " + mk + "/matrix: " + std::to_string(mm.size()) + " rows for " +
                      std::to_string(names.size()) + " names");
  for (std::size_t i = 0; i < mm.size(); ++i) {
    if (!mm[i].is_array() || mm[i].size() != names.size())
      throw ConfigError(at + "/from: " + mk + "/matrix/" + std::to_string(i) + ": expected " +
                        std::to_string(names.size()) + " numbers");
    std::vector<double> row;
    for (std::size_t k = 0; k < mm[i].size(); ++k)
      row.push_back(
          Number(mm[i][k], mk + "/matrix/" + std::to_string(i) + "/" + std::to_string(k)));
    matrix.push_back(row);
  }
  e->covariance_source = full ? "/uncertainty/covariance"
                              : "/uncertainty/correlation with /uncertainty/parameters/*/std_error "
                                "(rounded correlations)";
  std::set<std::string> wanted;
  if (!only.is_null()) {
    if (!only.is_array() || only.empty())
      throw ConfigError(at + "/parameters: expected a non-empty array of parameter names, got " +
                        Got(only));
    for (const auto& n : only) {
      if (!n.is_string())
        throw ConfigError(at + "/parameters: expected parameter names, got " + Got(n));
      wanted.insert(n.get<std::string>());
    }
  }
  std::vector<int> idx;  // index into names
  std::set<std::string> seen;
  const Json& ps = u.at("parameters");
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const Json& p = ps[i];
    const std::string pi = f + "/parameters/" + std::to_string(i);
    if (!p.is_object() || !p.contains("name") || !p.at("name").is_string())
      throw ConfigError(at + "/from: " + pi + ": expected an object with a \"name\"");
    const std::string name = p.at("name").get<std::string>();
    if (!wanted.empty() && !wanted.count(name)) continue;
    seen.insert(name);
    EnsembleParameter ep;
    ep.name = name;
    if (p.contains("pointer") && p.at("pointer").is_string()) {
      ep.pointers = {p.at("pointer").get<std::string>()};
    } else if (p.contains("pointers") && p.at("pointers").is_array()) {
      for (const auto& q : p.at("pointers"))
        if (q.is_string()) ep.pointers.push_back(q.get<std::string>());
    }
    if (ep.pointers.empty()) {
      e->notes.push_back(name + ": no model pointer, not drawn");
      continue;
    }
    if (p.contains("point") && p.at("point").is_string() &&
        !p.at("point").get<std::string>().empty()) {
      e->notes.push_back(name + ": fitted per operating point, not drawn");
      continue;
    }
    const auto at_name = std::find(names.begin(), names.end(), name);
    if (at_name == names.end() || !p.contains("std_error") || !p.at("std_error").is_number()) {
      e->notes.push_back(name + ": not free in the final stage (no covariance), not drawn");
      continue;
    }
    ep.value = Number(p.at("value"), pi + "/value");
    ep.sigma = Number(p.at("std_error"), pi + "/std_error");
    idx.push_back(static_cast<int>(at_name - names.begin()));
    e->parameters.push_back(ep);
  }
  for (const auto& w : wanted)
    if (!seen.count(w))
      throw ConfigError(at + "/parameters: \"" + w + "\" is not a fitted parameter of " + e->from);
  if (e->parameters.empty())
    throw ConfigError(at + "/from: " + f + ": no fitted parameter with a covariance to draw");
  const std::size_t d = idx.size();
  e->covariance.assign(d, std::vector<double>(d));
  for (std::size_t i = 0; i < d; ++i)
    for (std::size_t k = 0; k < d; ++k) {
      const double c = matrix[idx[i]][idx[k]];
      e->covariance[i][k] = full ? c : c * e->parameters[i].sigma * e->parameters[k].sigma;
    }
  if (full)  // the standard errors are the covariance's diagonal
    for (std::size_t i = 0; i < d; ++i) {
      const double s = std::sqrt(std::max(0.0, e->covariance[i][i]));
      if (std::fabs(s - e->parameters[i].sigma) > 1e-6 * std::max(s, 1e-300))
        throw ConfigError(at + "/from: " + f + ": the covariance's diagonal of " +
                          e->parameters[i].name + " (sigma " + FormatG(s, 8) +
                          ") disagrees with its std_error " + FormatG(e->parameters[i].sigma, 8));
    }
}

}  // namespace

std::vector<std::optional<Json>> ResolvedValues(const LoadedScenario& s,
                                                const std::vector<std::string>& pointers) {
  const Json multi = s.multi_cylinder ? MultiCylinderObjects(s.multi) : Json();
  std::vector<std::optional<Json>> out = ResolvedValues(s.model, pointers);
  for (std::size_t i = 0; i < pointers.size(); ++i) {
    if (auto v = AtPointer(s.scenario_json, pointers[i])) {
      out[i] = v;
    } else if (s.multi_cylinder) {
      if (auto w = AtPointer(multi, pointers[i])) out[i] = w;
    }
  }
  return out;
}

std::vector<std::optional<Json>> ResolvedValues(const LoadedModel& m,
                                                const std::vector<std::string>& pointers) {
  const Json doc = ModelToJson(m.model, m.hardware ? &*m.hardware : nullptr);
  std::vector<std::optional<Json>> out;
  for (const auto& p : pointers) out.push_back(AtPointer(doc, p));
  return out;
}

std::string SetItem(const std::string& pointer, const Json& value) {
  return pointer + "=" + value.dump();
}

/// A run of a design before it is a StudyRun: its name, its own sets, its parameters, its label.
struct PendingRun {
  std::string name, where, label, role;
  int index = -1;
  std::vector<std::pair<std::string, Json>> parameters;
  std::vector<std::string> sets;
  std::string scenario;
};

/// What expanding a design needs: the study file, the design's pointer, the base run, the limits.
struct DesignContext {
  const std::string& path;
  const std::string& ak;  ///< "<file>: /designs/<k>/<kind>"
  const Ctx& c;
  const Base& base;
  const StudyLoadOptions& options;
};

std::vector<std::pair<std::string, Json>> FromValues(const std::vector<std::string>& pointers,
                                                     const std::vector<Json>& values) {
  std::vector<std::pair<std::string, Json>> ps;
  for (std::size_t i = 0; i < pointers.size(); ++i) ps.emplace_back(pointers[i], values[i]);
  return ps;
}

/// A design's run count against the limits (--max-runs, the hard limit).
void CheckRunCount(const DesignContext& x, long n) {
  const std::string& ak = x.ak;
  if (n <= 0) throw ConfigError(ak + ": empty design (no runs)");
  if (n > kStudyHardMaxRuns)
    throw ConfigError(ak + ": " + std::to_string(n) + " runs, more than the hard limit of " +
                      std::to_string(kStudyHardMaxRuns) +
                      " runs per study, with or without --yes (docs/input_limits.md)");
  if (x.options.max_runs > 0 && n > x.options.max_runs)
    throw ConfigError(ak + ": " + std::to_string(n) + " runs, more than the limit of " +
                      std::to_string(x.options.max_runs) +
                      "; give --yes to run them (or --max-runs N)");
}

/// The runs of a sweep: one per value of its factor.
std::vector<PendingRun> ExpandSweep(const DesignDoc& d, const DesignContext& x, StudyDesign* out) {
  StudyDesign& des = *out;
  const std::string& ak = x.ak;
  const Ctx& c = x.c;
  std::vector<PendingRun> pend;
  const Factor fa = ParseFactor(*d.sweep, ak, c);
  CheckRunCount(x, static_cast<long>(fa.values.size()));
  des.pointers = fa.pointers;
  for (std::size_t k = 0; k < fa.values.size(); ++k)
    pend.push_back({fa.labels[k],
                    ak + " (value " + std::to_string(k) + ")",
                    fa.labels[k],
                    "",
                    -1,
                    FromValues(fa.pointers, fa.values[k]),
                    {},
                    ""});
  return pend;
}

/// The runs of a grid: every combination of its factors, the last varying fastest.
std::vector<PendingRun> ExpandGrid(const DesignDoc& d, const DesignContext& x, StudyDesign* out) {
  StudyDesign& des = *out;
  const std::string& ak = x.ak;
  const Ctx& c = x.c;
  std::vector<PendingRun> pend;
  const std::vector<FactorDoc>& spec = *d.grid;
  std::vector<Factor> fs;
  long n = 1;
  for (std::size_t i = 0; i < spec.size(); ++i) {
    fs.push_back(ParseFactor(spec[i], ak + "/" + std::to_string(i), c));
    for (const auto& p : fs.back().pointers) {
      if (std::find(des.pointers.begin(), des.pointers.end(), p) != des.pointers.end())
        throw ConfigError(ak + "/" + std::to_string(i) + ": " + p +
                          " is already a factor of this grid");
      des.pointers.push_back(p);
    }
    n *= static_cast<long>(fs.back().values.size());
    if (n > kStudyHardMaxRuns) CheckRunCount(x, n);  // before the product overflows
  }
  CheckRunCount(x, n);
  for (long r = 0; r < n; ++r) {
    long rem = r;
    PendingRun p;
    std::vector<std::size_t> level(fs.size());
    for (std::size_t i = fs.size(); i-- > 0;) {  // the last factor varies fastest
      level[i] = static_cast<std::size_t>(rem % static_cast<long>(fs[i].values.size()));
      rem /= static_cast<long>(fs[i].values.size());
    }
    for (std::size_t i = 0; i < fs.size(); ++i) {
      p.name += (i ? "_" : "") + fs[i].labels[level[i]];
      for (std::size_t q = 0; q < fs[i].pointers.size(); ++q)
        p.parameters.emplace_back(fs[i].pointers[q], fs[i].values[level[i]][q]);
    }
    p.label = p.name;
    p.where = ak + " (point " + std::to_string(r) + ")";
    pend.push_back(p);
  }
  return pend;
}

/// The runs of a Latin-hypercube or Sobol design over its ranges.
std::vector<PendingRun> ExpandSampled(const DesignDoc& d, const DesignContext& x,
                                      StudyDesign* out) {
  StudyDesign& des = *out;
  const std::string& ak = x.ak;
  std::vector<PendingRun> pend;
  const bool lhs = des.kind == "latin_hypercube";
  const SampledDoc& spec = lhs ? *d.latin_hypercube : *d.sobol;
  if (!lhs && spec.seed) throw ConfigError(ak + "/seed: only for latin_hypercube");
  const long n = static_cast<long>(spec.samples);
  const std::vector<Range> rs = ParseRanges(spec.ranges, ak + "/ranges");
  CheckRunCount(x, n);
  if (!lhs && static_cast<int>(rs.size()) > study::kSobolMaxDimension)
    throw ConfigError(ak + "/ranges: " + std::to_string(rs.size()) +
                      " parameters; the Sobol design supports up to " +
                      std::to_string(study::kSobolMaxDimension) + " (use latin_hypercube)");
  if (lhs) des.seed = static_cast<std::uint64_t>(spec.seed.value_or(1));
  const auto u =
      lhs ? study::LatinHypercube(static_cast<int>(n), static_cast<int>(rs.size()), *des.seed)
          : study::Sobol(static_cast<int>(n), static_cast<int>(rs.size()));
  for (const auto& r : rs) des.pointers.push_back(r.pointer);
  for (long i = 0; i < n; ++i) {
    PendingRun p;
    p.name = "s" + Padded(static_cast<int>(i + 1), static_cast<int>(n));
    p.label = p.name;
    p.index = static_cast<int>(i);
    p.role = "sample";
    p.where = ak + " (sample " + std::to_string(i + 1) + ")";
    for (std::size_t k = 0; k < rs.size(); ++k)
      p.parameters.emplace_back(rs[k].pointer, Json(rs[k].At(u[i][k])));
    pend.push_back(p);
  }
  return pend;
}

/// The runs of an ensemble: the nominal run, the draws, the finite differences.
std::vector<PendingRun> ExpandEnsemble(const DesignDoc& d, const DesignContext& x,
                                       StudyDesign* out) {
  StudyDesign& des = *out;
  const std::string& ak = x.ak;
  const Base& base = x.base;
  const std::string& path = x.path;
  std::vector<PendingRun> pend;
  const EnsembleDoc& spec = *d.ensemble;
  EnsembleSpec& e = des.ensemble;
  e.from = spec.from ? Resolve(*spec.from, path) : base.model_file;
  if (e.from.empty())
    throw ConfigError(ak + "/from: the base model is inline; name the calibrated model file");
  e.samples = static_cast<int>(spec.samples);
  e.seed = static_cast<std::uint64_t>(spec.seed.value_or(1));
  des.seed = e.seed;
  e.linearised = spec.linearised;
  if (spec.fd_step_sigma) e.fd_step_sigma = *spec.fd_step_sigma;
  if (e.samples < 2 && e.samples != 0)
    throw ConfigError(ak + "/samples = " + std::to_string(e.samples) +
                      ": violated constraint samples >= 2 (a spread needs two draws)");
  if (e.samples == 0 && !e.linearised) throw ConfigError(ak + ": empty design (no runs)");
  ReadEnsembleSource(&e, ak, spec.parameters ? Json(*spec.parameters) : Json());
  const std::size_t np = e.parameters.size();
  CheckRunCount(x, 1 + e.samples + (e.linearised ? 2 * static_cast<long>(np) : 0));
  try {
    std::vector<double> mean;
    for (const auto& p : e.parameters) mean.push_back(p.value);
    const study::NormalDraws nd =
        study::DrawMultivariateNormal(mean, e.covariance, e.samples, e.seed);
    e.draws = nd.samples;
    e.factorization = nd.factorization;
  } catch (const std::invalid_argument& err) {
    throw ConfigError(ak + "/from: " + e.from + ": " + err.what());
  }
  for (const auto& p : e.parameters)
    for (const auto& q : p.pointers) des.pointers.push_back(q);
  auto params = [&](const std::vector<double>& v) {
    std::vector<std::pair<std::string, Json>> ps;
    for (std::size_t i = 0; i < np; ++i)
      for (const auto& q : e.parameters[i].pointers) ps.emplace_back(q, Json(v[i]));
    return ps;
  };
  std::vector<double> nominal;
  for (const auto& p : e.parameters) nominal.push_back(p.value);
  pend.push_back(
      {"nominal", ak + " (nominal run)", "nominal", "nominal", -1, params(nominal), {}, ""});
  for (int i = 0; i < e.samples; ++i)
    pend.push_back({"s" + Padded(i + 1, e.samples),
                    ak + " (sample " + std::to_string(i + 1) + ")",
                    "s" + Padded(i + 1, e.samples),
                    "sample",
                    i,
                    params(e.draws[i]),
                    {},
                    ""});
  if (e.linearised)
    for (std::size_t i = 0; i < np; ++i)
      for (int sgn : {+1, -1}) {
        std::vector<double> v = nominal;
        v[i] += sgn * e.fd_step_sigma * e.parameters[i].sigma;
        const std::string nm =
            "fd_" + SafeLabel(e.parameters[i].name) + (sgn > 0 ? "_plus" : "_minus");
        pend.push_back({nm,
                        ak + " (finite difference of " + e.parameters[i].name + ")",
                        nm,
                        sgn > 0 ? "fd_plus" : "fd_minus",
                        static_cast<int>(i),
                        params(v),
                        {},
                        ""});
      }
  return pend;
}

/// The runs listed by name.
std::vector<PendingRun> ExpandRuns(const DesignDoc& d, const DesignContext& x, StudyDesign* out) {
  StudyDesign& des = *out;
  const std::string& ak = x.ak;
  const Base& base = x.base;
  const std::string& path = x.path;
  std::vector<PendingRun> pend;
  const std::vector<RunDoc>& spec = *d.runs;
  CheckRunCount(x, static_cast<long>(spec.size()));
  for (std::size_t i = 0; i < spec.size(); ++i) {
    const std::string ai = ak + "/" + std::to_string(i);
    PendingRun p;
    p.name = spec[i].name;
    if (!ValidName(p.name))
      throw ConfigError(ai + "/name = \"" + p.name +
                        "\": expected a name of letters, digits, '_', '-', '.', '+'");
    p.label = p.name;
    p.where = ai;
    if (spec[i].scenario) {
      if (base.kind != StudyRunKind::kTransient)
        throw ConfigError(ai + "/scenario: only for transient studies");
      p.scenario = Resolve(*spec[i].scenario, path);
    }
    if (spec[i].set) {
      p.sets = SetItems(&*spec[i].set, ai + "/set");
      for (auto it = spec[i].set->begin(); it != spec[i].set->end(); ++it) {
        p.parameters.emplace_back(it.key(), it.value());
        if (std::find(des.pointers.begin(), des.pointers.end(), it.key()) == des.pointers.end())
          des.pointers.push_back(it.key());
      }
    }
    pend.push_back(p);
  }
  return pend;
}

/// The base run of a study, loaded: for "base" values and to find bad base input before any run.
Base LoadBase(const BaseDoc& b, const Json& bj, const std::string& path, const std::string& ab,
              const StudyLoadOptions& options) {
  Base base;
  base.kind = b.scenario ? StudyRunKind::kTransient : StudyRunKind::kSimulate;
  if (base.kind == StudyRunKind::kTransient) {
    base.scenario = Resolve(*b.scenario, path);
    for (const char* k : {"speed_rpm", "fuel_mg"})
      if (bj.contains(k))
        throw ConfigError(ab + "/" + k +
                          ": only for a steady base (a model without a scenario); "
                          "a transient's speed and load are in its scenario");
  } else if (!b.model) {
    throw ConfigError(ab + ": give \"scenario\" (transient runs) or \"model\" (steady runs)");
  }
  if (b.model) base.model = Resolve(*b.model, path);
  if (!options.model_override.empty()) base.model = options.model_override;
  if (b.cylinder_model) base.cylinder_model = Resolve(*b.cylinder_model, path);
  if (!options.cylinder_model_override.empty())
    base.cylinder_model = options.cylinder_model_override;
  if (base.kind == StudyRunKind::kSimulate && !base.cylinder_model.empty())
    throw ConfigError(ab + "/cylinder_model: only for transients of multi-cylinder models");
  base.sets = SetItems(b.set ? &*b.set : nullptr, ab + "/set");
  if (base.kind == StudyRunKind::kSimulate) {
    for (const char* k : {"speed_rpm", "fuel_mg"})
      if (bj.contains(k)) {
        for (const auto& item : base.sets)
          if (item.substr(0, item.find('=')) == std::string("/operating_point/") + k)
            throw ConfigError(ab + "/" + k + " and " + ab + "/set both set /operating_point/" + k);
        base.sets.push_back(SetItem(std::string("/operating_point/") + k, bj.at(k)));
      }
  }
  try {
    if (base.kind == StudyRunKind::kTransient) {
      base.scenario_loaded =
          LoadScenario(base.scenario, base.model, base.sets, base.cylinder_model);
      base.model_file = base.scenario_loaded->multi_cylinder
                            ? base.scenario_loaded->cylinder_model_path
                            : base.scenario_loaded->scenario.model_path;
    } else {
      base.model_loaded = LoadModel(base.model, base.sets);
      base.model_file = base.model;
    }
  } catch (const ConfigError& e) {
    throw ConfigError(ab + ": the base run: " + e.what());
  }
  return base;
}

/// The windows of summary figures, each [lo, hi] with lo < hi.
std::vector<std::pair<std::string, std::pair<double, double>>> Windows(
    const NamedList<std::vector<double>>& windows, const std::string& root) {
  std::vector<std::pair<std::string, std::pair<double, double>>> out;
  for (const auto& [figure, lohi] : windows) {
    const std::string ai = root + "/windows/" + EscapeToken(figure);
    if (lohi.size() != 2)
      throw ConfigError(ai + ": expected [lo, hi], got " + std::to_string(lohi.size()) +
                        " numbers");
    if (!(lohi[0] < lohi[1]))
      throw ConfigError(ai + ": violated constraint lo < hi ([" + FormatG(lohi[0], 12) + ", " +
                        FormatG(lohi[1], 12) + "])");
    out.push_back({figure, {lohi[0], lohi[1]}});
  }
  return out;
}

/// The study's runs of a design: the base's sets, the design's, then the run's own values.
void AddRuns(std::vector<PendingRun>& pend, const Base& base,
             const std::vector<std::string>& design_sets, StudyDesign* des, Study* st) {
  for (auto& p : pend) {
    StudyRun r;
    r.design = des->name;
    r.name = p.name;
    r.where = p.where;
    r.scenario = p.scenario.empty() ? base.scenario : p.scenario;
    r.model = base.model;
    r.cylinder_model = base.cylinder_model;
    r.sets = base.sets;
    r.sets.insert(r.sets.end(), design_sets.begin(), design_sets.end());
    for (const auto& [ptr, v] : p.parameters) r.sets.push_back(SetItem(ptr, v));
    r.sets.insert(r.sets.end(), p.sets.begin(), p.sets.end());
    r.parameters = p.parameters;
    r.label = p.label;
    r.role = p.role;
    r.index = p.index;
    des->runs.push_back(st->runs.size());
    st->runs.push_back(std::move(r));
  }
}

Study LoadStudy(const std::string& path, const StudyLoadOptions& options) {
  Study st;
  st.path = path;
  const Json doc = LoadJsonFile(path);
  RefuseOtherFileKind(doc, path, "study");
  st.document = doc;
  const std::string& f = path;
  const std::string root = f + ": ";
  if (!doc.is_object()) throw ConfigError(root + "expected an object, got " + Got(doc));
  StudyDoc sd;
  {
    DocumentProblems pr(path);
    ReadDocument(doc, &sd, &pr);
    pr.ThrowIfAny();
  }
  if (sd.format_version != kStudyFormatVersion)
    throw ConfigError(root + "/format_version = " + std::to_string(sd.format_version) +
                      ": this idisim reads study files of format " +
                      std::to_string(kStudyFormatVersion));
  st.name = sd.name;
  st.description = sd.description.value_or("");
  st.run_plots = sd.run_plots;
  st.per_degree = sd.per_degree;
  if (sd.windows) st.windows = Windows(*sd.windows, root);

  // The base run.
  const std::string ab = root + "/base";
  const BaseDoc& b = sd.base;
  const Base base = LoadBase(b, doc.at("base"), path, ab, options);
  st.kind = base.kind;
  auto add_column = [&](const std::string& p) {
    if (std::find(st.parameter_pointers.begin(), st.parameter_pointers.end(), p) ==
        st.parameter_pointers.end())
      st.parameter_pointers.push_back(p);
  };
  if (b.set)
    for (auto it = b.set->begin(); it != b.set->end(); ++it) add_column(it.key());

  // The designs.
  std::set<std::string> design_names;
  long total = 0;
  std::vector<std::pair<std::string, long>> counts;
  for (std::size_t di = 0; di < sd.designs.size(); ++di) {
    const std::string ad = root + "/designs/" + std::to_string(di);
    const DesignDoc& d = sd.designs[di];
    StudyDesign des;
    des.pointer = "/designs/" + std::to_string(di);
    des.name = d.name;
    if (!ValidName(des.name))
      throw ConfigError(ad + "/name = \"" + des.name +
                        "\": expected a name of letters, digits, '_', '-', '.', '+' (a directory "
                        "name, not starting with '.' or '-')");
    if (!design_names.insert(des.name).second)
      throw ConfigError(ad + "/name = \"" + des.name + "\": another design has this name");
    int kinds = 0;
    const std::pair<const char*, bool> given[] = {
        {"sweep", d.sweep.has_value()},
        {"grid", d.grid.has_value()},
        {"latin_hypercube", d.latin_hypercube.has_value()},
        {"sobol", d.sobol.has_value()},
        {"ensemble", d.ensemble.has_value()},
        {"runs", d.runs.has_value()}};
    for (const auto& [k, present] : given)
      if (present) {
        des.kind = k;
        ++kinds;
      }
    if (kinds != 1)
      throw ConfigError(ad +
                        ": give exactly one of sweep, grid, latin_hypercube, sobol, ensemble, "
                        "runs (" +
                        std::to_string(kinds) + " given)");
    const Json* dset = d.set ? &*d.set : nullptr;
    const std::vector<std::string> design_sets = SetItems(dset, ad + "/set");
    Ctx c{f, &base, dset};
    const std::string ak = ad + "/" + des.kind;

    const DesignContext x{path, ak, c, base, options};
    std::vector<PendingRun> pend;
    if (d.sweep) pend = ExpandSweep(d, x, &des);
    if (d.grid) pend = ExpandGrid(d, x, &des);
    if (d.latin_hypercube || d.sobol) pend = ExpandSampled(d, x, &des);
    if (d.ensemble) pend = ExpandEnsemble(d, x, &des);
    if (d.runs) pend = ExpandRuns(d, x, &des);
    // Names unique within the design.
    std::set<std::string> names;
    for (const auto& p : pend)
      if (!names.insert(p.name).second)
        throw ConfigError(ak + ": two runs are named \"" + p.name +
                          "\" (give \"labels\" to tell the values apart)");
    total += static_cast<long>(pend.size());
    counts.emplace_back(des.name, static_cast<long>(pend.size()));
    AddRuns(pend, base, design_sets, &des, &st);
    if (dset)
      for (auto it = dset->begin(); it != dset->end(); ++it) add_column(it.key());
    for (const auto& p : des.pointers) add_column(p);
    st.designs.push_back(std::move(des));
  }
  if (total > kStudyHardMaxRuns)
    throw ConfigError(root + "/designs: " + std::to_string(total) +
                      " runs, more than the hard limit of " + std::to_string(kStudyHardMaxRuns) +
                      " runs per study, with or without --yes (docs/input_limits.md)");
  if (options.max_runs > 0 && total > options.max_runs) {
    std::string per;
    for (const auto& [n, k] : counts)
      per += (per.empty() ? "" : ", ") + n + " " + std::to_string(k);
    throw ConfigError(root + "/designs: " + std::to_string(total) + " runs (" + per +
                      "), more than the limit of " + std::to_string(options.max_runs) +
                      "; give --yes to run them (or --max-runs N)");
  }
  return st;
}

Json schema::StudyBody() {
  Json root = SchemaWriter::Of<StudyDoc>();
  root["properties"]["format_version"]["const"] = kStudyFormatVersion;
  // A design holds one kind; a window is [lo, hi].
  Json one_kind = Json::array();
  for (const char* k : {"sweep", "grid", "latin_hypercube", "sobol", "ensemble", "runs"})
    one_kind.push_back(Json{{"required", {k}}});
  root["properties"]["designs"]["items"]["oneOf"] = one_kind;
  Json& window = root["properties"]["windows"]["additionalProperties"];
  window["minItems"] = 2;
  window["maxItems"] = 2;
  return root;
}

std::vector<KeyRow> schema::StudyKeys() { return KeyTableWriter::RowsOf<StudyDoc>(); }

}  // namespace idisim::io
