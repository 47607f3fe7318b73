// The measurement-set file on the document layer (io/measurement_set_json.h).
// SPDX-License-Identifier: MIT
#include "io/measurement_set_json.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <optional>
#include <utility>

#include "core/errors.h"
#include "io/document.h"
#include "io/key_suggest.h"
#include "io/schema.h"

namespace idisim::io {
namespace measurement_set {

double PaPerUnit(const std::string& unit) {
  constexpr double kPaPerPsi =
      6894.757293168;  ///< 1 psi = 0.45359237 kg · 9.80665 m/s² / (0.0254 m)²
  if (unit == "bar") return units::kPaPerBar;
  if (unit == "kPa") return 1e3;
  if (unit == "Pa") return 1.0;
  if (unit == "MPa") return units::kPaPerMPa;
  return kPaPerPsi;  // "psi"
}

namespace {

namespace fs = std::filesystem;

// ------------------------------------------------------------------------------------------------
// The documents of a set file (io/document.h): keys, kinds, ranges and defaults of a point after
// the merge with /defaults. The rules across keys (which keys a convention, a layout type or a
// pegging method takes, the fuel as one of three keys, ...) are Rules' below, on the finished
// document.

struct ColumnsDoc {
  int crank_angle = 0, p_main = 0;
  std::optional<int> p_pre;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("crank_angle").AtLeast(1).Doc("column of the crank angle (1-based)"),
             &crank_angle);
    a->Visit(Key("p_main").AtLeast(1).Doc("column of the main-chamber pressure (1-based)"),
             &p_main);
    a->Visit(
        Key("p_pre").AtLeast(1).Doc(
            "column of the prechamber pressure (1-based; of prechamber_file when it is given)"),
        &p_pre);
  }
};

struct CrankAngleDoc {
  std::string convention;
  std::optional<double> firing_tdc_deg;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("convention")
                 .Choices({"tdc0_pm360", "zero_to_720"})
                 .Doc("0 = firing TDC over -360...360, or 0...720 with firing TDC at "
                      "firing_tdc_deg (never guessed)"),
             &convention);
    a->Visit(Key("firing_tdc_deg")
                 .AtLeast(0)
                 .Below(kCycleDeg)
                 .Doc("zero_to_720 only: the file angle of firing TDC [deg]"),
             &firing_tdc_deg);
  }
};

struct CycleLayoutDoc {
  std::string type;
  std::optional<int> cycles;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("type")
                 .Choices({"averaged", "stacked"})
                 .Doc("one (averaged) cycle, or cycles one after another"),
             &type);
    a->Visit(Key("cycles").Range(1, 100000).Doc("stacked only: the number of cycles"), &cycles);
  }
};

struct FormatDoc {
  Delimiter delimiter = Delimiter::kComma;
  int header_lines = 0;
  ColumnsDoc columns;
  std::string pressure_unit;
  Reference pressure_reference = Reference::kAbsolute;
  std::optional<double> ambient_bar;
  CrankAngleDoc crank_angle;
  CycleLayoutDoc cycle_layout;
  std::optional<int> samples_per_cycle;
  bool check_pressure_rise = true;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("delimiter")
                 .Choices({",", ";", "\t", "whitespace"})
                 .Doc("field separator (whitespace: any run of spaces and tabs)"),
             &delimiter);
    a->Visit(Key("header_lines").AtLeast(0).Default(0).Doc("lines skipped at the top"),
             &header_lines);
    a->Visit(Key("columns").Doc("the columns of the trace file"), &columns);
    a->Visit(Key("pressure_unit")
                 .Choices({"bar", "kPa", "Pa", "MPa", "psi"})
                 .Doc("unit of the pressure columns"),
             &pressure_unit);
    a->Visit(
        Key("pressure_reference")
            .Choices({"absolute", "gauge", "unpegged"})
            .Doc("gauge: absolute = value + ambient_bar; unpegged: processing/pegging makes it "
                 "absolute"),
        &pressure_reference);
    a->Visit(Key("ambient_bar")
                 .Above(0)
                 .Below(10)
                 .Doc("gauge only: the ambient pressure added to the values [bar]"),
             &ambient_bar);
    a->Visit(Key("crank_angle").Doc("the crank-angle convention of the file"), &crank_angle);
    a->Visit(Key("cycle_layout").Doc("how many cycles the file holds"), &cycle_layout);
    a->Visit(Key("samples_per_cycle")
                 .AtLeast(kMinRows)
                 .Doc("the samples every cycle must have (not checked when omitted)"),
             &samples_per_cycle);
    a->Visit(Key("check_pressure_rise")
                 .Default(1)
                 .Doc("the unit check on the rise above the gas-exchange level"),
             &check_pressure_rise);
  }
};

struct ExhaustDoc {
  double co_pct = 0, hc_ppm = 0, co2_pct = 0;
  int hc_carbon_atoms = 0;
  std::optional<std::string> source;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("CO_pct").Range(0, 15).Doc("CO [% by volume]"), &co_pct);
    a->Visit(Key("HC_ppm").Range(0, 1e5).Doc("HC [ppm] as the analyser's equivalent"), &hc_ppm);
    a->Visit(Key("HC_carbon_atoms")
                 .Range(1, 20)
                 .Doc("carbon atoms of that equivalent (6: n-hexane, 3: propane, 1: C1)"),
             &hc_carbon_atoms);
    a->Visit(Key("CO2_pct").Above(0).AtMost(20).Doc("CO2 [% by volume]"), &co2_pct);
    a->Visit(Key("source").Doc("where the analysis comes from"), &source);
  }
};

struct OperatingDoc {
  double speed_rpm = 0;
  std::optional<double> fuel_mg, fuel_g_s;
  std::optional<int> fuel_g_s_from_column;
  double p_intake_bar = 0, t_intake_k = 0;
  std::optional<double> static_injection_deg_btdc;
  std::optional<ExhaustDoc> exhaust;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("speed_rpm").Above(0).AtMost(20000).Doc("engine speed [rpm]"), &speed_rpm);
    a->Visit(Key("fuel_mg").Range(0, 10000).Doc("fuel per cycle [mg], 0 = motored (one of the "
                                                "three fuel keys)"),
             &fuel_mg);
    a->Visit(Key("fuel_g_s").AtLeast(0).Doc("fuel mass flow [g/s] (one of the three fuel keys)"),
             &fuel_g_s);
    a->Visit(
        Key("fuel_g_s_from_column")
            .AtLeast(1)
            .Doc("fuel mass flow [g/s] as the mean of this column (one of the three fuel keys)"),
        &fuel_g_s_from_column);
    a->Visit(Key("p_intake_bar").Above(0).Below(20).Doc("intake pressure [bar absolute]"),
             &p_intake_bar);
    a->Visit(Key("T_intake_K").Range(150, 600).Doc("intake temperature [K]"), &t_intake_k);
    a->Visit(Key("static_injection_deg_btdc")
                 .Range(-90, 90)
                 .Doc("static (or measured start of) injection [deg BTDC]"),
             &static_injection_deg_btdc);
    a->Visit(Key("exhaust").Doc("exhaust-gas analysis (null: none)"), &exhaust);
  }
};

struct SmoothingDoc {
  std::string method;
  int window = 0, order = 0;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("method").Choices({"savitzky_golay"}).Doc("the filter"), &method);
    a->Visit(Key("window").Range(3, 10001).Doc("window [samples], odd"), &window);
    a->Visit(Key("order").Range(0, 10).Doc("polynomial order, below window - 1"), &order);
  }
};

struct AppliedFilterDoc {
  std::string method;
  double window_deg = 0;
  int order = 0;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("method").Choices({"savitzky_golay"}).Doc("the filter"), &method);
    a->Visit(Key("window_deg").Above(0).AtMost(90).Doc("window [crank-angle degrees]"),
             &window_deg);
    a->Visit(Key("order").Range(0, 6).Doc("polynomial order"), &order);
  }
};

struct PeggingDoc {
  std::string method;
  std::optional<std::vector<double>> window_deg;
  std::optional<double> value, exponent, compression_ratio, stroke_mm, con_rod_mm;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("method")
                 .Choices({"intake_pressure", "offset_bar", "polytropic"})
                 .Doc("how the level is found"),
             &method);
    a->Visit(Key("window_deg")
                 .Range(-360, 360)
                 .Doc("intake_pressure, polytropic: [from, to] [deg], 0 = firing TDC"),
             &window_deg);
    a->Visit(Key("value").Range(-100, 100).Doc("offset_bar: bar added to every sample"), &value);
    a->Visit(Key("exponent").Above(1).Below(1.7).Doc("polytropic: the exponent (1.35)"), &exponent);
    a->Visit(Key("compression_ratio").Above(1).Below(100).Doc("polytropic: compression ratio"),
             &compression_ratio);
    a->Visit(Key("stroke_mm").Above(0).Doc("polytropic: stroke [mm]"), &stroke_mm);
    a->Visit(Key("con_rod_mm").Above(0).Doc("polytropic: con-rod length [mm], over stroke / 2"),
             &con_rod_mm);
  }
};

struct ProcessingDoc {
  double tdc_offset_deg = 0;
  std::optional<SmoothingDoc> smoothing;
  std::optional<AppliedFilterDoc> applied_filter;
  std::optional<PeggingDoc> pegging;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("tdc_offset_deg")
                 .Range(-kMaxTdcOffsetDeg, kMaxTdcOffsetDeg)
                 .Default(0)
                 .Doc("theta = theta_file - D: the file angle of the true firing TDC [deg]"),
             &tdc_offset_deg);
    a->Visit(Key("smoothing").Doc("Savitzky-Golay smoothing of each cycle (null: none)"),
             &smoothing);
    a->Visit(Key("applied_filter")
                 .Doc("the filter the trace went through before the set, applied to the model "
                      "(null: none)"),
             &applied_filter);
    a->Visit(Key("pegging").Doc("makes the pressure absolute (null: none)"), &pegging);
  }
};

struct PointDoc {
  std::string name;
  std::optional<std::string> description, session;
  std::string file;
  std::optional<std::string> prechamber_file;
  FormatDoc format;
  OperatingDoc operating;
  ProcessingDoc processing;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("name").NonEmpty().Doc("the point's name, unique within the set"), &name);
    a->Visit(Key("description").Doc("free text"), &description);
    a->Visit(Key("session").NonEmpty().Doc("this point's measurement session (default: the set's)"),
             &session);
    a->Visit(Key("file").NonEmpty().Doc("the trace file, relative to the set's folder"), &file);
    a->Visit(Key("prechamber_file").NonEmpty().Doc("the prechamber pressure in a file of its own"),
             &prechamber_file);
    a->Visit(Key("format").Doc("how to read the file"), &format);
    a->Visit(Key("operating").Doc("the operating data"), &operating);
    a->Visit(Key("processing").Default(0).Doc("the pre-processing"), &processing);
  }
};

/// /defaults: sections whose keys every point takes unless it gives them. The merge (MergedSet)
/// moves them into the points before reading, so the reader never meets them here; the rows give
/// the schema and the key table.
struct DefaultsDoc {
  std::optional<FormatDoc> format;
  std::optional<OperatingDoc> operating;
  std::optional<ProcessingDoc> processing;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("format").Doc("keys of /points/<i>/format that a point does not give"), &format);
    a->Visit(Key("operating").Doc("keys of /points/<i>/operating that a point does not give"),
             &operating);
    a->Visit(Key("processing").Doc("keys of /points/<i>/processing that a point does not give"),
             &processing);
  }
};

struct SetDoc {
  std::string name;
  std::optional<std::string> description, session;
  std::optional<NamedList<Json>> provenance;
  double sigma_floor_bar = kDefaultSigmaFloorBar;
  std::optional<DefaultsDoc> defaults;
  std::vector<PointDoc> points;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("name").Doc("the set's name"), &name);
    a->Visit(Key("description").Doc("free text"), &description);
    a->Visit(Key("session").NonEmpty().Doc("the measurement session of its points (default: name)"),
             &session);
    a->Visit(Key("provenance").Doc("how the set was made (not interpreted)"), &provenance);
    a->Visit(Key("sigma_floor_bar")
                 .Above(0)
                 .AtMost(10)
                 .Default(kDefaultSigmaFloorBar)
                 .Doc("lower limit of the per-sample sigma [bar]"),
             &sigma_floor_bar);
    a->Visit(Key("defaults").Doc("sections shared by every point"), &defaults);
    a->Visit(Key("points").NonEmpty().Doc("the operating points"), &points);
  }
};

// ------------------------------------------------------------------------------------------------
// The merge with /defaults.

const std::vector<std::string> kSections = {"format", "operating", "processing"};
const char* const kFuelKeys[] = {"fuel_mg", "fuel_g_s", "fuel_g_s_from_column"};

/// The keys of a section whose null switches a default's block off.
std::vector<std::string> Switchable(const std::string& section) {
  if (section == "operating") return {"exhaust"};
  if (section == "processing") return {"smoothing", "applied_filter", "pegging"};
  return {};
}

/// A point's section `own` (null: the point has none) merged over the same section `dflt` of
/// /defaults (null: none) at `at`: the point's keys win, a point that gives a fuel key takes none
/// of the defaults', a null block is none. `aliases` gets each key taken from the defaults.
Json MergedSection(const std::string& section, const Json* own, const Json* dflt,
                   const std::string& at, PointerAliases* aliases) {
  Json merged = own != nullptr ? *own : Json::object();
  if (dflt != nullptr) {
    bool own_fuel = false;
    for (const char* k : kFuelKeys) own_fuel = own_fuel || merged.contains(k);
    for (auto it = dflt->begin(); it != dflt->end(); ++it) {
      const bool fuel =
          std::find(std::begin(kFuelKeys), std::end(kFuelKeys), it.key()) != std::end(kFuelKeys);
      if (merged.contains(it.key()) || (section == "operating" && fuel && own_fuel)) continue;
      merged[it.key()] = it.value();
      const std::string token = "/" + EscapeToken(it.key());
      (*aliases)[at + token] = "/defaults/" + section + token;
    }
  }
  for (const std::string& k : Switchable(section))
    if (merged.contains(k) && merged.at(k).is_null()) merged.erase(k);
  return merged;
}

/// The sections of /defaults that are objects; the others, and unknown keys, are problems.
std::map<std::string, const Json*> DefaultSections(const Json& d, DocumentProblems* pr) {
  std::map<std::string, const Json*> out;
  if (!d.is_object()) {
    pr->Add("/defaults", "/defaults: expected an object, got " + JsonGot(d));
    return out;
  }
  for (auto it = d.begin(); it != d.end(); ++it) {
    const std::string at = "/defaults/" + EscapeToken(it.key());
    if (std::find(kSections.begin(), kSections.end(), it.key()) == kSections.end()) {
      const std::string hint = Suggest(it.key(), kSections);
      pr->Add(at, "unknown key " + at +
                      (hint.empty() ? "" : " (did you mean /defaults/" + hint + "?)"));
    } else if (!it->is_object()) {
      pr->Add(at, at + ": expected an object, got " + JsonGot(*it));
    } else {
      out[it.key()] = &*it;
    }
  }
  return out;
}

/// The document the reader reads: the set with every point's sections merged over /defaults, and
/// /defaults taken out; `aliases` records where each merged key came from.
Json MergedSet(const Json& j, PointerAliases* aliases, DocumentProblems* pr) {
  Json m = j;
  std::map<std::string, const Json*> dflt;
  if (const auto d = j.find("defaults"); d != j.end()) {
    dflt = DefaultSections(*d, pr);
    m.erase("defaults");
  }
  const auto points = m.find("points");
  if (points == m.end() || !points->is_array()) return m;
  for (std::size_t i = 0; i < points->size(); ++i) {
    Json& pt = (*points)[i];
    if (!pt.is_object()) continue;  // the reader names it
    for (const std::string& s : kSections) {
      const auto own = pt.find(s);
      if (own != pt.end() && !own->is_object()) continue;  // the reader names it
      const auto d = dflt.find(s);
      if (own == pt.end() && d == dflt.end()) continue;
      pt[s] =
          MergedSection(s, own != pt.end() ? &*own : nullptr, d != dflt.end() ? d->second : nullptr,
                        "/points/" + std::to_string(i) + "/" + s, aliases);
    }
  }
  return m;
}

// ------------------------------------------------------------------------------------------------
// The rules across keys, on the finished document.

/// Adds the problems of the rules, each at the file's pointer of the value (a merged key's at
/// /defaults), in the grammar of the document layer.
class Rules {
 public:
  Rules(const Json& doc, const PointerAliases& aliases, DocumentProblems* pr)
      : doc_(doc), aliases_(aliases), pr_(pr) {}
  /// The file's pointer of `p` of the read document.
  std::string At(const std::string& p) const { return AliasedPointer(p, &aliases_); }
  /// "<P> = <value>: violated constraint <rule>".
  void Violated(const std::string& p, const std::string& rule) const {
    std::string value = "?";
    try {
      value = JsonExcerpt(doc_.at(Json::json_pointer(p)));
    } catch (const Json::exception&) {
      // not in the document (cannot happen for a value that was read): "?"
    }
    pr_->Add(At(p), At(p) + " = " + value + ": violated constraint " + rule);
  }
  /// "<P>: <what>".
  void Problem(const std::string& p, const std::string& what) const {
    pr_->Add(At(p), At(p) + ": " + what);
  }
  /// "missing key <P> (<why>)".
  void Missing(const std::string& p, const std::string& why) const {
    pr_->Add(At(p), "missing key " + At(p) + " (" + why + ")");
  }

 private:
  const Json& doc_;
  const PointerAliases& aliases_;
  DocumentProblems* pr_;
};

std::string ResolvePath(const std::string& set_path, const std::string& rel) {
  fs::path p(rel);
  if (p.is_absolute()) return p.lexically_normal().string();
  const fs::path dir = fs::path(set_path).parent_path();
  return (dir / p).lexically_normal().string();
}

/// The columns and the pressure of /format.
void ColumnsFrom(const FormatDoc& d, const std::string& at, bool has_pre_file, Format* f,
                 const Rules& r) {
  const std::string cols = at + "/columns";
  f->col_angle = d.columns.crank_angle;
  f->col_main = d.columns.p_main;
  f->col_pre = d.columns.p_pre.value_or(0);
  f->ptr_col_angle = r.At(cols + "/crank_angle");
  f->ptr_col_main = r.At(cols + "/p_main");
  if (d.columns.p_pre) f->ptr_col_pre = r.At(cols + "/p_pre");
  if (has_pre_file && !d.columns.p_pre)
    r.Missing(cols + "/p_pre", "required with prechamber_file: its prechamber-pressure column");
  if (f->col_main == f->col_angle) r.Violated(cols + "/p_main", "p_main != crank_angle");
  if (f->col_pre != 0 && f->col_pre == f->col_angle)
    r.Violated(cols + "/p_pre", "p_pre != crank_angle");
  if (f->col_pre != 0 && f->col_pre == f->col_main && !has_pre_file)
    r.Violated(cols + "/p_pre",
               "p_pre != p_main (unless the prechamber pressure is in prechamber_file)");
  f->unit = d.pressure_unit;
  f->ptr_unit = r.At(at + "/pressure_unit");
  f->pa_per_unit = PaPerUnit(f->unit);
  f->check_rise = d.check_pressure_rise;
  f->reference = d.pressure_reference;
  static const char* const kReferences[] = {"absolute", "gauge", "unpegged"};
  f->reference_text = kReferences[static_cast<int>(d.pressure_reference)];
  if (f->reference == Reference::kGauge) {
    if (d.ambient_bar)
      f->ambient_pa = units::BarToPa(*d.ambient_bar);
    else
      r.Missing(at + "/ambient_bar",
                "required with pressure_reference \"gauge\": absolute = gauge + ambient");
  } else if (d.ambient_bar) {
    r.Problem(at + "/ambient_bar", "only used with pressure_reference \"gauge\" (here \"" +
                                       f->reference_text + "\"); remove it");
  }
}

Format FormatFrom(const FormatDoc& d, const std::string& at, bool has_pre_file, const Rules& r) {
  Format f;
  f.delimiter = d.delimiter;
  static const char* const kDelimiters[] = {",", ";", "\\t", "whitespace"};
  f.delimiter_text = kDelimiters[static_cast<int>(d.delimiter)];
  f.header_lines = d.header_lines;
  ColumnsFrom(d, at, has_pre_file, &f, r);
  const std::string ca = at + "/crank_angle";
  if (d.crank_angle.convention == "zero_to_720") {
    f.zero_to_720 = true;
    if (d.crank_angle.firing_tdc_deg)
      f.firing_tdc_deg = *d.crank_angle.firing_tdc_deg;
    else
      r.Missing(ca + "/firing_tdc_deg",
                "required with convention \"zero_to_720\": the file angle of firing TDC");
  } else if (d.crank_angle.firing_tdc_deg) {
    r.Problem(ca + "/firing_tdc_deg",
              "only with convention \"zero_to_720\" (with \"tdc0_pm360\" firing TDC is at 0); "
              "remove it");
  }
  const std::string cl = at + "/cycle_layout";
  f.ptr_layout = r.At(cl);
  if (d.cycle_layout.type == "stacked") {
    f.stacked = true;
    if (d.cycle_layout.cycles)
      f.cycles = *d.cycle_layout.cycles;
    else
      r.Missing(cl + "/cycles", "required with type \"stacked\": the number of cycles");
  } else if (d.cycle_layout.cycles) {
    r.Problem(cl + "/cycles", "only with type \"stacked\" (\"averaged\" is one cycle); remove it");
  }
  if (d.samples_per_cycle) {
    f.samples_per_cycle = *d.samples_per_cycle;
    f.ptr_samples = r.At(at + "/samples_per_cycle");
  }
  return f;
}

void OperatingFrom(const OperatingDoc& d, const std::string& at, PointSpec* pt, const Rules& r) {
  pt->speed_rpm = d.speed_rpm;
  pt->p_intake_bar = d.p_intake_bar;
  pt->t_intake_k = d.t_intake_k;
  // Fuel: exactly one of three keys (the merge took the defaults' only for a point with none).
  std::vector<std::string> given;
  if (d.fuel_mg) given.emplace_back("fuel_mg");
  if (d.fuel_g_s) given.emplace_back("fuel_g_s");
  if (d.fuel_g_s_from_column) given.emplace_back("fuel_g_s_from_column");
  if (given.empty()) {
    r.Missing(at + "/fuel_mg",
              "fuel per cycle, 0 = motored; or fuel_g_s, or fuel_g_s_from_column: one of them");
  } else {
    if (given.size() > 1)
      r.Problem(at + "/" + given[1],
                "give only one of fuel_mg, fuel_g_s, fuel_g_s_from_column (also " +
                    r.At(at + "/" + given[0]) + ")");
    pt->ptr_fuel = r.At(at + "/" + given[0]);
    if (given[0] == "fuel_g_s_from_column") {
      pt->fuel_kind = FuelKind::kColumn;
      pt->fuel_column = *d.fuel_g_s_from_column;
    } else {
      pt->fuel_kind = given[0] == "fuel_mg" ? FuelKind::kMg : FuelKind::kGramPerSecond;
      pt->fuel_value = given[0] == "fuel_mg" ? *d.fuel_mg : *d.fuel_g_s;
    }
  }
  if (d.static_injection_deg_btdc) {
    pt->has_injection = true;
    pt->injection_deg_btdc = *d.static_injection_deg_btdc;
  }
  if (d.exhaust) {
    pt->has_exhaust = true;
    pt->co_pct = d.exhaust->co_pct;
    pt->hc_ppm = d.exhaust->hc_ppm;
    pt->hc_carbon_atoms = d.exhaust->hc_carbon_atoms;
    pt->co2_pct = d.exhaust->co2_pct;
  }
}

/// The keys of a pegging method besides "method", and those it requires.
struct MethodKeys {
  const char* method;
  PegMethod peg;
  std::vector<std::string> keys, required;
  const char* why;  ///< what the required keys are
};

const std::vector<MethodKeys>& PegMethods() {
  static const std::vector<MethodKeys> methods = {
      {"intake_pressure",
       PegMethod::kIntakePressure,
       {"window_deg"},
       {"window_deg"},
       "[from, to] in deg CA"},
      {"offset_bar", PegMethod::kOffset, {"value"}, {"value"}, "bar, added to the trace"},
      {"polytropic",
       PegMethod::kPolytropic,
       {"window_deg", "exponent", "compression_ratio", "stroke_mm", "con_rod_mm"},
       {"window_deg", "compression_ratio", "stroke_mm", "con_rod_mm"},
       "polytropic pegging needs the window and the volume: window_deg, compression_ratio, "
       "stroke_mm, con_rod_mm"},
  };
  return methods;
}

Pegging PeggingFrom(const PeggingDoc& d, const std::string& at, const Rules& r) {
  Pegging g;
  g.ptr = r.At(at);
  const MethodKeys* m = nullptr;
  for (const MethodKeys& k : PegMethods())
    if (d.method == k.method) m = &k;
  g.method = m->peg;
  const std::pair<std::string, bool> present[] = {
      {"window_deg", d.window_deg.has_value()},
      {"value", d.value.has_value()},
      {"exponent", d.exponent.has_value()},
      {"compression_ratio", d.compression_ratio.has_value()},
      {"stroke_mm", d.stroke_mm.has_value()},
      {"con_rod_mm", d.con_rod_mm.has_value()}};
  std::string keys = "method";
  for (const std::string& k : m->keys) keys += ", " + k;
  for (const auto& [key, has] : present) {
    const auto in = [&](const std::vector<std::string>& v) {
      return std::find(v.begin(), v.end(), key) != v.end();
    };
    if (has && !in(m->keys))
      r.Problem(at + "/" + key, "not a key of method \"" + std::string(m->method) +
                                    "\" (its keys: " + keys + "); remove it");
    if (!has && in(m->required)) r.Missing(at + "/" + key, m->why);
  }
  if (d.window_deg) {
    const std::vector<double>& w = *d.window_deg;
    const std::string wp = at + "/window_deg";
    if (w.size() != 2) {
      r.Violated(wp, "window_deg is [from, to]");
    } else {
      g.window_lo_deg = w[0];
      g.window_hi_deg = w[1];
      if (!(w[0] < w[1])) r.Violated(wp, "from < to");
    }
  }
  g.offset_pa = units::BarToPa(d.value.value_or(0.0));
  g.exponent = d.exponent.value_or(kDefaultPolytropicExponent);
  g.compression_ratio = d.compression_ratio.value_or(0.0);
  if (d.stroke_mm && d.con_rod_mm && !(*d.con_rod_mm > 0.5 * *d.stroke_mm))
    r.Violated(at + "/con_rod_mm", "con_rod_mm > stroke_mm / 2");
  g.stroke_m = d.stroke_mm.value_or(0.0) * units::kMPerMm;
  g.con_rod_m = d.con_rod_mm.value_or(0.0) * units::kMPerMm;
  return g;
}

void ProcessingFrom(const ProcessingDoc& d, const std::string& at, PointSpec* pt, const Rules& r) {
  pt->tdc_offset_deg = d.tdc_offset_deg;
  if (d.smoothing) {
    const std::string sp = at + "/smoothing";
    pt->smooth = {true, d.smoothing->window, d.smoothing->order, r.At(sp)};
    if (d.smoothing->window % 2 == 0) r.Violated(sp + "/window", "window is odd");
    if (d.smoothing->order >= d.smoothing->window - 1)
      r.Violated(sp + "/order", "order < window - 1");
  }
  if (d.applied_filter) pt->applied = {d.applied_filter->window_deg, d.applied_filter->order};
  if (d.pegging) pt->peg = PeggingFrom(*d.pegging, at + "/pegging", r);
  if (pt->fmt.reference == Reference::kUnpegged && pt->peg.method == PegMethod::kNone)
    r.Missing(at + "/pegging",
              "required with pressure_reference \"unpegged\": \"intake_pressure\", "
              "\"offset_bar\" or \"polytropic\"");
}

PointSpec PointFrom(const PointDoc& d, const std::string& at, const std::string& path,
                    const Rules& r) {
  PointSpec pt;
  pt.ptr = at;
  pt.name = d.name;
  pt.description = d.description.value_or("");
  pt.session = d.session.value_or("");
  pt.ptr_file = at + "/file";
  pt.file = ResolvePath(path, d.file);
  if (d.prechamber_file) {
    pt.ptr_pre_file = at + "/prechamber_file";
    pt.pre_file = ResolvePath(path, *d.prechamber_file);
  }
  pt.fmt = FormatFrom(d.format, at + "/format", !pt.pre_file.empty(), r);
  OperatingFrom(d.operating, at + "/operating", &pt, r);
  ProcessingFrom(d.processing, at + "/processing", &pt, r);
  return pt;
}

SetSpec SetFrom(const SetDoc& d, const std::string& path, const Rules& r) {
  SetSpec s;
  s.name = d.name;
  s.description = d.description.value_or("");
  // The points of one session share the session-scope nuisances of a calibration (TDC offset).
  s.session = d.session.value_or(d.name);
  s.sigma_floor_bar = d.sigma_floor_bar;
  std::map<std::string, std::string> names;
  for (std::size_t i = 0; i < d.points.size(); ++i) {
    const std::string at = "/points/" + std::to_string(i);
    PointSpec pt = PointFrom(d.points[i], at, path, r);
    const auto [it, inserted] = names.emplace(pt.name, at + "/name");
    if (!inserted)
      r.Problem(at + "/name", "duplicate point name \"" + pt.name + "\" (also " + it->second +
                                  "); names must be unique within the set");
    s.points.push_back(std::move(pt));
  }
  return s;
}

}  // namespace

SetSpec ReadSetFile(const Json& j, const std::string& path, const SetOrigins* origins) {
  RefuseOtherFileKind(j, path, "measurement set");
  DocumentProblems pr(path, origins);
  if (!j.is_object()) {
    pr.Add("", "/: expected an object, got " + JsonKind(j));
    pr.ThrowIfAny();
  }
  PointerAliases aliases;
  const Json merged = MergedSet(j, &aliases, &pr);
  SetDoc d;
  ReadDocument(merged, &d, &pr, &aliases);
  pr.ThrowIfAny();
  SetSpec s = SetFrom(d, path, Rules(merged, aliases, &pr));
  pr.ThrowIfAny();
  return s;
}

}  // namespace measurement_set

Json schema::MeasurementSetBody() {
  using measurement_set::SetDoc;
  Json root = SchemaWriter::Of<SetDoc>();
  Json& top = root["properties"];
  // A point's section may take any of its keys from /defaults: the file requires none of them
  // (the merged point does: the loader's rule); a null block is none. A section's schema is one
  // $defs entry for the points and /defaults.
  Json& point = top["points"]["items"];
  point["required"] = Json::array({"name", "file"});
  Json defs = Json::object();
  for (Json* sections : {&point["properties"], &top["defaults"]["properties"]}) {
    for (const std::string& s : measurement_set::kSections) {
      Json& section = (*sections)[s];
      section.erase("required");
      for (const std::string& k : measurement_set::Switchable(s))
        section["properties"][k]["type"] = Json::array({"object", "null"});
      const Json doc = section.value("description", Json());
      section.erase("description");
      defs[s] = section;
      section = Json{{"$ref", "#/$defs/" + s}};
      if (doc.is_string()) section["description"] = doc;
    }
  }
  root["$defs"] = defs;  // last: a new key of root moves `top` (ordered_json objects are vectors)
  return root;
}

std::vector<KeyRow> schema::MeasurementSetKeys() {
  // The keys of /defaults/<section> are those of /points/<i>/<section>: listed there once.
  std::vector<KeyRow> rows;
  for (KeyRow& r : KeyTableWriter::RowsOf<measurement_set::SetDoc>()) {
    const bool in_defaults =
        r.key.rfind("/defaults/", 0) == 0 && std::count(r.key.begin(), r.key.end(), '/') > 2;
    if (!in_defaults) rows.push_back(std::move(r));
  }
  return rows;
}

}  // namespace idisim::io
