// Measurement sets: reads bench pressure traces as they are and pre-processes them for calibration.
// SPDX-License-Identifier: MIT
#include "io/measurements.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

#include "analysis/analysis.h"
#include "core/errors.h"
#include "core/units.h"
#include "geometry/slider_crank.h"
#include "io/files.h"
#include "io/key_suggest.h"
#include "io/schema.h"
#include "io/text.h"
#include "io/utf8.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;

// ------------------------------------------------------------------------------------------------
// Limits and defaults (documented in docs/measurements.md).

constexpr double kDefaultSigmaFloorBar = 0.05;
constexpr int kMinRows = 100;         ///< a trace needs at least this many data rows
constexpr double kMinCoverage = 0.9;  ///< … and must cover 90 % of the 720° cycle
constexpr double kCycleDeg = 720.0;
constexpr double kAngleMatchTolDeg = 1e-3;  ///< stacked cycles must repeat the angles this well
constexpr double kPeakMinBar = 2.0;         ///< plausible peak cylinder pressure [bar] …
constexpr double kPeakMaxBar = 400.0;       ///< … for the unit check
/// Smallest plausible rise of a compression-ignition cylinder pressure above its gas-exchange
/// level, in units of the intake pressure. The model's motored compression gives p_in (CR^n − 1)
/// ≈ 23 at CR 10 and 60 at the E-6's CR 21; measured motored traces reach about 0.65 of that (the
/// TU/e engine at CR 21.5: 39), so 10 keeps real motored traces down to CR ≈ 10. Independent of a
/// pegging offset; format/check_pressure_rise = false switches it off.
constexpr double kMinRiseOverIntake = 10.0;
constexpr double kRangeSlackDeg = 30.0;  ///< tolerance of the convention's angle range
constexpr double kMaxTdcOffsetDeg = 30.0;
constexpr double kDefaultPolytropicExponent = 1.35;
constexpr double kPaPerPsi =
    6894.757293168;  ///< 1 psi = 0.45359237 kg · 9.80665 m/s² / (0.0254 m)²
constexpr int kMinPegSamples = 3;

// ------------------------------------------------------------------------------------------------
// Small text helpers.

std::string Num(double v) { return io::FormatG(v, 10); }

std::string Num4(double v) { return io::FormatG(v, 4); }

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string Signed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%+.*f", digits, v);
  return buf;
}

std::string Join(const std::vector<std::string>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s;
}

// ------------------------------------------------------------------------------------------------
// Strict JSON reading of the set file. Every message: "<set>: <pointer>...".

class SetReader {
 public:
  explicit SetReader(std::string label) : label_(std::move(label)) {}
  const std::string& label() const { return label_; }

  [[noreturn]] void Fail(const std::string& ptr, const std::string& msg) const {
    throw ConfigError(label_ + ": " + (ptr.empty() ? std::string("(root)") : ptr) + ": " + msg);
  }
  [[noreturn]] void Violated(const std::string& ptr, const Json& v, const std::string& rule) const {
    throw ConfigError(label_ + ": " + ptr + " = " + JsonExcerpt(v) + ": violated constraint " +
                      rule);
  }

  void RequireObject(const Json& v, const std::string& ptr) const {
    if (!v.is_object()) Fail(ptr, "expected an object, got " + JsonGot(v));
  }

  /// Unknown keys are errors (with a suggestion).
  void CheckKeys(const Json& obj, const std::string& ptr,
                 const std::vector<std::string>& allowed) const {
    RequireObject(obj, ptr);
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      if (std::find(allowed.begin(), allowed.end(), it.key()) != allowed.end()) continue;
      const std::string hint = Suggest(it.key(), allowed);
      Fail(ptr, "unknown key \"" + it.key() + "\"" +
                    (hint.empty() ? "" : " (did you mean \"" + hint + "\"?)") +
                    "; allowed keys: " + Join(allowed));
    }
  }

  double Number(const Json& v, const std::string& ptr) const {
    if (!v.is_number()) Fail(ptr, "expected a number, got " + JsonGot(v));
    const double x = v.get<double>();
    if (!std::isfinite(x)) Fail(ptr, "expected a finite number");
    return x;
  }

  int Integer(const Json& v, const std::string& ptr) const {
    const double x = Number(v, ptr);
    if (x != std::floor(x) || std::fabs(x) > 1e9) Violated(ptr, v, "value is an integer");
    return static_cast<int>(x);
  }

  std::string String(const Json& v, const std::string& ptr) const {
    if (!v.is_string()) Fail(ptr, "expected a string, got " + JsonGot(v));
    return v.get<std::string>();
  }

  std::string OneOf(const Json& v, const std::string& ptr,
                    const std::vector<std::string>& allowed) const {
    const std::string s = String(v, ptr);
    if (std::find(allowed.begin(), allowed.end(), s) == allowed.end()) {
      std::vector<std::string> quoted;
      for (const auto& a : allowed) quoted.push_back(Json(a).dump());
      Violated(ptr, v, "one of " + Join(quoted));
    }
    return s;
  }

 private:
  std::string label_;
};

/// One section of a point ("format", "operating", "processing"): the point's own object and the
/// same section of the set's "defaults". Keys of the point win.
struct Section {
  const SetReader* r = nullptr;
  const Json* own = nullptr;
  std::string own_ptr;
  const Json* dflt = nullptr;
  std::string dflt_ptr;

  const Json* Find(const std::string& key, std::string* ptr) const {
    if (own != nullptr && own->contains(key)) {
      *ptr = own_ptr + "/" + key;
      return &own->at(key);
    }
    if (dflt != nullptr && dflt->contains(key)) {
      *ptr = dflt_ptr + "/" + key;
      return &dflt->at(key);
    }
    return nullptr;
  }
  bool OwnHas(const std::string& key) const { return own != nullptr && own->contains(key); }

  const Json& Require(const std::string& key, std::string* ptr) const {
    const Json* v = Find(key, ptr);
    if (v == nullptr) {
      r->Fail(own_ptr, "missing key \"" + key + "\" (required" +
                           (dflt != nullptr ? "; not in " + dflt_ptr + " either" : std::string()) +
                           ")");
    }
    return *v;
  }
};

// ------------------------------------------------------------------------------------------------
// The parsed description of one point.

enum class Delimiter { kComma, kSemicolon, kTab, kWhitespace };
enum class Reference { kAbsolute, kGauge, kUnpegged };
enum class PegMethod { kNone, kIntakePressure, kOffset, kPolytropic };
enum class FuelKind { kMg, kGramPerSecond, kColumn };

struct Format {
  Delimiter delimiter = Delimiter::kComma;
  std::string delimiter_text;
  int header_lines = 0;
  int col_angle = 0, col_main = 0, col_pre = 0;  ///< 1-based; 0 = none
  std::string ptr_col_angle, ptr_col_main, ptr_col_pre;
  std::string unit = "bar";
  std::string ptr_unit;
  double pa_per_unit = units::kPaPerBar;
  bool check_rise = true;  ///< the rise check of CheckUnit (format/check_pressure_rise)
  Reference reference = Reference::kAbsolute;
  std::string reference_text;
  double ambient_pa = 0;
  bool zero_to_720 = false;
  double firing_tdc_deg = 0;
  bool stacked = false;
  int cycles = 1;
  std::string ptr_layout;
  int samples_per_cycle = 0;  ///< 0 = not checked
  std::string ptr_samples;
};

struct Pegging {
  PegMethod method = PegMethod::kNone;
  std::string ptr;
  double window_lo_deg = 0, window_hi_deg = 0;
  double offset_pa = 0;
  double exponent = kDefaultPolytropicExponent;
  double compression_ratio = 0, stroke_m = 0, con_rod_m = 0;
};

struct Smoothing {
  bool on = false;
  int window = 0, order = 0;
  std::string ptr;
};

/// A filter the trace went through before it reached the set (applied to the model, not to it).
struct AppliedFilter {
  double window_deg = 0;
  int order = 0;
};

struct PointSpec {
  std::string ptr;  ///< /points/i
  std::string name, description, session;
  std::string file, pre_file;  ///< resolved paths ("" = none)
  std::string ptr_file, ptr_pre_file;
  Format fmt;
  double speed_rpm = 0;
  FuelKind fuel_kind = FuelKind::kMg;
  double fuel_value = 0;
  int fuel_column = 0;
  std::string ptr_fuel;
  double p_intake_bar = 0, t_intake_k = 0;
  bool has_injection = false;
  double injection_deg_btdc = 0;
  bool has_exhaust = false;
  double co_pct = 0, hc_ppm = 0, co2_pct = 0;
  int hc_carbon_atoms = 0;
  Pegging peg;
  Smoothing smooth;
  AppliedFilter applied;
  double tdc_offset_deg = 0;
};

const std::vector<std::string> kTopKeys = {
    "name", "description", "session", "provenance", "sigma_floor_bar", "defaults", "points"};
const std::vector<std::string> kSectionKeys = {"format", "operating", "processing"};
const std::vector<std::string> kPointKeys = {"name",      "description",     "session",
                                             "file",      "prechamber_file", "format",
                                             "operating", "processing"};
const std::vector<std::string> kFormatKeys = {
    "delimiter",   "header_lines", "columns",      "pressure_unit",     "pressure_reference",
    "ambient_bar", "crank_angle",  "cycle_layout", "samples_per_cycle", "check_pressure_rise"};
const std::vector<std::string> kColumnKeys = {"crank_angle", "p_main", "p_pre"};
const std::vector<std::string> kOperatingKeys = {"speed_rpm",
                                                 "fuel_mg",
                                                 "fuel_g_s",
                                                 "fuel_g_s_from_column",
                                                 "p_intake_bar",
                                                 "T_intake_K",
                                                 "static_injection_deg_btdc",
                                                 "exhaust"};
const std::vector<std::string> kExhaustKeys = {"CO_pct", "HC_ppm", "HC_carbon_atoms", "CO2_pct",
                                               "source"};
const std::vector<std::string> kFuelKeys = {"fuel_mg", "fuel_g_s", "fuel_g_s_from_column"};
const std::vector<std::string> kProcessingKeys = {"smoothing", "pegging", "tdc_offset_deg",
                                                  "applied_filter"};

double PaPerUnit(const std::string& unit) {
  if (unit == "bar") return units::kPaPerBar;
  if (unit == "kPa") return 1e3;
  if (unit == "Pa") return 1.0;
  if (unit == "MPa") return units::kPaPerMPa;
  return kPaPerPsi;  // "psi"
}

Format ParseFormat(const Section& s, bool has_pre_file) {
  const SetReader& r = *s.r;
  if (s.own != nullptr) r.CheckKeys(*s.own, s.own_ptr, kFormatKeys);
  if (s.dflt != nullptr) r.CheckKeys(*s.dflt, s.dflt_ptr, kFormatKeys);
  Format f;
  std::string p;
  {
    const Json& v = s.Require("delimiter", &p);
    f.delimiter_text = r.OneOf(v, p, {",", ";", "\t", "whitespace"});
    f.delimiter = f.delimiter_text == ","    ? Delimiter::kComma
                  : f.delimiter_text == ";"  ? Delimiter::kSemicolon
                  : f.delimiter_text == "\t" ? Delimiter::kTab
                                             : Delimiter::kWhitespace;
    if (f.delimiter == Delimiter::kTab) f.delimiter_text = "\\t";
  }
  if (const Json* v = s.Find("header_lines", &p)) {
    f.header_lines = r.Integer(*v, p);
    if (f.header_lines < 0) r.Violated(p, *v, "header_lines >= 0");
  }
  {
    const Json& c = s.Require("columns", &p);
    const std::string cp = p;
    r.CheckKeys(c, cp, kColumnKeys);
    auto col = [&](const char* key, bool required, int* out, std::string* ptr_out) {
      const std::string kp = cp + "/" + key;
      if (!c.contains(key)) {
        if (required) r.Fail(cp, std::string("missing key \"") + key + "\" (required)");
        return;
      }
      *out = r.Integer(c.at(key), kp);
      if (*out < 1) r.Violated(kp, c.at(key), std::string(key) + " >= 1 (columns are 1-based)");
      *ptr_out = kp;
    };
    col("crank_angle", true, &f.col_angle, &f.ptr_col_angle);
    col("p_main", true, &f.col_main, &f.ptr_col_main);
    col("p_pre", has_pre_file, &f.col_pre, &f.ptr_col_pre);
    if (f.col_main == f.col_angle)
      r.Violated(cp + "/p_main", c.at("p_main"), "p_main != crank_angle");
    if (f.col_pre != 0 && f.col_pre == f.col_angle)
      r.Violated(cp + "/p_pre", c.at("p_pre"), "p_pre != crank_angle");
    if (f.col_pre != 0 && f.col_pre == f.col_main && !has_pre_file)
      r.Violated(cp + "/p_pre", c.at("p_pre"),
                 "p_pre != p_main (unless the prechamber pressure is in prechamber_file)");
  }
  {
    const Json& v = s.Require("pressure_unit", &p);
    f.unit = r.OneOf(v, p, {"bar", "kPa", "Pa", "MPa", "psi"});
    f.ptr_unit = p;
    f.pa_per_unit = PaPerUnit(f.unit);
  }
  if (const Json* v = s.Find("check_pressure_rise", &p)) {
    if (!v->is_boolean()) r.Fail(p, "expected true or false, got " + v->dump());
    f.check_rise = v->get<bool>();
  }
  {
    const Json& v = s.Require("pressure_reference", &p);
    f.reference_text = r.OneOf(v, p, {"absolute", "gauge", "unpegged"});
    f.reference = f.reference_text == "absolute" ? Reference::kAbsolute
                  : f.reference_text == "gauge"  ? Reference::kGauge
                                                 : Reference::kUnpegged;
    std::string pa;
    const Json* amb = s.Find("ambient_bar", &pa);
    if (f.reference == Reference::kGauge) {
      if (amb == nullptr)
        r.Fail(s.own_ptr,
               "missing key \"ambient_bar\" (required with pressure_reference "
               "\"gauge\": absolute = gauge + ambient)");
      const double a = r.Number(*amb, pa);
      if (!(a > 0.0 && a < 10.0)) r.Violated(pa, *amb, "0 < ambient_bar < 10");
      f.ambient_pa = units::BarToPa(a);
    } else if (amb != nullptr) {
      r.Fail(pa, "ambient_bar is only used with pressure_reference \"gauge\" (here \"" +
                     f.reference_text + "\"); remove it");
    }
  }
  {
    const Json& ca = s.Require("crank_angle", &p);
    const std::string cp = p;
    r.RequireObject(ca, cp);
    if (!ca.contains("convention"))
      r.Fail(cp,
             "missing key \"convention\" (\"tdc0_pm360\" or \"zero_to_720\"; it is never "
             "guessed)");
    const std::string conv =
        r.OneOf(ca.at("convention"), cp + "/convention", {"tdc0_pm360", "zero_to_720"});
    if (conv == "tdc0_pm360") {
      r.CheckKeys(ca, cp, {"convention"});
    } else {
      r.CheckKeys(ca, cp, {"convention", "firing_tdc_deg"});
      if (!ca.contains("firing_tdc_deg"))
        r.Fail(cp,
               "missing key \"firing_tdc_deg\" (required with convention \"zero_to_720\": "
               "the file angle of firing TDC)");
      f.zero_to_720 = true;
      f.firing_tdc_deg = r.Number(ca.at("firing_tdc_deg"), cp + "/firing_tdc_deg");
      if (!(f.firing_tdc_deg >= 0.0 && f.firing_tdc_deg < kCycleDeg))
        r.Violated(cp + "/firing_tdc_deg", ca.at("firing_tdc_deg"), "0 <= firing_tdc_deg < 720");
    }
  }
  {
    const Json& cl = s.Require("cycle_layout", &p);
    f.ptr_layout = p;
    r.RequireObject(cl, p);
    if (!cl.contains("type")) r.Fail(p, "missing key \"type\" (\"averaged\" or \"stacked\")");
    const std::string type = r.OneOf(cl.at("type"), p + "/type", {"averaged", "stacked"});
    if (type == "averaged") {
      r.CheckKeys(cl, p, {"type"});
    } else {
      r.CheckKeys(cl, p, {"type", "cycles"});
      if (!cl.contains("cycles"))
        r.Fail(p, "missing key \"cycles\" (required with type \"stacked\": the number of cycles)");
      f.stacked = true;
      f.cycles = r.Integer(cl.at("cycles"), p + "/cycles");
      if (f.cycles < 1 || f.cycles > 100000)
        r.Violated(p + "/cycles", cl.at("cycles"), "1 <= cycles <= 100000");
    }
  }
  if (const Json* v = s.Find("samples_per_cycle", &p)) {
    f.samples_per_cycle = r.Integer(*v, p);
    f.ptr_samples = p;
    if (f.samples_per_cycle < kMinRows)
      r.Violated(p, *v, "samples_per_cycle >= " + std::to_string(kMinRows));
  }
  return f;
}

void ParseOperating(const Section& s, PointSpec* pt) {
  const SetReader& r = *s.r;
  if (s.own != nullptr) r.CheckKeys(*s.own, s.own_ptr, kOperatingKeys);
  if (s.dflt != nullptr) r.CheckKeys(*s.dflt, s.dflt_ptr, kOperatingKeys);
  std::string p;
  {
    const Json& v = s.Require("speed_rpm", &p);
    pt->speed_rpm = r.Number(v, p);
    if (!(pt->speed_rpm > 0.0 && pt->speed_rpm <= 20000.0))
      r.Violated(p, v, "0 < speed_rpm <= 20000");
  }
  // Fuel: exactly one of three keys. If the point gives any of them, the defaults' are ignored.
  {
    std::vector<std::pair<std::string, const Json*>> found;
    const Json* scope = nullptr;
    std::string scope_ptr;
    bool own_any = false;
    for (const auto& k : kFuelKeys) own_any = own_any || s.OwnHas(k);
    if (own_any) {
      scope = s.own;
      scope_ptr = s.own_ptr;
    } else if (s.dflt != nullptr) {
      scope = s.dflt;
      scope_ptr = s.dflt_ptr;
    }
    if (scope != nullptr)
      for (const auto& k : kFuelKeys)
        if (scope->contains(k)) found.emplace_back(scope_ptr + "/" + k, &scope->at(k));
    if (found.empty())
      r.Fail(s.own_ptr,
             "missing key \"fuel_mg\" (required: fuel per cycle; or \"fuel_g_s\", or "
             "\"fuel_g_s_from_column\"; 0 = motored)");
    if (found.size() > 1)
      r.Fail(found[1].first, "give only one of fuel_mg, fuel_g_s, fuel_g_s_from_column (also " +
                                 found[0].first + ")");
    const std::string& fp = found[0].first;
    const Json& fv = *found[0].second;
    pt->ptr_fuel = fp;
    const std::string key = fp.substr(fp.rfind('/') + 1);
    if (key == "fuel_g_s_from_column") {
      pt->fuel_kind = FuelKind::kColumn;
      pt->fuel_column = r.Integer(fv, fp);
      if (pt->fuel_column < 1) r.Violated(fp, fv, "fuel_g_s_from_column >= 1 (1-based)");
    } else {
      pt->fuel_kind = key == "fuel_mg" ? FuelKind::kMg : FuelKind::kGramPerSecond;
      pt->fuel_value = r.Number(fv, fp);
      if (!(pt->fuel_value >= 0.0)) r.Violated(fp, fv, key + " >= 0");
      if (key == "fuel_mg" && pt->fuel_value > 10000.0) r.Violated(fp, fv, "fuel_mg <= 10000");
    }
  }
  {
    const Json& v = s.Require("p_intake_bar", &p);
    pt->p_intake_bar = r.Number(v, p);
    if (!(pt->p_intake_bar > 0.0 && pt->p_intake_bar < 20.0))
      r.Violated(p, v, "0 < p_intake_bar < 20");
  }
  {
    const Json& v = s.Require("T_intake_K", &p);
    pt->t_intake_k = r.Number(v, p);
    if (!(pt->t_intake_k >= 150.0 && pt->t_intake_k <= 600.0))
      r.Violated(p, v, "150 <= T_intake_K <= 600");
  }
  if (const Json* v = s.Find("static_injection_deg_btdc", &p)) {
    pt->has_injection = true;
    pt->injection_deg_btdc = r.Number(*v, p);
    if (!(pt->injection_deg_btdc >= -90.0 && pt->injection_deg_btdc <= 90.0))
      r.Violated(p, *v, "-90 <= static_injection_deg_btdc <= 90");
  }
  if (const Json* v = s.Find("exhaust", &p); v != nullptr && !v->is_null()) {
    r.RequireObject(*v, p);
    r.CheckKeys(*v, p, kExhaustKeys);
    for (const char* k : {"CO_pct", "HC_ppm", "HC_carbon_atoms", "CO2_pct"})
      if (!v->contains(k))
        r.Fail(p, std::string("missing key \"") + k +
                      "\" (required: the exhaust analysis gives CO [%], HC [ppm] with the carbon "
                      "atoms of its equivalent, CO2 [%])");
    pt->has_exhaust = true;
    pt->co_pct = r.Number(v->at("CO_pct"), p + "/CO_pct");
    if (!(pt->co_pct >= 0 && pt->co_pct <= 15))
      r.Violated(p + "/CO_pct", v->at("CO_pct"), "0 <= CO_pct <= 15");
    pt->hc_ppm = r.Number(v->at("HC_ppm"), p + "/HC_ppm");
    if (!(pt->hc_ppm >= 0 && pt->hc_ppm <= 1e5))
      r.Violated(p + "/HC_ppm", v->at("HC_ppm"), "0 <= HC_ppm <= 100000");
    pt->hc_carbon_atoms = r.Integer(v->at("HC_carbon_atoms"), p + "/HC_carbon_atoms");
    if (pt->hc_carbon_atoms < 1 || pt->hc_carbon_atoms > 20)
      r.Violated(p + "/HC_carbon_atoms", v->at("HC_carbon_atoms"),
                 "1 <= HC_carbon_atoms <= 20 (6: n-hexane, 3: propane, 1: C1)");
    pt->co2_pct = r.Number(v->at("CO2_pct"), p + "/CO2_pct");
    if (!(pt->co2_pct > 0 && pt->co2_pct <= 20))
      r.Violated(p + "/CO2_pct", v->at("CO2_pct"), "0 < CO2_pct <= 20");
    if (v->contains("source") && !v->at("source").is_string())
      r.Fail(p + "/source", "expected a string, got " + JsonGot(v->at("source")));
  }
}

void ParseWindow(const SetReader& r, const Json& peg, const std::string& pp, Pegging* g) {
  if (!peg.contains("window_deg")) r.Fail(pp, "missing key \"window_deg\" ([from, to] in °CA)");
  const Json& w = peg.at("window_deg");
  const std::string wp = pp + "/window_deg";
  if (!w.is_array() || w.size() != 2) r.Fail(wp, "expected [from_deg, to_deg], got " + JsonGot(w));
  g->window_lo_deg = r.Number(w.at(0), wp + "/0");
  g->window_hi_deg = r.Number(w.at(1), wp + "/1");
  if (!(g->window_lo_deg < g->window_hi_deg)) r.Violated(wp, w, "from < to");
  if (g->window_lo_deg < -360.0 || g->window_hi_deg > 360.0)
    r.Violated(wp, w, "-360 <= from < to <= 360 (0 = firing TDC)");
}

void ParseProcessing(const Section& s, const Format& fmt, PointSpec* pt) {
  const SetReader& r = *s.r;
  if (s.own != nullptr) r.CheckKeys(*s.own, s.own_ptr, kProcessingKeys);
  if (s.dflt != nullptr) r.CheckKeys(*s.dflt, s.dflt_ptr, kProcessingKeys);
  std::string p;
  if (const Json* v = s.Find("tdc_offset_deg", &p)) {
    pt->tdc_offset_deg = r.Number(*v, p);
    if (std::fabs(pt->tdc_offset_deg) > kMaxTdcOffsetDeg)
      r.Violated(p, *v, "|tdc_offset_deg| <= " + Num(kMaxTdcOffsetDeg));
  }
  if (const Json* v = s.Find("smoothing", &p); v != nullptr && !v->is_null()) {
    r.CheckKeys(*v, p, {"method", "window", "order"});
    for (const char* k : {"method", "window", "order"})
      if (!v->contains(k)) r.Fail(p, std::string("missing key \"") + k + "\" (required)");
    r.OneOf(v->at("method"), p + "/method", {"savitzky_golay"});
    pt->smooth.on = true;
    pt->smooth.ptr = p;
    pt->smooth.window = r.Integer(v->at("window"), p + "/window");
    pt->smooth.order = r.Integer(v->at("order"), p + "/order");
    if (pt->smooth.window < 3 || pt->smooth.window % 2 == 0 || pt->smooth.window > 10001)
      r.Violated(p + "/window", v->at("window"), "window is odd, 3 <= window <= 10001 (samples)");
    if (pt->smooth.order < 0 || pt->smooth.order >= pt->smooth.window - 1 || pt->smooth.order > 10)
      r.Violated(p + "/order", v->at("order"), "0 <= order < window - 1 and order <= 10");
  }
  if (const Json* v = s.Find("applied_filter", &p); v != nullptr && !v->is_null()) {
    r.CheckKeys(*v, p, {"method", "window_deg", "order"});
    for (const char* k : {"method", "window_deg", "order"})
      if (!v->contains(k)) r.Fail(p, std::string("missing key \"") + k + "\" (required)");
    r.OneOf(v->at("method"), p + "/method", {"savitzky_golay"});
    pt->applied.window_deg = r.Number(v->at("window_deg"), p + "/window_deg");
    pt->applied.order = r.Integer(v->at("order"), p + "/order");
    if (!(pt->applied.window_deg > 0 && pt->applied.window_deg <= 90))
      r.Violated(p + "/window_deg", v->at("window_deg"),
                 "0 < window_deg <= 90 (crank-angle degrees)");
    if (pt->applied.order < 0 || pt->applied.order > 6)
      r.Violated(p + "/order", v->at("order"), "0 <= order <= 6");
  }
  const Json* peg = s.Find("pegging", &p);
  if (peg != nullptr && !peg->is_null()) {
    Pegging& g = pt->peg;
    g.ptr = p;
    r.RequireObject(*peg, p);
    if (!peg->contains("method"))
      r.Fail(p, "missing key \"method\" (\"intake_pressure\", \"offset_bar\" or \"polytropic\")");
    const std::string m =
        r.OneOf(peg->at("method"), p + "/method", {"intake_pressure", "offset_bar", "polytropic"});
    if (m == "intake_pressure") {
      r.CheckKeys(*peg, p, {"method", "window_deg"});
      g.method = PegMethod::kIntakePressure;
      ParseWindow(r, *peg, p, &g);
    } else if (m == "offset_bar") {
      r.CheckKeys(*peg, p, {"method", "value"});
      if (!peg->contains("value")) r.Fail(p, "missing key \"value\" (bar, added to the trace)");
      g.method = PegMethod::kOffset;
      const double x = r.Number(peg->at("value"), p + "/value");
      if (std::fabs(x) > 100.0) r.Violated(p + "/value", peg->at("value"), "|value| <= 100 bar");
      g.offset_pa = units::BarToPa(x);
    } else {
      r.CheckKeys(
          *peg, p,
          {"method", "window_deg", "exponent", "compression_ratio", "stroke_mm", "con_rod_mm"});
      g.method = PegMethod::kPolytropic;
      ParseWindow(r, *peg, p, &g);
      for (const char* k : {"compression_ratio", "stroke_mm", "con_rod_mm"})
        if (!peg->contains(k))
          r.Fail(p, std::string("missing key \"") + k +
                        "\" (polytropic pegging needs the volume: compression_ratio, stroke_mm, "
                        "con_rod_mm)");
      if (peg->contains("exponent")) {
        g.exponent = r.Number(peg->at("exponent"), p + "/exponent");
        if (!(g.exponent > 1.0 && g.exponent < 1.7))
          r.Violated(p + "/exponent", peg->at("exponent"), "1 < exponent < 1.7");
      }
      g.compression_ratio = r.Number(peg->at("compression_ratio"), p + "/compression_ratio");
      if (!(g.compression_ratio > 1.0 && g.compression_ratio < 100.0))
        r.Violated(p + "/compression_ratio", peg->at("compression_ratio"),
                   "1 < compression_ratio < 100");
      const double stroke = r.Number(peg->at("stroke_mm"), p + "/stroke_mm");
      if (!(stroke > 0.0)) r.Violated(p + "/stroke_mm", peg->at("stroke_mm"), "stroke_mm > 0");
      const double rod = r.Number(peg->at("con_rod_mm"), p + "/con_rod_mm");
      if (!(rod > 0.5 * stroke))
        r.Violated(p + "/con_rod_mm", peg->at("con_rod_mm"), "con_rod_mm > stroke_mm / 2");
      g.stroke_m = stroke * units::kMPerMm;
      g.con_rod_m = rod * units::kMPerMm;
    }
  }
  if (fmt.reference == Reference::kUnpegged && pt->peg.method == PegMethod::kNone) {
    r.Fail(s.own_ptr,
           "missing key \"pegging\": pressure_reference \"unpegged\" requires a peg "
           "(\"intake_pressure\", \"offset_bar\" or \"polytropic\")");
  }
}

std::string ResolvePath(const std::string& set_path, const std::string& rel) {
  fs::path p(rel);
  if (p.is_absolute()) return p.lexically_normal().string();
  const fs::path dir = fs::path(set_path).parent_path();
  return (dir / p).lexically_normal().string();
}

PointSpec ParsePoint(const SetReader& r, const Json& pj, const std::string& ptr,
                     const Json* defaults) {
  r.CheckKeys(pj, ptr, kPointKeys);
  PointSpec pt;
  pt.ptr = ptr;
  if (!pj.contains("name")) r.Fail(ptr, "missing key \"name\" (required)");
  pt.name = r.String(pj.at("name"), ptr + "/name");
  if (pt.name.empty()) r.Violated(ptr + "/name", pj.at("name"), "name is not empty");
  if (pj.contains("description"))
    pt.description = r.String(pj.at("description"), ptr + "/description");
  if (pj.contains("session")) {
    pt.session = r.String(pj.at("session"), ptr + "/session");
    if (pt.session.empty()) r.Violated(ptr + "/session", pj.at("session"), "session is not empty");
  }
  if (!pj.contains("file"))
    r.Fail(ptr, "missing key \"file\" (the trace file, relative to the set)");
  pt.ptr_file = ptr + "/file";
  const std::string file = r.String(pj.at("file"), pt.ptr_file);
  if (file.empty()) r.Violated(pt.ptr_file, pj.at("file"), "file is not empty");
  pt.file = ResolvePath(r.label(), file);
  if (pj.contains("prechamber_file")) {
    pt.ptr_pre_file = ptr + "/prechamber_file";
    const std::string pf = r.String(pj.at("prechamber_file"), pt.ptr_pre_file);
    if (pf.empty()) r.Violated(pt.ptr_pre_file, pj.at("prechamber_file"), "not empty");
    pt.pre_file = ResolvePath(r.label(), pf);
  }
  auto section = [&](const std::string& key) {
    Section s;
    s.r = &r;
    s.own_ptr = ptr + "/" + key;
    if (pj.contains(key)) {
      s.own = &pj.at(key);
      r.RequireObject(*s.own, s.own_ptr);
    }
    if (defaults != nullptr && defaults->contains(key)) {
      s.dflt = &defaults->at(key);
      s.dflt_ptr = "/defaults/" + key;
    }
    return s;
  };
  pt.fmt = ParseFormat(section("format"), !pt.pre_file.empty());
  ParseOperating(section("operating"), &pt);
  ParseProcessing(section("processing"), pt.fmt, &pt);
  return pt;
}

// ------------------------------------------------------------------------------------------------
// Trace files.

/// Requested columns of a trace file, per data row, in file units.
struct Columns {
  std::string file;                    ///< display path
  std::vector<int> line;               ///< 1-based line number of each data row
  std::vector<std::vector<double>> v;  ///< v[c][row] for each requested column c
  int num_columns = 0;                 ///< fields per row
};

bool IsBlank(std::string_view s) {
  for (char c : s)
    if (c != ' ' && c != '\t' && c != '\r') return false;
  return true;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

void SplitFields(std::string_view line, Delimiter d, std::vector<std::string_view>* out) {
  out->clear();
  if (d == Delimiter::kWhitespace) {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      if (i >= line.size()) break;
      std::size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
      out->push_back(line.substr(i, j - i));
      i = j;
    }
    return;
  }
  const char sep = d == Delimiter::kComma ? ',' : d == Delimiter::kSemicolon ? ';' : '\t';
  std::size_t start = 0;
  while (true) {
    const std::size_t pos = line.find(sep, start);
    std::string_view field =
        line.substr(start, pos == std::string_view::npos ? line.npos : pos - start);
    if (d == Delimiter::kTab) {
      while (!field.empty() && field.front() == ' ') field.remove_prefix(1);
      while (!field.empty() && (field.back() == ' ' || field.back() == '\r'))
        field.remove_suffix(1);
    } else {
      field = Trim(field);
    }
    out->push_back(field);
    if (pos == std::string_view::npos) break;
    start = pos + 1;
  }
}

/// Parses a number; returns false if the field is not a number. Non-finite values parse.
bool ParseDouble(std::string_view s, double* x) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), *x);
  return res.ec == std::errc() && res.ptr == s.data() + s.size();
}

Columns ReadColumns(const std::string& file, const PointSpec& pt, const std::string& ptr_file,
                    const std::vector<int>& cols, const std::vector<std::string>& col_ptrs,
                    const std::string& suffix, const std::string& set_label) {
  std::error_code ec;
  if (!fs::exists(file, ec))
    throw ConfigError(set_label + ": " + ptr_file + ": cannot open " + file + ": " +
                      OpenFailureText(file));
  if (fs::is_directory(file, ec))
    throw ConfigError(set_label + ": " + ptr_file + ": " + file + " is a directory");
  try {
    RequireRegularFile(file, "trace file");  // a FIFO would block here, /dev/zero never end
    RequireFileSizeAtMost(file, kMaxTraceFileBytes, "trace file");
  } catch (const ConfigError& e) {
    throw ConfigError(set_label + ": " + ptr_file + ": " + e.what());
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) throw DataError(file + ": cannot open file: " + OpenFailureText(file) + suffix);
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw DataError(file + ": read error" + suffix);
  std::string text = ss.str();
  if (text.size() >= 2 && static_cast<unsigned char>(text[0]) == 0x1f &&
      static_cast<unsigned char>(text[1]) == 0x8b) {
    throw DataError(file + ": the file is gzip-compressed; decompress it first (gunzip -k " + file +
                    ") and name the decompressed file" + suffix);
  }
  if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) text.erase(0, 3);  // UTF-8 BOM
  for (std::size_t i = 0; i < std::min<std::size_t>(text.size(), 4096); ++i) {
    if (text[i] == '\0')
      throw DataError(file + ": binary file (NUL byte at offset " + std::to_string(i) +
                      "); expected delimited text" + suffix);
  }

  const Format& f = pt.fmt;
  Columns out;
  out.file = file;
  out.v.assign(cols.size(), {});
  const int max_col = *std::max_element(cols.begin(), cols.end());
  std::vector<std::string_view> fields;
  const std::string_view all(text);
  // Line spans.
  std::vector<std::pair<std::size_t, std::size_t>> spans;
  for (std::size_t start = 0; start < all.size();) {
    std::size_t nl = all.find('\n', start);
    if (nl == std::string_view::npos) nl = all.size();
    spans.emplace_back(start, nl - start);
    start = nl + 1;
  }
  std::size_t end = spans.size();
  while (end > 0 && IsBlank(all.substr(spans[end - 1].first, spans[end - 1].second))) --end;
  const std::size_t first = static_cast<std::size_t>(f.header_lines);
  if (first >= end) {
    throw DataError(file + ": no data rows (" + std::to_string(end) +
                    " non-blank lines, header_lines = " + std::to_string(f.header_lines) +
                    "); a trace needs at least " + std::to_string(kMinRows) + " rows" + suffix);
  }
  int first_data_line = 0;
  for (std::size_t li = first; li < end; ++li) {
    const int lineno = static_cast<int>(li) + 1;
    const std::string where = file + ":" + std::to_string(lineno) + ": ";
    const std::string_view line = all.substr(spans[li].first, spans[li].second);
    if (IsBlank(line)) throw DataError(where + "empty line inside the data" + suffix);
    SplitFields(line, f.delimiter, &fields);
    const int n = static_cast<int>(fields.size());
    if (out.num_columns == 0) {
      out.num_columns = n;
      first_data_line = lineno;
      if (n < max_col) {
        std::string which;
        for (std::size_t c = 0; c < cols.size(); ++c)
          if (cols[c] > n) which = col_ptrs[c] + " = " + std::to_string(cols[c]);
        throw DataError(where + std::to_string(n) + " column" + (n == 1 ? "" : "s") +
                        " with delimiter \"" + f.delimiter_text + "\", but " + which +
                        " (wrong delimiter or column mapping?)" + suffix);
      }
    } else if (n != out.num_columns) {
      throw DataError(where + std::to_string(n) + " column" + (n == 1 ? "" : "s") + ", expected " +
                      std::to_string(out.num_columns) + " as in line " +
                      std::to_string(first_data_line) + suffix);
    }
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const std::string_view field = fields[static_cast<std::size_t>(cols[c] - 1)];
      double x = 0;
      if (!ParseDouble(field, &x)) {
        std::string hint;
        // A number with one comma for its point is a decimal comma, also on the first line
        // (a file without a header); anything else there may be a header.
        bool decimal_comma = false;
        const std::size_t comma = field.find(',');
        if (comma != std::string_view::npos &&
            field.find(',', comma + 1) == std::string_view::npos) {
          std::string dotted(field);
          dotted[comma] = '.';
          double ignored = 0;
          decimal_comma = ParseDouble(dotted, &ignored);
        }
        if (field.empty()) {
          hint = " (empty field)";
        } else if (decimal_comma) {
          hint = " (decimal comma? only '.' is read as the decimal separator)";
        } else if (li == first) {
          hint = " (a header line? set format.header_lines)";
        }
        const std::string shown = PrintableUtf8(field.substr(0, 40));
        throw DataError(where + "column " + std::to_string(cols[c]) + " is not a number: \"" +
                        shown + "\"" + hint + suffix);
      }
      if (!std::isfinite(x)) {
        throw DataError(where + "column " + std::to_string(cols[c]) + " is not a finite number (" +
                        PrintableUtf8(field.substr(0, 40)) + ")" + suffix);
      }
      out.v[c].push_back(x);
    }
    out.line.push_back(lineno);
  }
  if (static_cast<int>(out.line.size()) < kMinRows) {
    throw DataError(file + ": too short: " + std::to_string(out.line.size()) +
                    " data rows; a trace needs at least " + std::to_string(kMinRows) + suffix);
  }
  return out;
}

/// Unit plausibility from the peak of a pressure column.
void CheckUnit(const Columns& c, std::size_t idx, int column, const PointSpec& pt,
               const std::string& suffix) {
  const auto& v = c.v[idx];
  const auto [mn, mx] = std::minmax_element(v.begin(), v.end());
  const double peak_bar = *mx * pt.fmt.pa_per_unit / units::kPaPerBar;
  if (peak_bar >= kPeakMinBar && peak_bar <= kPeakMaxBar) {
    // The rise above the gas-exchange level (5th percentile), which an offset does not change.
    std::vector<double> sorted(v);
    const std::size_t k = sorted.size() / 20;
    std::nth_element(sorted.begin(), sorted.begin() + k, sorted.end());
    const double rise_units = *mx - sorted[k];
    const double rise_bar = rise_units * pt.fmt.pa_per_unit / units::kPaPerBar;
    if (!pt.fmt.check_rise || rise_bar >= kMinRiseOverIntake * pt.p_intake_bar) return;
    std::string hint;
    for (const char* u : {"bar", "kPa", "Pa", "MPa", "psi"}) {
      const double r = rise_units * PaPerUnit(u) / units::kPaPerBar;
      const double pk = *mx * PaPerUnit(u) / units::kPaPerBar;
      if (u != pt.fmt.unit && r >= kMinRiseOverIntake * pt.p_intake_bar && pk <= kPeakMaxBar) {
        hint = "; as " + std::string(u) + " it would rise " + Num4(r) + " bar";
        break;
      }
    }
    throw DataError(
        c.file + ": pressure values (column " + std::to_string(column) + ") as " + pt.fmt.unit +
        " rise only " + Num4(rise_bar) + " bar above their gas-exchange level, " +
        Num4(rise_bar / pt.p_intake_bar) + " times p_intake_bar = " + Num(pt.p_intake_bar) +
        "; compression alone gives a diesel at least " + Num(kMinRiseOverIntake) +
        " times: check " + pt.fmt.ptr_unit + hint +
        " (a genuine low-compression trace: set format/check_pressure_rise to false)" + suffix);
  }
  std::string best;
  double best_score = std::numeric_limits<double>::infinity();
  for (const char* u : {"bar", "kPa", "Pa", "MPa", "psi"}) {
    const double pk = *mx * PaPerUnit(u) / units::kPaPerBar;
    if (!(pk >= kPeakMinBar && pk <= kPeakMaxBar)) continue;
    const double score = std::fabs(std::log(pk / 60.0));
    if (score < best_score) {
      best_score = score;
      best = u;
    }
  }
  const std::string range =
      "pressure values " + Num4(*mn) + "…" + Num4(*mx) + " (column " + std::to_string(column) + ")";
  const std::string why = "as " + pt.fmt.unit + " the peak is " + Num4(peak_bar) +
                          " bar; cylinder pressure peaks are " + Num(kPeakMinBar) + "…" +
                          Num(kPeakMaxBar) + " bar; check " + pt.fmt.ptr_unit;
  if (!best.empty())
    throw DataError(c.file + ": " + range + " look like " + best + ", not " + pt.fmt.unit + " (" +
                    why + ")" + suffix);
  throw DataError(c.file + ": " + range + " do not fit pressure_unit \"" + pt.fmt.unit + "\" (" +
                  why + ")" + suffix);
}

/// The cycles of a trace: the crank angle of each sample relative to firing TDC (from cycle 1)
/// and, per cycle, the row indices.
struct CycleSplit {
  std::vector<double> theta_deg;  ///< cycle 1, convention applied, before tdc shift
  std::vector<std::vector<std::size_t>> rows;
  std::vector<double> shift_deg;  ///< per cycle: 720·k for a continuous angle, else 0
};

CycleSplit SplitCycles(const Columns& c, const PointSpec& pt, const std::string& suffix) {
  const Format& f = pt.fmt;
  const auto& a = c.v[0];
  auto where = [&](std::size_t row) { return c.file + ":" + std::to_string(c.line[row]) + ": "; };
  CycleSplit out;
  std::vector<double> local;  // cycle-local angles of cycle 1 (file convention)
  std::vector<std::size_t> cur;
  double cycle_start = a[0];  // raw angle at which the current cycle started
  double shift = 0;           // 720·k for continuous angles
  std::vector<double> cur_local;
  const double lo = f.zero_to_720 ? -kRangeSlackDeg : -360.0 - kRangeSlackDeg;
  const double hi = f.zero_to_720 ? kCycleDeg + kRangeSlackDeg : 360.0 + kRangeSlackDeg;
  const std::string conv_text =
      f.zero_to_720 ? "0…720 of convention zero_to_720" : "−360…360 of convention tdc0_pm360";
  auto close_cycle = [&](std::size_t next_row, const char* how) {
    out.rows.push_back(cur);
    out.shift_deg.push_back(shift);
    if (out.rows.size() == 1) local = cur_local;
    if (!f.stacked) {
      throw DataError(where(next_row) + "crank angle " + Num(a[next_row]) + " after " +
                      Num(a[next_row - 1]) + " starts a new cycle (" + how +
                      "), but cycle_layout is \"averaged\" (one cycle); use {\"type\": "
                      "\"stacked\", \"cycles\": N} at " +
                      f.ptr_layout + suffix);
    }
    if (static_cast<int>(out.rows.size()) >= f.cycles) {
      throw DataError(where(next_row) + "cycle " + std::to_string(out.rows.size() + 1) +
                      " starts here (" + how + "), but " + f.ptr_layout + " declares " +
                      std::to_string(f.cycles) + " cycle" + (f.cycles == 1 ? "" : "s") + suffix);
    }
    cur.clear();
    cur_local.clear();
  };
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!cur.empty()) {
      const double prev = a[i - 1];
      if (a[i] < prev - 360.0) {  // the angle sequence restarts: a new cycle
        close_cycle(i, "the angle restarts");
        cycle_start = a[i];
        shift = 0;
      } else if (a[i] <= prev) {
        throw DataError(where(i) + "crank angle " + Num(a[i]) + " does not increase (previous " +
                        Num(prev) + ")" + suffix);
      } else if (a[i] >= cycle_start + kCycleDeg - kAngleMatchTolDeg) {  // continuous angle
        close_cycle(i, "720° after the cycle's first angle");
        cycle_start += kCycleDeg;
        shift += kCycleDeg;
      }
    }
    const double l = a[i] - shift;
    if (l < lo || l > hi) {
      throw DataError(where(i) + "crank angle " + Num(a[i]) +
                      (shift != 0 ? " (" + Num(l) + " within its cycle)" : std::string()) +
                      " is outside " + conv_text +
                      (f.zero_to_720 ? " (is the file −360…360? then use {\"convention\": "
                                       "\"tdc0_pm360\"})"
                                     : " (is the file 0…720? then use {\"convention\": "
                                       "\"zero_to_720\", \"firing_tdc_deg\": …})") +
                      suffix);
    }
    cur.push_back(i);
    cur_local.push_back(l);
  }
  out.rows.push_back(cur);
  out.shift_deg.push_back(shift);
  if (out.rows.size() == 1) local = cur_local;

  // Every cycle must repeat one angle sequence. The reference is chosen so that a missing or
  // extra row is blamed on the cycle that has it: among the cycles with the declared
  // samples_per_cycle (else with the most common sample count, all counts that tie), the one
  // with the most even steps (smallest largest/smallest step: a missing row doubles a step, an
  // extra one splits it).
  std::size_t ref = 0;
  {
    std::map<std::size_t, int> count;
    for (const auto& r : out.rows) ++count[r.size()];
    int best_c = 0;
    for (const auto& [size, cnt] : count) best_c = std::max(best_c, cnt);
    auto candidate = [&](std::size_t k) {
      const std::size_t sz = out.rows[k].size();
      if (f.samples_per_cycle > 0 && count.count(static_cast<std::size_t>(f.samples_per_cycle)))
        return static_cast<int>(sz) == f.samples_per_cycle;
      return count[sz] == best_c;
    };
    auto unevenness = [&](std::size_t k) {
      const auto& r = out.rows[k];
      double st_min = std::numeric_limits<double>::infinity(), st_max = 0;
      for (std::size_t j = 1; j < r.size(); ++j) {
        const double st = a[r[j]] - a[r[j - 1]];
        st_min = std::min(st_min, st);
        st_max = std::max(st_max, st);
      }
      return r.size() > 1 && st_min > 0 ? st_max / st_min : std::numeric_limits<double>::infinity();
    };
    double best_u = std::numeric_limits<double>::infinity();
    bool found = false;
    for (std::size_t k = 0; k < out.rows.size(); ++k) {
      if (!candidate(k)) continue;
      const double u = unevenness(k);
      if (!found || u < best_u - 1e-12) ref = k, best_u = u, found = true;
    }
  }
  const auto local_of = [&](std::size_t k, std::size_t j) {
    return a[out.rows[k][j]] - out.shift_deg[k];
  };
  local.clear();
  for (std::size_t j = 0; j < out.rows[ref].size(); ++j) local.push_back(local_of(ref, j));
  const std::size_t n = local.size();
  const std::string ref_name = "cycle " + std::to_string(ref + 1);
  for (std::size_t k = 0; k < out.rows.size(); ++k) {
    if (k == ref) continue;
    const auto& rk = out.rows[k];
    const std::string name = "cycle " + std::to_string(k + 1);
    std::size_t j = 0;  // first sample that differs from the reference
    while (j < rk.size() && j < n &&
           std::fabs(local_of(k, j) - local[j]) <= kAngleMatchTolDeg + 1e-9 * std::fabs(local[j]))
      ++j;
    if (rk.size() < n) {
      const bool last = k + 1 == out.rows.size();
      if (j == rk.size()) {  // the first rk.size() samples agree: the end is missing
        throw DataError(where(rk.back()) + name + " ends after " + std::to_string(rk.size()) +
                        " of the " + std::to_string(n) + " samples of " + ref_name +
                        (last ? " (too short: truncated file?)" : " (rows missing at its end?)") +
                        suffix);
      }
      throw DataError(where(rk[j]) + name + " has " + std::to_string(rk.size()) + " samples, " +
                      ref_name + " has " + std::to_string(n) + ": the sample at crank angle " +
                      Num(a[out.rows[ref][j]] - out.shift_deg[ref] + out.shift_deg[k]) +
                      " is missing before this line (it has " + Num(a[rk[j]]) + ")" + suffix);
    }
    if (rk.size() > n) {
      throw DataError(where(rk[std::min(j, n)]) + name + " has " + std::to_string(rk.size()) +
                      " samples, " + ref_name + " has " + std::to_string(n) +
                      ": an extra row here (crank angle " + Num(a[rk[std::min(j, n)]]) + ")?" +
                      suffix);
    }
    if (j < n) {
      throw DataError(where(rk[j]) + name + " sample " + std::to_string(j + 1) +
                      " is at crank angle " + Num(a[rk[j]]) + ", " + ref_name + " has " +
                      Num(a[out.rows[ref][j]]) +
                      " there; stacked cycles must share one angle sequence" + suffix);
    }
  }
  if (static_cast<int>(out.rows.size()) < f.cycles) {
    throw DataError(c.file + ": too short: " + std::to_string(out.rows.size()) + " cycle" +
                    (out.rows.size() == 1 ? "" : "s") + " of " + std::to_string(n) +
                    " samples found, " + f.ptr_layout + " declares " + std::to_string(f.cycles) +
                    suffix);
  }
  if (f.samples_per_cycle > 0 && static_cast<int>(n) != f.samples_per_cycle) {
    throw DataError(c.file + ": " + std::to_string(n) + " samples per cycle, but " + f.ptr_samples +
                    " = " + std::to_string(f.samples_per_cycle) + suffix);
  }
  // Coverage: at least 90 % of the 720° cycle.
  std::vector<double> steps;
  for (std::size_t j = 1; j < n; ++j) steps.push_back(local[j] - local[j - 1]);
  std::vector<double> sorted = steps;
  std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
  const double median_step = sorted[sorted.size() / 2];
  const double span = local.back() - local.front() + median_step;
  if (span < kMinCoverage * kCycleDeg - 1e-9) {
    throw DataError(c.file + ": too short: the cycle covers " + Fixed(span, 1) + "° (" +
                    Num(local.front()) + "…" + Num(local.back()) + ", " + std::to_string(n) +
                    " samples at " + Num4(median_step) + "°) of the 720° cycle; at least " +
                    Num(100 * kMinCoverage) + " % (" + Num(kMinCoverage * kCycleDeg) +
                    "°) is needed" + suffix);
  }
  out.theta_deg.resize(n);
  for (std::size_t j = 0; j < n; ++j)
    out.theta_deg[j] = f.zero_to_720 ? local[j] - f.firing_tdc_deg : local[j];
  return out;
}

/// Mean of p over samples with lo ≤ θ ≤ hi; *count gets their number.
double WindowMean(const std::vector<double>& theta_deg, const std::vector<double>& p, double lo,
                  double hi, int* count) {
  double s = 0;
  int n = 0;
  for (std::size_t j = 0; j < p.size(); ++j) {
    if (theta_deg[j] >= lo - 1e-9 && theta_deg[j] <= hi + 1e-9) {
      s += p[j];
      ++n;
    }
  }
  *count = n;
  return n > 0 ? s / n : 0.0;
}

/// Offset Δ of p + Δ = C V^−n over the window (linear least squares in C and Δ).
bool PolytropicOffset(const std::vector<double>& theta_deg, const std::vector<double>& p,
                      const Pegging& g, double* offset) {
  geometry::CylinderGeometry<double> geo{0.1, g.stroke_m, g.con_rod_m, g.compression_ratio, 0.0};
  double sxx = 0, sx = 0, sxp = 0, sp = 0;
  int n = 0;
  double vmin = std::numeric_limits<double>::infinity(), vmax = 0;
  for (std::size_t j = 0; j < p.size(); ++j) {
    if (theta_deg[j] < g.window_lo_deg - 1e-9 || theta_deg[j] > g.window_hi_deg + 1e-9) continue;
    const double v = geometry::MainVolume(geo, units::DegToRad(theta_deg[j]));
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
    const double x = std::pow(v / geo.ClearanceVolume(), -g.exponent);
    sxx += x * x;
    sx += x;
    sxp += x * p[j];
    sp += p[j];
    ++n;
  }
  if (n < kMinPegSamples || vmax < 1.05 * vmin) return false;
  // Minimise Σ (C x − Δ − p)²:  [Σx² −Σx; −Σx n] [C; Δ] = [Σxp; −Σp].
  const double det = sxx * n - sx * sx;
  if (!(std::fabs(det) > 1e-12 * sxx * n)) return false;
  *offset = (sxx * (-sp) + sx * sxp) / det;
  return std::isfinite(*offset);
}

struct Stats {
  double mean = 0, lo = 0, hi = 0;
};
Stats Summarise(const std::vector<double>& v) {
  Stats s;
  if (v.empty()) return s;
  s.lo = *std::min_element(v.begin(), v.end());
  s.hi = *std::max_element(v.begin(), v.end());
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  return s;
}

std::string OffsetText(const std::vector<double>& offsets_pa) {
  const Stats s = Summarise(offsets_pa);
  std::string t = Signed(units::PaToBar(s.mean), 4) + " bar";
  if (offsets_pa.size() > 1)
    t += " (mean of " + std::to_string(offsets_pa.size()) + " cycles, range " +
         Signed(units::PaToBar(s.lo), 4) + "…" + Signed(units::PaToBar(s.hi), 4) + ")";
  return t;
}

engine::MeasuredPoint LoadPoint(const PointSpec& pt, double sigma_floor_pa,
                                const std::string& set_label) {
  const std::string suffix = " (point '" + pt.name + "' of " + set_label + ")";
  const Format& f = pt.fmt;
  engine::MeasuredPoint mp;
  mp.name = pt.name;

  // 1. Read.
  const bool pre_in_main = f.col_pre != 0 && pt.pre_file.empty();
  std::vector<int> cols = {f.col_angle, f.col_main};
  std::vector<std::string> col_ptrs = {f.ptr_col_angle, f.ptr_col_main};
  const std::size_t i_pre = cols.size();
  if (pre_in_main) {
    cols.push_back(f.col_pre);
    col_ptrs.push_back(f.ptr_col_pre);
  }
  const std::size_t i_fuel = cols.size();
  if (pt.fuel_kind == FuelKind::kColumn) {
    cols.push_back(pt.fuel_column);
    col_ptrs.push_back(pt.ptr_fuel);
  }
  Columns main = ReadColumns(pt.file, pt, pt.ptr_file, cols, col_ptrs, suffix, set_label);
  mp.source_files.push_back(pt.file);
  CheckUnit(main, 1, f.col_main, pt, suffix);
  Columns pre;
  const bool has_pre = f.col_pre != 0;
  if (has_pre && !pt.pre_file.empty()) {
    pre = ReadColumns(pt.pre_file, pt, pt.ptr_pre_file, {f.col_angle, f.col_pre},
                      {f.ptr_col_angle, f.ptr_col_pre}, suffix, set_label);
    mp.source_files.push_back(pt.pre_file);
    if (pre.line.size() != main.line.size()) {
      throw DataError(pt.pre_file + ": " + std::to_string(pre.line.size()) + " data rows, but " +
                      pt.file + " has " + std::to_string(main.line.size()) +
                      "; the prechamber file must have the same crank angles" + suffix);
    }
    for (std::size_t i = 0; i < pre.line.size(); ++i) {
      if (std::fabs(pre.v[0][i] - main.v[0][i]) > kAngleMatchTolDeg) {
        throw DataError(pt.pre_file + ":" + std::to_string(pre.line[i]) + ": crank angle " +
                        Num(pre.v[0][i]) + " differs from " + pt.file + ":" +
                        std::to_string(main.line[i]) + " (" + Num(main.v[0][i]) +
                        "); the prechamber file must have the same crank angles" + suffix);
      }
    }
    CheckUnit(pre, 1, f.col_pre, pt, suffix);
  } else if (pre_in_main) {
    CheckUnit(main, i_pre, f.col_pre, pt, suffix);
  }
  const std::vector<double>& raw_pre = !has_pre      ? main.v[1]
                                       : pre_in_main ? main.v[i_pre]
                                                     : pre.v[1];

  // 2. Cycles.
  const CycleSplit cs = SplitCycles(main, pt, suffix);
  const std::size_t n = cs.theta_deg.size();
  const std::size_t ncyc = cs.rows.size();
  {
    std::string d = pt.file + ": " + std::to_string(main.line.size()) + " rows × " +
                    std::to_string(main.num_columns) + " columns (delimiter \"" + f.delimiter_text +
                    "\", " + std::to_string(f.header_lines) + " header lines); crank angle col " +
                    std::to_string(f.col_angle) + ", p_main col " + std::to_string(f.col_main);
    if (has_pre)
      d += ", p_pre col " + std::to_string(f.col_pre) +
           (pt.pre_file.empty() ? std::string() : " of " + pt.pre_file);
    d += "; " + f.unit + " → Pa, " + f.reference_text;
    if (f.reference == Reference::kGauge)
      d += " (+ ambient " + Num(units::PaToBar(f.ambient_pa)) + " bar)";
    d += "; " +
         std::string(f.zero_to_720 ? "zero_to_720 (firing TDC at " + Num(f.firing_tdc_deg) + "°)"
                                   : "tdc0_pm360") +
         "; " + std::to_string(ncyc) + " cycle" + (ncyc == 1 ? "" : "s") + " × " +
         std::to_string(n) + " samples";
    mp.processing.push_back({"read", d});
  }

  // 3. TDC shift and wrap into [−360°, 360°); rotate so that θ increases.
  std::vector<double> w(n);
  for (std::size_t j = 0; j < n; ++j) {
    const double t = cs.theta_deg[j] - pt.tdc_offset_deg;
    w[j] = t - kCycleDeg * std::floor((t + 360.0) / kCycleDeg);
  }
  std::size_t rot = 0;
  for (std::size_t j = 1; j < n; ++j)
    if (w[j] < w[j - 1]) {
      rot = j;
      break;
    }
  std::vector<std::size_t> order(n);
  for (std::size_t j = 0; j < n; ++j) order[j] = (j + rot) % n;
  std::vector<double> theta_deg(n);
  for (std::size_t j = 0; j < n; ++j) theta_deg[j] = w[order[j]];
  for (std::size_t j = 1; j < n; ++j) IDISIM_DEMAND(theta_deg[j] > theta_deg[j - 1]);
  mp.processing.push_back(
      {"tdc_shift", "θ = θ_file − (" + Num(pt.tdc_offset_deg) + "°) (tdc_offset_deg" +
                        (pt.tdc_offset_deg == 0 ? ": none" : "") +
                        "), wrapped into [−360°, 360°); θ " + Fixed(theta_deg.front(), 3) + "…" +
                        Fixed(theta_deg.back(), 3) + "°"});

  // Per-cycle pressures in Pa absolute (before pegging), in the order of θ.
  const double add = f.reference == Reference::kGauge ? f.ambient_pa : 0.0;
  std::vector<std::vector<double>> pm(ncyc, std::vector<double>(n)), pp;
  if (has_pre) pp.assign(ncyc, std::vector<double>(n));
  for (std::size_t k = 0; k < ncyc; ++k) {
    for (std::size_t j = 0; j < n; ++j) {
      const std::size_t row = cs.rows[k][order[j]];
      pm[k][j] = main.v[1][row] * f.pa_per_unit + add;
      if (has_pre) pp[k][j] = raw_pre[row] * f.pa_per_unit + add;
    }
  }

  // The sample noise as read, before any smoothing (for analysis' noise test).
  {
    auto median_noise = [](const std::vector<std::vector<double>>& cycles) {
      std::vector<double> v;
      for (const auto& c : cycles) v.push_back(analysis::NoiseEstimate(c));
      if (v.empty()) return 0.0;
      std::sort(v.begin(), v.end());
      return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
    };
    mp.raw_noise_pa = median_noise(pm);
    mp.raw_noise_pre_pa = median_noise(pp);
  }

  // 4. Smoothing (per cycle).
  if (pt.smooth.on) {
    double smin = std::numeric_limits<double>::infinity(), smax = 0;
    for (std::size_t j = 1; j < n; ++j) {
      smin = std::min(smin, theta_deg[j] - theta_deg[j - 1]);
      smax = std::max(smax, theta_deg[j] - theta_deg[j - 1]);
    }
    if (smax - smin > 1e-3 * smax + 1e-6) {
      throw DataError(pt.file + ": smoothing (" + pt.smooth.ptr +
                      ") needs a uniform crank-angle step; the steps are " + Num4(smin) + "…" +
                      Num4(smax) + "°" + suffix);
    }
    if (static_cast<std::size_t>(pt.smooth.window) > n) {
      throw DataError(pt.file + ": the smoothing window (" + std::to_string(pt.smooth.window) +
                      " samples, " + pt.smooth.ptr + "/window) is longer than the cycle (" +
                      std::to_string(n) + " samples)" + suffix);
    }
    const double step = (theta_deg.back() - theta_deg.front()) / static_cast<double>(n - 1);
    const bool periodic = std::fabs(step * static_cast<double>(n) - kCycleDeg) < 0.5 * step;
    for (auto& c : pm) c = SmoothSavitzkyGolay(c, pt.smooth.window, pt.smooth.order, periodic);
    for (auto& c : pp) c = SmoothSavitzkyGolay(c, pt.smooth.window, pt.smooth.order, periodic);
    mp.processing.push_back(
        {"smooth_savitzky_golay",
         "order " + std::to_string(pt.smooth.order) + ", window " +
             std::to_string(pt.smooth.window) + " samples (" + Num4(step * pt.smooth.window) +
             "°), symmetric weights (zero phase), each cycle" + (has_pre ? ", both chambers" : "") +
             (periodic ? "; periodic over the cycle" : "; ends: fit of the first/last window")});
  }

  // 5. Pegging (per cycle, each chamber).
  if (pt.peg.method != PegMethod::kNone) {
    const Pegging& g = pt.peg;
    std::vector<double> off_main, off_pre;
    const std::string window = "[" + Num(g.window_lo_deg) + "°, " + Num(g.window_hi_deg) + "°]";
    auto offset_of = [&](const std::vector<double>& p, const char* chamber) {
      if (g.method == PegMethod::kOffset) return g.offset_pa;
      double off = 0;
      int count = 0;
      if (g.method == PegMethod::kIntakePressure) {
        const double mean = WindowMean(theta_deg, p, g.window_lo_deg, g.window_hi_deg, &count);
        off = units::BarToPa(pt.p_intake_bar) - mean;
      } else {
        WindowMean(theta_deg, p, g.window_lo_deg, g.window_hi_deg, &count);
        if (count >= kMinPegSamples && !PolytropicOffset(theta_deg, p, g, &off)) {
          throw DataError(pt.file + ": polytropic pegging over " + window + " (" + g.ptr +
                          ") failed for the " + chamber +
                          " pressure: the volume hardly changes there or the fit is singular; "
                          "use a compression window such as [-100, -60]" +
                          suffix);
        }
      }
      if (count < kMinPegSamples) {
        throw DataError(pt.file + ": the pegging window " + window + " (" + g.ptr +
                        "/window_deg) holds " + std::to_string(count) + " sample" +
                        (count == 1 ? "" : "s") + " (after the TDC shift, θ " +
                        Fixed(theta_deg.front(), 2) + "…" + Fixed(theta_deg.back(), 2) +
                        "°); at least " + std::to_string(kMinPegSamples) + " are needed" + suffix);
      }
      return off;
    };
    for (auto& c : pm) {
      const double off = offset_of(c, "main-chamber");
      off_main.push_back(off);
      for (double& x : c) x += off;
    }
    for (auto& c : pp) {
      const double off = offset_of(c, "prechamber");
      off_pre.push_back(off);
      for (double& x : c) x += off;
    }
    std::string d = g.method == PegMethod::kIntakePressure
                        ? "intake_pressure: mean over " + window + " set to p_intake " +
                              Num(pt.p_intake_bar) + " bar"
                    : g.method == PegMethod::kOffset
                        ? "offset_bar: " + Signed(units::PaToBar(g.offset_pa), 4) + " bar added"
                        : "polytropic: p + Δ = C V^−" + Num(g.exponent) + " over " + window +
                              " (CR " + Num(g.compression_ratio) + ")";
    if (g.method != PegMethod::kOffset) {
      d += "; offset main " + OffsetText(off_main);
      if (has_pre) d += ", prechamber " + OffsetText(off_pre);
    }
    d += "; each cycle";
    mp.processing.push_back({"peg", d});
  }

  // 6. Average and σ.
  auto average = [&](const std::vector<std::vector<double>>& c, std::vector<double>* mean,
                     std::vector<double>* sigma, std::vector<double>* std_raw) {
    mean->assign(n, 0.0);
    sigma->assign(n, sigma_floor_pa);
    std_raw->assign(n, 0.0);
    for (std::size_t j = 0; j < n; ++j) {
      double s = 0;
      for (std::size_t k = 0; k < ncyc; ++k) s += c[k][j];
      const double m = s / static_cast<double>(ncyc);
      (*mean)[j] = m;
      if (ncyc > 1) {
        double q = 0;
        for (std::size_t k = 0; k < ncyc; ++k) q += (c[k][j] - m) * (c[k][j] - m);
        const double sd = std::sqrt(q / static_cast<double>(ncyc - 1));
        (*std_raw)[j] = sd;
        (*sigma)[j] = std::max(sd, sigma_floor_pa);
      }
    }
  };
  std::vector<double> sd_main, sd_pre;
  average(pm, &mp.p_main_pa, &mp.sigma_pa, &sd_main);
  if (has_pre) average(pp, &mp.p_pre_pa, &mp.sigma_pre_pa, &sd_pre);
  mp.cycles_averaged = static_cast<int>(ncyc);
  mp.cycle_p_main_pa = std::move(pm);  // not used below; kept for the cycle analysis
  mp.cycle_p_pre_pa = std::move(pp);
  {
    auto median = [](std::vector<double> v) {
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      return v[v.size() / 2];
    };
    std::string d;
    if (ncyc > 1) {
      d = std::to_string(ncyc) +
          " cycles: mean per crank angle; σ = max(standard deviation over "
          "the cycles, floor " +
          Num(units::PaToBar(sigma_floor_pa)) + " bar); std median " +
          Num4(units::PaToBar(median(sd_main))) + " bar, max " +
          Num4(units::PaToBar(*std::max_element(sd_main.begin(), sd_main.end()))) + " bar (main)";
      if (has_pre)
        d += ", median " + Num4(units::PaToBar(median(sd_pre))) + " bar, max " +
             Num4(units::PaToBar(*std::max_element(sd_pre.begin(), sd_pre.end()))) +
             " bar (prechamber)";
    } else {
      d = "1 cycle (already averaged): σ = sigma_floor_bar " + Num(units::PaToBar(sigma_floor_pa)) +
          " bar";
    }
    mp.processing.push_back({"average", d});
  }
  auto check_positive = [&](const std::vector<double>& p, const char* chamber) {
    for (std::size_t j = 0; j < n; ++j) {
      if (!(p[j] > 0.0)) {
        throw DataError(pt.file + ": the " + std::string(chamber) + " pressure is " +
                        Num4(units::PaToBar(p[j])) + " bar absolute at θ = " +
                        Fixed(theta_deg[j], 2) + "° after pre-processing (must be > 0): check " +
                        "pressure_reference, pressure_unit and pegging" + suffix);
      }
    }
  };
  check_positive(mp.p_main_pa, "main-chamber");
  if (has_pre) check_positive(mp.p_pre_pa, "prechamber");
  mp.theta_rad.resize(n);
  for (std::size_t j = 0; j < n; ++j) mp.theta_rad[j] = units::DegToRad(theta_deg[j]);

  // Operating data.
  mp.speed_rad_s = units::RpmToRadS(pt.speed_rpm);
  const double cycles_per_s = pt.speed_rpm / 120.0;
  if (pt.fuel_kind == FuelKind::kMg) {
    mp.fuel_kg = pt.fuel_value * units::kKgPerMg;
  } else {
    double g_s = pt.fuel_value;
    if (pt.fuel_kind == FuelKind::kColumn) {
      g_s = 0;
      for (double x : main.v[i_fuel]) g_s += x;
      g_s /= static_cast<double>(main.v[i_fuel].size());
      if (!(g_s >= 0.0)) {
        throw DataError(pt.file + ": the fuel column " + std::to_string(pt.fuel_column) + " (" +
                        pt.ptr_fuel + ") has a negative mean " + Num4(g_s) + " g/s" + suffix);
      }
    }
    mp.fuel_kg = g_s / cycles_per_s * units::kKgPerG;
    mp.processing.push_back(
        {"fuel", "fuel per cycle " + Fixed(mp.fuel_kg / units::kKgPerMg, 3) + " mg = " + Num4(g_s) +
                     " g/s" +
                     (pt.fuel_kind == FuelKind::kColumn
                          ? " (mean of column " + std::to_string(pt.fuel_column) + ")"
                          : std::string()) +
                     " ÷ (" + Num(pt.speed_rpm) + " rpm / 120)"});
  }
  mp.p_intake_pa = units::BarToPa(pt.p_intake_bar);
  mp.t_intake_k = pt.t_intake_k;
  mp.applied_filter_window_rad = units::DegToRad(pt.applied.window_deg);
  mp.applied_filter_order = pt.applied.order;
  if (pt.applied.window_deg > 0)
    mp.processing.push_back(
        {"applied_filter", "Savitzky-Golay filter of the source (window " +
                               Num(pt.applied.window_deg) + " deg, order " +
                               std::to_string(pt.applied.order) +
                               "): applied to the model trace before comparison"});
  mp.has_injection_timing = pt.has_injection;
  mp.static_injection_rad = pt.has_injection ? -units::DegToRad(pt.injection_deg_btdc) : 0.0;
  mp.has_exhaust = pt.has_exhaust;
  mp.exhaust_co = pt.co_pct * 1e-2;
  mp.exhaust_co2 = pt.co2_pct * 1e-2;
  mp.exhaust_hc = pt.hc_ppm * 1e-6;
  mp.exhaust_hc_carbon_atoms = pt.hc_carbon_atoms;
  return mp;
}

}  // namespace

engine::MeasurementSet MeasurementSetFromJson(const Json& j, const std::string& path) {
  const SetReader r(path);
  RefuseOtherFileKind(j, path, "measurement set");
  r.CheckKeys(j, "", kTopKeys);
  engine::MeasurementSet set;
  set.path = path;
  if (!j.contains("name")) r.Fail("", "missing key \"name\" (required)");
  set.name = r.String(j.at("name"), "/name");
  if (j.contains("description")) set.description = r.String(j.at("description"), "/description");
  // The measurement session of the points that do not name their own (default: the set's name):
  // the points of one session share the session-scope nuisances of a calibration (TDC offset).
  std::string session = set.name;
  if (j.contains("session")) {
    session = r.String(j.at("session"), "/session");
    if (session.empty()) r.Violated("/session", j.at("session"), "session is not empty");
  }
  if (j.contains("provenance") && !j.at("provenance").is_object())
    r.Fail("/provenance", "expected an object, got " + JsonGot(j.at("provenance")));
  double floor_bar = kDefaultSigmaFloorBar;
  if (j.contains("sigma_floor_bar")) {
    floor_bar = r.Number(j.at("sigma_floor_bar"), "/sigma_floor_bar");
    if (!(floor_bar > 0.0 && floor_bar <= 10.0))
      r.Violated("/sigma_floor_bar", j.at("sigma_floor_bar"), "0 < sigma_floor_bar <= 10");
  }
  const Json* defaults = nullptr;
  if (j.contains("defaults")) {
    defaults = &j.at("defaults");
    r.CheckKeys(*defaults, "/defaults", kSectionKeys);
    for (auto it = defaults->begin(); it != defaults->end(); ++it)
      r.RequireObject(*it, "/defaults/" + it.key());
  }
  if (!j.contains("points")) r.Fail("", "missing key \"points\" (required: the operating points)");
  const Json& points = j.at("points");
  if (!points.is_array()) r.Fail("/points", "expected an array, got " + JsonGot(points));
  if (points.empty()) r.Violated("/points", points, "at least one point");
  std::vector<PointSpec> specs;
  std::map<std::string, std::string> names;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string ptr = "/points/" + std::to_string(i);
    PointSpec pt = ParsePoint(r, points.at(i), ptr, defaults);
    const auto [it, inserted] = names.emplace(pt.name, ptr + "/name");
    if (!inserted)
      r.Fail(ptr + "/name", "duplicate point name \"" + pt.name + "\" (also " + it->second +
                                "); names must be unique within the set");
    specs.push_back(std::move(pt));
  }
  for (const PointSpec& pt : specs) {
    set.points.push_back(LoadPoint(pt, units::BarToPa(floor_bar), path));
    set.points.back().session = pt.session.empty() ? session : pt.session;
  }
  return set;
}

engine::MeasurementSet LoadMeasurementSet(const std::string& path,
                                          const std::vector<std::string>& sets) {
  Json j = LoadJsonFile(path);
  ApplyOverrides(j, sets, path);
  return MeasurementSetFromJson(j, path);
}

Json schema::MeasurementSetBody() {
  // The key lists the loader checks (kTopKeys, ...), with the types of their values and the
  // limits it keeps in named constants; the other value rules, and the keys of the sub-objects
  // that depend on a "convention", "type" or "method" (crank_angle, cycle_layout, smoothing,
  // pegging), are the loader's only.
  const Json any_number = Json{{"type", "number"}};
  const Json any_integer = Json{{"type", "integer"}};
  const Json any_string = Json{{"type", "string"}};
  const Json object = Json{{"type", "object"}};
  Json root = ClosedObject(kTopKeys, {"name", "points"});
  Json& top = root["properties"];
  top["name"] = any_string;
  top["description"] = any_string;
  top["provenance"] = object;
  top["sigma_floor_bar"] = any_number;
  top["sigma_floor_bar"]["default"] = kDefaultSigmaFloorBar;
  Json format = ClosedObject(kFormatKeys);
  Json& fp = format["properties"];
  for (const char* k : {"delimiter", "pressure_unit", "pressure_reference"}) fp[k] = any_string;
  fp["header_lines"] = any_integer;
  fp["columns"] = ClosedObject(kColumnKeys, {"crank_angle", "p_main"});
  for (const std::string& c : kColumnKeys) fp["columns"]["properties"][c] = any_integer;
  fp["ambient_bar"] = any_number;
  fp["crank_angle"] = object;
  fp["cycle_layout"] = object;
  fp["samples_per_cycle"] = Integer(kMinRows, std::numeric_limits<int>::max(), "");
  fp["check_pressure_rise"] = Json{{"type", "boolean"}};
  Json operating = ClosedObject(kOperatingKeys);
  for (const std::string& k : kOperatingKeys) operating["properties"][k] = any_number;
  operating["properties"]["fuel_g_s_from_column"] = any_integer;
  Json exhaust = ClosedObject(kExhaustKeys, {"CO_pct", "HC_ppm", "HC_carbon_atoms", "CO2_pct"});
  for (const char* k : {"CO_pct", "HC_ppm", "CO2_pct"}) exhaust["properties"][k] = any_number;
  exhaust["properties"]["HC_carbon_atoms"] = any_integer;
  exhaust["properties"]["source"] = any_string;
  operating["properties"]["exhaust"] = exhaust;
  Json processing = ClosedObject(kProcessingKeys);
  Json& pp = processing["properties"];
  pp["smoothing"] = Json{{"type", {"object", "null"}}};
  pp["pegging"] = Json{{"type", {"object", "null"}}};
  pp["applied_filter"] = Json{{"type", {"object", "null"}}};
  pp["tdc_offset_deg"] = Number(-kMaxTdcOffsetDeg, kMaxTdcOffsetDeg, "TDC offset D [deg]");
  Json sections = ClosedObject(kSectionKeys);
  for (const std::string& k : kSectionKeys)
    sections["properties"][k] = Json{{"$ref", "#/$defs/" + k}};
  top["defaults"] = sections;
  Json point = ClosedObject(kPointKeys, {"name", "file"});
  for (const char* k : {"name", "description", "file", "prechamber_file"})
    point["properties"][k] = any_string;
  for (const std::string& k : kSectionKeys) point["properties"][k] = Json{{"$ref", "#/$defs/" + k}};
  top["points"] = Json{{"type", "array"}, {"minItems", 1}, {"items", point}};
  // Last: a new key of root moves `top` (ordered_json objects are vectors).
  Json defs = Json::object();
  defs["format"] = format;
  defs["operating"] = operating;
  defs["processing"] = processing;
  root["$defs"] = defs;
  return root;
}

}  // namespace idisim::io
