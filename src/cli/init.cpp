// `idisim init`: a starting model, measurement set, example trace and calibration recipe for a
// user's own engine, from the shipped IDI (Ricardo E-6) or DI (TU/e 1D90) model with the geometry
// replaced and the size-dependent values scaled (docs/init.md).
// SPDX-License-Identifier: MIT
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "cli/commands.h"
#include "cli/synthesize.h"
#include "core/errors.h"
#include "core/units.h"
#include "engine/plausibility.h"
#include "idisim_init_templates.h"
#include "io/files.h"
#include "io/model_json.h"
#include "io/text.h"
#include "io/utf8.h"
#include "thermo/gas.h"

namespace idisim::cli {
namespace {

namespace fs = std::filesystem;
using io::Json;
using Pointer = Json::json_pointer;

/// Plausibility limits of the geometry of a reciprocating diesel (beyond the registry's ranges).
constexpr double kMinRodRatio = 2.5;  ///< con-rod length / crank radius (real engines: 3 … 4.5)
constexpr double kMaxRodRatio = 6.0;
constexpr double kMinBoreStroke = 0.5;  ///< bore / stroke
constexpr double kMaxBoreStroke = 2.0;
constexpr double kMinDieselCr = 12.0;     ///< compression ignition needs a high compression ratio
constexpr double kMaxPistonSpeed = 25.0;  ///< mean piston speed 2 S n [m/s]
/// The example trace: 10 stacked cycles at 0.5°, the noise and offsets a bench trace has.
constexpr int kExampleCycles = 10;
constexpr double kExampleResDeg = 0.5;
constexpr double kExampleNoiseBar = 0.05;
constexpr double kExamplePegBar = 0.3;

std::string Num(double v) { return io::FormatG(v, 6); }

[[noreturn]] void Bad(const std::string& opt, double v, const std::string& rule) {
  throw ConfigError(opt + " = " + Num(v) + ": violated constraint " + rule);
}

/// The option must be finite and lie in the model registry's range of `pointer`.
void CheckInRegistry(const std::string& opt, double v, const std::string& pointer) {
  const auto f = io::FindField(pointer);
  IDISIM_DEMAND(f.has_value());
  if (!std::isfinite(v) || !io::InRange(v, *f))
    Bad(opt, v, "within " + io::RangeText(*f) + " (the range of the model file's " + pointer + ")");
}

double At(const Json& j, const char* p) { return j.at(Pointer(p)).get<double>(); }
/// A scaled value, to four significant digits: a starting value, not a measurement.
void Put(Json& j, const char* p, double v) { j[Pointer(p)] = std::stod(io::FormatG(v, 4)); }
/// A value the user gave, as given.
void PutExact(Json& j, const char* p, double v) { j[Pointer(p)] = v; }

using Opts = InitArgs;

/// The model document for the user's engine: the template with the geometry replaced, the
/// size-dependent values scaled, the transient hardware and the template's provenance dropped.
/// `notes` receives one line per scaled value (for README.md).
Json ScaledModel(const Opts& o, std::vector<std::string>* notes) {
  const bool idi = o.templ == "idi";
  Json j = Json::parse(idi ? kIdiTemplate : kDiTemplate);
  const double b0 = At(j, "/geometry/bore_mm"), s0 = At(j, "/geometry/stroke_mm");
  const double cr0 = At(j, "/geometry/compression_ratio");
  const double rb = o.bore / b0;
  const double rv = (o.bore * o.bore * o.stroke) / (b0 * b0 * s0);  // swept volume
  const double vc0 = kPi / 4 * b0 * b0 * s0 / (cr0 - 1);            // clearance volume [mm³]
  const double vc = kPi / 4 * o.bore * o.bore * o.stroke / (o.cr - 1);
  auto scale = [&](const char* p, double factor, const std::string& why) {
    const double before = At(j, p);
    Put(j, p, before * factor);
    notes->push_back("`" + std::string(p) + "`: " + Num(before) + " → " + Num(At(j, p)) + " (" +
                     why + ")");
  };
  j["name"] = o.name;
  j["description"] =
      o.name + ": starting model written by idisim init from the shipped " +
      (idi ? std::string(kIdiTemplatePath) + " (IDI, Ricardo E-6 with a Comet prechamber)"
           : std::string(kDiTemplatePath) + " (DI, TU/e 1D90)") +
      ": bore " + Num(o.bore) + " mm, stroke " + Num(o.stroke) + " mm, con-rod " + Num(o.rod) +
      " mm, CR " + Num(o.cr) +
      "; valve sizes, prechamber and full-load fuel scaled with size, everything else (valve "
      "timing, walls, heat transfer, combustion, friction, boundary) the template's own: "
      "placeholders to replace or calibrate (README.md beside this file).";
  PutExact(j, "/geometry/bore_mm", o.bore);
  PutExact(j, "/geometry/stroke_mm", o.stroke);
  PutExact(j, "/geometry/con_rod_mm", o.rod);
  PutExact(j, "/geometry/compression_ratio", o.cr);
  for (const char* v : {"intake", "exhaust"}) {
    const std::string base = std::string("/valves/") + v;
    scale((base + "/diameter_mm").c_str(), rb, "with the bore");
    scale((base + "/max_lift_mm").c_str(), rb, "with the bore");
  }
  if (idi) {
    const double rpc = vc / vc0;  // the prechamber keeps its share of the clearance volume
    scale("/prechamber/volume_cm3", rpc, "same share of the clearance volume");
    scale("/prechamber/throat_area_mm2", rb * rb, "same share of the piston area");
    scale("/prechamber/ht_length_mm", std::cbrt(rpc), "with the prechamber size");
    scale("/prechamber/ht_area_cm2", std::pow(rpc, 2.0 / 3.0), "with the prechamber size");
  }
  // The boundary of the user's test cell: the charge density scales the fuel the air can burn.
  const double rho0 = At(j, "/boundary/p_intake_bar") / At(j, "/boundary/T_intake_K");
  for (const auto& [p, v, opt] :
       {std::tuple{"/boundary/p_intake_bar", o.p_intake, "--p-intake-bar"},
        std::tuple{"/boundary/T_intake_K", o.t_intake, "--T-intake-K"},
        std::tuple{"/boundary/p_exhaust_bar", o.p_exhaust, "--p-exhaust-bar"}}) {
    if (std::isnan(v)) continue;
    notes->push_back("`" + std::string(p) + "`: " + Num(At(j, p)) + " → " + Num(v) + " (" + opt +
                     ")");
    PutExact(j, p, v);
  }
  const double rho_ratio = (At(j, "/boundary/p_intake_bar") / At(j, "/boundary/T_intake_K")) / rho0;
  if (std::isnan(o.full_load_fuel)) {
    scale("/injection/full_load_fuel_mg", rv * rho_ratio,
          rho_ratio == 1.0
              ? std::string("with the swept volume")
              : "with the swept volume and the intake density (× " + Num(rho_ratio) + ")");
    // The operating point's fuel is at most full load: a larger --fuel-mg is the full load.
    if (!std::isnan(o.fuel) && o.fuel > At(j, "/injection/full_load_fuel_mg")) {
      notes->push_back("`/injection/full_load_fuel_mg`: raised to " + Num(o.fuel) +
                       " (--fuel-mg is above the scaled full load; give --full-load-fuel-mg)");
      PutExact(j, "/injection/full_load_fuel_mg", o.fuel);
    }
  } else {
    notes->push_back(
        "`/injection/full_load_fuel_mg`: " + Num(At(j, "/injection/full_load_fuel_mg")) + " → " +
        Num(o.full_load_fuel) + " (--full-load-fuel-mg)");
    PutExact(j, "/injection/full_load_fuel_mg", o.full_load_fuel);
  }
  const double fuel0 = At(j, "/operating_point/fuel_mg");
  if (std::isnan(o.fuel)) {
    scale("/operating_point/fuel_mg", rv * rho_ratio,
          "with the swept volume and the intake density; give --fuel-mg");
  } else {
    PutExact(j, "/operating_point/fuel_mg", o.fuel);
    notes->push_back("`/operating_point/fuel_mg`: " + Num(fuel0) + " → " + Num(o.fuel) +
                     " (--fuel-mg)");
  }
  PutExact(j, "/operating_point/speed_rpm", o.speed);
  // A steady fit needs no transient hardware; the template's belongs to its own engine.
  for (const char* k : {"mechanics", "governor", "fuel_pump", "provenance", "uncertainty"})
    j.erase(k);
  return j;
}

std::string Readme(const Opts& o, const Json& model, const std::vector<std::string>& notes,
                   const engine::SteadySummary& s, const std::vector<std::string>& warnings,
                   const std::string& template_path) {
  const bool idi = o.templ == "idi";
  std::string t;
  t += "# " + o.name + ": starting files written by `idisim init`\n\n";
  t += "Written by `idisim init --template " + o.templ + " --bore-mm " + Num(o.bore) +
       " --stroke-mm " + Num(o.stroke) + " --con-rod-mm " + Num(o.rod) + " --compression-ratio " +
       Num(o.cr) + " --speed-rpm " + Num(o.speed) +
       (std::isnan(o.fuel) ? std::string() : " --fuel-mg " + Num(o.fuel)) +
       (std::isnan(o.p_intake) ? std::string() : " --p-intake-bar " + Num(o.p_intake)) +
       (std::isnan(o.t_intake) ? std::string() : " --T-intake-K " + Num(o.t_intake)) +
       (std::isnan(o.p_exhaust) ? std::string() : " --p-exhaust-bar " + Num(o.p_exhaust)) +
       (std::isnan(o.full_load_fuel) ? std::string()
                                     : " --full-load-fuel-mg " + Num(o.full_load_fuel)) +
       " --name " + o.name + "` from the shipped `" + template_path + "`" +
       (idi ? " (IDI: main chamber and prechamber)" : " (DI: main chamber only)") +
       ". JSON has no comments, so they are here. docs/init.md in the idisim repository walks "
       "through the next steps.\n\n";
  t += "## The files\n\n";
  t += "| file | what | loader / format |\n|---|---|---|\n";
  t += "| `engine.json` | the engine model (format 2) | docs/model_file.md |\n";
  t += "| `measurements/set.json` | the measurement set: one example point, `example`, that "
       "reads `example.csv` | docs/measurements.md |\n";
  t += "| `measurements/example.csv` | a **synthetic** trace of `engine.json` itself (idisim "
       "synthesize: " +
       std::to_string(kExampleCycles) + " stacked cycles at " + Num(kExampleResDeg) + "°, noise " +
       Num(kExampleNoiseBar) + " bar, unpegged by " + Num(kExamplePegBar) +
       " bar), so that the commands below run before you have data; **not a measurement** | "
       "docs/measurements.md |\n";
  t += std::string("| `calibration.json` | the calibration recipe: ") +
       (idi ? "combustion and heat transfer of both chambers" : "combustion and heat transfer") +
       ", per-point peg, TDC and IVC-pressure offsets | docs/calibration.md |\n\n";
  t += "The example model at its operating point (" + Num(o.speed) + " rpm, " +
       Num(At(model, "/operating_point/fuel_mg")) + " mg/cycle): IMEP net " +
       Num(units::PaToBar(s.imep_net_pa)) + " bar, p_max " + Num(units::PaToBar(s.pmax_main_pa)) +
       " bar, " + (s.converged ? "periodic steady after " : "NOT periodic steady after ") +
       std::to_string(s.cycles_simulated) + " cycles.\n\n";
  if (!warnings.empty()) {
    t += "**Warnings of that run** (fix the operating point or the boundary before you calibrate):"
         "\n\n";
    for (const std::string& w : warnings) t += "- " + w + "\n";
    t += "\n";
  }
  t += "## What was taken from your engine, scaled, or left as a placeholder\n\n";
  t += "From the command line: `/geometry/*` (bore, stroke, con-rod, compression ratio), "
       "`/operating_point/speed_rpm`" +
       std::string(std::isnan(o.fuel) ? "" : ", `/operating_point/fuel_mg`") + ", `/name`.\n\n";
  t += "Scaled from the template with the engine's size (replace them with your engine's values "
       "where you know them):\n\n";
  for (const std::string& n : notes) t += "- " + n + "\n";
  t += "\n**Placeholders** (the template's values, not your engine's): replace them from your "
       "engine's drawings and test cell, or let the calibration fit them:\n\n";
  t += "- `/valves/*`: the valve timing (`opens_deg_*`, `closes_deg_*`) and `cd_scale`: from the "
       "camshaft data;\n";
  t += "- `/boundary`: intake and exhaust pressure and temperature of your test cell;\n";
  t += "- `/walls`: wall temperatures;\n";
  t += "- `/injection`: timing, delay, duration, pressure, spray (SMD) constants: from the "
       "injection system;\n";
  t += "- `/fuel`: heating value, H/C ratio, density of your fuel;\n";
  t += "- `/heat_transfer`, `/combustion`: the laws' constants; `calibration.json` fits " +
       std::string(idi ? "K1 of both chambers, the prechamber's act_K and the Annand a of both"
                       : "the main chamber's K1, act_K and Annand a") +
       ";\n";
  t += "- `/friction`: Millington–Hartless constants (bar, size-independent correlation);\n";
  if (idi)
    t += "- `/prechamber`: throat discharge coefficients and swirl ratio (the template's Comet "
         "Mk V);\n";
  t += "- `/numerics`: the integrator's settings (usually fine as they are).\n\n";
  t += "The transient hardware (`/mechanics`, `/governor`, `/fuel_pump`) is left out: a steady "
       "model and a calibration need none. `idisim transient` says which block is missing; copy "
       "them from `" +
       std::string(idi ? template_path : "models/di-example/engine.json") + "` (the shipped " +
       (idi ? "IDI" : "DI") +
       " model that has them) and adapt them to your engine first (docs/model_file.md, \"Transient "
       "hardware\"; docs/transient.md).\n\n";
  t += "## Your traces\n\n";
  t += "Put your pressure-trace file beside `measurements/set.json` and edit the point `example` "
       "(or add one point per trace): `file`, then `format` (delimiter, header lines, 1-based "
       "columns of crank angle and pressure" +
       std::string(idi ? " (and `p_pre` for the prechamber)" : "") +
       ", pressure unit and reference, crank-angle convention, averaged or stacked cycles), "
       "`operating` (speed, fuel, intake pressure and temperature, injection timing) and "
       "`processing` (pegging, TDC offset). Every key is in docs/measurements.md. Then list the "
       "point names in `calibration.json` if you want a subset (`points`).\n\n";
  t += "## Next commands (from this directory)\n\n";
  t += "    idisim simulate engine.json --out results/simulate\n";
  t += "    idisim analyze measurements/set.json --model engine.json --out results/analyze\n";
  t += "    idisim calibrate calibration.json --out results/calibration\n";
  t += "    idisim simulate results/calibration/calibrated.json --out results/calibrated\n";
  t += "\nThe JSON Schemas of these files (for an editor or a validator) are in idisim's "
       "docs/schema (`idisim schema model`, `idisim schema measurement-set`, `idisim schema "
       "recipe` print them); the loaders check more than a schema can (docs/schema/README.md).\n";
  return t;
}

Json Recipe(bool idi, double p_intake_bar) {
  Json r = Json::object();
  r["description"] =
      std::string("Starting recipe written by idisim init: ") +
      (idi ? "the Whitehouse-Way K1 of both chambers, the prechamber's act and the Annand a of "
             "both chambers (the free values of calibration/ricardo-e6/steady.json)"
           : "the main chamber's Whitehouse-Way K1 and act and its Annand a") +
      " fitted to the traces of measurements/set.json, with per-point peg, TDC and IVC-pressure "
      "offsets (docs/calibration.md, docs/init.md).";
  r["model"] = "engine.json";
  r["measurements"] = "measurements/set.json";
  Json free = Json::array();
  auto add = [&](const char* p, double lo, double hi, bool log) {
    Json f{{"pointer", p}, {"lower", lo}, {"upper", hi}};
    if (log) f["scale"] = "log";
    free.push_back(f);
  };
  if (idi) {
    add("/combustion/prechamber/K1", 0.001, 0.5, true);
    add("/combustion/main/K1", 0.001, 2, true);
    add("/combustion/prechamber/act_K", 4000, 20000, false);
    add("/heat_transfer/main/a", 0.1, 1.5, false);
    add("/heat_transfer/prechamber/a", 0.05, 1.5, false);
  } else {
    add("/combustion/main/K1", 0.001, 2, true);
    add("/combustion/main/act_K", 2000, 20000, false);
    add("/heat_transfer/main/a", 0.1, 1.5, false);
  }
  r["free"] = free;
  Json pp = Json::object();
  pp["peg_offset_bar"] = Json{{"lower", -3}, {"upper", 3}};
  pp["peg_offset_pre_bar"] = idi ? Json{{"lower", -3}, {"upper", 3}} : Json(false);
  pp["tdc_offset_deg"] = Json{{"lower", -2}, {"upper", 2}};
  pp["ivc_temperature_K"] = false;
  // The IVC pressure's bounds scale with the intake pressure: 0.7–1.4 bar at the templates'
  // 1.013 bar (a naturally aspirated engine).
  const double k = p_intake_bar / 1.013;
  pp["ivc_pressure_bar"] = Json{{"lower", std::stod(io::FormatG(0.7 * k, 3))},
                                {"upper", std::stod(io::FormatG(1.4 * k, 3))}};
  r["per_point"] = pp;
  r["window"] = Json{{"start_deg", "ivc"}, {"end_deg", "evo"}};
  r["solver"] = Json{{"max_iterations", 50}};
  r["derivatives"] = "automatic";
  return r;
}

// Every option's rule, before anything is written.
void CheckInitOptions(const InitArgs* o) {
  for (const auto& [opt, v] :
       std::vector<std::pair<std::string, double>>{{"--bore-mm", o->bore},
                                                   {"--stroke-mm", o->stroke},
                                                   {"--con-rod-mm", o->rod},
                                                   {"--compression-ratio", o->cr},
                                                   {"--speed-rpm", o->speed}})
    if (!(std::isfinite(v) && v > 0)) Bad(opt, v, opt.substr(2) + " > 0");
  CheckInRegistry("--bore-mm", o->bore, "/geometry/bore_mm");
  CheckInRegistry("--stroke-mm", o->stroke, "/geometry/stroke_mm");
  CheckInRegistry("--con-rod-mm", o->rod, "/geometry/con_rod_mm");
  CheckInRegistry("--compression-ratio", o->cr, "/geometry/compression_ratio");
  CheckInRegistry("--speed-rpm", o->speed, "/operating_point/speed_rpm");
  if (!std::isnan(o->fuel)) {
    if (!(std::isfinite(o->fuel) && o->fuel > 0))
      Bad("--fuel-mg", o->fuel, "fuel-mg > 0 (a fired point: the recipe fits combustion)");
    CheckInRegistry("--fuel-mg", o->fuel, "/operating_point/fuel_mg");
  }
  for (const auto& [opt, v, ptr] : std::vector<std::tuple<std::string, double, std::string>>{
           {"--p-intake-bar", o->p_intake, "/boundary/p_intake_bar"},
           {"--T-intake-K", o->t_intake, "/boundary/T_intake_K"},
           {"--p-exhaust-bar", o->p_exhaust, "/boundary/p_exhaust_bar"},
           {"--full-load-fuel-mg", o->full_load_fuel, "/injection/full_load_fuel_mg"}})
    if (!std::isnan(v)) CheckInRegistry(opt, v, ptr);
  const double rod_ratio = o->rod / (0.5 * o->stroke);
  if (!(rod_ratio >= kMinRodRatio && rod_ratio <= kMaxRodRatio))
    throw ConfigError("--con-rod-mm = " + Num(o->rod) + " with --stroke-mm " + Num(o->stroke) +
                      ": violated constraint " + Num(kMinRodRatio) +
                      " <= con-rod / crank radius <= " + Num(kMaxRodRatio) + " (got " +
                      Num(rod_ratio) + "; the crank radius is stroke/2; engines have 3 to 4.5)");
  const double bs = o->bore / o->stroke;
  if (!(bs >= kMinBoreStroke && bs <= kMaxBoreStroke))
    throw ConfigError("--bore-mm = " + Num(o->bore) + " with --stroke-mm " + Num(o->stroke) +
                      ": violated constraint " + Num(kMinBoreStroke) +
                      " <= bore / stroke <= " + Num(kMaxBoreStroke) + " (got " + Num(bs) + ")");
  if (o->cr < kMinDieselCr)
    Bad("--compression-ratio", o->cr,
        "compression-ratio >= " + Num(kMinDieselCr) +
            " (the templates are compression-ignition engines)");
  const double piston_speed = 2.0 * o->stroke * 1e-3 * o->speed / 60.0;
  if (piston_speed > kMaxPistonSpeed)
    throw ConfigError("--speed-rpm = " + Num(o->speed) + " with --stroke-mm " + Num(o->stroke) +
                      ": violated constraint mean piston speed 2 S n <= " + Num(kMaxPistonSpeed) +
                      " m/s (got " + Num(piston_speed) + " m/s)");
  io::RequireUtf8(o->name, "--name");
  io::RequireUtf8(o->out, "--out");
  if (o->name.empty()) throw ConfigError("--name: violated constraint name is not empty");
  std::error_code ec;
  if (fs::exists(o->out, ec) && !fs::is_directory(o->out, ec))
    throw ConfigError("--out " + o->out + ": exists and is not a directory");
  if (fs::is_directory(o->out, ec) && !fs::is_empty(o->out, ec) && !o->force)
    throw ConfigError("--out " + o->out +
                      ": the directory exists and is not empty; give another one, or --force "
                      "to write init's files into it (replacing files of the same names)");
}

// The synthetic example trace of the new model (`trace`) and the measurement set that reads it.
Json ExampleSet(const InitArgs* o, const Json& model, const io::LoadedModel& lm,
                const std::string& model_text, SynthesizedTrace* trace) {
  SynthesisSpec spec;
  spec.speed_rpm = o->speed;
  spec.fuel_mg = At(model, "/operating_point/fuel_mg");
  spec.cycles = kExampleCycles;
  spec.noise_bar = kExampleNoiseBar;
  spec.peg_bar = kExamplePegBar;
  spec.res_deg = kExampleResDeg;
  spec.name = "example";
  spec.trace_file = "example.csv";
  spec.model_label = "../engine.json";
  spec.model_sha256 = io::Sha256Hex(model_text);
  *trace = SynthesizeTrace(lm.model, spec);
  Json set = trace->set;
  set["name"] = o->name;
  set["description"] =
      "Measurement set of " + o->name +
      " written by idisim init. Its one point, \"example\", reads example.csv: a SYNTHETIC trace "
      "of engine.json itself (idisim synthesize), not a measurement; replace file, format, "
      "operating and processing with your trace's (README.md beside engine.json; "
      "docs/measurements.md).";
  set["provenance"]["generator"] = "idisim init (idisim synthesize)";
  set["points"][0]["description"] = "SYNTHETIC example (engine.json at " + Num(o->speed) +
                                    " rpm, " + Num(spec.fuel_mg) +
                                    " mg/cycle): replace with your own trace";
  return set;
}

}  // namespace

int RunInit(const InitArgs& args, CommandResult* result) {
  const InitArgs* o = &args;
  CheckInitOptions(o);
  // The model, checked by the project's own loader, and its steady run.
  std::vector<std::string> notes;
  const Json model = ScaledModel(*o, &notes);
  const std::string template_path = o->templ == "idi" ? kIdiTemplatePath : kDiTemplatePath;
  const io::LoadedModel lm = io::ModelFromJson(model, "engine.json (written by idisim init)");
  std::fprintf(stderr, "idisim init: %s from %s; running the model at %g rpm, %g mg/cycle\n",
               o->name.c_str(), template_path.c_str(), o->speed,
               At(model, "/operating_point/fuel_mg"));
  const std::string model_text = io::JsonDocumentText(model);
  SynthesizedTrace trace;
  const Json set = ExampleSet(o, model, lm, model_text, &trace);
  // The first run's warnings (simulate's), on stderr and in README.md.
  const std::vector<std::string> warnings = engine::SteadyRunWarnings(
      lm.model.config.operating.fuel_kg, thermo::GasModel(lm.model.config.gas).StoichiometricAfr(),
      trace.fired);
  for (const std::string& w : warnings)
    std::fprintf(stderr, "idisim init: warning: %s\n", w.c_str());
  if (!trace.fired.converged)
    std::fprintf(stderr,
                 "idisim init: warning: the model did not reach a periodic steady state in %d "
                 "cycles (check the operating point)\n",
                 trace.fired.cycles_simulated);
  const Json recipe = Recipe(o->templ == "idi", At(model, "/boundary/p_intake_bar"));

  io::OutputStage stage(o->out);
  fs::create_directories(stage.dir() + "measurements");
  io::WriteFileAtomic(stage.dir() + "engine.json", model_text);
  io::WriteFileAtomic(stage.dir() + "measurements/example.csv", trace.csv);
  io::WriteFileAtomic(stage.dir() + "measurements/set.json", set.dump(2) + "\n");
  io::WriteFileAtomic(stage.dir() + "calibration.json", recipe.dump(2) + "\n");
  io::WriteFileAtomic(stage.dir() + "README.md",
                      Readme(*o, model, notes, trace.fired, warnings, template_path));
  stage.Commit();
  std::fprintf(stderr,
               "idisim init: model IMEP %.3f bar, p_max %.2f bar (%s after %d cycles)\n"
               "idisim init: wrote %sengine.json, measurements/set.json, "
               "measurements/example.csv (synthetic), calibration.json, README.md\n",
               units::PaToBar(trace.fired.imep_net_pa), units::PaToBar(trace.fired.pmax_main_pa),
               trace.fired.converged ? "converged" : "NOT converged", trace.fired.cycles_simulated,
               stage.final_dir().c_str());
  if (result) {
    result->out = stage.final_dir();
    result->documents.emplace("engine.json", model);
    result->documents.emplace("measurements/set.json", set);
    result->documents.emplace("calibration.json", recipe);
  }
  return 0;
}

Runner RegisterInit(CLI::App& app) {
  auto o = std::make_shared<InitArgs>();
  auto* cmd = app.add_subcommand(
      "init",
      "starting model, measurement set (with a synthetic example trace) and calibration recipe "
      "for your own engine, from the shipped IDI or DI model (docs/init.md)");
  cmd->add_option("--template", o->templ,
                  "idi: from models/ricardo-e6 (prechamber); di: from models/tue-1d90")
      ->required()
      ->check(CLI::IsMember({"idi", "di"}));
  cmd->add_option("--bore-mm", o->bore, "bore [mm]")->required();
  cmd->add_option("--stroke-mm", o->stroke, "stroke [mm]")->required();
  cmd->add_option("--con-rod-mm", o->rod, "con-rod length, centre to centre [mm]")->required();
  cmd->add_option("--compression-ratio", o->cr, "geometric compression ratio")->required();
  cmd->add_option("--speed-rpm", o->speed, "speed of the operating point [rpm]")->required();
  cmd->add_option("--fuel-mg", o->fuel,
                  "fuel per cycle of the operating point [mg] (default: the template's, scaled "
                  "with the swept volume)");
  cmd->add_option("--p-intake-bar", o->p_intake,
                  "intake (boost) pressure [bar abs] (default: the template's 1.013)");
  cmd->add_option("--T-intake-K", o->t_intake,
                  "intake temperature [K] (after the charge cooler; default: the template's)");
  cmd->add_option("--p-exhaust-bar", o->p_exhaust,
                  "exhaust back pressure [bar abs] (turbine inlet; default: the template's)");
  cmd->add_option("--full-load-fuel-mg", o->full_load_fuel,
                  "full-load fuel per cycle [mg] (default: the template's, scaled with the swept "
                  "volume and the intake density)");
  cmd->add_option("--name", o->name, "engine name (default my-engine)");
  cmd->add_option("--out", o->out, "directory to write (new or empty)")->required();
  cmd->add_flag("--force", o->force, "write into a non-empty --out (replacing init's files)");
  return [o]() -> int { return RunInit(*o); };
}

}  // namespace idisim::cli
