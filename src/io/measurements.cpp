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
#include "analysis/trace_processing.h"
#include "core/errors.h"
#include "core/units.h"
#include "io/files.h"
#include "io/measurement_set_json.h"
#include "io/text.h"
#include "io/utf8.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;

// ------------------------------------------------------------------------------------------------
// Limits and defaults (documented in docs/measurements.md; those of the set file's keys are in
// io/measurement_set_json.h).

// The parsed spec of the set file.
using measurement_set::Delimiter;
using measurement_set::Format;
using measurement_set::FuelKind;
using measurement_set::kCycleDeg;
using measurement_set::kMinRows;
using measurement_set::PaPerUnit;
using measurement_set::Pegging;
using measurement_set::PegMethod;
using measurement_set::PointSpec;
using measurement_set::Reference;

constexpr double kMinCoverage = 0.9;        ///< a trace must cover 90 % of the 720° cycle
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
using analysis::kMinPegSamples;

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

/// The text of a trace file, checked (a regular file of at most kMaxTraceFileBytes, no gzip, no
/// NUL byte) and without a UTF-8 byte-order mark.
std::string TraceText(const std::string& file, const std::string& ptr_file,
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
  return text;
}

Columns ReadColumns(const std::string& file, const PointSpec& pt, const std::string& ptr_file,
                    const std::vector<int>& cols, const std::vector<std::string>& col_ptrs,
                    const std::string& suffix, const std::string& set_label) {
  const std::string text = TraceText(file, ptr_file, suffix, set_label);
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

/// The reference cycle the others must repeat, chosen so that a missing or extra row is blamed on
/// the cycle that has it: among the cycles with the declared samples_per_cycle (else with the most
/// common sample count, all counts that tie), the one with the most even steps (smallest
/// largest/smallest step: a missing row doubles a step, an extra one splits it).
std::size_t ReferenceCycle(const CycleSplit& out, const std::vector<double>& a, const Format& f) {
  std::size_t ref = 0;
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
  return ref;
}

/// Every cycle repeats the angle sequence of cycle `ref` (its cycle-local angles `local`).
void CheckCyclesMatch(const Columns& c, const CycleSplit& out, std::size_t ref,
                      const std::vector<double>& local, const std::string& suffix) {
  const auto& a = c.v[0];
  auto where = [&](std::size_t row) { return c.file + ":" + std::to_string(c.line[row]) + ": "; };
  const auto local_of = [&](std::size_t k, std::size_t j) {
    return a[out.rows[k][j]] - out.shift_deg[k];
  };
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
}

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

  // Every cycle must repeat one angle sequence, that of the reference cycle.
  const std::size_t ref = ReferenceCycle(out, a, f);
  const auto local_of = [&](std::size_t k, std::size_t j) {
    return a[out.rows[k][j]] - out.shift_deg[k];
  };
  local.clear();
  for (std::size_t j = 0; j < out.rows[ref].size(); ++j) local.push_back(local_of(ref, j));
  const std::size_t n = local.size();
  CheckCyclesMatch(c, out, ref, local, suffix);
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

/// The trace file(s) of a point as read: the main file's requested columns (crank angle, p_main,
/// then p_pre when it is in the main file, then the fuel column) and a prechamber file's.
struct Traces {
  Columns main, pre;
  bool has_pre = false;      ///< a prechamber pressure, in the main file or its own
  bool pre_in_main = false;  ///< … in the main file, column i_pre
  std::size_t i_pre = 0, i_fuel = 0;
  /// The raw prechamber column (the main pressure's when there is none).
  const std::vector<double>& RawPre() const {
    return !has_pre ? main.v[1] : pre_in_main ? main.v[i_pre] : pre.v[1];
  }
};

/// 1. Read: the columns of the trace file(s), their units checked; the files into `mp`.
Traces ReadTraces(const PointSpec& pt, const std::string& suffix, const std::string& set_label,
                  engine::MeasuredPoint* mp) {
  const Format& f = pt.fmt;
  Traces t;
  t.pre_in_main = f.col_pre != 0 && pt.pre_file.empty();
  std::vector<int> cols = {f.col_angle, f.col_main};
  std::vector<std::string> col_ptrs = {f.ptr_col_angle, f.ptr_col_main};
  t.i_pre = cols.size();
  if (t.pre_in_main) {
    cols.push_back(f.col_pre);
    col_ptrs.push_back(f.ptr_col_pre);
  }
  t.i_fuel = cols.size();
  if (pt.fuel_kind == FuelKind::kColumn) {
    cols.push_back(pt.fuel_column);
    col_ptrs.push_back(pt.ptr_fuel);
  }
  t.main = ReadColumns(pt.file, pt, pt.ptr_file, cols, col_ptrs, suffix, set_label);
  mp->source_files.push_back(pt.file);
  CheckUnit(t.main, 1, f.col_main, pt, suffix);
  t.has_pre = f.col_pre != 0;
  if (t.has_pre && !pt.pre_file.empty()) {
    t.pre = ReadColumns(pt.pre_file, pt, pt.ptr_pre_file, {f.col_angle, f.col_pre},
                        {f.ptr_col_angle, f.ptr_col_pre}, suffix, set_label);
    mp->source_files.push_back(pt.pre_file);
    const Columns& main = t.main;
    const Columns& pre = t.pre;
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
  } else if (t.pre_in_main) {
    CheckUnit(t.main, t.i_pre, f.col_pre, pt, suffix);
  }
  return t;
}

/// The detail of the "read" step.
std::string ReadDetail(const PointSpec& pt, const Traces& t, std::size_t ncyc, std::size_t n) {
  const Format& f = pt.fmt;
  std::string d = pt.file + ": " + std::to_string(t.main.line.size()) + " rows × " +
                  std::to_string(t.main.num_columns) + " columns (delimiter \"" + f.delimiter_text +
                  "\", " + std::to_string(f.header_lines) + " header lines); crank angle col " +
                  std::to_string(f.col_angle) + ", p_main col " + std::to_string(f.col_main);
  if (t.has_pre)
    d += ", p_pre col " + std::to_string(f.col_pre) +
         (pt.pre_file.empty() ? std::string() : " of " + pt.pre_file);
  d += "; " + f.unit + " → Pa, " + f.reference_text;
  if (f.reference == Reference::kGauge)
    d += " (+ ambient " + Num(units::PaToBar(f.ambient_pa)) + " bar)";
  d += "; " +
       std::string(f.zero_to_720 ? "zero_to_720 (firing TDC at " + Num(f.firing_tdc_deg) + "°)"
                                 : "tdc0_pm360") +
       "; " + std::to_string(ncyc) + " cycle" + (ncyc == 1 ? "" : "s") + " × " + std::to_string(n) +
       " samples";
  return d;
}

using analysis::Cycles;

/// 4. Smoothing (per cycle) of `pm` and `pp`, recorded in `mp`.
void Smooth(const PointSpec& pt, const std::vector<double>& theta_deg, const std::string& suffix,
            Cycles* pm, Cycles* pp, engine::MeasuredPoint* mp) {
  const std::size_t n = theta_deg.size();
  const analysis::GridSteps steps = analysis::StepsOf(theta_deg);
  if (!steps.Uniform()) {
    throw DataError(pt.file + ": smoothing (" + pt.smooth.ptr +
                    ") needs a uniform crank-angle step; the steps are " + Num4(steps.min_deg) +
                    "…" + Num4(steps.max_deg) + "°" + suffix);
  }
  if (static_cast<std::size_t>(pt.smooth.window) > n) {
    throw DataError(pt.file + ": the smoothing window (" + std::to_string(pt.smooth.window) +
                    " samples, " + pt.smooth.ptr + "/window) is longer than the cycle (" +
                    std::to_string(n) + " samples)" + suffix);
  }
  const double step = (theta_deg.back() - theta_deg.front()) / static_cast<double>(n - 1);
  const bool periodic = analysis::CoversCycle(theta_deg);
  analysis::SmoothCycles(pt.smooth.window, pt.smooth.order, periodic, pm);
  analysis::SmoothCycles(pt.smooth.window, pt.smooth.order, periodic, pp);
  mp->processing.push_back(
      {"smooth_savitzky_golay",
       "order " + std::to_string(pt.smooth.order) + ", window " + std::to_string(pt.smooth.window) +
           " samples (" + Num4(step * pt.smooth.window) +
           "°), symmetric weights (zero phase), each cycle" +
           (pp->empty() ? "" : ", both chambers") +
           (periodic ? "; periodic over the cycle" : "; ends: fit of the first/last window")});
}

/// 5. Pegging (per cycle, each chamber) of `pm` and `pp`, recorded in `mp`.
void Peg(const PointSpec& pt, const std::vector<double>& theta_deg, const std::string& suffix,
         Cycles* pm, Cycles* pp, engine::MeasuredPoint* mp) {
  const Pegging& g = pt.peg;
  std::vector<double> off_main, off_pre;
  const std::string window = "[" + Num(g.window_lo_deg) + "°, " + Num(g.window_hi_deg) + "°]";
  auto offset_of = [&](const std::vector<double>& p, const char* chamber) {
    if (g.method == PegMethod::kOffset) return g.offset_pa;
    double off = 0;
    int count = 0;
    if (g.method == PegMethod::kIntakePressure) {
      const double mean =
          analysis::WindowMean(theta_deg, p, g.window_lo_deg, g.window_hi_deg, &count);
      off = units::BarToPa(pt.p_intake_bar) - mean;
    } else {
      analysis::WindowMean(theta_deg, p, g.window_lo_deg, g.window_hi_deg, &count);
      const analysis::PolytropicPeg poly{g.stroke_m, g.con_rod_m,     g.compression_ratio,
                                         g.exponent, g.window_lo_deg, g.window_hi_deg};
      if (count >= kMinPegSamples && !analysis::FixedExponentPegOffset(theta_deg, p, poly, &off)) {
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
  for (auto& c : *pm) {
    const double off = offset_of(c, "main-chamber");
    off_main.push_back(off);
    for (double& x : c) x += off;
  }
  for (auto& c : *pp) {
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
    if (!pp->empty()) d += ", prechamber " + OffsetText(off_pre);
  }
  d += "; each cycle";
  mp->processing.push_back({"peg", d});
}

/// 6. Average and σ of `pm` and `pp` into `mp` (which keeps the cycles), recorded.
void AverageCycles(double sigma_floor_pa, Cycles pm, Cycles pp, engine::MeasuredPoint* mp) {
  const std::size_t ncyc = pm.size();
  const bool has_pre = !pp.empty();
  std::vector<double> sd_main, sd_pre;
  analysis::CycleMean m = analysis::MeanOverCycles(pm, sigma_floor_pa);
  mp->p_main_pa = std::move(m.mean);
  mp->sigma_pa = std::move(m.sigma);
  sd_main = std::move(m.std_dev);
  if (has_pre) {
    m = analysis::MeanOverCycles(pp, sigma_floor_pa);
    mp->p_pre_pa = std::move(m.mean);
    mp->sigma_pre_pa = std::move(m.sigma);
    sd_pre = std::move(m.std_dev);
  }
  mp->cycles_averaged = static_cast<int>(ncyc);
  mp->cycle_p_main_pa = std::move(pm);  // kept for the cycle analysis
  mp->cycle_p_pre_pa = std::move(pp);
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
  mp->processing.push_back({"average", d});
}

/// The operating data of the point into `mp` (the fuel from its column of the main file).
void OperatingData(const PointSpec& pt, const Traces& t, const std::string& suffix,
                   engine::MeasuredPoint* mp) {
  mp->speed_rad_s = units::RpmToRadS(pt.speed_rpm);
  const double cycles_per_s = pt.speed_rpm / 120.0;
  if (pt.fuel_kind == FuelKind::kMg) {
    mp->fuel_kg = pt.fuel_value * units::kKgPerMg;
  } else {
    double g_s = pt.fuel_value;
    if (pt.fuel_kind == FuelKind::kColumn) {
      g_s = 0;
      for (double x : t.main.v[t.i_fuel]) g_s += x;
      g_s /= static_cast<double>(t.main.v[t.i_fuel].size());
      if (!(g_s >= 0.0)) {
        throw DataError(pt.file + ": the fuel column " + std::to_string(pt.fuel_column) + " (" +
                        pt.ptr_fuel + ") has a negative mean " + Num4(g_s) + " g/s" + suffix);
      }
    }
    mp->fuel_kg = g_s / cycles_per_s * units::kKgPerG;
    mp->processing.push_back(
        {"fuel", "fuel per cycle " + Fixed(mp->fuel_kg / units::kKgPerMg, 3) +
                     " mg = " + Num4(g_s) + " g/s" +
                     (pt.fuel_kind == FuelKind::kColumn
                          ? " (mean of column " + std::to_string(pt.fuel_column) + ")"
                          : std::string()) +
                     " ÷ (" + Num(pt.speed_rpm) + " rpm / 120)"});
  }
  mp->p_intake_pa = units::BarToPa(pt.p_intake_bar);
  mp->t_intake_k = pt.t_intake_k;
  mp->applied_filter_window_rad = units::DegToRad(pt.applied.window_deg);
  mp->applied_filter_order = pt.applied.order;
  if (pt.applied.window_deg > 0)
    mp->processing.push_back(
        {"applied_filter", "Savitzky-Golay filter of the source (window " +
                               Num(pt.applied.window_deg) + " deg, order " +
                               std::to_string(pt.applied.order) +
                               "): applied to the model trace before comparison"});
  mp->has_injection_timing = pt.has_injection;
  mp->static_injection_rad = pt.has_injection ? -units::DegToRad(pt.injection_deg_btdc) : 0.0;
  mp->has_exhaust = pt.has_exhaust;
  mp->exhaust_co = pt.co_pct * 1e-2;
  mp->exhaust_co2 = pt.co2_pct * 1e-2;
  mp->exhaust_hc = pt.hc_ppm * 1e-6;
  mp->exhaust_hc_carbon_atoms = pt.hc_carbon_atoms;
}

engine::MeasuredPoint LoadPoint(const PointSpec& pt, double sigma_floor_pa,
                                const std::string& set_label) {
  const std::string suffix = " (point '" + pt.name + "' of " + set_label + ")";
  const Format& f = pt.fmt;
  engine::MeasuredPoint mp;
  mp.name = pt.name;

  // 1. Read; 2. Cycles.
  const Traces t = ReadTraces(pt, suffix, set_label, &mp);
  const CycleSplit cs = SplitCycles(t.main, pt, suffix);
  const std::size_t n = cs.theta_deg.size();
  const std::size_t ncyc = cs.rows.size();
  mp.processing.push_back({"read", ReadDetail(pt, t, ncyc, n)});

  // 3. TDC shift.
  std::vector<std::size_t> order;
  const std::vector<double> theta_deg =
      analysis::TdcFrameAngles(cs.theta_deg, pt.tdc_offset_deg, &order);
  mp.processing.push_back(
      {"tdc_shift", "θ = θ_file − (" + Num(pt.tdc_offset_deg) + "°) (tdc_offset_deg" +
                        (pt.tdc_offset_deg == 0 ? ": none" : "") +
                        "), wrapped into [−360°, 360°); θ " + Fixed(theta_deg.front(), 3) + "…" +
                        Fixed(theta_deg.back(), 3) + "°"});

  // Per-cycle pressures in Pa absolute (before pegging), in the order of θ.
  const double add = f.reference == Reference::kGauge ? f.ambient_pa : 0.0;
  const std::vector<double>& raw_pre = t.RawPre();
  Cycles pm(ncyc, std::vector<double>(n)), pp;
  if (t.has_pre) pp.assign(ncyc, std::vector<double>(n));
  for (std::size_t k = 0; k < ncyc; ++k) {
    for (std::size_t j = 0; j < n; ++j) {
      const std::size_t row = cs.rows[k][order[j]];
      pm[k][j] = t.main.v[1][row] * f.pa_per_unit + add;
      if (t.has_pre) pp[k][j] = raw_pre[row] * f.pa_per_unit + add;
    }
  }

  // The sample noise as read, before any smoothing (for analysis' noise test).
  mp.raw_noise_pa = analysis::MedianNoise(pm);
  mp.raw_noise_pre_pa = analysis::MedianNoise(pp);

  // 4. Smoothing; 5. pegging; 6. average and σ.
  if (pt.smooth.on) Smooth(pt, theta_deg, suffix, &pm, &pp, &mp);
  if (pt.peg.method != PegMethod::kNone) Peg(pt, theta_deg, suffix, &pm, &pp, &mp);
  AverageCycles(sigma_floor_pa, std::move(pm), std::move(pp), &mp);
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
  if (t.has_pre) check_positive(mp.p_pre_pa, "prechamber");
  mp.theta_rad.resize(n);
  for (std::size_t j = 0; j < n; ++j) mp.theta_rad[j] = units::DegToRad(theta_deg[j]);
  OperatingData(pt, t, suffix, &mp);
  return mp;
}

engine::MeasurementSet SetFromJson(const Json& j, const std::string& path,
                                   const SetOrigins* origins) {
  const measurement_set::SetSpec spec = measurement_set::ReadSetFile(j, path, origins);
  engine::MeasurementSet set;
  set.path = path;
  set.name = spec.name;
  set.description = spec.description;
  for (const PointSpec& pt : spec.points) {
    set.points.push_back(LoadPoint(pt, units::BarToPa(spec.sigma_floor_bar), path));
    set.points.back().session = pt.session.empty() ? spec.session : pt.session;
  }
  return set;
}

}  // namespace

engine::MeasurementSet MeasurementSetFromJson(const Json& j, const std::string& path) {
  return SetFromJson(j, path, nullptr);
}

engine::MeasurementSet LoadMeasurementSet(const std::string& path,
                                          const std::vector<std::string>& sets) {
  Json j = LoadJsonFile(path);
  ApplyOverrides(j, sets, path);
  const SetOrigins origins = OriginsOf(sets);
  return SetFromJson(j, path, &origins);
}

}  // namespace idisim::io
