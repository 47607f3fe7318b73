// `idisim transient`: load-acceptance transient from a scenario file.
// SPDX-License-Identifier: MIT
#include "transient/transient.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/console.h"
#include "core/errors.h"
#include "core/units.h"
#include "engine/combustion_check.h"
#include "engine/plausibility.h"
#include "io/calibration_report.h"
#include "io/files.h"
#include "io/html_report.h"
#include "io/json.h"
#include "io/multi_model_json.h"
#include "io/outputs.h"
#include "io/scenario_json.h"
#include "io/speed_signal.h"
#include "io/text.h"
#include "io/version.h"
#include "multicyl/multi_transient.h"
#include "transient/iso8528.h"
#include "transient/wheel_signal.h"

namespace idisim::cli {
namespace {

using io::Json;
using io::NumberOrNull;

io::CsvTable CyclesCsv(const transient::TransientResult& r, bool prechamber) {
  const double nan = std::numeric_limits<double>::quiet_NaN();  // DI: no prechamber (empty cell)
  using namespace units;
  std::vector<std::string> head{"cycle",
                                "time_s",
                                "speed_rpm",
                                "speed_end_rpm",
                                "fuel_mg",
                                "engine_torque_Nm",
                                "indicated_torque_Nm",
                                "load_torque_Nm",
                                "bmep_bar",
                                "sleeve_z_mm",
                                "servo_y_mm",
                                "rack_mm",
                                "mean_accel_rad_s2",
                                "bsfc_g_kWh",
                                "pmax_main_bar",
                                "pmax_pre_bar",
                                "k1_factor",
                                "fmep_bar"};
  // Multi-cylinder: total fuel, manifolds and per-cylinder columns (cylinder numbers 1-based).
  const std::size_t n_cyl = r.cycles.empty() ? 0 : r.cycles.front().cylinders.size();
  if (n_cyl > 0) {
    head.insert(head.end(), {"total_fuel_mg", "p_intake_manifold_bar", "p_exhaust_manifold_bar"});
    for (std::size_t i = 0; i < n_cyl; ++i) {
      const std::string c = "cyl" + std::to_string(i + 1) + "_";
      head.insert(head.end(), {c + "fuel_mg", c + "bmep_bar", c + "brake_efficiency",
                               c + "pmax_main_bar", c + "pmax_pre_bar"});
    }
  }
  head.push_back(n_cyl > 0 ? "combustion_efficiency_evo_lowest" : "combustion_efficiency_evo");
  io::CsvTable t(head);
  auto add = [&](const transient::CycleRecord& c) {
    std::vector<double> row{double(c.cycle),
                            c.t_end_s,
                            RadSToRpm(c.speed_rad_s),
                            RadSToRpm(c.speed_end_rad_s),
                            c.fuel_kg / kKgPerMg,
                            c.engine_torque_nm,
                            c.indicated_torque_nm,
                            c.load_torque_nm,
                            PaToBar(c.bmep_pa),
                            c.sleeve_m / kMPerMm,
                            c.servo_m / kMPerMm,
                            c.rack_m / kMPerMm,
                            c.mean_accel_rad_s2,
                            c.bsfc_kg_j * 1e3 * 3.6e6,
                            PaToBar(c.pmax_main_pa),
                            prechamber ? PaToBar(c.pmax_pre_pa) : nan,
                            c.k1_factor,
                            PaToBar(c.fmep_pa)};
    if (n_cyl > 0) {
      row.insert(row.end(), {c.total_fuel_kg / kKgPerMg, PaToBar(c.intake_manifold_pa),
                             PaToBar(c.exhaust_manifold_pa)});
      for (const auto& k : c.cylinders)
        row.insert(row.end(), {k.fuel_kg / kKgPerMg, PaToBar(k.bmep_pa), k.brake_efficiency,
                               PaToBar(k.pmax_main_pa), prechamber ? PaToBar(k.pmax_pre_pa) : nan});
    }
    row.push_back(c.combustion_efficiency_evo);
    t.AddRow(row);
  };
  for (const auto& c : r.settle_cycles) add(c);
  for (const auto& c : r.cycles) add(c);
  return t;
}

// Multi-cylinder plot: engine panels and one line per cylinder; cylinders whose fuel system
// differs from the model's base values are drawn thick and named in the key.
std::string MultiPlot(const std::string& title, const std::vector<std::string>& names) {
  const int n = static_cast<int>(names.size());
  // Columns of cycles.csv by name (CyclesCsv).
  const auto curve = [](const std::string& col, const std::string& style, const std::string& what) {
    return "'cycles.csv' using \"cycle\":\"" + col + "\" with " + style + " title '" + what + "'";
  };
  std::string s =
      "# gnuplot script written by idisim transient; data: cycles.csv\n"
      "set datafile separator ','\nset terminal pngcairo size 1200,1400 noenhanced\n"
      "set output 'transient.png'\nset multiplot layout 4,2 title " +
      io::GnuplotQuoted(title) +
      "\n"
      "set grid\nset key top right\nset xlabel 'cycle (0 = load change)'\n"
      "set ylabel 'speed [rpm]'\nplot " +
      curve("speed_rpm", "linespoints pt 7 ps 0.4", "mean speed") +
      "\nset ylabel 'torque [N m]'\nplot " +
      curve("engine_torque_Nm", "lines lw 2", "engine (brake)") + ", " +
      curve("load_torque_Nm", "lines lw 2 dt 2", "load") +
      "\nset ylabel 'fuel, all cylinders [mg/cycle]'\nplot " +
      curve("total_fuel_mg", "lines lw 2", "total fuel") + "\nset ylabel 'governor [mm]'\nplot " +
      curve("sleeve_z_mm", "lines lw 2", "sleeve z") + ", " +
      curve("servo_y_mm", "lines lw 2", "servo y") + ", " +
      curve("rack_mm", "lines lw 2", "rack h") + "\n";
  const char* panels[][2] = {{"fuel_mg", "fuel per cylinder [mg]"},
                             {"bmep_bar", "bmep per cylinder [bar]"},
                             {"brake_efficiency", "brake efficiency per cylinder [-]"},
                             {"pmax_main_bar", "p_max main chamber per cylinder [bar]"}};
  s += "set key bottom right font ',9' spacing 0.9\n";
  for (const auto& pn : panels) {
    s += std::string("set ylabel '") + pn[1] + "'\nplot ";
    for (int i = 0; i < n; ++i) {
      const bool odd = names[i].find('*') != std::string::npos;
      s += (i ? ", " : "") + curve("cyl" + std::to_string(i + 1) + "_" + pn[0],
                                   std::string("lines lw ") + (odd ? "3" : "1"), names[i]);
    }
    s += "\n";
  }
  s += "unset multiplot\n";
  return s;
}

io::CsvTable SamplesCsv(const transient::TransientResult& r, int cylinders) {
  using namespace units;
  if (cylinders == 0) {
    io::CsvTable t({"time_s", "theta_deg", "speed_rpm", "p_main_bar", "p_pre_bar", "gas_torque_Nm",
                    "inertia_torque_Nm", "load_torque_Nm", "injection_rate_mg_deg"});
    for (const auto& s : r.samples)
      t.AddRow({s.t_s, RadToDeg(s.theta_rad), RadSToRpm(s.omega), PaToBar(s.p_main),
                PaToBar(s.p_pre), s.gas_torque, s.inertia_torque, s.load_torque,
                s.fuel_rate * kRadPerDeg / kKgPerMg});
    return t;
  }
  // Multi-cylinder: θ of the first cylinder of the firing order, every cylinder's pressure,
  // the torques summed over the cylinders.
  std::vector<std::string> cols{"time_s", "theta_deg", "speed_rpm"};
  for (int i = 1; i <= cylinders; ++i) cols.push_back("p_cyl" + std::to_string(i) + "_bar");
  for (const char* c : {"gas_torque_Nm", "inertia_torque_Nm", "load_torque_Nm"}) cols.push_back(c);
  io::CsvTable t(cols);
  const auto n = static_cast<std::size_t>(cylinders);
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    const auto& s = r.samples[k];
    std::vector<double> row{s.t_s, RadToDeg(s.theta_rad), RadSToRpm(s.omega)};
    for (std::size_t i = 0; i < n; ++i)
      row.push_back(PaToBar(r.sample_cylinder_pressures[k * n + i]));
    for (double v : {s.gas_torque, s.inertia_torque, s.load_torque}) row.push_back(v);
    t.AddRow(row);
  }
  return t;
}

// The speed signal of the run's last whole engine cycles (transient --speed-signal): empty
// `csv` when the run holds no whole cycle after the load change.
struct RunSignal {
  std::string csv;
  transient::WheelSignal signal;
};
RunSignal SpeedSignalOfRun(const transient::TransientResult& r, const transient::Wheel& wheel,
                           int cycles) {
  RunSignal out;
  if (r.samples.size() < 2) return out;
  std::vector<double> a, t, w;
  for (const auto& s : r.samples) {
    a.push_back(s.theta_rad);
    t.push_back(s.t_s);
    w.push_back(s.omega);
  }
  out.signal = transient::SampleWheel(transient::AngleTimeRecord(a, t, w), wheel, cycles);
  if (out.signal.cycles == 0) return out;
  out.csv = wheel.encoder() ? io::EncoderSignalCsv(out.signal.angle_rad, out.signal.value)
                            : io::ToothSignalCsv(out.signal.angle_rad, out.signal.value);
  return out;
}

// Multi-panel plot in the manner of the publication's Fig. 1 (columns of cycles.csv).
const char* kPlot = R"(# gnuplot script written by idisim transient; data: cycles.csv
set datafile separator ','
set terminal pngcairo size 1200,1400 noenhanced
set output 'transient.png'
set multiplot layout 4,2 title %TITLE%
set grid
set key top right
set xlabel 'cycle (0 = load change)'
set ylabel 'speed [rpm]'
plot 'cycles.csv' using "cycle":"speed_rpm" with linespoints pt 7 ps 0.4 title 'mean speed'
set key bottom right
set ylabel 'fuel [mg/cycle]'
plot 'cycles.csv' using "cycle":"fuel_mg" with linespoints pt 7 ps 0.4 title 'fuel'
set ylabel 'torque [N m]'
plot 'cycles.csv' using "cycle":"engine_torque_Nm" with lines lw 2 title 'engine (brake)', 'cycles.csv' using "cycle":"load_torque_Nm" with lines lw 2 dt 2 title 'load'
set ylabel 'bmep [bar]'
plot 'cycles.csv' using "cycle":"bmep_bar" with lines lw 2 title 'bmep'
set key top right
set ylabel 'governor [mm]'
plot 'cycles.csv' using "cycle":"sleeve_z_mm" with lines lw 2 title 'sleeve z', 'cycles.csv' using "cycle":"servo_y_mm" with lines lw 2 title 'servo y', 'cycles.csv' using "cycle":"rack_mm" with lines lw 2 title 'rack h'
set ylabel 'mean angular acceleration [rad/s^2]'
plot 'cycles.csv' using "cycle":"mean_accel_rad_s2" with lines lw 2 title 'epsilon'
set ylabel 'bsfc [g/kWh]'
set yrange [0:1000]
plot 'cycles.csv' using "cycle":"bsfc_g_kWh" with lines lw 2 title 'bsfc'
set autoscale y
set key bottom right
set ylabel 'p_max [bar]'
plot 'cycles.csv' using "cycle":"pmax_main_bar" with lines lw 2 title 'main'%PRE_PMAX%
unset multiplot
)";

// A cycle (or a cylinder of it) that burns more fuel than it injects is a failed run (exit 3):
// the first such violation, or "".
std::string CombustionViolation(const transient::TransientResult& r) {
  std::string violation;
  for (const auto& c : r.cycles) {
    const std::string at = "cycle " + std::to_string(c.cycle) + ": combustion efficiency at EVO";
    violation = engine::CombustionEfficiencyViolation(c.combustion_efficiency_evo, at.c_str());
    for (std::size_t k = 0; violation.empty() && k < c.cylinders.size(); ++k) {
      const std::string cyl = "cycle " + std::to_string(c.cycle) + ", cylinder " +
                              std::to_string(k + 1) + ": combustion efficiency at EVO";
      violation = engine::CombustionEfficiencyViolation(c.cylinders[k].combustion_efficiency_evo,
                                                        cyl.c_str());
    }
    if (!violation.empty()) break;
  }
  return violation;
}

// The ISO 8528-5 grading of the run (summary.json /iso8528_5).
Json Iso8528Json(const transient::TransientResult& r, const transient::Scenario& sc) {
  const transient::Iso8528Grade g =
      transient::GradeIso8528(r, sc.initial_fraction, sc.final_fraction);
  Json iso;
  iso["graded"] = g.graded;
  iso["reason"] = g.graded ? Json(nullptr) : Json(g.reason);
  iso["class"] = g.graded ? Json(g.class_reached) : Json(nullptr);
  iso["load_change"] = g.load_increase ? "increase" : "decrease";
  iso["frequency_dip_pct"] = NumberOrNull(g.dip_pct);
  iso["frequency_rise_pct"] = NumberOrNull(g.rise_pct);
  iso["steady_state_change_pct"] = NumberOrNull(g.steady_change_pct);
  Json classes = Json::array();
  for (std::size_t k = 0; k < transient::kIso8528Classes.size(); ++k) {
    const auto& c = transient::kIso8528Classes[k];
    Json jc;
    jc["class"] = c.name;
    jc["met"] = g.graded ? Json(static_cast<bool>(g.meets[k])) : Json(nullptr);
    jc["recovery_time_s"] = NumberOrNull(g.recovery_s[k]);
    jc["limit_dip_pct"] = c.dip_pct;
    jc["limit_rise_pct"] = c.rise_pct;
    jc["limit_recovery_s"] = c.recovery_s;
    jc["limit_band_pct"] = c.band_pct;
    jc["limit_steady_change_pct"] = c.droop_pct;
    classes.push_back(jc);
  }
  iso["classes"] = classes;
  iso["definition"] =
      "speed stands for frequency (cycle-mean speeds at the cycle mid-times); reference: the "
      "speed before the load change. Dip/rise: the lowest/highest speed's deviation from it; "
      "steady-state change: the final speed's (ISO's droop refers to no load -> rated load); "
      "recovery time: from the start of the load change until the speed stays within +-band/2 "
      "of the final speed, band the class's steady-state band. Limits: physics.md (G1 recovery "
      "and the G1/G3 droop estimated there). Class: the strictest whose every limit is met";
  return iso;
}

// The multi-cylinder keys of summary.json; `names` gets the cylinders' plot labels.
void AddCylinders(const io::LoadedScenario& ls, const transient::TransientResult& r, bool idi,
                  Json* j, std::vector<std::string>* names) {
  using namespace units;
  if (ls.multi_cylinder) {
    const auto& mc = ls.multi;
    const auto& p = ls.model.model.config;
    const double base_soi = p.injection.static_timing_rad;
    (*j)["cylinder_count"] = mc.CylinderCount();
    (*j)["firing_order"] = mc.firing_order;
    (*j)["single_cylinder_philosophy"] = mc.single_cylinder_philosophy;
    (*j)["final_total_fuel_mg"] = NumberOrNull(r.final_total_fuel_kg / kKgPerMg);
    (*j)["fuel_mg_definition"] = "fuel per cylinder and cycle, mean over the cylinders";
    Json cyls = Json::array();
    for (int i = 0; i < mc.CylinderCount(); ++i) {
      const auto& ov = mc.cylinders[i];
      const double soi_deg = -ov.static_timing_rad / kRadPerDeg;
      const bool odd = std::fabs(ov.static_timing_rad - base_soi) > 1e-12 ||
                       std::fabs(ov.delay_s - p.injection.delay_s) > 1e-15 ||
                       ov.fuel_delivery_factor != 1.0;
      char name[96];
      std::snprintf(name, sizeof name, "cyl %d (SOI %g deg BTDC)%s", i + 1, soi_deg,
                    odd ? " *" : "");
      names->push_back(name);
      Json c;
      c["cylinder"] = i + 1;
      c["static_injection_deg_btdc"] = soi_deg;
      c["differs_from_base"] = odd;
      if (!r.cycles.empty()) {
        const auto& k = r.cycles.back().cylinders[i];
        c["final_fuel_mg"] = k.fuel_kg / kKgPerMg;
        c["final_imep_bar"] = PaToBar(k.imep_pa);
        c["final_bmep_bar"] = PaToBar(k.bmep_pa);
        c["final_brake_efficiency"] = NumberOrNull(k.brake_efficiency);
        c["final_pmax_main_bar"] = PaToBar(k.pmax_main_pa);
        c["final_pmax_pre_bar"] = idi ? Json(PaToBar(k.pmax_pre_pa)) : Json(nullptr);
      }
      cyls.push_back(c);
    }
    (*j)["cylinders"] = cyls;
  }
}

// The run's warnings: its own, leaving the calibrated operating range (if the model has one),
// cycles that did not ignite or burned incompletely by EVO.
std::vector<std::string> RunWarnings(const transient::TransientResult& r,
                                     const std::optional<io::OperatingRange>& range) {
  using namespace units;
  std::vector<std::string> warnings = r.warnings;
  // Extrapolation check against the calibrated operating range (if the model has one).
  if (range) {
    double s_lo = 1e300, s_hi = 0, f_lo = 1e300, f_hi = 0;
    for (const auto& c : r.cycles) {
      s_lo = std::min(s_lo, RadSToRpm(c.speed_rad_s));
      s_hi = std::max(s_hi, RadSToRpm(c.speed_rad_s));
      f_lo = std::min(f_lo, c.fuel_kg / kKgPerMg);
      f_hi = std::max(f_hi, c.fuel_kg / kKgPerMg);
    }
    const double cs_lo = range->speed_lo_rpm, cs_hi = range->speed_hi_rpm;
    const double cf_lo = range->fuel_lo_mg, cf_hi = range->fuel_hi_mg;
    char buf[300];
    if (!r.cycles.empty() && (s_lo < cs_lo - 1e-6 || s_hi > cs_hi + 1e-6)) {
      std::snprintf(buf, sizeof buf,
                    "speed %.0f-%.0f rpm leaves the calibrated range %.0f-%.0f rpm (extrapolation)",
                    s_lo, s_hi, cs_lo, cs_hi);
      warnings.push_back(buf);
    }
    if (!r.cycles.empty() && (f_lo < cf_lo - 1e-6 || f_hi > cf_hi + 1e-6)) {
      std::snprintf(buf, sizeof buf,
                    "fuel %.2f-%.2f mg leaves the calibrated range %.2f-%.2f mg (extrapolation)",
                    f_lo, f_hi, cf_lo, cf_hi);
      warnings.push_back(buf);
    }
  }
  // Cycles that did not ignite or burned incompletely by EVO (any cylinder).
  {
    int n_low = 0, worst_cycle = 0, worst_cyl = 0;
    double worst = 2.0;
    for (const auto& c : r.cycles) {
      auto note = [&](double e, int cyl) {
        if (!engine::CombustionIncomplete(e)) return;
        if (e < worst) {
          worst = e;
          worst_cycle = c.cycle;
          worst_cyl = cyl;
        }
      };
      bool low = engine::CombustionIncomplete(c.combustion_efficiency_evo);
      if (c.cylinders.empty())
        note(c.combustion_efficiency_evo, 0);
      else
        for (std::size_t i = 0; i < c.cylinders.size(); ++i)
          note(c.cylinders[i].combustion_efficiency_evo, static_cast<int>(i) + 1);
      n_low += low ? 1 : 0;
    }
    if (n_low > 0) {
      const std::string where =
          std::to_string(n_low) + " of " + std::to_string(r.cycles.size()) +
          " cycles burn incompletely; the lowest, cycle " + std::to_string(worst_cycle) +
          (worst_cyl > 0 ? " cylinder " + std::to_string(worst_cyl) : std::string());
      warnings.push_back(engine::CombustionWarning(worst, where));
    }
  }
  return warnings;
}

// The publication's windows of the scenario (/published) against the summary's figures.
void AddPublishedWindows(const TransientArgs* o, const io::LoadedScenario& ls, Json* j,
                         std::vector<std::string>* warnings) {
  // The publication's windows of this case (the scenario's /published): inside or not.
  // With overrides (--set, --model) the run is not the published case: compared all the same,
  // and said so.
  const bool as_published = o->sets.empty() && o->model.empty() && o->cylinder_model.empty();
  if (ls.scenario.published) {
    Json pub = Json::array();
    for (const auto& [figure, w] : *ls.scenario.published) {
      const Json v = j->contains(figure) ? (*j)[figure] : Json();
      // A misspelled figure is a warning; one that is null in this run (no equilibrium) is not.
      if (!j->contains(figure) || !(v.is_number() || v.is_null()))
        warnings->push_back("/published/" + figure + ": the summary has no number " + figure +
                            (j->contains(figure) ? " (it is " + std::string(v.type_name()) + ")"
                                                 : " (no such figure)"));
      const bool inside = v.is_number() && w.low <= v.get<double>() && v.get<double>() <= w.high;
      pub.push_back({{"figure", figure},
                     {"value", v},
                     {"low", w.low},
                     {"high", w.high},
                     {"within", inside},
                     {"source", w.source}});
    }
    (*j)["published_windows"] = pub;
    (*j)["published_case"] = as_published;
  }
}

Json ProvenanceJson(const TransientArgs* o, const io::LoadedScenario& ls,
                    const Json& cylinder_provenance) {
  Json prov;
  prov["scenario_file"] = o->scenario;
  prov["scenario_sha256"] = io::Sha256File(o->scenario);
  prov["model_file"] = ls.scenario.model_path;
  prov["model_sha256"] = io::Sha256File(ls.scenario.model_path);
  prov["overrides"] = o->sets;
  prov["model_overrides_applied"] = ls.model_sets;
  if (!cylinder_provenance.is_null()) prov["cylinder_model"] = cylinder_provenance;
  if (!ls.model.provenance.is_null()) prov["model_provenance"] = ls.model.provenance;
  prov["idisim_version"] = IDISIM_VERSION;
  prov["git_revision"] = io::GitRevision();
  return prov;
}

// speed_signal.csv (--speed-signal) into `dir` and summary.json /speed_signal; its table, or none
// (and a warning) when the run holds no whole cycle.
std::optional<io::CsvTable> WriteSpeedSignal(const TransientArgs* o, const transient::Wheel& wheel,
                                             const transient::TransientResult& r,
                                             const std::string& dir, io::OutputStage* stage,
                                             Json* j, std::vector<std::string>* warnings) {
  using namespace units;
  std::optional<io::CsvTable> signal_table;
  const RunSignal sig = SpeedSignalOfRun(r, wheel, o->speed_signal_cycles);
  Json js;
  js["file"] = sig.csv.empty() ? Json(nullptr) : Json("speed_signal.csv");
  js["wheel"] = o->speed_signal;
  js["cycles"] = sig.signal.cycles;
  js["definition"] =
      "the last whole engine cycles of the run, angles from a firing TDC of the first cylinder "
      "of the firing order, times from the load change (docs/diagnose.md)";
  if (!sig.csv.empty()) {
    js["start_time_s"] = sig.signal.start_time_s;
    js["end_time_s"] = sig.signal.end_time_s;
    js["mean_speed_rpm"] =
        RadSToRpm(sig.signal.cycles * 4 * kPi / (sig.signal.end_time_s - sig.signal.start_time_s));
    io::WriteFileAtomic(dir + "speed_signal.csv", sig.csv);
    signal_table.emplace(
        std::vector<std::string>{wheel.encoder() ? "crank_angle_deg" : "tooth_angle_deg",
                                 wheel.encoder() ? "speed_rpm" : "time_s"});
    for (std::size_t k = 0; k < sig.signal.angle_rad.size(); ++k)
      signal_table->AddRow({RadToDeg(sig.signal.angle_rad[k]), wheel.encoder()
                                                                   ? RadSToRpm(sig.signal.value[k])
                                                                   : sig.signal.value[k]});
  } else {
    stage->RemoveAtCommit({"speed_signal.csv"});
    warnings->push_back(
        "--speed-signal: the run holds no whole engine cycle after the load "
        "change; no speed_signal.csv");
    (*j)["warnings"] = *warnings;
  }
  (*j)["speed_signal"] = js;
  return signal_table;
}

std::string TransientHtml(const TransientArgs* o, const io::LoadedScenario& ls,
                          const transient::TransientResult& r, const Json& j,
                          const Json& cylinder_provenance, const std::vector<std::string>& warnings,
                          const std::string& dir) {
  io::HtmlReport h("idisim transient: " + ls.scenario.name);
  h.Status(std::string("stop reason: ") + r.stop_reason + (r.stalled ? " (stalled)" : "") +
               (r.diverged ? " (diverged)" : "") + (r.cannot_start ? " (cannot start)" : ""),
           !r.diverged && !r.cannot_start && !r.stalled && r.converged);
  h.Heading("Inputs");
  std::string overrides;
  for (const auto& item : o->sets) overrides += (overrides.empty() ? "" : "; ") + item;
  std::vector<io::HtmlReport::KeyValue> kv{{"scenario", ls.scenario.name},
                                           {"model", ls.model.model.config.name},
                                           {"overrides", overrides.empty() ? "none" : overrides}};
  if (ls.multi_cylinder) kv.push_back({"cylinders", std::to_string(ls.multi.CylinderCount())});
  for (const auto& b : io::BuildRows()) kv.push_back(b);
  h.KeyValues(kv);
  std::vector<io::InputFile> files{
      {"scenario", o->scenario, j["provenance"]["scenario_sha256"].get<std::string>()},
      {"model", ls.scenario.model_path, j["provenance"]["model_sha256"].get<std::string>()}};
  if (!cylinder_provenance.is_null())
    files.push_back({"cylinder model", cylinder_provenance["file"].get<std::string>(),
                     cylinder_provenance["sha256"].get<std::string>()});
  h.Inputs(files);
  h.Heading("Key figures");
  h.Figures(j, {{"speed_droop_pct", "speed droop [%]"},
                {"min_speed_rpm", "minimum speed [rpm]"},
                {"min_speed_cycle", "cycle of the minimum"},
                {"initial_speed_rpm", "initial speed [rpm]"},
                {"final_speed_rpm", "final speed [rpm]"},
                {"recovery_period_s", "recovery period [s]"},
                {"equilibrium_cycle", "equilibrium cycle"},
                {"initial_fuel_mg", "initial fuel [mg/cycle]"},
                {"final_fuel_mg", "final fuel [mg/cycle]"},
                {"final_total_fuel_mg", "final fuel, all cylinders [mg/cycle]"},
                {"final_load_pct", "final load [%]"},
                {"cycles", "cycles"},
                {"converged", "converged"},
                {"stalled", "stalled"},
                {"diverged", "diverged"}});
  {
    const Json& iso = j["iso8528_5"];
    h.Heading("ISO 8528-5 performance class");
    if (!iso["graded"].get<bool>()) {
      h.Note("not graded: " + iso["reason"].get<std::string>());
    } else {
      const bool up = iso["load_change"] == "increase";
      h.KeyValues({{"class reached", iso["class"].get<std::string>()},
                   {up ? "frequency dip [%]" : "frequency rise [%]",
                    io::CellText(iso[up ? "frequency_dip_pct" : "frequency_rise_pct"])},
                   {"steady-state change [%]", io::CellText(iso["steady_state_change_pct"])}});
      std::vector<std::vector<std::string>> rows;
      for (const auto& c : iso["classes"])
        rows.push_back({c["class"].get<std::string>(), c["met"].get<bool>() ? "yes" : "no",
                        io::CellText(c[up ? "limit_dip_pct" : "limit_rise_pct"]),
                        io::CellText(c["recovery_time_s"]), io::CellText(c["limit_recovery_s"]),
                        io::CellText(c["limit_band_pct"]),
                        io::CellText(c["limit_steady_change_pct"])});
      h.Table({"class", "met", up ? "dip limit [%]" : "rise limit [%]", "recovery [s]",
               "recovery limit [s]", "band [%]", "steady change limit [%]"},
              rows, "iso8528");
    }
    h.Note(iso["definition"].get<std::string>());
  }
  if (j.contains("published_windows")) {
    h.Heading("Published windows");
    std::vector<std::vector<std::string>> rows;
    int inside = 0;
    for (const auto& w : j["published_windows"]) {
      inside += w["within"].get<bool>() ? 1 : 0;
      rows.push_back({w["figure"].get<std::string>(), io::CellText(w["value"]),
                      io::CellText(w["low"]) + " … " + io::CellText(w["high"]),
                      w["within"].get<bool>() ? "yes" : "NO", w["source"].get<std::string>()});
    }
    h.Status(std::to_string(inside) + " of " + std::to_string(j["published_windows"].size()) +
                 " published windows met",
             inside == static_cast<int>(j["published_windows"].size()));
    h.Table({"figure", "this run", "window", "inside", "source"}, rows);
    if (!j["published_case"].get<bool>())
      h.Note(
          "the run has overrides (--set, --model): it is not the published case, so the "
          "windows say how far it is from it, not whether it reproduces it");
  }
  if (ls.multi_cylinder && j.contains("cylinders")) {
    std::vector<std::vector<std::string>> rows;
    for (const auto& c : j["cylinders"])
      rows.push_back({io::CellText(c["cylinder"]), io::CellText(c["static_injection_deg_btdc"]),
                      io::CellText(c["differs_from_base"]),
                      io::CellText(c.value("final_fuel_mg", Json())),
                      io::CellText(c.value("final_bmep_bar", Json())),
                      io::CellText(c.value("final_pmax_main_bar", Json()))});
    h.Table({"cylinder", "static injection [deg BTDC]", "differs from base", "final fuel [mg]",
             "final bmep [bar]", "final p_max main [bar]"},
            rows, "cylinders");
  }
  h.Heading("Warnings");
  h.Warnings(warnings);
  h.Heading("Plots");
  if (o->no_plot)
    h.Note("no plots: the run was made with --no-plot");
  else if (r.cycles.empty())
    h.Note("no plots: no cycle to plot");
  else
    h.Image(dir + "transient.png", "transient.png: speed, fuel, torques, governor per cycle");
  return h.ToString();
}

// The console's account of the run and the exit code.
int ReportOutcome(const transient::TransientResult& r, const Json& j,
                  const std::vector<std::string>& warnings, const std::string& violation) {
  using namespace units;
  for (const auto& w : warnings)
    std::fprintf(Console(), "idisim transient: warning: %s\n", w.c_str());
  if (!violation.empty()) {
    std::fprintf(Console(), "idisim transient: error: physically impossible result: %s\n",
                 violation.c_str());
    return 3;
  }
  if (r.cannot_start) {
    std::fprintf(Console(), "idisim transient: %s; see summary.json\n", r.stop_reason.c_str());
    return 3;
  }
  if (r.diverged) {
    if (r.cycles.empty())
      std::fprintf(Console(), "idisim transient: %s; no cycle to report, see summary.json\n",
                   r.stop_reason.c_str());
    else
      std::fprintf(Console(),
                   "idisim transient: %s after %zu cycles; outputs written up to the last finite "
                   "cycle, see summary.json\n",
                   r.stop_reason.c_str(), r.cycles.size());
    return 3;
  }
  char eq[64] = "";
  if (r.converged)
    std::snprintf(eq, sizeof eq, " (equilibrium at cycle %d, %.2f s)", r.equilibrium_cycle,
                  r.equilibrium_time_s);
  std::fprintf(Console(),
               "idisim transient: %s after %zu cycles%s: droop %.2f %%, min %.1f rpm at cycle "
               "%d, final %.1f rpm, %.2f mg; real-time factor %.1f\n",
               r.stop_reason.c_str(), r.cycles.size(), eq, 100 * r.speed_droop,
               RadSToRpm(r.min_speed_rad_s), r.min_speed_cycle, RadSToRpm(r.final_speed_rad_s),
               r.final_fuel_kg / kKgPerMg, j["timing"]["real_time_factor"].get<double>());
  const Json& iso = j["iso8528_5"];
  if (iso["graded"].get<bool>())
    std::fprintf(Console(), "idisim transient: ISO 8528-5 class %s (summary.json /iso8528_5)\n",
                 iso["class"].get<std::string>().c_str());
  else
    std::fprintf(Console(), "idisim transient: ISO 8528-5 not graded: %s\n",
                 iso["reason"].get<std::string>().c_str());
  if (j.contains("published_windows")) {
    std::string out;
    int inside = 0;
    for (const auto& w : j["published_windows"]) {
      inside += w["within"].get<bool>() ? 1 : 0;
      if (!w["within"].get<bool>())
        out += (out.empty() ? "; outside: " : ", ") + w["figure"].get<std::string>();
    }
    std::fprintf(Console(),
                 "idisim transient: %d of %zu published windows met%s (summary.json "
                 "/published_windows%s)\n",
                 inside, j["published_windows"].size(), out.c_str(),
                 j["published_case"].get<bool>()
                     ? ""
                     : "; the run has overrides, so it is not the published case");
  }
  return 0;
}

// summary.json of the run (before its speed signal); `cyl_names` gets the cylinders' plot labels
// and `warnings` the run's warnings.
Json SummaryJson(const TransientArgs* o, const io::LoadedScenario& ls,
                 const transient::TransientResult& r, double wall, const std::string& violation,
                 const std::optional<io::OperatingRange>& range, const Json& cylinder_provenance,
                 std::vector<std::string>* cyl_names, std::vector<std::string>* warnings) {
  using namespace units;
  const bool idi = ls.model.model.HasPrechamber();
  Json j;
  j["scenario"] = ls.scenario.name;
  j["stop_reason"] = r.stop_reason;
  j["invariant_violated"] = violation.empty() ? Json(nullptr) : Json(violation);
  j["converged"] = r.converged;
  j["stalled"] = r.stalled;
  j["diverged"] = r.diverged;
  j["cannot_start"] = r.cannot_start;
  j["speed_droop_pct"] = NumberOrNull(100.0 * r.speed_droop);
  j["recovery_period_s"] = NumberOrNull(r.recovery_period_s);
  j["recovery_period_definition"] =
      "time from the start of the load change to the first instant after the speed minimum at "
      "which the speed has made up 98 % of the difference between its minimum and its final "
      "value (cycle-mean speeds at the cycle mid-times, linear interpolation); without "
      "undershoot, the time at which 98 % of the total speed change is complete";
  j["iso8528_5"] = Iso8528Json(r, ls.scenario);
  j["min_speed_rpm"] = NumberOrNull(RadSToRpm(r.min_speed_rad_s));
  j["min_speed_cycle"] = r.cycles.empty() ? Json(nullptr) : Json(r.min_speed_cycle);
  j["initial_speed_rpm"] = io::RoundSignificant(RadSToRpm(r.initial_speed_rad_s), 12);
  j["final_speed_rpm"] = NumberOrNull(RadSToRpm(r.final_speed_rad_s));
  j["initial_fuel_mg"] = NumberOrNull(r.initial_fuel_kg / kKgPerMg);
  j["final_fuel_mg"] = NumberOrNull(r.final_fuel_kg / kKgPerMg);
  j["final_load_pct"] = NumberOrNull(100.0 * r.final_load_fraction);
  if (ls.multi_cylinder) AddCylinders(ls, r, idi, &j, cyl_names);
  j["full_load_torque_Nm"] = NumberOrNull(r.full_load_torque_nm);
  j["cycles"] = static_cast<int>(r.cycles.size());
  if (r.converged) {
    j["equilibrium_cycle"] = r.equilibrium_cycle;
    j["equilibrium_time_s"] = r.equilibrium_time_s;
  } else {
    j["equilibrium_cycle"] = nullptr;
    j["equilibrium_time_s"] = nullptr;
  }
  j["equilibrium_definition"] =
      "first cycle from which every cycle-to-cycle change of the spec section 6 stop test "
      "(mean speed and torques, governor positions) stays within its tolerance; the run stops "
      "after /stop/converged_cycles such cycles (cycles = equilibrium_cycle + "
      "converged_cycles - 1); time at the end of that cycle, from the start of the load change";
  j["thermo_settle_cycles"] = r.thermo_cycles;
  j["simulated_time_s"] = r.simulated_time_s;
  const double real_time_factor = wall > 0 ? r.simulated_time_s / wall : 0.0;
  j["timing"] = {{"wall_s", wall}, {"real_time_factor", real_time_factor}};
  *warnings = RunWarnings(r, range);
  AddPublishedWindows(o, ls, &j, warnings);
  j["warnings"] = *warnings;
  j["provenance"] = ProvenanceJson(o, ls, cylinder_provenance);
  j["scenario_document"] = ls.scenario_json;
  return j;
}

}  // namespace

int RunTransient(const TransientArgs& args, CommandResult* result) {
  const TransientArgs* o = &args;
  const io::LoadedScenario ls = io::LoadScenario(o->scenario, o->model, o->sets, o->cylinder_model);
  io::Json cylinder_provenance;
  if (ls.multi_cylinder && !ls.cylinder_model_path.empty()) {
    cylinder_provenance["file"] = ls.cylinder_model_path;
    cylinder_provenance["sha256"] = io::Sha256File(ls.cylinder_model_path);
    if (!ls.cylinder_provenance.is_null())
      cylinder_provenance["provenance"] = ls.cylinder_provenance;
  }
  // The calibrated operating range (extrapolation warning), checked now, not after the run.
  const std::optional<io::OperatingRange> range =
      cylinder_provenance.contains("provenance")
          ? io::ReadOperatingRange(ls.cylinder_provenance, ls.cylinder_model_path)
          : io::ReadOperatingRange(ls.model.provenance, ls.scenario.model_path);
  const bool idi = ls.model.model.HasPrechamber();
  std::fprintf(Console(), "idisim transient: %s with %s\n", ls.scenario.name.c_str(),
               ls.scenario.model_path.c_str());
  transient::TransientOptions opt;
  const bool want_signal = !o->speed_signal.empty();
  const transient::Wheel wheel =
      want_signal ? transient::ParseWheel(o->speed_signal, "--speed-signal") : transient::Wheel{};
  if (o->speed_signal_cycles < 0 || o->speed_signal_cycles > 100000)
    throw ConfigError("--speed-signal-cycles " + std::to_string(o->speed_signal_cycles) +
                      ": violated constraint 0 <= cycles <= 100000 (0: every whole cycle)");
  opt.record_per_degree = o->per_degree || want_signal;
  const auto t0 = std::chrono::steady_clock::now();
  io::OutputStage stage(o->out);  // checked and locked now; outputs appear at Commit
  // No output may be a file this run reads (a scenario or model named summary.json in --out).
  for (const char* f : {"summary.json", "cycles.csv", "per_degree.csv", "speed_signal.csv",
                        "transient.gp", "transient.png", "report.html"}) {
    const std::string path = o->out + "/" + f;
    io::RefuseOverwritingInput(path, o->scenario, "scenario");
    io::RefuseOverwritingInput(path, ls.scenario.model_path, "model");
    if (!o->cylinder_model.empty())
      io::RefuseOverwritingInput(path, o->cylinder_model, "cylinder model");
  }
  const transient::TransientResult r =
      ls.multi_cylinder
          ? multicyl::RunMultiTransient(ls.model.model, *ls.model.hardware, ls.multi, ls.scenario,
                                        opt)
          : transient::RunTransient(ls.model.model, *ls.model.hardware, ls.scenario, opt);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  using namespace units;
  const std::string violation = CombustionViolation(r);
  const bool failed = r.diverged || r.cannot_start || !violation.empty();
  std::vector<std::string> cyl_names, warnings;
  Json j =
      SummaryJson(o, ls, r, wall, violation, range, cylinder_provenance, &cyl_names, &warnings);

  const std::string dir = stage.dir();
  const io::CsvTable cycles = CyclesCsv(r, idi);
  io::WriteFileAtomic(dir + "cycles.csv", cycles.ToString());
  std::optional<io::CsvTable> samples;
  if (o->per_degree) {
    samples = SamplesCsv(r, ls.multi_cylinder ? ls.multi.CylinderCount() : 0);
    io::WriteFileAtomic(dir + "per_degree.csv", samples->ToString());
  } else {
    stage.RemoveAtCommit({"per_degree.csv"});
  }
  std::optional<io::CsvTable> signal_table;
  if (want_signal)
    signal_table = WriteSpeedSignal(o, wheel, r, dir, &stage, &j, &warnings);
  else
    stage.RemoveAtCommit({"speed_signal.csv"});
  io::WriteFileAtomic(dir + "summary.json", j.dump(2) + "\n");
  if (o->no_plot || r.cycles.empty()) stage.RemoveAtCommit({"transient.gp", "transient.png"});
  if (!o->no_plot && !r.cycles.empty()) {
    // A DI engine has no prechamber p_max (an empty column).
    const std::string script =
        ls.multi_cylinder
            ? MultiPlot(ls.scenario.name, cyl_names)
            : io::FillTemplate(
                  kPlot,
                  {{"%TITLE%", io::GnuplotQuoted(ls.scenario.name)},
                   {"%PRE_PMAX%", idi ? ", 'cycles.csv' using \"cycle\":\"pmax_pre_bar\" with "
                                        "lines lw 2 dt 2 title 'prechamber'"
                                      : ""}});
    const std::string warn = io::WritePlot(dir, "transient.gp", script, "transient.png");
    if (!warn.empty())
      std::fprintf(Console(), "idisim transient: warning: plot skipped: %s\n", warn.c_str());
  }
  io::WriteFileAtomic(dir + "report.html",
                      TransientHtml(o, ls, r, j, cylinder_provenance, warnings, dir));
  stage.Commit();
  if (result) {
    result->exit_code = failed ? 3 : 0;
    result->out = o->out;
    result->documents.emplace("summary.json", j);
    result->tables.emplace("cycles.csv", cycles);
    if (samples) result->tables.emplace("per_degree.csv", *samples);
    if (signal_table) result->tables.emplace("speed_signal.csv", *signal_table);
  }
  return ReportOutcome(r, j, warnings, violation);
}

Runner RegisterTransient(CLI::App& app) {
  auto o = std::make_shared<TransientArgs>();
  auto* cmd = app.add_subcommand("transient", "load-acceptance transient from a scenario file");
  cmd->add_option("scenario", o->scenario, "scenario file (JSON)")->required();
  cmd->add_option("--model", o->model, "engine model file (replaces the scenario's /model)");
  cmd->add_option("--cylinder-model", o->cylinder_model,
                  "multi-cylinder models: the cylinder model every cylinder shares (replaces the "
                  "model's /cylinder_model; its /overrides still apply), e.g. a calibrated "
                  "single-cylinder model file");
  cmd->add_option("--set", o->sets,
                  "override: /pointer=value, in the scenario if it has the key, else in the model");
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_flag("--per-degree", o->per_degree, "also write per-crank-angle samples");
  cmd->add_option(
      "--speed-signal", o->speed_signal,
      "also write speed_signal.csv, the crank-speed signal of a wheel (e.g. 60-2: tooth "
      "times) or 'encoder' (speed every degree), the format idisim diagnose reads");
  cmd->add_option("--speed-signal-cycles", o->speed_signal_cycles,
                  "the last N whole engine cycles in speed_signal.csv (0: all)");
  cmd->add_flag("--no-plot", o->no_plot, "do not run gnuplot");
  return [o]() -> int { return RunTransient(*o); };
}

}  // namespace idisim::cli
