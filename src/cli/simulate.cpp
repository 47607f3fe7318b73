// `idisim simulate`: steady-state cycle of one cylinder at one operating point.
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cli/commands.h"
#include "core/console.h"
#include "core/errors.h"
#include "core/units.h"
#include "engine/combustion_check.h"
#include "engine/plausibility.h"
#include "engine/steady.h"
#include "io/files.h"
#include "io/html_report.h"
#include "io/model_json.h"
#include "io/outputs.h"
#include "io/text.h"
#include "io/version.h"
#include "thermo/gas.h"

namespace idisim::cli {
namespace {

using io::Json;
using io::NumberOrNull;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool TraceFinite(const engine::SteadyResult& r) {
  for (const auto& row : r.trace)
    if (!std::isfinite(row.d.p_main) || !std::isfinite(row.d.t_main) ||
        !std::isfinite(row.d.p_pre) || !std::isfinite(row.d.t_pre))
      return false;
  return !r.trace.empty();
}

/// The trace of the last cycle; without a prechamber (DI) its columns are empty cells.
io::CsvTable TraceCsv(const engine::SteadyResult& r, bool prechamber) {
  using namespace units;
  const auto pre = [&](double v) { return prechamber ? v : kNaN; };
  io::CsvTable t({"theta_deg",
                  "v_main_cm3",
                  "p_main_bar",
                  "p_pre_bar",
                  "T_main_K",
                  "T_pre_K",
                  "mdot_throat_g_s",
                  "mdot_intake_g_s",
                  "mdot_exhaust_g_s",
                  "lift_intake_mm",
                  "lift_exhaust_mm",
                  "injection_rate_mg_deg",
                  "prep_main_mg_deg",
                  "prep_pre_mg_deg",
                  "react_main_mg_deg",
                  "react_pre_mg_deg",
                  "hrr_main_J_deg",
                  "hrr_pre_J_deg",
                  "heat_loss_main_J_deg",
                  "heat_loss_pre_J_deg",
                  "heat_release_cum_J",
                  "fuel_unprepared_main_mg",
                  "fuel_unprepared_pre_mg",
                  "fuel_prepared_main_mg",
                  "fuel_prepared_pre_mg",
                  "o2_relative_main",
                  "o2_relative_pre"});
  const double per_deg = kRadPerDeg;  // [x/rad] → [x/deg]
  for (const auto& row : r.trace) {
    const auto& d = row.d;
    t.AddRow({RadToDeg(row.theta_rad),
              d.v_main / kM3PerCm3,
              PaToBar(d.p_main),
              pre(PaToBar(d.p_pre)),
              d.t_main,
              pre(d.t_pre),
              pre(d.mdot_throat / kKgPerG),
              d.mdot_intake / kKgPerG,
              d.mdot_exhaust / kKgPerG,
              d.lift_intake / kMPerMm,
              d.lift_exhaust / kMPerMm,
              d.injection_rate * per_deg / kKgPerMg,
              d.prep_main * per_deg / kKgPerMg,
              pre(d.prep_pre * per_deg / kKgPerMg),
              d.react_main * per_deg / kKgPerMg,
              pre(d.react_pre * per_deg / kKgPerMg),
              d.hrr_main * per_deg,
              pre(d.hrr_pre * per_deg),
              -d.qw_main * per_deg,
              pre(-d.qw_pre * per_deg),
              row.heat_release_cum_j,
              d.unprep_main / kKgPerMg,
              pre(d.unprep_pre / kKgPerMg),
              d.prepared_main / kKgPerMg,
              pre(d.prepared_pre / kKgPerMg),
              d.o2_rel_main,
              pre(d.o2_rel_pre)});
  }
  return t;
}

// The indicator diagram of the main chamber: p–V and log p–log V (columns by name).
const char* kPvScript = R"(# gnuplot script written by idisim simulate; data: trace.csv
set datafile separator ','
set terminal pngcairo size 1100,520 noenhanced
set output 'pv.png'
set multiplot layout 1,2 title %TITLE%
set grid
set key top right
set xlabel 'main-chamber volume [cm3]'
set ylabel 'main-chamber pressure [bar]'
plot 'trace.csv' using "v_main_cm3":"p_main_bar" with lines lw 2 title 'p-V'
set logscale xy
set key bottom left
set xlabel 'volume [cm3] (log)'
set ylabel 'pressure [bar] (log)'
plot 'trace.csv' using "v_main_cm3":"p_main_bar" with lines lw 2 title 'log p - log V'
unset multiplot
)";

const char* kPlotScript = R"(# gnuplot script written by idisim simulate; data: trace.csv
set datafile separator ','
set terminal pngcairo size 1000,800 noenhanced
set output 'cycle.png'
set multiplot layout 2,1 title %TITLE%
set key top right
set grid
set xrange [-90:120]
set ylabel 'pressure [bar]'
plot 'trace.csv' using "theta_deg":"p_main_bar" with lines lw 2 title 'main chamber'%PRE_P%
set xlabel 'crank angle [deg], 0 = firing TDC'
set ylabel 'heat-release rate [J/deg]'
plot 'trace.csv' using "theta_deg":"hrr_main_J_deg" with lines lw 2 title 'main chamber'%PRE_HRR%
unset multiplot
)";

// The model with the operating-point flags applied as overrides (`sets` gets every override). The
// flags are validated like any other value; an error about one names the flag as typed, not the
// --set item it became.
io::LoadedModel LoadWithFlags(const SimulateArgs* o, std::vector<std::string>* sets) {
  *sets = o->sets;
  std::vector<std::pair<std::string, std::string>> flag_items;  // --set item, flag
  auto flag = [&](const char* ptr, const char* name, double v) {
    flag_items.push_back({std::string(ptr) + "=" + io::FormatG(v, 17),
                          std::string(name) + " " + io::FormatG(v, 17)});
    sets->push_back(flag_items.back().first);
  };
  if (o->speed_rpm) {
    RefuseFlagAndSet(o->sets, "/operating_point/speed_rpm", "--speed-rpm");
    flag("/operating_point/speed_rpm", "--speed-rpm", *o->speed_rpm);
  }
  if (o->fuel_mg) {
    RefuseFlagAndSet(o->sets, "/operating_point/fuel_mg", "--fuel-mg");
    flag("/operating_point/fuel_mg", "--fuel-mg", *o->fuel_mg);
  }
  try {
    return io::LoadModel(o->model, *sets);
  } catch (const ConfigError& e) {
    std::string msg = e.what();
    for (const auto& [item, as_typed] : flag_items)
      for (auto at = msg.find("--set " + item); at != std::string::npos;
           at = msg.find("--set " + item, at))
        msg.replace(at, 6 + item.size(), as_typed);
    throw ConfigError(msg);
  }
}

// summary.json of the run; `warnings` gets its warnings.
Json SimulateSummary(const SimulateArgs* o, const io::LoadedModel& m,
                     const std::vector<std::string>& sets, const engine::SteadyResult& r,
                     bool finite, const std::string& violation, double wall,
                     std::vector<std::string>* warnings_out) {
  using namespace units;
  const auto& p = m.model.config;
  const bool idi = m.model.HasPrechamber();
  const auto& s = r.summary;
  Json j;
  j["status"] = !finite              ? "diverged"
                : !violation.empty() ? "implausible"
                                     : (s.converged ? "converged" : "not_converged");
  j["invariant_violated"] = violation.empty() ? Json(nullptr) : Json(violation);
  j["model"] = p.name;
  // Echoes of the inputs in file units, without the round-off of the SI round trip.
  j["speed_rpm"] = io::RoundSignificant(RadSToRpm(p.operating.speed_rad_s), 12);
  j["fuel_mg"] = io::RoundSignificant(p.operating.fuel_kg / kKgPerMg, 12);
  j["imep_gross_bar"] = NumberOrNull(PaToBar(s.imep_gross_pa));
  j["imep_net_bar"] = NumberOrNull(PaToBar(s.imep_net_pa));
  j["bmep_bar"] = NumberOrNull(PaToBar(s.bmep_pa));
  j["fmep_bar"] = NumberOrNull(PaToBar(s.fmep_pa));
  j["pmax_main_bar"] = NumberOrNull(PaToBar(s.pmax_main_pa));
  j["pmax_main_deg"] = NumberOrNull(RadToDeg(s.pmax_main_rad));
  // A DI engine has no prechamber: null, not a copy of the main chamber.
  j["pmax_pre_bar"] = idi ? NumberOrNull(PaToBar(s.pmax_pre_pa)) : Json(nullptr);
  j["pmax_pre_deg"] = idi ? NumberOrNull(RadToDeg(s.pmax_pre_rad)) : Json(nullptr);
  j["ca5_deg"] = NumberOrNull(RadToDeg(s.ca5_rad));
  j["ca10_deg"] = NumberOrNull(RadToDeg(s.ca10_rad));
  j["ca50_deg"] = NumberOrNull(RadToDeg(s.ca50_rad));
  j["ca90_deg"] = NumberOrNull(RadToDeg(s.ca90_rad));
  j["burn_duration_10_90_deg"] = NumberOrNull(RadToDeg(s.ca90_rad - s.ca10_rad));
  j["max_dp_dtheta_bar_deg"] = NumberOrNull(s.max_dp_dtheta_pa_rad / kPaPerBar * kRadPerDeg);
  j["max_dp_dtheta_deg"] = NumberOrNull(RadToDeg(s.max_dp_dtheta_rad));
  j["max_hrr_step_J_deg"] = NumberOrNull(s.max_hrr_step_j_rad * kRadPerDeg);
  j["pre_lead_max_bar"] = NumberOrNull(s.pre_lead_max_pa / kPaPerBar);
  j["pre_lag_max_bar"] = idi ? NumberOrNull(s.pre_lag_max_pa / kPaPerBar) : Json(nullptr);
  j["soi_dynamic_deg"] = NumberOrNull(RadToDeg(s.soi_dynamic_rad));
  // Ignition by the Livengood-Wu integral: only a law with an ignition delay has it.
  j["ignition_deg"] = NumberOrNull(RadToDeg(s.ignition_rad));
  j["ignition_delay_deg"] = NumberOrNull(RadToDeg(s.ignition_rad - s.soi_dynamic_rad));
  j["fuel_injected_at_ignition"] = NumberOrNull(s.injected_at_ignition);
  j["fuel_prepared_at_ignition"] = NumberOrNull(s.prepared_at_ignition);
  j["indicated_efficiency"] = NumberOrNull(s.indicated_efficiency);
  j["bsfc_g_kwh"] = NumberOrNull(s.bsfc_kg_j * 1e3 * 3.6e6);
  j["volumetric_efficiency"] = NumberOrNull(s.volumetric_efficiency);
  j["trapped_mass_mg"] = NumberOrNull(s.trapped_mass_kg / kKgPerMg);
  j["residual_products_fraction"] = NumberOrNull(s.residual_fraction);
  j["combustion_efficiency"] = NumberOrNull(s.combustion_efficiency);
  j["combustion_efficiency_evo"] = NumberOrNull(s.combustion_efficiency_evo);
  j["heat_loss_J"] = NumberOrNull(s.heat_loss_j);
  j["energy_closure_rel"] = NumberOrNull(s.energy_closure_rel);
  j["mass_closure_rel"] = NumberOrNull(s.mass_closure_rel);
  // Only a model with the optional terms has their figures (docs/models/crevices.md).
  const engine::CylinderParams<double>& cyl = m.model.cylinder;
  if (cyl.main.crevice_volume_m3 != 0 || (idi && cyl.prechamber->crevice_volume_m3 != 0))
    j["crevice_mass_max_mg"] = NumberOrNull(s.crevice_mass_max_kg / kKgPerMg);
  if (cyl.main.blow_by_area_m2 != 0) j["blow_by_mg"] = NumberOrNull(s.blow_by_kg / kKgPerMg);
  // Overall fuel-air equivalence ratio on the fresh charge (trapped mass less residual).
  const double afr_st = thermo::GasModel(p.gas).StoichiometricAfr();
  j["equivalence_ratio"] =
      NumberOrNull(engine::FreshChargeEquivalenceRatio(p.operating.fuel_kg, afr_st, s));
  const std::vector<std::string> warnings =
      engine::SteadyRunWarnings(p.operating.fuel_kg, afr_st, s);
  *warnings_out = warnings;
  j["warnings"] = warnings;
  j["cycles_to_converge"] = s.converged ? Json(s.cycles_to_converge) : Json(nullptr);
  j["cycles_simulated"] = s.cycles_simulated;
  j["steady_tolerance"] = p.numerics.steady_tolerance;
  j["step_deg"] = RadToDeg(s.step_rad);
  if (s.adaptive_steps) {
    j["integrator"] = "ROS2 (Rosenbrock-W, order 2), error-controlled steps";
    j["step_tolerance"] = p.numerics.step_tolerance;
    j["steps_per_cycle"] = s.steps_per_cycle;
    j["steps_rejected_per_cycle"] = s.steps_rejected;
  } else {
    j["integrator"] = "ROS2 (Rosenbrock-W, order 2), fixed step";
  }
  j["timing"] = {{"wall_s", wall}};
  Json inputs;
  inputs["model_file"] = o->model;
  inputs["model_sha256"] = io::Sha256File(o->model);
  inputs["overrides"] = sets;
  inputs["model"] = io::ModelToJson(m);
  j["inputs"] = inputs;
  j["idisim_version"] = IDISIM_VERSION;
  j["git_revision"] = io::GitRevision();

  return j;
}

// cycle.gp/png and pv.gp/png (a finite run without --no-plot).
void SimulatePlots(const engine::ModelConfig& p, bool idi, const std::string& dir) {
  using namespace units;
  // A DI engine has no prechamber curves (their columns are empty).
  const auto pre_curve = [&](const char* col) {
    return idi ? std::string(", 'trace.csv' using \"theta_deg\":\"") + col +
                     "\" with lines lw 2 dt 2 title 'prechamber'"
               : std::string();
  };
  const std::string title =
      p.name + " at " + std::to_string(int(std::lround(RadSToRpm(p.operating.speed_rad_s)))) +
      " rpm, " + std::to_string(p.operating.fuel_kg / kKgPerMg).substr(0, 5) + " mg";
  const std::string script =
      io::FillTemplate(kPlotScript, {{"%TITLE%", io::GnuplotQuoted(title)},
                                     {"%PRE_P%", pre_curve("p_pre_bar")},
                                     {"%PRE_HRR%", pre_curve("hrr_pre_J_deg")}});
  std::string warn = io::WritePlot(dir, "cycle.gp", script, "cycle.png");
  if (warn.empty())
    warn = io::WritePlot(dir, "pv.gp",
                         io::FillTemplate(kPvScript, {{"%TITLE%", io::GnuplotQuoted(title)}}),
                         "pv.png");
  if (!warn.empty())
    std::fprintf(Console(), "idisim simulate: warning: plot skipped: %s\n", warn.c_str());
}

std::string SimulateHtml(const SimulateArgs* o, const engine::ModelConfig& p, bool idi,
                         const Json& j, const std::vector<std::string>& sets, bool finite,
                         bool converged, const std::string& violation,
                         const std::vector<std::string>& warnings, const std::string& dir) {
  io::HtmlReport h("idisim simulate: " + p.name);
  h.Status(std::string("status: ") + j["status"].get<std::string>() +
               (violation.empty() ? "" : ": " + violation),
           finite && converged && violation.empty());
  h.Heading("Inputs");
  std::string overrides;
  for (const auto& item : sets) overrides += (overrides.empty() ? "" : "; ") + item;
  std::vector<io::HtmlReport::KeyValue> kv{{"model", p.name},
                                           {"speed [rpm]", io::CellText(j["speed_rpm"])},
                                           {"fuel [mg/cycle]", io::CellText(j["fuel_mg"])},
                                           {"overrides", overrides.empty() ? "none" : overrides}};
  for (const auto& b : io::BuildRows()) kv.push_back(b);
  h.KeyValues(kv);
  h.Inputs({{"model", o->model, j["inputs"]["model_sha256"].get<std::string>()}});
  h.Heading("Key figures");
  std::vector<io::HtmlReport::KeyValue> figures{
      {"imep_net_bar", "IMEP net [bar]"},
      {"imep_gross_bar", "IMEP gross [bar]"},
      {"bmep_bar", "bmep [bar]"},
      {"fmep_bar", "fmep [bar]"},
      {"pmax_main_bar", "p_max main chamber [bar]"},
      {"pmax_main_deg", "angle of p_max main [deg]"},
      {"pmax_pre_bar", "p_max prechamber [bar]"},
      {"ca10_deg", "CA10 [deg]"},
      {"ca50_deg", "CA50 [deg]"},
      {"ca90_deg", "CA90 [deg]"},
      {"max_dp_dtheta_bar_deg", "max dp/dtheta [bar/deg]"},
      {"indicated_efficiency", "indicated efficiency [-]"},
      {"bsfc_g_kwh", "bsfc [g/kWh]"},
      {"volumetric_efficiency", "volumetric efficiency [-]"},
      {"equivalence_ratio", "equivalence ratio [-]"},
      {"combustion_efficiency_evo", "combustion efficiency at EVO [-]"},
      {"cycles_simulated", "cycles simulated"},
      {"cycles_to_converge", "cycles to converge"}};
  // A DI engine has no prechamber: no row for it.
  if (!idi)
    figures.erase(std::remove_if(figures.begin(), figures.end(),
                                 [](const auto& f) { return f.first == "pmax_pre_bar"; }),
                  figures.end());
  h.Figures(j, figures);
  h.Heading("Warnings");
  h.Warnings(warnings);
  h.Heading("Plots");
  if (o->no_plot)
    h.Note("no plots: the run was made with --no-plot");
  else if (!finite)
    h.Note("no plots: the cycle diverged");
  else {
    h.Image(dir + "cycle.png", idi ? "cycle.png: pressures and heat-release rates of both chambers"
                                   : "cycle.png: cylinder pressure and heat-release rate");
    h.Image(dir + "pv.png", idi ? "pv.png: the main chamber's p-V and log p-log V diagrams"
                                : "pv.png: p-V and log p-log V diagrams");
  }
  return h.ToString();
}

// The console's account of the run and the exit code.
int ReportSimulate(const engine::SteadySummary& s, bool finite, const std::string& violation,
                   const std::vector<std::string>& warnings, double wall) {
  using namespace units;
  if (!finite) {
    std::fprintf(Console(),
                 "idisim simulate: the cycle diverged (non-finite state) in cycle %d; no trace "
                 "written, see summary.json\n",
                 s.cycles_simulated);
    return 3;
  }
  for (const auto& w : warnings)
    std::fprintf(Console(), "idisim simulate: warning: %s\n", w.c_str());
  if (!violation.empty()) {
    std::fprintf(Console(), "idisim simulate: error: physically impossible result: %s\n",
                 violation.c_str());
    return 3;
  }
  if (s.converged)
    std::fprintf(Console(), "idisim simulate: converged after %d cycles", s.cycles_to_converge);
  else
    std::fprintf(Console(), "idisim simulate: not converged within %d cycles (see summary.json)",
                 s.cycles_simulated);
  std::fprintf(Console(), ": IMEP %.3f bar, p_max %.1f bar, %.3f s\n", PaToBar(s.imep_net_pa),
               PaToBar(s.pmax_main_pa), wall);
  return 0;
}

}  // namespace

int RunSimulate(const SimulateArgs& args, CommandResult* result) {
  const SimulateArgs* o = &args;
  std::vector<std::string> sets;
  const io::LoadedModel m = LoadWithFlags(o, &sets);
  io::OutputStage stage(o->out);  // checked and locked now; outputs appear at Commit
  // No output may be the model this run reads (a model named summary.json in --out).
  for (const char* f :
       {"summary.json", "trace.csv", "cycle.gp", "cycle.png", "pv.gp", "pv.png", "report.html"})
    io::RefuseOverwritingInput(o->out + "/" + f, o->model, "model");
  const auto& p = m.model.config;
  const bool idi = m.model.HasPrechamber();
  std::fprintf(Console(), "idisim simulate: %s at %.1f rpm, %.3f mg/cycle\n", p.name.c_str(),
               units::RadSToRpm(p.operating.speed_rad_s), p.operating.fuel_kg / units::kKgPerMg);
  const auto t0 = std::chrono::steady_clock::now();
  engine::SteadyOptions so;
  so.fixed_steps = o->fixed_steps;
  const engine::SteadyResult r = engine::RunSteady(m.model, so);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& s = r.summary;
  const bool finite = !s.diverged && TraceFinite(r) && std::isfinite(s.imep_net_pa);
  // A finite result that breaks a plausibility invariant is a failed run (exit 3).
  const std::string violation = finite ? engine::PlausibilityViolation(s) : std::string();
  using namespace units;
  std::vector<std::string> warnings;
  const Json j = SimulateSummary(o, m, sets, r, finite, violation, wall, &warnings);
  const std::string dir = stage.dir();
  std::optional<io::CsvTable> trace;
  if (finite) {
    trace = TraceCsv(r, idi);
    io::WriteFileAtomic(dir + "trace.csv", trace->ToString());
  } else {
    stage.RemoveAtCommit({"trace.csv"});
  }
  io::WriteFileAtomic(dir + "summary.json", j.dump(2) + "\n");
  if (!finite || o->no_plot) stage.RemoveAtCommit({"cycle.gp", "cycle.png", "pv.gp", "pv.png"});
  if (finite && !o->no_plot) SimulatePlots(p, idi, dir);
  io::WriteFileAtomic(dir + "report.html", SimulateHtml(o, p, idi, j, sets, finite, s.converged,
                                                        violation, warnings, dir));
  stage.Commit();
  if (result) {
    result->exit_code = finite && violation.empty() ? 0 : 3;
    result->out = o->out;
    result->documents.emplace("summary.json", j);
    if (trace) result->tables.emplace("trace.csv", *trace);
  }
  return ReportSimulate(s, finite, violation, warnings, wall);
}

Runner RegisterSimulate(CLI::App& app) {
  struct Flags {
    SimulateArgs args;
    double speed_rpm = 0, fuel_mg = 0;
    CLI::Option* speed_opt = nullptr;
    CLI::Option* fuel_opt = nullptr;
  };
  auto o = std::make_shared<Flags>();
  auto* cmd = app.add_subcommand("simulate", "steady-state cycle at one operating point");
  cmd->add_option("model", o->args.model, "engine model file (JSON)")->required();
  o->speed_opt =
      cmd->add_option("--speed-rpm", o->speed_rpm, "engine speed [rpm] (default: the model's)");
  o->fuel_opt = cmd->add_option("--fuel-mg", o->fuel_mg, "fuel per cycle [mg]; 0 = motored");
  cmd->add_option("--set", o->args.sets,
                  "override a model value: /json/pointer=value (repeatable)");
  cmd->add_option("--out", o->args.out, "output directory")->required();
  cmd->add_flag("--no-plot", o->args.no_plot, "do not run gnuplot");
  cmd->add_flag("--fixed-steps", o->args.fixed_steps,
                "the fixed grid (step_deg, coarse_step_deg) whatever numerics/step_tolerance says");
  return [o]() -> int {
    if (o->speed_opt->count()) o->args.speed_rpm = o->speed_rpm;
    if (o->fuel_opt->count()) o->args.fuel_mg = o->fuel_mg;
    return RunSimulate(o->args);
  };
}

}  // namespace idisim::cli
