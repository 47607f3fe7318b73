// Model files, format 2 (see model_json.h).
// SPDX-License-Identifier: MIT
#include "io/model_json.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <system_error>
#include <tuple>
#include <utility>

#include "core/errors.h"
#include "core/units.h"
#include "io/document.h"
#include "io/files.h"
#include "io/key_suggest.h"
#include "io/schema.h"
#include "io/text.h"
#include "io/utf8.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;
using Pointer = Json::json_pointer;

constexpr const char* kProvenance = "/provenance";
constexpr const char* kUncertainty = "/uncertainty";
constexpr const char* kFormatVersion = "/format_version";
constexpr const char* kSystem = "/combustion_system";
constexpr const char* kGasLaw = "/thermo/gas_law";
constexpr const char* kSmdScaling = "/injection/smd_scaling";
constexpr const char* kMaxCycles = "/numerics/max_cycles";
constexpr const char* kPumpSpeeds = "/fuel_pump/speed_rpm";
constexpr const char* kPumpRacks = "/fuel_pump/rack_mm";
constexpr const char* kPumpFuel = "/fuel_pump/fuel_mg";
constexpr const char* kHardwareBlocks[] = {"/mechanics", "/governor", "/fuel_pump"};
/// What a transient takes from each block of kHardwareBlocks, for its "missing" message.
constexpr const char* kHardwareNeeds[] = {"the crank-train masses (/mechanics)", "a governor",
                                          "a fuel-pump map"};
constexpr int kMaxCyclesMin = 1;
constexpr int kMaxCyclesMax = 1000;

/// Keys that are not scalars of the registry.
struct ExplicitKey {
  std::string pointer;
  std::string doc;
  std::string type;
  std::string allowed;
  Json schema;  ///< the same rule as a JSON Schema (idisim schema model)
};

/// A number array of the pump map: finite numbers (rows: an array of such arrays).
Json PumpArraySchema(const std::string& doc, bool rows) {
  Json num = Json::object();
  num["type"] = "number";
  if (rows) num["minimum"] = 0;
  Json a = Json::object();
  a["type"] = "array";
  a["description"] = doc;
  if (rows) {
    Json row = Json::object();
    row["type"] = "array";
    row["items"] = num;
    a["items"] = row;
  } else {
    a["items"] = num;
  }
  a["minItems"] = 2;
  return a;
}

/// The explicit keys of a model with the given slots present and hardware (or not).
std::vector<ExplicitKey> ExplicitKeys(bool prechamber, bool hardware) {
  Json version = Json::object();
  version["const"] = kModelFormatVersion;
  version["description"] = "model-file format version";
  Json name = schema::String({}, "model name (used in output file names and reports)");
  name["minLength"] = 1;
  std::vector<ExplicitKey> k = {
      {kFormatVersion, "model-file format version", "integer", "2", version},
      {"/name", "model name (used in output file names and reports)", "string", "non-empty", name},
      {"/description", "free text: engine, source, purpose", "string", "any",
       schema::String({}, "free text: engine, source, purpose")},
      {kSystem, "\"idi\": main chamber + prechamber; \"di\": main chamber only", "string",
       "\"idi\", \"di\"",
       schema::String({"idi", "di"},
                      "\"idi\": main chamber + prechamber; \"di\": main chamber only")},
  };
  for (const engine::LawSlot& s : engine::LawSlots()) {
    if (s.prechamber && !prechamber) continue;
    std::string allowed;
    for (const auto& n : s.names) allowed += (allowed.empty() ? "\"" : ", \"") + n + "\"";
    const std::string doc = std::string(s.term) + " law of this block";
    k.push_back(
        {std::string(s.block) + "/model", doc, "string", allowed, schema::String(s.names, doc)});
  }
  k.push_back({kGasLaw, "gas-property law: NASA7 polynomials or constant γ", "string",
               "\"nasa7\", \"constant_gamma\"",
               schema::String({"nasa7", "constant_gamma"},
                              "gas-property law: NASA7 polynomials or constant γ")});
  Json boolean = Json::object();
  boolean["type"] = "boolean";
  boolean["description"] = "apply the SMD scaling K1 = K1_0 (SMD_0/SMD)² of (5)";
  k.push_back({kSmdScaling, "apply the SMD scaling K1 = K1_0 (SMD_0/SMD)² of (5)", "boolean",
               "true, false", boolean});
  k.push_back({kMaxCycles, "cycle limit of the periodic-steady-state iteration", "integer",
               "[1, 1000]",
               schema::Integer(kMaxCyclesMin, kMaxCyclesMax,
                               "cycle limit of the periodic-steady-state iteration")});
  if (hardware) {
    k.push_back({kPumpSpeeds, "fuel-pump map: speed axis [rpm]", "array of numbers",
                 "strictly increasing, >= 2 values",
                 PumpArraySchema("fuel-pump map: speed axis [rpm]", false)});
    k.push_back({kPumpRacks, "fuel-pump map: rack axis h [mm]", "array of numbers",
                 "strictly increasing, >= 2 values",
                 PumpArraySchema("fuel-pump map: rack axis h [mm]", false)});
    const std::string fuel_doc =
        "fuel-pump map: fuel per cycle [mg], one row per speed, one column per rack";
    k.push_back({kPumpFuel, fuel_doc, "array of arrays",
                 "finite, >= 0, rows x columns = speeds x racks", PumpArraySchema(fuel_doc, true)});
  }
  return k;
}

const ExplicitKey* FindExplicit(const std::vector<ExplicitKey>& keys, const std::string& pointer) {
  for (const ExplicitKey& k : keys)
    if (pointer == k.pointer) return &k;
  return nullptr;
}

std::string LastToken(const std::string& pointer) { return pointer.substr(pointer.rfind('/') + 1); }

/// "/a/b/c" → {"", "/a", "/a/b"}.
std::vector<std::string> Ancestors(const std::string& pointer) {
  std::vector<std::string> out;
  for (std::size_t pos = pointer.find('/'); pos != std::string::npos;
       pos = pointer.find('/', pos + 1)) {
    out.push_back(pointer.substr(0, pos));
  }
  return out;
}

/// Shortest %g-style text of a double.
std::string Num(double v) { return io::FormatG(v, 10); }

/// Derived quantities in messages: 6 significant digits.
std::string Num6(double v) { return io::FormatG(v, 6); }

/// The problems of one document (io/document.h).
using Problems = DocumentProblems;

/// What a document chose: the combustion system, a law per slot (−1: slot absent, or its "model"
/// is missing or unknown), and whether it carries the transient hardware.
struct Selection {
  bool di = false;
  std::vector<int> law;  ///< per engine::LawSlots()
  bool hardware = false;
  bool operator<(const Selection& o) const {
    return std::tie(di, law, hardware) < std::tie(o.di, o.law, o.hardware);
  }
};

/// The prototype model of a selection: its laws with their defaults (an unknown law: the first).
engine::EngineModel Prototype(const Selection& sel) {
  engine::EngineModel m{engine::BlankCylinder(!sel.di), {}};
  const auto& slots = engine::LawSlots();
  for (std::size_t i = 0; i < slots.size(); ++i)
    if (sel.law[i] > 0 && (!slots[i].prechamber || !sel.di)) slots[i].set(&m, sel.law[i]);
  return m;
}

/// The set of keys a document with a given selection may hold.
struct Schema {
  std::set<std::string> leaves;
  std::set<std::string> objects;  ///< every ancestor of a leaf, including "" (the root)
  std::map<std::string, std::vector<std::string>> children;  ///< object → its child keys
  std::map<std::string, FieldInfo> fields;
  std::vector<ExplicitKey> explicit_keys;

  void AddLeaf(const std::string& p) {
    leaves.insert(p);
    const std::vector<std::string> anc = Ancestors(p);
    for (std::size_t i = 0; i < anc.size(); ++i) {
      const std::string next = i + 1 < anc.size() ? anc[i + 1] : p;
      objects.insert(anc[i]);
      std::vector<std::string>& ch = children[anc[i]];
      const std::string key = LastToken(next);
      if (std::find(ch.begin(), ch.end(), key) == ch.end()) ch.push_back(key);
    }
  }
};

Schema BuildSchema(const Selection& sel) {
  Schema s;
  s.explicit_keys = ExplicitKeys(!sel.di, sel.hardware);
  for (const ExplicitKey& k : s.explicit_keys) s.AddLeaf(k.pointer);
  engine::EngineModel proto = Prototype(sel);
  LoadedModel lm;
  lm.model = proto;
  if (sel.hardware) lm.hardware = transient::Hardware{};
  const auto& slots = engine::LawSlots();
  VisitLoadedFields(lm, [&](auto&, const FieldInfo& f) {
    const std::string p = f.Pointer();
    // The fields of a slot whose law is unknown are not known either.
    for (std::size_t i = 0; i < slots.size(); ++i)
      if (sel.law[i] < 0 && p.compare(0, std::string(slots[i].block).size() + 1,
                                      std::string(slots[i].block) + "/") == 0)
        return;
    s.AddLeaf(p);
    s.fields.emplace(p, f);
  });
  s.AddLeaf(kProvenance);
  s.AddLeaf(kUncertainty);
  return s;
}

const Schema& GetSchema(const Selection& sel) {
  static std::mutex mutex;
  static std::map<Selection, Schema> cache;  // entries are never removed: references stay valid
  const std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(sel);
  if (it == cache.end()) it = cache.emplace(sel, BuildSchema(sel)).first;
  return it->second;
}

/// Keys and objects that only a model with a prechamber has.
const std::set<std::string>& IdiOnly() {
  static const std::set<std::string> out = [] {
    Selection idi, di;
    idi.law.assign(engine::LawSlots().size(), 0);
    di = idi;
    di.di = true;
    idi.hardware = di.hardware = true;
    const Schema& a = GetSchema(idi);
    const Schema& b = GetSchema(di);
    std::set<std::string> r;
    for (const auto& l : a.leaves)
      if (!b.leaves.count(l)) r.insert(l);
    for (const auto& o : a.objects)
      if (!b.objects.count(o)) r.insert(o);
    return r;
  }();
  return out;
}

/// Rejects keys the schema does not know; records objects of the wrong type in `bad`.
void CheckKeys(const Json& node, const std::string& path, const Schema& s, bool di, Problems& pr,
               std::set<std::string>& bad) {
  const std::map<std::string, std::string>* owners = nullptr;
  engine::AllFields(&owners);
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string p = path + "/" + EscapeToken(it.key());
    if (bad.count(p)) continue;
    if (p == kProvenance || p == kUncertainty) {
      if (!it->is_object()) pr.Add(p, p + ": expected an object, got " + JsonGot(*it));
      continue;
    }
    if (di && IdiOnly().count(p)) {
      pr.Add(p, p + ": not allowed for combustion_system \"di\" (IDI-only key; remove it or use "
                    "combustion_system \"idi\")");
      continue;
    }
    if (s.leaves.count(p)) continue;  // types are checked when the value is read
    if (s.objects.count(p)) {
      if (it->is_object()) {
        CheckKeys(*it, p, s, di, pr, bad);
      } else {
        pr.Add(p, p + ": expected an object, got " + JsonGot(*it));
        bad.insert(p);
      }
      continue;
    }
    const auto owner = owners->find(p);
    if (owner != owners->end()) {
      const Json* law = node.contains("model") ? &node.at("model") : nullptr;
      pr.Add(p, "unknown key " + p + ": a key of the law " + owner->second + ", and " + path +
                    " chooses " + (law ? JsonExcerpt(*law) : std::string("no law")));
      continue;
    }
    const auto ch = s.children.find(path);
    const std::string hint = ch == s.children.end() ? std::string() : Suggest(it.key(), ch->second);
    pr.Add(p,
           "unknown key " + p + (hint.empty() ? "" : " (did you mean " + path + "/" + hint + "?)"));
  }
}

bool UnderBad(const std::string& pointer, const std::set<std::string>& bad) {
  for (const std::string& a : Ancestors(pointer)) {
    if (bad.count(a)) return true;
  }
  return bad.count(pointer) > 0;
}

/// Reads the model document; all problems are collected in `pr`.
class Reader {
 public:
  Reader(const Json& j, Problems& pr, const std::set<std::string>& bad,
         const std::vector<ExplicitKey>& keys)
      : j_(j), pr_(pr), bad_(bad), keys_(keys) {}

  /// The value at `p`, or nullptr (and a "missing key" problem unless `optional`).
  const Json* Find(const std::string& p, const std::string& doc, bool optional = false) {
    const Pointer jp(p);
    if (!j_.contains(jp)) {
      if (!optional && !UnderBad(p, bad_)) {
        pr_.Add(p, "missing key " + p + " (" + doc + ")" +
                       (IdiOnly().count(p) ? " — required for combustion_system \"idi\"" : ""));
      }
      return nullptr;
    }
    return &j_.at(jp);
  }

  const Json* FindOfKind(const std::string& p, const std::string& doc, const char* kind,
                         bool ok_kind(const Json&), bool optional = false) {
    const Json* v = Find(p, doc, optional);
    if (v == nullptr) return nullptr;
    if (!ok_kind(*v)) {
      pr_.Add(p, p + ": expected " + kind + ", got " + JsonGot(*v));
      return nullptr;
    }
    return v;
  }

  void Violation(const std::string& p, const std::string& rule) {
    pr_.Add(p, p + " = " + JsonExcerpt(j_.at(Pointer(p))) + ": violated constraint " + rule);
  }

  /// A scalar field: number, finite, in range; stores value·scale + offset. A missing key with a
  /// default takes the default.
  void Scalar(double& out, const FieldInfo& f) {
    const std::string p = f.Pointer();
    const Json* v = FindOfKind(
        p, f.doc, "a number", [](const Json& x) { return x.is_number(); }, f.has_default);
    if (v == nullptr) {
      if (f.has_default && !j_.contains(Pointer(p))) out = ToSi(f.default_value, f);
      return;
    }
    const double x = v->get<double>();
    const std::string name = f.key;
    if (!std::isfinite(x)) {
      Violation(p, name + " is finite");
      return;
    }
    if (f.min_inclusive ? x < f.min : x <= f.min) {
      Violation(p, name + (f.min_inclusive ? " >= " : " > ") + Num(f.min));
      return;
    }
    if (std::isfinite(f.max) && (f.max_inclusive ? x > f.max : x >= f.max)) {
      Violation(p, name + (f.max_inclusive ? " <= " : " < ") + Num(f.max));
      return;
    }
    out = ToSi(x, f);
  }

  /// A string that must be one of `allowed` (or any non-empty / any string if `allowed` is
  /// empty). Returns the index in `allowed` or -1.
  int String(const std::string& p, const std::vector<std::string>& allowed, std::string* out,
             bool non_empty = false) {
    const ExplicitKey* k = FindExplicit(keys_, p);
    const Json* v = FindOfKind(p, k != nullptr ? k->doc : "", "a string",
                               [](const Json& x) { return x.is_string(); });
    if (v == nullptr) return -1;
    const std::string s = v->get<std::string>();
    if (out != nullptr) *out = s;
    if (allowed.empty()) {
      if (non_empty && s.empty()) Violation(p, LastToken(p) + " is not empty");
      return 0;
    }
    for (std::size_t i = 0; i < allowed.size(); ++i) {
      if (s == allowed[i]) return static_cast<int>(i);
    }
    std::string set;
    for (const std::string& a : allowed) set += (set.empty() ? "\"" : ", \"") + a + "\"";
    Violation(p, LastToken(p) + " in {" + set + "}");
    return -1;
  }

  void Bool(const std::string& p, bool* out) {
    const Json* v = FindOfKind(p, FindExplicit(keys_, p)->doc, "a boolean (true or false)",
                               [](const Json& x) { return x.is_boolean(); });
    if (v != nullptr) *out = v->get<bool>();
  }

  void Int(const std::string& p, int lo, int hi, int* out) {
    const Json* v = FindOfKind(p, FindExplicit(keys_, p)->doc, "an integer",
                               [](const Json& x) { return x.is_number_integer(); });
    if (v == nullptr) return;
    const double x = v->get<double>();
    if (x < lo) {
      Violation(p, LastToken(p) + " >= " + std::to_string(lo));
    } else if (x > hi) {
      Violation(p, LastToken(p) + " <= " + std::to_string(hi));
    } else {
      *out = static_cast<int>(x);
    }
  }

  /// An array of finite numbers (or, with `rows`, an array of such arrays, flattened row-major).
  /// An array of numbers, or with `rows` an array of arrays of numbers (flattened into `out`, the
  /// length of each row in `rows`).
  bool NumberArray(const std::string& p, double scale, std::vector<double>* out,
                   std::vector<std::size_t>* rows = nullptr) {
    const Json* v =
        FindOfKind(p, FindExplicit(keys_, p)->doc, rows ? "an array of arrays" : "an array",
                   [](const Json& x) { return x.is_array(); });
    if (v == nullptr) return false;
    out->clear();
    auto take = [&](const Json& x, const std::string& where) {
      if (!x.is_number() || !std::isfinite(x.get<double>())) {
        pr_.Add(p, where + ": expected a finite number, got " + JsonGot(x));
        return false;
      }
      out->push_back(x.get<double>() * scale);
      return true;
    };
    if (rows == nullptr) {
      for (std::size_t i = 0; i < v->size(); ++i)
        if (!take((*v)[i], p + "/" + std::to_string(i))) return false;
      return true;
    }
    rows->clear();
    for (std::size_t i = 0; i < v->size(); ++i) {
      const Json& row = (*v)[i];
      if (!row.is_array()) {
        pr_.Add(p, p + "/" + std::to_string(i) + ": expected an array, got " + JsonGot(row));
        return false;
      }
      rows->push_back(row.size());
      for (std::size_t k = 0; k < row.size(); ++k)
        if (!take(row[k], p + "/" + std::to_string(i) + "/" + std::to_string(k))) return false;
    }
    return true;
  }

  const Json& doc() const { return j_; }

 private:
  const Json& j_;
  Problems& pr_;
  const std::set<std::string>& bad_;
  const std::vector<ExplicitKey>& keys_;
};

/// Rules between fields; only run when every field is valid on its own.
void CheckCrossFields(const LoadedModel& lm, Reader& r) {
  using units::kDegPerRad;
  const engine::EngineModel& m = lm.model;
  const auto& g = m.cylinder.geometry;
  const auto& cfg = m.config;
  if (lm.hardware) {
    const auto& hw = *lm.hardware;
    if (hw.crank.rod_cg_from_crankpin_m > g.con_rod_m) {
      r.Violation("/mechanics/rod_cg_from_crankpin_mm",
                  "rod_cg_from_crankpin_mm <= con_rod_mm = " + Num6(g.con_rod_m / units::kMPerMm));
    }
    governor::GovernorParams<double> gv = hw.governor;
    gv.preload_m = 0.0;  // set by the transient from its initial point
    if (auto e = governor::Validate(gv)) r.Violation("/governor/servo_B", "governor: " + *e);
  }
  if (!(g.con_rod_m > 0.5 * g.stroke_m)) {
    r.Violation("/geometry/con_rod_mm",
                "con_rod_mm > stroke_mm/2 = " + Num6(0.5 * g.stroke_m / units::kMPerMm));
  }
  if (m.HasPrechamber()) {
    const double vc = g.ClearanceVolume();
    if (!(g.prechamber_volume_m3 < vc)) {
      r.Violation("/prechamber/volume_cm3",
                  "volume_cm3 < V_s/(CR - 1) = " + Num6(vc / units::kM3PerCm3) +
                      " (the clearance volume): the main dead volume V_s/(CR - 1) - V_pc would be "
                      "<= 0");
    }
    const double ap = g.PistonArea();
    if (!(m.cylinder.prechamber->throat_area_m2 < ap)) {
      r.Violation("/prechamber/throat_area_mm2",
                  "throat_area_mm2 < piston area = " + Num6(ap / units::kM2PerMm2));
    }
  }
  struct ValveCheck {
    const gas_exchange::Valve& v;
    const char* name;
    const char* close_pointer;
    const char* diameter_pointer;
  };
  const ValveCheck valves[] = {
      {cfg.intake, "intake", "/valves/intake/closes_deg_abdc", "/valves/intake/diameter_mm"},
      {cfg.exhaust, "exhaust", "/valves/exhaust/closes_deg_atdc", "/valves/exhaust/diameter_mm"},
  };
  for (const ValveCheck& c : valves) {
    const std::string where = " (opens at " + Num6(c.v.open_rad * kDegPerRad) + " deg, closes at " +
                              Num6(c.v.close_rad * kDegPerRad) +
                              " deg; crank angle from firing TDC, gas-exchange TDC at 360 deg)";
    if (!(c.v.close_rad > c.v.open_rad)) {
      r.Violation(c.close_pointer, std::string(c.name) + " closes after it opens" + where);
    } else if (!(c.v.close_rad - c.v.open_rad < 4.0 * kPi)) {
      r.Violation(c.close_pointer, std::string(c.name) + " open duration < 720 deg" + where);
    }
    if (!(c.v.diameter_m < g.bore_m)) {
      r.Violation(c.diameter_pointer, "diameter_mm < bore_mm = " + Num6(g.bore_m / units::kMPerMm));
    }
  }
}

/// The conversion command for a format-1 file.
std::string ConvertHint(const std::string& label) {
  return "convert it with: idisim convert-model " + label +
         " --out NEW.json (docs/model_file.md, "
         "\"Format versions\")";
}

// The fuel-pump map of the transient hardware: speeds, racks and one row of fuel per speed.
void ReadPumpMap(Reader* r, Problems* pr, transient::Hardware* hardware) {
  std::vector<double> speeds, racks, fuel;
  std::vector<std::size_t> rows;
  const bool ok = r->NumberArray(kPumpSpeeds, units::kRadSPerRpm, &speeds) &&
                  r->NumberArray(kPumpRacks, units::kMPerMm, &racks) &&
                  r->NumberArray(kPumpFuel, units::kKgPerMg, &fuel, &rows);
  if (ok) {
    // One row per speed, each with one value per rack: a ragged map whose total still matches
    // would shift values between rows.
    std::size_t ragged = rows.size();
    for (std::size_t i = 0; i < rows.size() && ragged == rows.size(); ++i)
      if (rows[i] != racks.size()) ragged = i;
    if (rows.size() != speeds.size()) {
      pr->Add(kPumpFuel, std::string(kPumpFuel) + ": violated constraint " +
                             std::to_string(speeds.size()) + " rows of " +
                             std::to_string(racks.size()) + " values (speeds x racks), got " +
                             std::to_string(rows.size()) + " rows");
    } else if (ragged < rows.size()) {
      const std::string row = std::string(kPumpFuel) + "/" + std::to_string(ragged);
      pr->Add(row, row + ": violated constraint " + std::to_string(racks.size()) +
                       " values (one per rack of " + kPumpRacks + "), got " +
                       std::to_string(rows[ragged]) + " (the row of speed " +
                       Num(speeds[ragged] / units::kRadSPerRpm) + " rpm)");
    } else {
      hardware->pump = governor::PumpMap{speeds, racks, fuel};
      if (auto e = governor::Validate(hardware->pump)) pr->Add("/fuel_pump", "/fuel_pump: " + *e);
    }
  }
}

LoadedModel ParseModel(const Json& j, const std::string& label, const SetOrigins* origins,
                       bool require_hardware) {
  Problems pr(label, origins);
  if (!j.is_object()) {
    pr.Add("", "expected a JSON object at the top level, got " + JsonGot(j));
    pr.ThrowIfAny();
  }
  // The format version, the combustion system and the laws decide which keys are allowed; read
  // them first.
  if (!j.contains("format_version"))
    throw ConfigError(label +
                      ": a format 1 model file (no /format_version); this idisim reads "
                      "format " +
                      std::to_string(kModelFormatVersion) + ": " + ConvertHint(label));
  Selection sel;
  sel.law.assign(engine::LawSlots().size(), -1);
  std::set<std::string> bad;
  {
    const std::set<std::string> none;
    Problems sys_pr(label, origins);
    const std::vector<ExplicitKey> keys = ExplicitKeys(true, true);
    Reader r(j, sys_pr, none, keys);
    const Json& fv = j.at("format_version");
    if (!fv.is_number_integer() || fv.get<double>() != kModelFormatVersion)
      sys_pr.Add(
          kFormatVersion,
          std::string(kFormatVersion) + " = " + JsonExcerpt(fv) +
              ": violated constraint format_version = " + std::to_string(kModelFormatVersion) +
              " (the model-file format this idisim reads)" +
              (fv.is_number_integer() && fv.get<double>() == 1 ? "; " + ConvertHint(label)
                                                               : std::string()));
    const int i = r.String(kSystem, {"idi", "di"}, nullptr);
    sel.di = i == 1;
    sys_pr.ThrowIfAny();
    const auto& slots = engine::LawSlots();
    for (std::size_t k = 0; k < slots.size(); ++k) {
      if (slots[k].prechamber && sel.di) continue;
      const std::string block = slots[k].block;
      if (j.contains(Pointer(block)) && !j.at(Pointer(block)).is_object())
        continue;  // CheckKeys reports it (and skips its keys)
      sel.law[k] = r.String(block + "/model", slots[k].names, nullptr);
      if (sel.law[k] < 0) bad.insert(block);
    }
    // The transient hardware: none (a steady model), all of it, or what is missing named.
    std::string given, absent;
    for (const char* b : kHardwareBlocks) {
      std::string& list = j.contains(b + 1) ? given : absent;
      list += (list.empty() ? "" : ", ") + std::string(b);
    }
    sel.hardware = !given.empty();
    for (std::size_t h = 0; h < std::size(kHardwareBlocks); ++h) {
      const char* b = kHardwareBlocks[h];
      if (j.contains(b + 1)) continue;
      if (require_hardware) {
        sys_pr.Add(b, std::string(b) + ": missing; the transient needs " + kHardwareNeeds[h] +
                          " (docs/transient.md; docs/model_file.md, \"Transient hardware\")");
      } else if (sel.hardware) {
        sys_pr.Add(b, std::string(b) + ": missing; the transient hardware comes as a whole: " +
                          given + " given, so give " + absent +
                          " too, or none of them for a steady model (docs/model_file.md, "
                          "\"Transient hardware\")");
      }
      if (sel.hardware) bad.insert(b);  // its keys are not reported one by one
    }
    // Problems with the laws are reported now, with everything else that is wrong.
    for (const auto& line : sys_pr.Lines()) pr.AddLine(line);
  }
  const Schema& schema = GetSchema(sel);
  CheckKeys(j, "", schema, sel.di, pr, bad);

  LoadedModel out;
  out.model = Prototype(sel);
  if (sel.hardware) out.hardware = transient::Hardware{};
  engine::ModelConfig& cfg = out.model.config;
  Reader r(j, pr, bad, schema.explicit_keys);
  r.String("/name", {}, &cfg.name, /*non_empty=*/true);
  r.String("/description", {}, &cfg.description);
  const int law = r.String(kGasLaw, {"nasa7", "constant_gamma"}, nullptr);
  if (law >= 0) cfg.gas.law = law == 0 ? thermo::GasLaw::kNasa7 : thermo::GasLaw::kConstantGamma;
  r.Bool(kSmdScaling, &cfg.injection.smd_scaling);
  r.Int(kMaxCycles, kMaxCyclesMin, kMaxCyclesMax, &cfg.numerics.max_cycles);
  VisitLoadedFields(out, [&](double& v, const FieldInfo& f) {
    if (!UnderBad(f.Pointer(), bad)) r.Scalar(v, f);
  });
  if (out.hardware) ReadPumpMap(&r, &pr, &*out.hardware);
  pr.ThrowIfAny();
  CheckCrossFields(out, r);
  pr.ThrowIfAny();

  if (j.contains("provenance")) out.provenance = j.at("provenance");
  if (j.contains("uncertainty")) out.uncertainty = j.at("uncertainty");
  return out;
}

Json NumberJson(double v) {
  IDISIM_DEMAND(std::isfinite(v));
  if (v == std::floor(v) && std::fabs(v) < 1e15) return Json(static_cast<std::int64_t>(v));
  return Json(v);
}

const char* GasLawName(thermo::GasLaw law) {
  return law == thermo::GasLaw::kNasa7 ? "nasa7" : "constant_gamma";
}

std::string MdEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += "\\";
    out.push_back(c);
  }
  return out;
}

std::string ConversionText(const FieldInfo& f) {
  constexpr double d2r = units::kRadPerDeg;
  if (std::fabs(std::fabs(f.scale) - d2r) < 1e-15) {
    std::string s = "θ = ";
    const double off_deg = f.offset / d2r;
    if (f.offset != 0) s += Num(off_deg) + "°";
    if (f.scale < 0) {
      s += f.offset != 0 ? " − v" : "−v";
    } else {
      s += f.offset != 0 ? " + v" : "v";
    }
    return s + " (deg → rad)";
  }
  std::string s = f.scale == 1 ? std::string("= v") : "× " + Num(f.scale);
  if (f.offset != 0) s += " + " + Num(f.offset);
  return s;
}

/// A law object with "model" first, then its other keys.
Json WithModelFirst(const Json& o, const std::string& name) {
  Json out = Json::object();
  out["model"] = name;
  for (auto it = o.begin(); it != o.end(); ++it) out[it.key()] = it.value();
  return out;
}

}  // namespace

bool InRange(double file_value, const FieldInfo& f) {
  const bool lo = f.min_inclusive ? file_value >= f.min : file_value > f.min;
  const bool hi = f.max_inclusive ? file_value <= f.max : file_value < f.max;
  return lo && hi;
}

std::string RangeText(const FieldInfo& f) {
  const std::string lo = std::isfinite(f.min) ? Num(f.min) : "−∞";
  const std::string hi = std::isfinite(f.max) ? Num(f.max) : "∞";
  return std::string(f.min_inclusive && std::isfinite(f.min) ? "[" : "(") + lo + ", " + hi +
         (f.max_inclusive && std::isfinite(f.max) ? "]" : ")");
}

LoadedModel ModelFromJson(const Json& j, const std::string& file_label, const SetOrigins* origins,
                          bool require_hardware) {
  if (j.is_object() && j.contains("cylinders") && j.contains("multi_cylinder"))
    throw ConfigError(
        file_label +
        ": a multi-cylinder model (top-level \"cylinders\"); `idisim transient` runs "
        "it, this command needs a single-cylinder model file (docs/multicylinder.md)");
  RefuseOtherFileKind(j, file_label, "model");
  return ParseModel(j, file_label, origins, require_hardware);
}

void InsertOptionalKeys(Json& j, const std::vector<std::string>& sets) {
  const auto& all = engine::AllFields();
  for (const std::string& item : sets) {
    const std::string ptr = item.substr(0, item.find('='));
    const auto f = all.find(ptr);
    if (f == all.end() || !f->second.omit_at_default) continue;
    try {
      const Pointer p(ptr);
      if (!j.is_object() || j.contains(p)) continue;
      // Only into an object (or where there is none yet): anything else is the loader's to report.
      const Pointer parent = p.parent_pointer();
      if (j.contains(parent) && !j.at(parent).is_object()) continue;
      j[p] = NumberJson(f->second.default_value);
    } catch (const Json::exception&) {
      continue;  // ApplyOverrides reports the item
    }
  }
}

LoadedModel LoadModel(const std::string& path, const std::vector<std::string>& sets,
                      bool require_hardware) {
  Json j = LoadJsonFile(path);
  InsertOptionalKeys(j, sets);
  ApplyOverrides(j, sets, path);
  const SetOrigins origins = OriginsOf(sets);
  LoadedModel m = ModelFromJson(j, path, &origins, require_hardware);
  m.path = path;
  return m;
}

namespace {
/// The model document; `every_key`: also the keys of optional terms at their defaults (the docs'
/// key table), which the written file leaves out.
Json ModelDocument(const engine::EngineModel& model, const transient::Hardware* hardware,
                   bool every_key);
}  // namespace

Json ModelToJson(const engine::EngineModel& model, const transient::Hardware* hardware) {
  return ModelDocument(model, hardware, false);
}

namespace {
Json ModelDocument(const engine::EngineModel& model, const transient::Hardware* hardware,
                   bool every_key) {
  LoadedModel lm;
  lm.model = model;
  if (hardware) lm.hardware = *hardware;
  const engine::ModelConfig& m = lm.model.config;
  Json j = Json::object();
  j["format_version"] = kModelFormatVersion;
  j["name"] = m.name;
  j["description"] = m.description;
  j["combustion_system"] = model.HasPrechamber() ? "idi" : "di";
  bool gas_law_done = false;
  bool smd_done = false;
  bool cycles_done = false;
  std::set<std::string> laws_done;
  auto gas_law = [&] {
    j[Pointer(kGasLaw)] = GasLawName(m.gas.law);
    gas_law_done = true;
  };
  auto smd = [&] {
    j[Pointer(kSmdScaling)] = m.injection.smd_scaling;
    smd_done = true;
  };
  auto cycles = [&] {
    j[Pointer(kMaxCycles)] = m.numerics.max_cycles;
    cycles_done = true;
  };
  auto law_name = [&](const engine::LawSlot& s) {
    if (!laws_done.insert(s.block).second) return;
    j[Pointer(std::string(s.block) + "/model")] = s.names[s.get(model)];
  };
  VisitLoadedFields(lm, [&](double& v, const FieldInfo& f) {
    if (!every_key && f.omit_at_default && v == ToSi(f.default_value, f)) return;
    const std::string p = f.Pointer();
    for (const engine::LawSlot& s : engine::LawSlots())
      if (f.block == std::string(s.block)) law_name(s);
    if (p == "/thermo/constant_gamma" && !gas_law_done) gas_law();
    if (p == "/numerics/steady_tolerance" && !cycles_done) cycles();
    j[Pointer(p)] = NumberJson(ToFileUnits(v, f));
    if (p == "/injection/smd_reference_um") smd();
  });
  for (const engine::LawSlot& s : engine::LawSlots())
    if (!s.prechamber || model.HasPrechamber()) law_name(s);
  if (!gas_law_done) gas_law();
  if (!smd_done) smd();
  if (!cycles_done) cycles();
  if (hardware) {
    Json speeds = Json::array(), racks = Json::array(), fuel = Json::array();
    const auto& pm = hardware->pump;
    auto to_file = [](double si, double scale) { return ToFileUnits(si, Field("").Si(scale)); };
    for (double w : pm.speed_rad_s) speeds.push_back(NumberJson(to_file(w, units::kRadSPerRpm)));
    for (double h : pm.rack_m) racks.push_back(NumberJson(to_file(h, units::kMPerMm)));
    for (std::size_t i = 0; i < pm.speed_rad_s.size(); ++i) {
      Json row = Json::array();
      for (std::size_t k = 0; k < pm.rack_m.size(); ++k)
        row.push_back(NumberJson(to_file(pm.At(i, k), units::kKgPerMg)));
      fuel.push_back(row);
    }
    j["fuel_pump"]["speed_rpm"] = speeds;
    j["fuel_pump"]["rack_mm"] = racks;
    j["fuel_pump"]["fuel_mg"] = fuel;
  }
  return j;
}
}  // namespace

Json ModelToJson(const LoadedModel& m) {
  Json j = ModelToJson(m.model, m.hardware ? &*m.hardware : nullptr);
  if (!m.provenance.is_null()) j["provenance"] = m.provenance;
  if (!m.uncertainty.is_null()) j["uncertainty"] = m.uncertainty;
  return j;
}

std::optional<FieldInfo> FindField(const std::string& pointer, const engine::EngineModel* model) {
  static const std::map<std::string, FieldInfo> hardware = [] {
    std::map<std::string, FieldInfo> out;
    transient::Hardware h;
    transient::VisitHardwareFields(
        h, [&](double&, const FieldInfo& f) { out.emplace(f.Pointer(), f); });
    return out;
  }();
  if (const auto it = hardware.find(pointer); it != hardware.end()) return it->second;
  if (model) {
    const auto fields = engine::FieldsOf(*model);
    const auto it = fields.find(pointer);
    if (it == fields.end()) return std::nullopt;
    return it->second;
  }
  const auto& all = engine::AllFields();
  const auto it = all.find(pointer);
  if (it == all.end()) return std::nullopt;
  return it->second;
}

std::string ModelFieldsMarkdown(const LoadedModel& example) {
  const Json flat =
      ModelDocument(example.model, example.hardware ? &*example.hardware : nullptr, true).flatten();
  std::map<std::string, FieldInfo> fields;
  LoadedModel copy = example;
  VisitLoadedFields(copy, [&](double&, const FieldInfo& f) { fields.emplace(f.Pointer(), f); });
  const std::vector<ExplicitKey> keys =
      ExplicitKeys(example.model.HasPrechamber(), example.hardware.has_value());
  std::string out = "| Key | Meaning | File value → SI | Valid range | " +
                    MdEscape(example.model.config.name) + " | Notes |\n|---|---|---|---|---|---|\n";
  std::set<std::string> arrays_done;
  for (auto it = flat.begin(); it != flat.end(); ++it) {
    const std::string& p = it.key();
    if (p.rfind(kProvenance, 0) == 0 || p.rfind(kUncertainty, 0) == 0) continue;
    // Array elements (the pump map) are listed once, under the array's own pointer.
    std::string parent = p;
    auto numeric_last = [](const std::string& q) {
      const std::string t = q.substr(q.rfind('/') + 1);
      return !t.empty() && std::all_of(t.begin(), t.end(), [](char c) {
        return std::isdigit(static_cast<unsigned char>(c));
      });
    };
    while (!parent.empty() && numeric_last(parent)) parent = parent.substr(0, parent.rfind('/'));
    if (parent != p) {
      if (!arrays_done.insert(parent).second) continue;
      if (const ExplicitKey* k = FindExplicit(keys, parent)) {
        out += "| `" + parent + "` | " + MdEscape(k->doc) + " | " + k->type + " | " +
               MdEscape(k->allowed) + " | (table) | transient hardware |\n";
      }
      continue;
    }
    const double x = it->is_number() ? it->get<double>() : 0.0;
    const std::string text = it->is_number() && std::fabs(x) >= 1e6 ? Num6(x) : JsonExcerpt(*it);
    const std::string value = "`" + MdEscape(text) + "`";
    std::vector<std::string> notes;
    if (IdiOnly().count(p)) notes.push_back("IDI only");
    const bool hardware_key = p.rfind("/mechanics/", 0) == 0 || p.rfind("/governor/", 0) == 0;
    if (const ExplicitKey* k = FindExplicit(keys, p)) {
      out += "| `" + p + "` | " + MdEscape(k->doc) + " | " + k->type + " | " +
             MdEscape(k->allowed) + " | " + value + " |" +
             (notes.empty() ? "" : " " + notes.front()) + " |\n";
      continue;
    }
    const auto f = fields.find(p);
    if (f == fields.end()) continue;
    const FieldInfo& fi = f->second;
    if (fi.calibratable) notes.push_back("calibratable");
    if (fi.calibratable_as_run) notes.push_back("calibratable as run (ivc_state model)");
    if (hardware_key) notes.push_back("transient hardware");
    if (fi.has_default) notes.push_back("default " + Num(fi.default_value));
    std::string n;
    for (const auto& s : notes) n += (n.empty() ? "" : ", ") + s;
    out += "| `" + p + "` | " + MdEscape(fi.doc) + " | " + ConversionText(fi) + " | " +
           RangeText(fi) + " | " + value + " |" + (n.empty() ? "" : " " + n) + " |\n";
  }
  return out;
}

std::string LawFieldsMarkdown() {
  std::string out =
      "| Slot | Law (`model`) | Key | Meaning | File value → SI | Valid range | Default |\n"
      "|---|---|---|---|---|---|---|\n";
  for (const engine::LawSlot& s : engine::LawSlots()) {
    for (std::size_t i = 0; i < s.names.size(); ++i) {
      engine::EngineModel m{engine::BlankCylinder(true), {}};
      s.set(&m, i);
      bool any = false;
      engine::VisitFields(m, [&](double&, const FieldInfo& f) {
        if (std::string(f.block) != s.block) return;
        any = true;
        out += "| `" + std::string(s.block) + "` | `\"" + s.names[i] + "\"` | `" + f.key + "` | " +
               MdEscape(f.doc) + " | " + ConversionText(f) + " | " + RangeText(f) + " | " +
               (f.has_default ? "`" + Num(f.default_value) + "`" : std::string("required")) +
               " |\n";
      });
      if (!any)
        out +=
            "| `" + std::string(s.block) + "` | `\"" + s.names[i] + "\"` | — | no keys | | | |\n";
    }
  }
  return out;
}

Json ConvertModelFormat1(const Json& v1, const std::string& label,
                         std::vector<std::string>* notes) {
  if (!v1.is_object()) throw ConfigError(label + ": expected a JSON object at the top level");
  if (v1.contains("format_version"))
    throw ConfigError(label + ": /format_version = " + JsonExcerpt(v1.at("format_version")) +
                      ": not a format 1 file (format 1 files have no /format_version)");
  auto note = [&](const std::string& s) {
    if (notes) notes->push_back(s);
  };
  const bool di = v1.contains("combustion_system") && v1.at("combustion_system") == "di";
  Json out = Json::object();
  out["format_version"] = kModelFormatVersion;
  note("added /format_version = " + std::to_string(kModelFormatVersion));
  // The laws every format 1 file had.
  const std::map<std::string, std::string> laws = {{"/heat_transfer/main", "annand"},
                                                   {"/heat_transfer/prechamber", "annand"},
                                                   {"/combustion/main", "whitehouse_way"},
                                                   {"/combustion/prechamber", "whitehouse_way"},
                                                   {"/friction", "millington_hartless"}};
  for (auto it = v1.begin(); it != v1.end(); ++it) out[it.key()] = it.value();
  for (const auto& [block, name] : laws) {
    const Pointer p(block);
    if (!out.contains(p) || !out.at(p).is_object()) continue;
    if ((block.find("prechamber") != std::string::npos) && di) continue;
    out[p] = WithModelFirst(out.at(p), name);
    note("added " + block + "/model = \"" + name + "\"");
  }
  const Pointer inertia("/mechanics/total_inertia_kg_m2");
  if (out.contains(inertia)) {
    out[Pointer("/mechanics")].erase("total_inertia_kg_m2");
    note(
        "dropped /mechanics/total_inertia_kg_m2: the transient takes G_tot from its scenario's "
        "/inertia_kg_m2");
  }
  return out;
}

namespace schema {
namespace {

/// Splits "/a/b" into {"a", "b"} (the model's keys need no escaping).
std::vector<std::string> Tokens(const std::string& pointer) {
  std::vector<std::string> out;
  std::size_t pos = 1;
  while (pos <= pointer.size()) {
    const std::size_t next = pointer.find('/', pos);
    out.push_back(pointer.substr(pos, next == std::string::npos ? std::string::npos : next - pos));
    if (next == std::string::npos) break;
    pos = next + 1;
  }
  return out;
}

void AddRequired(Json& node, const std::string& key) {
  if (!node.contains("required")) node["required"] = Json::array();
  for (const Json& r : node["required"])
    if (r == key) return;
  node["required"].push_back(key);
}

void RemoveRequired(Json& node, const std::string& key) {
  if (!node.contains("required")) return;
  Json kept = Json::array();
  for (const Json& r : node["required"])
    if (r != key) kept.push_back(r);
  if (kept.empty()) {
    node.erase("required");
  } else {
    node["required"] = kept;
  }
}

Json EmptyObject() { return ClosedObject(std::vector<std::string>{}); }

/// The object node at `tokens` below `root` (created, closed, as needed); `required` marks every
/// step required in its parent.
Json& Node(Json& root, const std::vector<std::string>& tokens, std::size_t n, bool required) {
  // (ordered_json objects are vectors: a new key moves its siblings, so look up again after
  // each insertion rather than holding a reference.)
  Json* node = &root;
  for (std::size_t i = 0; i < n; ++i) {
    if (required) AddRequired(*node, tokens[i]);
    if (!(*node)["properties"].contains(tokens[i]))
      (*node)["properties"][tokens[i]] = EmptyObject();
    node = &(*node)["properties"][tokens[i]];
  }
  return *node;
}

void Insert(Json& root, const std::string& pointer, const Json& leaf, bool required) {
  const std::vector<std::string> t = Tokens(pointer);
  Json& parent = Node(root, t, t.size() - 1, required);
  parent["properties"][t.back()] = leaf;
  if (required) AddRequired(parent, t.back());
}

/// {"properties": {a: {"properties": {b: X}}}} for pointer /a/b (a condition's sub-schema).
Json PathTo(const std::string& pointer, const Json& x) {
  const std::vector<std::string> t = Tokens(pointer);
  Json out = x;
  for (std::size_t i = t.size(); i-- > 0;) {
    Json o = Json::object();
    o["properties"][t[i]] = out;
    out = o;
  }
  return out;
}

}  // namespace

Json ModelFileBody() {
  const auto& slots = engine::LawSlots();
  Selection idi;
  idi.law.assign(slots.size(), 0);
  idi.hardware = true;
  const Schema& sch = GetSchema(idi);
  auto slot_of = [&](const std::string& p) -> int {
    for (std::size_t i = 0; i < slots.size(); ++i) {
      const std::string b = slots[i].block;
      if (p.compare(0, b.size() + 1, b + "/") == 0) return static_cast<int>(i);
    }
    return -1;
  };
  Json root = EmptyObject();
  std::set<std::string> done;
  auto explicit_key = [&](const ExplicitKey& k) {
    if (!done.insert(k.pointer).second) return;
    Insert(root, k.pointer, k.schema, true);
  };
  for (std::size_t i = 0; i < 4; ++i) explicit_key(sch.explicit_keys[i]);
  // The registry in file order; a law slot at its first key, with all its laws.
  LoadedModel proto;
  proto.model = Prototype(idi);
  proto.hardware = transient::Hardware{};
  std::vector<bool> slot_done(slots.size(), false);
  VisitLoadedFields(proto, [&](double&, const FieldInfo& f) {
    const std::string p = f.Pointer();
    const int si = slot_of(p);
    if (si < 0) {
      Insert(root, p, Number(f), !f.has_default);
      return;
    }
    if (slot_done[si]) return;
    slot_done[si] = true;
    const engine::LawSlot& slot = slots[si];
    const std::string model_ptr = std::string(slot.block) + "/model";
    explicit_key(*FindExplicit(sch.explicit_keys, model_ptr));
    const std::vector<std::string> t = Tokens(slot.block);
    Json& node = Node(root, t, t.size(), true);
    node.erase("additionalProperties");
    Json all = Json::array();
    for (std::size_t li = 0; li < slot.names.size(); ++li) {
      engine::EngineModel m{engine::BlankCylinder(true), {}};
      slot.set(&m, li);
      Json props = Json::object();
      Json req = Json::array();
      engine::VisitFields(m, [&](double&, const FieldInfo& g) {
        if (std::string(g.block) != slot.block) return;
        props[g.key] = Number(g);
        if (!g.has_default) req.push_back(g.key);
      });
      Json cond = Json::object();
      cond["if"]["properties"]["model"]["const"] = slot.names[li];
      cond["if"]["required"] = Json::array({"model"});
      cond["then"]["properties"] = props;
      if (!req.empty()) cond["then"]["required"] = req;
      all.push_back(cond);
    }
    node["allOf"] = all;
    node["unevaluatedProperties"] = false;
  });
  for (const ExplicitKey& k : sch.explicit_keys) explicit_key(k);
  for (const char* free_form : {kProvenance, kUncertainty}) {
    Json o = Json::object();
    o["type"] = "object";
    o["description"] = "free-form; written by the calibration, carried through unchanged";
    Insert(root, free_form, o, false);
  }
  // A DI model has none of the IDI-only keys; an IDI model needs the required ones.
  Json forbid = Json::object(), need = Json::object();
  for (const std::string& p : IdiOnly()) {
    const std::string parent = p.substr(0, p.rfind('/'));
    if (IdiOnly().count(parent) || slot_of(p) >= 0) continue;  // under an IDI-only object
    const std::vector<std::string> t = Tokens(p);
    Json& pnode = Node(root, t, t.size() - 1, false);
    bool was_required = false;
    if (pnode.contains("required"))
      for (const Json& r : pnode["required"]) was_required = was_required || r == t.back();
    RemoveRequired(pnode, t.back());
    forbid.merge_patch(PathTo(p, false));
    if (was_required) {
      Json* n = &need;
      for (std::size_t i = 0; i + 1 < t.size(); ++i) n = &(*n)["properties"][t[i]];
      AddRequired(*n, t.back());
    }
  }
  Json di_rule = Json::object();
  di_rule["if"]["properties"]["combustion_system"]["const"] = "di";
  di_rule["if"]["required"] = Json::array({"combustion_system"});
  di_rule["then"] = forbid;
  di_rule["else"] = need;
  // The transient hardware: optional, as a whole.
  Json dep = Json::object();
  for (const char* b : kHardwareBlocks) {
    RemoveRequired(root, b + 1);
    Json others = Json::array();
    for (const char* o : kHardwareBlocks)
      if (o != b) others.push_back(o + 1);
    dep[b + 1] = others;
  }
  root["dependentRequired"] = dep;
  root["allOf"] = Json::array({di_rule});
  return root;
}

}  // namespace schema

}  // namespace idisim::io
