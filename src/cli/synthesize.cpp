// `idisim synthesize`: a synthetic "measured" pressure trace from the model, with noise, cycle-to-
// cycle scatter and sensor offsets, plus a measurement-set JSON that reads it
// (docs/measurements.md). SPDX-License-Identifier: MIT
//
// Per operating point: engine::RunSteady (and, for the scatter, the same model motored), then
// engine::TraceSynthesizer (engine/synthetic_trace.h; periodic linear interpolation) for cycle
// k = 1…N and sample j at the file angle a_j = −360° + j·res:
//   p_k(a_j) = p_mot(a_j − D) + f_k [p(a_j − D) − p_mot(a_j − D)] + S z_kj − P,
//   f_k = 1 + (C/100) z_k,
// (so the file's TDC is off by D: true θ = a − D), with z standard normals from
// std::mt19937_64(seed) by Box–Muller (engine::StandardNormal, bit-for-bit reproducible; the draw
// order is z_k, then z_kj for the main chamber and the prechamber, sample by sample).
#include "cli/synthesize.h"

#include <unistd.h>

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/errors.h"
#include "core/units.h"
#include "engine/steady.h"
#include "engine/synthetic_trace.h"
#include "io/files.h"
#include "io/model_json.h"
#include "io/text.h"
#include "io/utf8.h"

namespace idisim::cli {
namespace {

namespace fs = std::filesystem;
using io::Json;

/// Window of the intake-pressure peg written into the set (BDC of the intake stroke).
constexpr int kPegWindowLoDeg = -190;
constexpr int kPegWindowHiDeg = -170;

bool Finite(const engine::SteadyResult& r) {
  if (r.trace.empty()) return false;
  for (const auto& row : r.trace)
    if (!std::isfinite(row.d.p_main) || !std::isfinite(row.d.p_pre)) return false;
  return true;
}

std::string NumText(double x) { return io::FormatG(x, 17); }

/// Short text of a number for descriptions.
std::string ShortText(double x) { return io::FormatG(x, 10); }

/// Decimals needed to print multiples of `res` exactly (at most 6).
int DecimalsFor(double res) {
  for (int d = 0; d < 6; ++d) {
    const double s = res * std::pow(10.0, d);
    if (std::fabs(s - std::round(s)) < 1e-9 * std::max(1.0, s)) return d;
  }
  return 6;
}

/// A model value in its file unit, as the shortest decimal (for the set JSON).
double FileValue(double si, const char* pointer) {
  const auto f = io::FindField(pointer);
  IDISIM_DEMAND(f.has_value());
  return ToFileUnits(si, *f);
}

[[noreturn]] void BadOption(const std::string& opt, double v, const std::string& rule) {
  throw ConfigError(opt + " = " + ShortText(v) + ": violated constraint " + rule);
}

// The options' ranges (nothing is written on bad input); returns the samples per cycle.
std::size_t CheckSynthesisOptions(const SynthesizeArgs* o) {
  if (o->cycles < 1 || o->cycles > 10000) BadOption("--cycles", o->cycles, "1 <= cycles <= 10000");
  if (!(o->noise_bar >= 0.0 && o->noise_bar <= 10.0))
    BadOption("--noise-bar", o->noise_bar, "0 <= noise-bar <= 10");
  if (!(o->scatter_pct >= 0.0 && o->scatter_pct <= 20.0))
    BadOption("--cycle-scatter-pct", o->scatter_pct, "0 <= cycle-scatter-pct <= 20");
  if (!(std::fabs(o->peg_bar) <= 10.0))
    BadOption("--peg-offset-bar", o->peg_bar, "|peg-offset-bar| <= 10");
  if (!(std::fabs(o->tdc_deg) <= 10.0))
    BadOption("--tdc-offset-deg", o->tdc_deg, "|tdc-offset-deg| <= 10");
  if (!(o->res_deg >= 0.01 && o->res_deg <= 5.0))
    BadOption("--resolution-deg", o->res_deg, "0.01 <= resolution-deg <= 5");
  const long m_long = std::lround(720.0 / o->res_deg);
  if (std::fabs(static_cast<double>(m_long) * o->res_deg - 720.0) > 1e-9 * 720.0)
    BadOption("--resolution-deg", o->res_deg, "720 / resolution-deg is an integer");
  return static_cast<std::size_t>(m_long);
}

// Writes both files or neither: each is written in full under a temporary name first (a
// full disk fails here, and both temporaries go), then both are renamed into place (no space
// needed; only a kill between the two renames could pair the new trace with an old set file).
void WriteTraceAndSet(const fs::path& out, const fs::path& set_path, const std::string& csv,
                      const Json& set) {
  const std::string tag = ".synthesize-" + std::to_string(::getpid());
  const std::string csv_tmp = out.string() + tag, set_tmp = set_path.string() + tag;
  auto drop = [&] {
    std::error_code ec;
    fs::remove(csv_tmp, ec);
    fs::remove(set_tmp, ec);
  };
  try {
    io::WriteFileAtomic(csv_tmp, csv);
    io::WriteFileAtomic(set_tmp, set.dump(2) + "\n");
  } catch (...) {
    drop();
    throw;
  }
  std::error_code ec;
  fs::rename(csv_tmp, out, ec);
  if (!ec) fs::rename(set_tmp, set_path, ec);
  if (ec) {
    drop();
    throw Error(out.string() +
                ": cannot move the written trace and set file into place: " + ec.message());
  }
}

// The measurement set that reads the synthetic file (offsets deliberately not corrected: that is
// the calibration's job), with the provenance of the trace.
Json SyntheticSet(const engine::EngineModel& model, const SynthesisSpec& spec, std::size_t m,
                  const engine::SteadyResult& fired, const std::string& csv) {
  using namespace units;
  const std::string& name = spec.name;
  const auto& p = model.config;
  const bool idi = model.HasPrechamber();
  const double floor_bar = spec.noise_bar > 0.0 ? 0.5 * spec.noise_bar : 0.05;
  Json fmt;
  fmt["delimiter"] = ",";
  fmt["header_lines"] = 1;
  fmt["columns"] = idi ? Json{{"crank_angle", 1}, {"p_main", 2}, {"p_pre", 3}}
                       : Json{{"crank_angle", 1}, {"p_main", 2}};
  fmt["pressure_unit"] = "bar";
  fmt["pressure_reference"] = "unpegged";
  fmt["crank_angle"] = Json{{"convention", "tdc0_pm360"}};
  fmt["cycle_layout"] = spec.cycles > 1 ? Json{{"type", "stacked"}, {"cycles", spec.cycles}}
                                        : Json{{"type", "averaged"}};
  fmt["samples_per_cycle"] = m;
  Json op;
  op["speed_rpm"] = spec.speed_rpm;
  op["fuel_mg"] = spec.fuel_mg;
  op["p_intake_bar"] = FileValue(p.boundary.p_intake_pa, "/boundary/p_intake_bar");
  op["T_intake_K"] = FileValue(p.boundary.t_intake_k, "/boundary/T_intake_K");
  if (p.operating.fuel_kg > 0.0)
    op["static_injection_deg_btdc"] =
        FileValue(p.injection.static_timing_rad, "/injection/static_timing_deg_btdc");
  Json proc;
  proc["pegging"] = Json{{"method", "intake_pressure"},
                         {"window_deg", Json::array({kPegWindowLoDeg, kPegWindowHiDeg})}};
  proc["tdc_offset_deg"] = 0;
  Json point;
  point["name"] = name;
  point["description"] = "synthetic: " + p.name + " at " + ShortText(spec.speed_rpm) + " rpm, " +
                         ShortText(spec.fuel_mg) + " mg/cycle";
  point["file"] = spec.trace_file;
  point["format"] = fmt;
  point["operating"] = op;
  point["processing"] = proc;
  Json prov;
  prov["generator"] = "idisim synthesize";
  prov["model"] = spec.model_label;
  prov["model_sha256"] = spec.model_sha256;
  prov["overrides"] = spec.overrides;
  prov["speed_rpm"] = spec.speed_rpm;
  prov["fuel_mg"] = spec.fuel_mg;
  prov["cycles"] = spec.cycles;
  prov["resolution_deg"] = spec.res_deg;
  prov["noise_bar"] = spec.noise_bar;
  prov["cycle_scatter_pct"] = spec.scatter_pct;
  prov["peg_offset_bar"] = spec.peg_bar;
  prov["tdc_offset_deg"] = spec.tdc_deg;
  prov["seed"] = spec.seed;
  prov["method"] =
      "p_k(a) = p_mot(a - D) + f_k [p(a - D) - p_mot(a - D)] + S z - P, f_k = 1 + C/100 z_k; "
      "z: Box-Muller normals from std::mt19937_64(seed); linear periodic interpolation of the "
      "RunSteady trace";
  prov["model_imep_net_bar"] = PaToBar(fired.summary.imep_net_pa);
  prov["model_pmax_main_bar"] = PaToBar(fired.summary.pmax_main_pa);
  prov["model_converged"] = fired.summary.converged;
  prov["trace_sha256"] = io::Sha256Hex(csv);
  Json set;
  set["name"] = name;
  // What the set leaves for a user to correct, only where it is there.
  std::vector<std::string> faults;
  if (spec.peg_bar != 0)
    faults.push_back("deliberately unpegged (offset " + ShortText(-spec.peg_bar) + " bar)");
  if (spec.tdc_deg != 0) faults.push_back("its TDC is off by " + ShortText(spec.tdc_deg) + " deg");
  std::string description = "Synthetic pressure trace written by idisim synthesize, not measured.";
  if (faults.size() == 2)
    description += " The file is " + faults[0] + " and " + faults[1] +
                   "; this set does not correct either (see provenance).";
  else if (faults.size() == 1)
    description += " The file is " + faults[0] + "; this set does not correct it (see provenance).";
  else
    description += " Absolute pressure on the model's own crank angle (see provenance).";
  set["description"] = description;
  set["provenance"] = prov;
  set["sigma_floor_bar"] = floor_bar;
  set["points"] = Json::array({point});

  return set;
}

}  // namespace

SynthesizedTrace SynthesizeTrace(const engine::EngineModel& model, const SynthesisSpec& spec) {
  using namespace units;
  const auto& p = model.config;
  const bool idi = model.HasPrechamber();
  const engine::SteadyResult fired = engine::RunSteady(model);
  if (!Finite(fired))
    throw Error("the model diverged at this operating point (non-finite state); nothing written");
  if (!fired.summary.converged)
    std::fprintf(stderr,
                 "idisim synthesize: warning: not periodic-steady after %d cycles; using the "
                 "last cycle\n",
                 fired.summary.cycles_simulated);
  const bool scatter_on = spec.scatter_pct > 0.0 && p.operating.fuel_kg > 0.0;
  engine::SteadyResult motored;
  if (scatter_on) {
    auto pm = model;
    pm.config.operating.fuel_kg = 0.0;
    motored = engine::RunSteady(pm);
    if (!Finite(motored)) throw Error("the motored baseline diverged; nothing written");
  }
  engine::SyntheticTraceOptions so;
  so.step_deg = spec.res_deg;
  so.tdc_shift_deg = spec.tdc_deg;
  so.offset_pa = -BarToPa(spec.peg_bar);
  so.noise_pa = BarToPa(spec.noise_bar);
  so.interpolation = engine::TraceInterpolation::kLinear;
  const engine::TraceSynthesizer synth(fired, scatter_on ? &motored : nullptr, so);
  const std::vector<double>& a_deg = synth.angles_deg();
  const std::size_t m = synth.samples();

  engine::StandardNormal normal(spec.seed, engine::StandardNormal::Sequence::kBoxMuller);
  const int adec = DecimalsFor(spec.res_deg);
  // One header line with the units (the set's header_lines skips it).
  std::string csv = idi ? "crank_angle_deg,p_main_bar,p_pre_bar\n" : "crank_angle_deg,p_main_bar\n";
  csv.reserve(static_cast<std::size_t>(spec.cycles) * m * 28);
  char line[128];
  std::vector<double> factors;
  for (int k = 0; k < spec.cycles; ++k) {
    const double fk = 1.0 + 0.01 * spec.scatter_pct * normal();  // drawn also without scatter
    factors.push_back(fk);
    const engine::SyntheticCycle c = synth.Cycle(fk, normal);
    for (std::size_t j = 0; j < m; ++j) {
      if (idi) {
        std::snprintf(line, sizeof line, "%.*f,%.4f,%.4f\n", adec, a_deg[j],
                      PaToBar(c.p_main_pa[j]), PaToBar(c.p_pre_pa[j]));
      } else {
        std::snprintf(line, sizeof line, "%.*f,%.4f\n", adec, a_deg[j], PaToBar(c.p_main_pa[j]));
      }
      csv += line;
    }
  }

  Json set = SyntheticSet(model, spec, m, fired, csv);

  SynthesizedTrace out;
  out.csv = std::move(csv);
  out.set = std::move(set);
  out.fired = fired.summary;
  out.factors = std::move(factors);
  out.scatter_on = scatter_on;
  out.samples = m;
  return out;
}

int RunSynthesize(const SynthesizeArgs& args, CommandResult* result) {
  const SynthesizeArgs* o = &args;
  using namespace units;
  const std::size_t m = CheckSynthesisOptions(o);
  // Both go into the set file (JSON, UTF-8).
  io::RequireUtf8(o->name, "--name");
  io::RequireUtf8(o->out, "--out");
  const fs::path out(o->out);
  if (out.filename().empty() || fs::is_directory(out))
    throw ConfigError("--out " + o->out + ": expected a file name, not a directory");
  const std::string stem = out.stem().string();
  const fs::path set_path = out.parent_path() / (stem + ".set.json");
  if (set_path == out)
    throw ConfigError("--out " + o->out +
                      ": the trace file would be its own set file; use "
                      "another name, e.g. " +
                      stem + ".csv");
  // Neither output may be the model this run reads.
  io::RefuseOverwritingInput(out.string(), o->model, "model");
  io::RefuseOverwritingInput(set_path.string(), o->model, "model");
  const std::string name = o->name.empty() ? stem : o->name;
  if (!out.parent_path().empty() && !fs::is_directory(out.parent_path()))
    throw ConfigError("--out " + o->out + ": directory " + out.parent_path().string() +
                      " does not exist");

  RefuseFlagAndSet(o->sets, "/operating_point/speed_rpm", "--speed-rpm");
  RefuseFlagAndSet(o->sets, "/operating_point/fuel_mg", "--fuel-mg");
  std::vector<std::string> sets = o->sets;
  sets.push_back("/operating_point/speed_rpm=" + NumText(o->speed_rpm));
  sets.push_back("/operating_point/fuel_mg=" + NumText(o->fuel_mg));
  const io::LoadedModel lm = io::LoadModel(o->model, sets);
  const auto& p = lm.model.config;
  std::fprintf(
      stderr, "idisim synthesize: %s at %g rpm, %g mg/cycle%s\n", p.name.c_str(), o->speed_rpm,
      o->fuel_mg,
      o->sets.empty() ? "" : (", " + std::to_string(o->sets.size()) + " overrides").c_str());

  SynthesisSpec spec;
  spec.speed_rpm = o->speed_rpm;
  spec.fuel_mg = o->fuel_mg;
  spec.cycles = o->cycles;
  spec.noise_bar = o->noise_bar;
  spec.scatter_pct = o->scatter_pct;
  spec.peg_bar = o->peg_bar;
  spec.tdc_deg = o->tdc_deg;
  spec.res_deg = o->res_deg;
  spec.seed = o->seed;
  spec.name = name;
  spec.trace_file = out.filename().string();
  spec.model_label = o->model;
  spec.model_sha256 = io::Sha256File(o->model);
  spec.overrides = o->sets;
  const SynthesizedTrace t = SynthesizeTrace(lm.model, spec);
  const std::string& csv = t.csv;
  const Json& set = t.set;
  const engine::SteadySummary& fired_summary = t.fired;
  const auto& factors = t.factors;
  const bool scatter_on = t.scatter_on;
  WriteTraceAndSet(out, set_path, csv, set);
  double fmin = 1, fmax = 1;
  for (double f : factors) {
    fmin = std::min(fmin, f);
    fmax = std::max(fmax, f);
  }
  std::fprintf(
      stderr, "idisim synthesize: model IMEP %.3f bar, p_max %.2f bar (%s after %d cycles)\n",
      PaToBar(fired_summary.imep_net_pa), PaToBar(fired_summary.pmax_main_pa),
      fired_summary.converged ? "converged" : "NOT converged", fired_summary.cycles_simulated);
  std::fprintf(stderr,
               "idisim synthesize: %d cycle%s x %zu samples at %g deg; noise %g bar; scatter "
               "%g %% of the combustion rise%s (factors %.4f..%.4f); peg offset -%g bar; TDC "
               "offset %+g deg (true = file - D); seed %" PRIu64 "\n",
               o->cycles, o->cycles == 1 ? "" : "s", m, o->res_deg, o->noise_bar, o->scatter_pct,
               scatter_on ? "" : " (none: motored or 0)", fmin, fmax, o->peg_bar, o->tdc_deg,
               o->seed);
  std::fprintf(stderr, "idisim synthesize: wrote %s and %s\n", out.string().c_str(),
               set_path.string().c_str());
  if (result) {
    result->out = out.string();
    result->documents.emplace("set.json", set);
    result->documents.emplace("set_path", Json(set_path.string()));
  }
  return 0;
}

Runner RegisterSynthesize(CLI::App& app) {
  auto o = std::make_shared<SynthesizeArgs>();
  auto* cmd = app.add_subcommand(
      "synthesize",
      "synthetic pressure trace (both chambers) with noise, scatter and offsets, "
      "plus a measurement set that reads it");
  cmd->add_option("model", o->model, "engine model file (JSON)")->required();
  cmd->add_option("--speed-rpm", o->speed_rpm, "engine speed [rpm]")->required();
  cmd->add_option("--fuel-mg", o->fuel_mg, "fuel per cycle [mg]; 0 = motored")->required();
  cmd->add_option("--out", o->out, "trace file to write (CSV); the set goes to <stem>.set.json")
      ->required();
  cmd->add_option("--cycles", o->cycles, "number of stacked cycles (default 10)");
  cmd->add_option("--noise-bar", o->noise_bar, "Gaussian noise σ per sample [bar] (default 0)");
  cmd->add_option("--cycle-scatter-pct", o->scatter_pct,
                  "σ of the per-cycle factor on the combustion pressure rise [%] (default 0)");
  cmd->add_option("--peg-offset-bar", o->peg_bar,
                  "subtracted from every pressure: the value a user must add back (default 0)");
  cmd->add_option("--tdc-offset-deg", o->tdc_deg,
                  "file angles are late by this: true θ = file angle − D (default 0)");
  cmd->add_option("--seed", o->seed, "seed of std::mt19937_64 (default 1)")
      ->check(CLI::Validator(
          [](std::string& v) {
            // Decimal digits without a leading zero (CLI11 reads 010 as octal 8), at most
            // 2^64 - 1 (CLI11 saturates a larger value silently).
            const std::string max = "18446744073709551615";
            const bool digits = v.find_first_not_of("0123456789") == std::string::npos &&
                                !v.empty() && (v[0] != '0' || v.size() == 1);
            const bool fits = v.size() < max.size() || (v.size() == max.size() && v <= max);
            return digits && fits
                       ? std::string()
                       : "violated constraint decimal integer in [0, " + max +
                             "] without leading zeros (got " + io::PrintableUtf8(v) + ")";
          },
          "INTEGER in [0, 2^64 - 1]"));
  cmd->add_option("--set", o->sets, "override a model value: /json/pointer=value (repeatable)");
  cmd->add_option("--name", o->name, "operating-point and set name (default: the file stem)");
  cmd->add_option("--resolution-deg", o->res_deg,
                  "crank-angle step of the file [deg] (default 0.2)");
  return [o]() -> int { return RunSynthesize(*o); };
}

}  // namespace idisim::cli
