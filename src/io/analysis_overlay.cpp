// Pressure-trace analysis of calibration points (measured and model by the same formula).
// SPDX-License-Identifier: MIT
#include "io/analysis_overlay.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/cycle_angle.h"
#include "core/units.h"
#include "io/outputs.h"

namespace idisim::io {

analysis::EngineData AnalysisEngine(const engine::EngineModel& m) {
  analysis::EngineData e;
  e.geometry = m.cylinder.geometry;
  e.gas = m.config.gas;
  e.lhv_j_kg = m.cylinder.lhv_j_kg;
  e.ivc_deg = units::RadToDeg(ToTdcFrame(m.config.intake.Closes()));
  e.evo_deg = units::RadToDeg(ToTdcFrame(m.config.exhaust.Opens()));
  return e;
}

analysis::OperatingData AnalysisOperating(const engine::MeasuredPoint& mp) {
  analysis::OperatingData op;
  op.p_intake_pa = mp.p_intake_pa;
  op.t_intake_k = mp.t_intake_k;
  op.fuel_kg = mp.fuel_kg;
  op.has_injection = mp.has_injection_timing;
  op.injection_deg = units::RadToDeg(mp.static_injection_rad);
  // The mean of N stacked cycles carries 1/√N of one cycle's noise.
  const double root_n =
      std::sqrt(static_cast<double>(std::max<std::size_t>(1, mp.cycle_p_main_pa.size())));
  op.noise_floor_pa = mp.raw_noise_pa / root_n;
  op.noise_floor_pre_pa = mp.raw_noise_pre_pa / root_n;
  return op;
}

HeatReleaseOverlay OverlayOf(const calibration::PointMetrics& p, const engine::EngineModel& fitted,
                             const engine::MeasuredPoint& mp) {
  HeatReleaseOverlay o;
  const analysis::EngineData e = AnalysisEngine(fitted);
  const analysis::OperatingData op = AnalysisOperating(mp);
  const analysis::Settings s = analysis::DefaultSettings(e, op);
  std::vector<double> th, pm, pmod, ppm, ppmod;
  const bool pre = !p.p_pre_model_bar.empty() && !p.p_pre_measured_bar.empty();
  for (std::size_t i = 0; i < p.theta_deg.size(); ++i) {
    if (!(std::isfinite(p.p_measured_bar[i]) && std::isfinite(p.p_model_bar[i]))) continue;
    if (!th.empty() && !(p.theta_deg[i] > units::RadToDeg(th.back()))) continue;
    th.push_back(units::DegToRad(p.theta_deg[i]));
    pm.push_back(units::BarToPa(p.p_measured_bar[i]));
    pmod.push_back(units::BarToPa(p.p_model_bar[i]));
    if (pre) {
      ppm.push_back(units::BarToPa(p.p_pre_measured_bar[i]));
      ppmod.push_back(units::BarToPa(p.p_pre_model_bar[i]));
    }
  }
  if (th.size() < 10) {
    o.measured.combustion = o.model.combustion = false;
    const double nan = std::nan("");
    o.measured.ca10_deg = o.measured.ca50_deg = o.measured.ca90_deg = nan;
    o.model.ca10_deg = o.model.ca50_deg = o.model.ca90_deg = nan;
    return o;
  }
  o.measured = analysis::AnalyseCycle(th, pm, ppm, e, op, s, &o.measured_trace);
  o.model = analysis::AnalyseCycle(th, pmod, ppmod, e, op, s, &o.model_trace);
  return o;
}

std::string OverlayCsv(const HeatReleaseOverlay& o) {
  CsvTable t({"theta_deg", "hrr_measured_J_deg", "hrr_model_J_deg", "q_cum_measured_J",
              "q_cum_model_J", "mfb_measured", "mfb_model"});
  const auto& a = o.measured_trace;
  const auto& b = o.model_trace;
  for (std::size_t j = 0; j < a.theta_deg.size(); ++j)
    t.AddRow({a.theta_deg[j], a.hrr_j_deg[j], b.hrr_j_deg[j], a.q_cum_j[j], b.q_cum_j[j], a.mfb[j],
              b.mfb[j]});
  return t.ToString();
}

std::string OverlayPlotScript(const std::string& title, const std::string& csv_name,
                              const std::string& png_name, bool with_mfb) {
  // One preamble and the rate panel; the MFB panel below it only where something burns.
  std::string tmpl = R"(# gnuplot script written by idisim calibrate (docs/analysis.md)
set datafile separator ','
f = %CSV%
)";
  tmpl += with_mfb ? "set terminal pngcairo size 1000,800 noenhanced\nset output %PNG%\n"
                     "set multiplot layout 2,1 title %TITLE%\n"
                   : "set terminal pngcairo size 1000,500 noenhanced\nset output %PNG%\n"
                     "set title %TITLE%\nset xlabel 'crank angle [deg], 0 = firing TDC'\n";
  tmpl += R"(set grid
set key top left
set xrange [-40:100]
set ylabel 'apparent heat-release rate [J/deg]'
plot f using "theta_deg":"hrr_measured_J_deg" with lines lw 2 title 'measured', \
     f using "theta_deg":"hrr_model_J_deg" with lines lw 2 dt 2 title 'model'
)";
  if (with_mfb)
    tmpl += R"(set xlabel 'crank angle [deg], 0 = firing TDC'
set ylabel 'mass fraction burned [-]'
set yrange [-0.05:1.05]
plot f using "theta_deg":"mfb_measured" with lines lw 2 title 'measured', \
     f using "theta_deg":"mfb_model" with lines lw 2 dt 2 title 'model'
unset multiplot
)";
  return FillTemplate(tmpl, {{"%PNG%", GnuplotQuoted(png_name)},
                             {"%TITLE%", GnuplotQuoted(title)},
                             {"%CSV%", GnuplotQuoted(csv_name)}});
}

void AddOverlayToReport(const HeatReleaseOverlay& o, Json* point) {
  Json j;
  const auto& a = o.measured;
  const auto& b = o.model;
  auto put = [&](const char* key, double measured, double model) {
    j[std::string(key) + "_measured_deg"] = NumberOrNull(measured);
    j[std::string(key) + "_model_deg"] = NumberOrNull(model);
    j[std::string(key) + "_error_deg"] = NumberOrNull(model - measured);
  };
  put("ca10", a.ca10_deg, b.ca10_deg);
  put("ca50", a.ca50_deg, b.ca50_deg);
  put("ca90", a.ca90_deg, b.ca90_deg);
  put("soc", a.soc_deg, b.soc_deg);
  j["heat_release_measured_J"] = NumberOrNull(a.q_cum_max_j);
  j["heat_release_model_J"] = NumberOrNull(b.q_cum_max_j);
  j["method"] =
      "idisim analyze's single-zone apparent heat release (gamma(T) of the model's gas law, both "
      "chambers where given) of the corrected measured and the model trace on the residual "
      "samples; docs/analysis.md";
  (*point)["burn_by_same_analysis"] = j;
}

}  // namespace idisim::io
