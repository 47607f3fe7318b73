// Model files: JSON loading with strict validation, --set overrides, and the inverse mapping.
// SPDX-License-Identifier: MIT
#include "io/model_json.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>

#include "core/errors.h"
#include "core/units.h"
#include "io/key_suggest.h"
#include "io/text.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;
using engine::CombustionSystem;
using engine::FieldInfo;
using Pointer = Json::json_pointer;

constexpr const char* kProvenance = "/provenance";
constexpr const char* kUncertainty = "/uncertainty";
constexpr const char* kGasLaw = "/thermo/gas_law";
constexpr const char* kSmdScaling = "/injection/smd_scaling";
constexpr const char* kMaxCycles = "/numerics/max_cycles";
constexpr const char* kPumpSpeeds = "/fuel_pump/speed_rpm";
constexpr const char* kPumpRacks = "/fuel_pump/rack_mm";
constexpr const char* kPumpFuel = "/fuel_pump/fuel_mg";
constexpr int kMaxCyclesMin = 1;
constexpr int kMaxCyclesMax = 1000;
/// At most this many problems are listed in one ConfigError.
constexpr std::size_t kMaxListedProblems = 20;

/// Keys that are not scalars of VisitFields.
struct ExplicitKey {
  const char* pointer;
  const char* doc;
  const char* type;
  const char* allowed;
};
constexpr ExplicitKey kExplicitKeys[] = {
    {"/name", "model name (used in output file names and reports)", "string", "non-empty"},
    {"/description", "free text: engine, source, purpose", "string", "any"},
    {"/combustion_system", "\"idi\": main chamber + prechamber; \"di\": main chamber only",
     "string", "\"idi\", \"di\""},
    {kGasLaw, "gas-property law: NASA7 polynomials or constant γ", "string",
     "\"nasa7\", \"constant_gamma\""},
    {kSmdScaling, "apply the SMD scaling K1 = K1_0 (SMD_0/SMD)² of (5)", "boolean", "true, false"},
    {kMaxCycles, "cycle limit of the periodic-steady-state iteration", "integer", "[1, 1000]"},
    {kPumpSpeeds, "fuel-pump map: speed axis [rpm]", "array of numbers",
     "strictly increasing, >= 2 values"},
    {kPumpRacks, "fuel-pump map: rack axis h [mm]", "array of numbers",
     "strictly increasing, >= 2 values"},
    {kPumpFuel, "fuel-pump map: fuel per cycle [mg], one row per speed, one column per rack",
     "array of arrays", "finite, >= 0, rows x columns = speeds x racks"},
};

const ExplicitKey* FindExplicit(const std::string& pointer) {
  for (const ExplicitKey& k : kExplicitKeys) {
    if (pointer == k.pointer) return &k;
  }
  return nullptr;
}

std::vector<FieldInfo> AllFields() {
  engine::EngineParams<double> m{};
  std::vector<FieldInfo> out;
  engine::VisitFields(m, [&](double&, const FieldInfo& f) { out.push_back(f); });
  return out;
}

/// RFC 6901 escaping of one reference token.
std::string EscapeToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out.push_back(c);
    }
  }
  return out;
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

/// Compact JSON text of a value for messages (never throws on bad UTF-8; long values truncated).
std::string Dump(const Json& v) {
  std::string s = v.dump(-1, ' ', false, Json::error_handler_t::replace);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

/// Kind of a JSON value for type checks: all numbers are one kind.
std::string KindName(const Json& v) {
  if (v.is_number()) return "number";
  return v.type_name();
}

std::string GotText(const Json& v) {
  if (v.is_object() || v.is_array()) return KindName(v);
  return KindName(v) + " " + Dump(v);
}

/// nlohmann's what() without the "[json.exception.x.y] " prefix and the position it repeats.
std::string JsonRule(const std::string& what) {
  std::string s = what;
  const std::size_t bracket = s.find("] ");
  if (s.rfind("[json.exception.", 0) == 0 && bracket != std::string::npos) {
    s = s.substr(bracket + 2);
  }
  const std::size_t col = s.find("column ");
  if (s.rfind("parse error", 0) == 0 && col != std::string::npos) {
    const std::size_t colon = s.find(": ", col);
    if (colon != std::string::npos) s = s.substr(colon + 2);
  } else if (s.rfind("parse error: ", 0) == 0) {
    s = s.substr(13);
  }
  return s;
}

/// The set of keys a model file may hold.
struct Schema {
  std::set<std::string> leaves;
  std::set<std::string> objects;  ///< every ancestor of a leaf, including "" (the root)
  std::set<std::string> idi_only;
  std::set<std::string> idi_only_objects;  ///< objects whose leaves are all IDI-only
  std::map<std::string, std::vector<std::string>> children;  ///< object → its child keys
  std::map<std::string, FieldInfo> fields;

  void AddLeaf(const std::string& p, bool idi) {
    leaves.insert(p);
    if (idi) idi_only.insert(p);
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

const Schema& GetSchema() {
  static const Schema schema = [] {
    Schema s;
    for (const ExplicitKey& k : kExplicitKeys) s.AddLeaf(k.pointer, false);
    for (const FieldInfo& f : AllFields()) {
      s.AddLeaf(f.pointer, f.idi_only);
      s.fields.emplace(f.pointer, f);
    }
    s.AddLeaf(kProvenance, false);
    s.AddLeaf(kUncertainty, false);
    for (const std::string& o : s.objects) {
      if (o.empty()) continue;
      bool all_idi = true;
      for (const std::string& l : s.leaves) {
        if (l.compare(0, o.size() + 1, o + "/") == 0 && !s.idi_only.count(l)) all_idi = false;
      }
      if (all_idi) s.idi_only_objects.insert(o);
    }
    return s;
  }();
  return schema;
}

/// Collects the problems of one document, so that a user sees all of them at once.
class Problems {
 public:
  Problems(std::string label, const SetOrigins* origins)
      : label_(std::move(label)), origins_(origins) {}

  /// A problem about `pointer`: "<file>: <message>[ (value from --set ...)]".
  void Add(const std::string& pointer, const std::string& message) {
    lines_.push_back(label_ + ": " + message + OriginNote(pointer, origins_));
  }

  void ThrowIfAny() const {
    if (lines_.empty()) return;
    std::string msg;
    for (std::size_t i = 0; i < lines_.size() && i < kMaxListedProblems; ++i) {
      if (i > 0) msg += '\n';
      msg += lines_[i];
    }
    if (lines_.size() > kMaxListedProblems) {
      msg += "\n(" + std::to_string(lines_.size() - kMaxListedProblems) + " more problems)";
    }
    throw ConfigError(msg);
  }

 private:
  std::string label_;
  const SetOrigins* origins_;
  std::vector<std::string> lines_;
};

/// Rejects keys the schema does not know; records objects of the wrong type in `bad`.
void CheckKeys(const Json& node, const std::string& path, bool di, Problems& pr,
               std::set<std::string>& bad) {
  const Schema& s = GetSchema();
  for (auto it = node.begin(); it != node.end(); ++it) {
    const std::string p = path + "/" + EscapeToken(it.key());
    if (p == kProvenance || p == kUncertainty) {
      if (!it->is_object()) pr.Add(p, p + ": expected an object, got " + GotText(*it));
      continue;
    }
    const bool idi_only = s.idi_only.count(p) > 0 || s.idi_only_objects.count(p) > 0;
    if (di && idi_only) {
      pr.Add(p, p + ": not allowed for combustion_system \"di\" (IDI-only key; remove it or use "
                    "combustion_system \"idi\")");
      continue;
    }
    if (s.leaves.count(p)) continue;  // types are checked when the value is read
    if (s.objects.count(p)) {
      if (it->is_object()) {
        CheckKeys(*it, p, di, pr, bad);
      } else {
        pr.Add(p, p + ": expected an object, got " + GotText(*it));
        bad.insert(p);
      }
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
  return false;
}

/// Reads the model document; all problems are collected in `pr`.
class Reader {
 public:
  Reader(const Json& j, Problems& pr, const std::set<std::string>& bad, bool di)
      : j_(j), pr_(pr), bad_(bad), di_(di) {}

  /// The value at `p`, or nullptr (and a "missing key" problem).
  const Json* Find(const std::string& p, const std::string& doc, bool idi_only = false) {
    const Pointer jp(p);
    if (!j_.contains(jp)) {
      if (!UnderBad(p, bad_)) {
        pr_.Add(p, "missing key " + p + " (" + doc + ")" +
                       (idi_only ? " — required for combustion_system \"idi\"" : ""));
      }
      return nullptr;
    }
    return &j_.at(jp);
  }

  const Json* FindOfKind(const std::string& p, const std::string& doc, const char* kind,
                         bool ok_kind(const Json&), bool idi_only = false) {
    const Json* v = Find(p, doc, idi_only);
    if (v == nullptr) return nullptr;
    if (!ok_kind(*v)) {
      pr_.Add(p, p + ": expected " + kind + ", got " + GotText(*v));
      return nullptr;
    }
    return v;
  }

  void Violation(const std::string& p, const std::string& rule) {
    pr_.Add(p, p + " = " + Dump(j_.at(Pointer(p))) + ": violated constraint " + rule);
  }

  /// A scalar field: number, finite, in range; stores value·scale + offset.
  void Scalar(double& out, const FieldInfo& f) {
    const std::string p = f.pointer;
    const Json* v = FindOfKind(
        p, f.doc, "a number", [](const Json& x) { return x.is_number(); }, f.idi_only);
    if (v == nullptr) return;
    const double x = v->get<double>();
    const std::string name = LastToken(p);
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
    const ExplicitKey* k = FindExplicit(p);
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
    const Json* v = FindOfKind(p, FindExplicit(p)->doc, "a boolean (true or false)",
                               [](const Json& x) { return x.is_boolean(); });
    if (v != nullptr) *out = v->get<bool>();
  }

  void Int(const std::string& p, int lo, int hi, int* out) {
    const Json* v = FindOfKind(p, FindExplicit(p)->doc, "an integer",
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
  bool NumberArray(const std::string& p, double scale, std::vector<double>* out,
                   std::size_t* rows = nullptr) {
    const Json* v = FindOfKind(p, FindExplicit(p)->doc, rows ? "an array of arrays" : "an array",
                               [](const Json& x) { return x.is_array(); });
    if (v == nullptr) return false;
    out->clear();
    auto take = [&](const Json& x, const std::string& where) {
      if (!x.is_number() || !std::isfinite(x.get<double>())) {
        pr_.Add(p, where + ": expected a finite number, got " + GotText(x));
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
    *rows = v->size();
    for (std::size_t i = 0; i < v->size(); ++i) {
      const Json& row = (*v)[i];
      if (!row.is_array()) {
        pr_.Add(p, p + "/" + std::to_string(i) + ": expected an array, got " + GotText(row));
        return false;
      }
      for (std::size_t k = 0; k < row.size(); ++k)
        if (!take(row[k], p + "/" + std::to_string(i) + "/" + std::to_string(k))) return false;
    }
    return true;
  }

  const Json& doc() const { return j_; }
  bool di() const { return di_; }

 private:
  const Json& j_;
  Problems& pr_;
  const std::set<std::string>& bad_;
  bool di_;
};

/// Rules between fields; only run when every field is valid on its own.
void CheckCrossFields(const engine::EngineParams<double>& m, Reader& r) {
  using units::kDegPerRad;
  const auto& g = m.cal.geometry;
  if (m.mechanics.crank.rod_cg_from_crankpin_m > g.con_rod_m) {
    r.Violation("/mechanics/rod_cg_from_crankpin_mm",
                "rod_cg_from_crankpin_mm <= con_rod_mm = " + Num6(g.con_rod_m / units::kMPerMm));
  }
  {
    governor::GovernorParams<double> gv = m.governor;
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
    if (!(m.cal.throat_area_m2 < ap)) {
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
      {m.intake, "intake", "/valves/intake/closes_deg_abdc", "/valves/intake/diameter_mm"},
      {m.exhaust, "exhaust", "/valves/exhaust/closes_deg_atdc", "/valves/exhaust/diameter_mm"},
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

LoadedModel ParseModel(const Json& j, const std::string& label, const SetOrigins* origins) {
  Problems pr(label, origins);
  if (!j.is_object()) {
    pr.Add("", "expected a JSON object at the top level, got " + GotText(j));
    pr.ThrowIfAny();
  }
  // The combustion system decides which keys are allowed; read it first.
  bool di = false;
  {
    const std::set<std::string> none;
    Problems sys_pr(label, origins);
    Reader r(j, sys_pr, none, false);
    const int i = r.String("/combustion_system", {"idi", "di"}, nullptr);
    di = i == 1;
    sys_pr.ThrowIfAny();
  }
  std::set<std::string> bad;
  CheckKeys(j, "", di, pr, bad);

  LoadedModel out;
  engine::EngineParams<double>& m = out.params;
  m = engine::EngineParams<double>{};
  m.system = di ? CombustionSystem::kDi : CombustionSystem::kIdi;
  Reader r(j, pr, bad, di);
  r.String("/name", {}, &m.name, /*non_empty=*/true);
  r.String("/description", {}, &m.description);
  const int law = r.String(kGasLaw, {"nasa7", "constant_gamma"}, nullptr);
  if (law >= 0) m.gas.law = law == 0 ? thermo::GasLaw::kNasa7 : thermo::GasLaw::kConstantGamma;
  r.Bool(kSmdScaling, &m.injection.smd_scaling);
  r.Int(kMaxCycles, kMaxCyclesMin, kMaxCyclesMax, &m.numerics.max_cycles);
  engine::VisitFields(m, [&](double& v, const FieldInfo& f) {
    if (f.idi_only && di) return;
    r.Scalar(v, f);
  });
  {
    std::vector<double> speeds, racks, fuel;
    std::size_t rows = 0;
    const bool ok = r.NumberArray(kPumpSpeeds, units::kRadSPerRpm, &speeds) &&
                    r.NumberArray(kPumpRacks, units::kMPerMm, &racks) &&
                    r.NumberArray(kPumpFuel, units::kKgPerMg, &fuel, &rows);
    if (ok) {
      if (rows != speeds.size() || (rows > 0 && fuel.size() != rows * racks.size())) {
        pr.Add(kPumpFuel, std::string(kPumpFuel) + ": violated constraint " +
                              std::to_string(speeds.size()) + " rows of " +
                              std::to_string(racks.size()) + " values (speeds x racks)");
      } else {
        m.pump = governor::PumpMap{speeds, racks, fuel};
        if (auto e = governor::Validate(m.pump)) pr.Add("/fuel_pump", "/fuel_pump: " + *e);
      }
    }
  }
  if (di) {
    auto& c = m.cal;
    c.geometry.prechamber_volume_m3 = 0.0;
    c.wall_prechamber_k = c.wall_head_k;
    c.annand_pre = c.annand_main;
    c.ww_pre = c.ww_main;
    c.throat_area_m2 = 1.0;
    c.throat_cd_in = 1.0;
    c.throat_cd_out = 1.0;
    c.prechamber_ht_length_m = 1.0;
    c.prechamber_ht_area_m2 = 1.0;
    c.swirl_velocity_ratio = 1.0;
  }
  pr.ThrowIfAny();
  CheckCrossFields(m, r);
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

std::string RangeText(const FieldInfo& f) {
  const std::string lo = std::isfinite(f.min) ? Num(f.min) : "−∞";
  const std::string hi = std::isfinite(f.max) ? Num(f.max) : "∞";
  return std::string(f.min_inclusive && std::isfinite(f.min) ? "[" : "(") + lo + ", " + hi +
         (f.max_inclusive && std::isfinite(f.max) ? "]" : ")");
}

}  // namespace

double ToSi(double file_value, const FieldInfo& f) { return file_value * f.scale + f.offset; }

double ToFileUnits(double si, const FieldInfo& f) {
  const double v0 = (si - f.offset) / f.scale;
  if (!std::isfinite(v0)) return v0;
  char buf[64];
  for (int digits = 1; digits <= 17; ++digits) {
    const auto res = std::to_chars(buf, buf + sizeof buf, v0, std::chars_format::general, digits);
    double v = 0;
    std::from_chars(buf, res.ptr, v);
    if (ToSi(v, f) == si) return v;
  }
  double up = v0;
  double down = v0;
  for (int k = 0; k < 8; ++k) {
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    if (ToSi(up, f) == si) return up;
    down = std::nextafter(down, -std::numeric_limits<double>::infinity());
    if (ToSi(down, f) == si) return down;
  }
  return v0;
}

std::optional<FieldInfo> FindField(const std::string& pointer) {
  const auto& fields = GetSchema().fields;
  const auto it = fields.find(pointer);
  if (it == fields.end()) return std::nullopt;
  return it->second;
}

Json LoadJsonFile(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw ConfigError(path + ": is a directory, expected a JSON file");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(
        path + ": cannot open file" +
        (fs::exists(path, ec) ? std::string(" (permission?)") : std::string(": no such file")));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": read error");
  const std::string text = ss.str();

  // Duplicate keys are legal JSON but nlohmann keeps only the last one: reject them.
  struct Frame {
    bool is_object;
    std::set<std::string> keys;
    std::string key;
    std::size_t count = 0;
  };
  std::vector<Frame> frames;
  auto element = [&] {
    if (!frames.empty() && !frames.back().is_object) ++frames.back().count;
  };
  auto path_of = [&] {
    std::string p;
    for (const Frame& f : frames) {
      p += "/" + (f.is_object ? EscapeToken(f.key) : std::to_string(f.count - 1));
    }
    return p;
  };
  const Json::parser_callback_t cb = [&](int, Json::parse_event_t ev, Json& parsed) {
    switch (ev) {
      case Json::parse_event_t::object_start:
        element();
        frames.push_back(Frame{true, {}, {}, 0});
        break;
      case Json::parse_event_t::array_start:
        element();
        frames.push_back(Frame{false, {}, {}, 0});
        break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!frames.empty()) frames.pop_back();
        break;
      case Json::parse_event_t::key: {
        Frame& f = frames.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) {
          throw ConfigError(path + ": duplicate key " + path_of());
        }
        break;
      }
      case Json::parse_event_t::value:
        element();
        break;
    }
    return true;
  };

  try {
    return Json::parse(text, cb, /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::parse_error& e) {
    // Line and column from the byte position (nlohmann's convention: 1-based, the last byte read).
    // At the end of the input or at a line break, point just after the last character instead.
    std::size_t b = std::min<std::size_t>(e.byte, text.size());
    const bool after = e.byte > text.size() || (b > 0 && text[b - 1] == '\n');
    if (after) {
      while (b > 0 && std::isspace(static_cast<unsigned char>(text[b - 1]))) --b;
    }
    const std::size_t line =
        1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + b, '\n'));
    const std::size_t nl = b == 0 ? std::string::npos : text.rfind('\n', b - 1);
    const std::size_t line_start = nl == std::string::npos ? 0 : nl + 1;
    const std::size_t column = b - line_start + (after ? 1 : 0);
    std::string excerpt = text.substr(line_start, text.find('\n', line_start) - line_start);
    if (!excerpt.empty() && excerpt.back() == '\r') excerpt.pop_back();
    std::string msg = path + ": line " + std::to_string(line) + ", column " +
                      std::to_string(column) + ": invalid JSON: " + JsonRule(e.what());
    if (excerpt.size() <= 200) {
      msg += "\n  " + excerpt + "\n  " + std::string(column > 0 ? column - 1 : 0, ' ') + "^";
    }
    throw ConfigError(msg);
  } catch (const Json::exception& e) {
    throw ConfigError(path + ": invalid JSON: " + JsonRule(e.what()));
  }
}

void ApplyOverrides(Json& j, const std::vector<std::string>& sets, const std::string& file_label) {
  for (const std::string& item : sets) {
    const std::string where = "--set " + item;
    if (item.empty() || item[0] != '/') {
      throw ConfigError(where +
                        ": expected /json/pointer=value with the pointer starting with '/', e.g. "
                        "--set /geometry/bore_mm=76.2");
    }
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) {
      throw ConfigError(where +
                        ": expected /json/pointer=value (no '=' found), e.g. "
                        "--set /geometry/bore_mm=76.2");
    }
    const std::string ptr_text = item.substr(0, eq);
    const std::string value_text = item.substr(eq + 1);
    Pointer ptr;
    try {
      ptr = Pointer(ptr_text);
    } catch (const Json::exception& e) {
      throw ConfigError(where + ": invalid JSON pointer " + ptr_text + ": " + JsonRule(e.what()));
    }
    bool exists = false;
    try {
      exists = j.contains(ptr);
    } catch (const Json::exception&) {
      exists = false;
    }
    if (!exists) {
      // Suggest a sibling of the deepest part of the pointer that exists.
      std::string hint;
      Pointer child = ptr;
      try {
        while (!child.parent_pointer().empty() && !j.contains(child.parent_pointer())) {
          child = child.parent_pointer();
        }
        const Json& parent = j.at(child.parent_pointer());
        if (parent.is_object()) {
          std::vector<std::string> keys;
          for (auto it = parent.begin(); it != parent.end(); ++it) keys.push_back(it.key());
          const std::string s = Suggest(child.back(), keys);
          if (!s.empty())
            hint = " (did you mean " + child.parent_pointer().to_string() + "/" + EscapeToken(s) +
                   "?)";
        }
      } catch (const Json::exception&) {
        hint.clear();
      }
      throw ConfigError(where + ": no such key in " + file_label + hint +
                        "; --set can only change keys a file already has");
    }
    Json value;
    try {
      value = Json::parse(value_text);
    } catch (const Json::exception&) {
      value = value_text;
    }
    Json& target = j.at(ptr);
    // A number may replace a string: some keys take either (a window start "ivc" or an angle);
    // the file's own loader then checks the value as if the file held it.
    const bool number_for_string = target.is_string() && value.is_number();
    if (KindName(target) != KindName(value) && !number_for_string) {
      std::string msg = where + ": " + ptr_text + " expects " +
                        (target.is_object() || target.is_array() ? "an " : "a ") +
                        KindName(target) + ", got " + GotText(value);
      if (target.is_string()) msg += " (quote it to force a string: " + ptr_text + "='\"...\"')";
      throw ConfigError(msg);
    }
    target = std::move(value);
  }
}

SetOrigins OriginsOf(const std::vector<std::string>& sets) {
  SetOrigins origins;
  for (const std::string& item : sets) origins[item.substr(0, item.find('='))] = item;
  return origins;
}

std::string OriginNote(const std::string& pointer, const SetOrigins* origins) {
  if (origins == nullptr) return "";
  for (const auto& [p, item] : *origins)
    if (pointer == p || pointer.compare(0, p.size() + 1, p + "/") == 0)
      return " (value from --set " + item + ")";
  return "";
}

LoadedModel ModelFromJson(const Json& j, const std::string& file_label) {
  return ModelFromJson(j, file_label, nullptr);
}

LoadedModel ModelFromJson(const Json& j, const std::string& file_label, const SetOrigins* origins) {
  if (j.is_object() && j.contains("cylinders") && j.contains("multi_cylinder"))
    throw ConfigError(
        file_label +
        ": a multi-cylinder model (top-level \"cylinders\"); `idisim transient` runs "
        "it, this command needs a single-cylinder model file (docs/multicylinder.md)");
  return ParseModel(j, file_label, origins);
}

LoadedModel LoadModel(const std::string& path, const std::vector<std::string>& sets) {
  Json j = LoadJsonFile(path);
  ApplyOverrides(j, sets, path);
  const SetOrigins origins = OriginsOf(sets);
  LoadedModel m = ModelFromJson(j, path, &origins);
  m.path = path;
  return m;
}

Json ModelToJson(const engine::EngineParams<double>& m) {
  Json j = Json::object();
  j["name"] = m.name;
  j["description"] = m.description;
  j["combustion_system"] = m.HasPrechamber() ? "idi" : "di";
  bool gas_law_done = false;
  bool smd_done = false;
  bool cycles_done = false;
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
  engine::VisitFields(m, [&](const double& v, const FieldInfo& f) {
    if (f.idi_only && !m.HasPrechamber()) return;
    const std::string p = f.pointer;
    if (p == "/thermo/constant_gamma" && !gas_law_done) gas_law();
    if (p == "/numerics/steady_tolerance" && !cycles_done) cycles();
    j[Pointer(p)] = NumberJson(ToFileUnits(v, f));
    if (p == "/injection/smd_reference_um") smd();
  });
  if (!gas_law_done) gas_law();
  if (!smd_done) smd();
  if (!cycles_done) cycles();
  Json speeds = Json::array(), racks = Json::array(), fuel = Json::array();
  const auto& pm = m.pump;
  auto to_file = [](double si, double scale) {
    const FieldInfo f{"", scale, 0, 0, 0, false, false, false, false, ""};
    return ToFileUnits(si, f);
  };
  for (double w : pm.speed_rad_s) speeds.push_back(NumberJson(to_file(w, units::kRadSPerRpm)));
  for (double h : pm.rack_m) racks.push_back(NumberJson(to_file(h, units::kMPerMm)));
  for (std::size_t i = 0; i < pm.speed_rad_s.size(); ++i) {
    Json row = Json::array();
    for (std::size_t k = 0; k < pm.rack_m.size(); ++k) {
      const double f = pm.At(i, k);
      row.push_back(NumberJson(to_file(f, units::kKgPerMg)));
    }
    fuel.push_back(row);
  }
  j["fuel_pump"]["speed_rpm"] = speeds;
  j["fuel_pump"]["rack_mm"] = racks;
  j["fuel_pump"]["fuel_mg"] = fuel;
  return j;
}

Json ModelToJson(const LoadedModel& m) {
  Json j = ModelToJson(m.params);
  if (!m.provenance.is_null()) j["provenance"] = m.provenance;
  if (!m.uncertainty.is_null()) j["uncertainty"] = m.uncertainty;
  return j;
}

std::string ModelFieldsMarkdown(const engine::EngineParams<double>& example) {
  const Schema& s = GetSchema();
  const Json flat = ModelToJson(example).flatten();
  std::string out = "| Key | Meaning | File value → SI | Valid range | " + MdEscape(example.name) +
                    " | Notes |\n|---|---|---|---|---|---|\n";
  std::set<std::string> arrays_done;
  for (auto it = flat.begin(); it != flat.end(); ++it) {
    const std::string& p = it.key();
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
      if (const ExplicitKey* k = FindExplicit(parent)) {
        out += "| `" + parent + "` | " + MdEscape(k->doc) + " | " + k->type + " | " +
               MdEscape(k->allowed) + " | (table) | |\n";
      }
      continue;
    }
    const double x = it->is_number() ? it->get<double>() : 0.0;
    const std::string text = it->is_number() && std::fabs(x) >= 1e6 ? Num6(x) : Dump(*it);
    const std::string value = "`" + MdEscape(text) + "`";
    if (const ExplicitKey* k = FindExplicit(p)) {
      out += "| `" + p + "` | " + MdEscape(k->doc) + " | " + k->type + " | " +
             MdEscape(k->allowed) + " | " + value + " | |\n";
      continue;
    }
    const auto f = s.fields.find(p);
    if (f == s.fields.end()) continue;
    const FieldInfo& fi = f->second;
    std::string notes;
    if (fi.idi_only) notes += "IDI only";
    if (fi.calibratable) notes += std::string(notes.empty() ? "" : ", ") + "calibratable";
    out += "| `" + p + "` | " + MdEscape(fi.doc) + " | " + ConversionText(fi) + " | " +
           RangeText(fi) + " | " + value + " |" + (notes.empty() ? "" : " " + notes) + " |\n";
  }
  return out;
}

}  // namespace idisim::io
