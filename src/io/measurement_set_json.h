// The measurement-set file (docs/measurements.md) on the document layer: each point's sections are
// merged key-wise over the set's /defaults, the merged document is read strictly (io/document.h),
// the rules across keys are checked on the finished document, every problem at once; the result is
// the parsed spec of every point, from which io/measurements.cpp reads and pre-processes the
// traces. SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <vector>

#include "core/units.h"
#include "io/json.h"

namespace idisim::io::measurement_set {

constexpr double kDefaultSigmaFloorBar = 0.05;
constexpr int kMinRows = 100;  ///< a trace needs at least this many data rows
constexpr double kCycleDeg = 720.0;
constexpr double kMaxTdcOffsetDeg = 30.0;
constexpr double kDefaultPolytropicExponent = 1.35;

/// The field separator; the values in the order of format/delimiter's choices.
enum class Delimiter { kComma, kSemicolon, kTab, kWhitespace };
/// The pressure reference; the values in the order of format/pressure_reference's choices.
enum class Reference { kAbsolute, kGauge, kUnpegged };
enum class PegMethod { kNone, kIntakePressure, kOffset, kPolytropic };
enum class FuelKind { kMg, kGramPerSecond, kColumn };

/// Pa per unit of a pressure_unit ("bar", "kPa", "Pa", "MPa", "psi").
double PaPerUnit(const std::string& unit);

/// How to read a point's trace file. The ptr_* members are the file's JSON pointers of the keys
/// (a key taken from /defaults at its /defaults pointer), for the messages about the traces.
struct Format {
  Delimiter delimiter = Delimiter::kComma;
  std::string delimiter_text;  ///< as messages show it ("\\t" for a tab)
  int header_lines = 0;
  int col_angle = 0, col_main = 0, col_pre = 0;  ///< 1-based; 0 = none
  std::string ptr_col_angle, ptr_col_main, ptr_col_pre;
  std::string unit = "bar";
  std::string ptr_unit;
  double pa_per_unit = units::kPaPerBar;
  bool check_rise = true;  ///< the rise check of the unit plausibility (format/check_pressure_rise)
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

/// One point of the set, its sections merged over /defaults and checked.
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

struct SetSpec {
  std::string name, description;
  std::string session;  ///< the session of the points that do not name their own
  double sigma_floor_bar = kDefaultSigmaFloorBar;
  std::vector<PointSpec> points;
};

/// The set document `j` of the file `path` (trace paths are resolved against its folder), read
/// strictly. Throws ConfigError listing every problem of the file ("<path>: <pointer>...", each
/// noting the --set item of `origins` its value came from), or one naming another kind of file.
SetSpec ReadSetFile(const Json& j, const std::string& path, const SetOrigins* origins);

}  // namespace idisim::io::measurement_set
