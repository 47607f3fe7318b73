// `idisim analyze`: the combustion engineer's view of measured pressure traces (docs/analysis.md):
// IMEP, peaks, apparent heat release, burn fractions, polytropic exponents, TDC and pegging checks
// per point and cycle statistics of stacked cycles; summary.json, CSVs and gnuplot plots.
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "analysis/analysis.h"
#include "cli/commands.h"
#include "core/errors.h"
#include "core/units.h"
#include "io/analysis_overlay.h"
#include "io/calibration_report.h"
#include "io/files.h"
#include "io/html_report.h"
#include "io/measurements.h"
#include "io/model_json.h"
#include "io/outputs.h"
#include "io/text.h"
#include "io/version.h"

namespace idisim::cli {
namespace {

using io::Json;
using io::NumberOrNull;
using units::PaToBar;

Json Window(analysis::WindowDeg w) { return Json::array({w.lo, w.hi}); }

Json CycleJson(const analysis::CycleResult& r) {
  Json j;
  j["imep_gross_bar"] = NumberOrNull(PaToBar(r.imep_gross_pa));
  j["imep_net_bar"] = NumberOrNull(PaToBar(r.imep_net_pa));
  j["imep_pumping_bar"] = NumberOrNull(PaToBar(r.imep_pumping_pa));
  j["pmax_bar"] = NumberOrNull(PaToBar(r.pmax_pa));
  j["pmax_deg"] = NumberOrNull(r.pmax_deg);
  j["pmax_pre_bar"] = NumberOrNull(PaToBar(r.pmax_pre_pa));
  j["pmax_pre_deg"] = NumberOrNull(r.pmax_pre_deg);
  j["max_dp_dtheta_bar_deg"] = NumberOrNull(PaToBar(r.dpdtheta_max_pa_deg));
  j["max_dp_dtheta_deg"] = NumberOrNull(r.dpdtheta_max_deg);
  j["combustion"] = r.combustion;
  j["heat_release_J"] = NumberOrNull(r.q_cum_max_j);
  j["heat_release_at_evo_from_ivc_J"] = NumberOrNull(r.q_cum_end_j);
  j["gross_heat_release_J"] = NumberOrNull(r.q_gross_max_j);
  j["wall_heat_J"] = NumberOrNull(r.q_wall_j);
  j["gross_release_fraction"] = NumberOrNull(r.gross_release_fraction);
  j["hrr_max_J_deg"] = NumberOrNull(r.hrr_max_j_deg);
  j["hrr_max_deg"] = NumberOrNull(r.hrr_max_deg);
  j["soc_deg"] = NumberOrNull(r.soc_deg);
  j["ignition_delay_deg"] = NumberOrNull(r.ignition_delay_deg);
  j["noise_bar"] = PaToBar(r.noise_pa);
  j["heat_release_noise_J"] = NumberOrNull(r.q_noise_j);
  j["ca5_deg"] = NumberOrNull(r.ca5_deg);
  j["ca10_deg"] = NumberOrNull(r.ca10_deg);
  j["ca50_deg"] = NumberOrNull(r.ca50_deg);
  j["ca90_deg"] = NumberOrNull(r.ca90_deg);
  j["burn_duration_0_10_deg"] = NumberOrNull(r.burn_0_10_deg);
  j["burn_duration_10_50_deg"] = NumberOrNull(r.burn_10_50_deg);
  j["burn_duration_10_90_deg"] = NumberOrNull(r.burn_10_90_deg);
  j["burn_duration_5_90_deg"] = NumberOrNull(r.burn_5_90_deg);
  j["polytropic_compression"] = NumberOrNull(r.n_compression);
  j["polytropic_compression_r2"] = NumberOrNull(r.r2_compression);
  j["polytropic_expansion"] = NumberOrNull(r.n_expansion);
  j["polytropic_expansion_r2"] = NumberOrNull(r.r2_expansion);
  j["compression_work_J"] = NumberOrNull(r.compression_work_j);
  j["trapped_mass_mg"] = NumberOrNull(r.trapped_mass_kg / units::kKgPerMg);
  j["compression_peak_deg"] = NumberOrNull(r.compression_peak_deg);
  j["loss_angle_deg"] = NumberOrNull(r.loss_angle_deg);
  j["tdc_check"] = r.tdc_check;
  j["peg_intake_offset_bar"] = NumberOrNull(PaToBar(r.peg_intake_offset_pa));
  j["peg_polytropic_offset_bar"] = NumberOrNull(PaToBar(r.peg_poly_offset_pa));
  j["peg_polytropic_exponent"] = NumberOrNull(r.peg_poly_exponent);
  j["peg_difference_bar"] = NumberOrNull(PaToBar(r.peg_poly_offset_pa - r.peg_intake_offset_pa));
  return j;
}

Json FitJson(const analysis::CompressionFit& f, const analysis::EngineData& e) {
  auto shift = [](const analysis::CompressionFit::Shift& x) {
    return Json{{"tdc_offset_deg", NumberOrNull(x.tdc_deg)},
                {"compression_ratio", NumberOrNull(x.cr)},
                {"peg_offset_bar", NumberOrNull(PaToBar(x.peg_pa))}};
  };
  Json j;
  j["ok"] = f.ok;
  j["note"] = f.note;
  j["method"] =
      "p + dp = p_c(theta - delta) by least squares over the window: p_c the single-zone "
      "compression of air (the model's gas law) with Hohenberg's wall heat, V = V_s/(CR - 1) + A_p "
      "x(phi); p_c at the window start, the peg dp, the TDC offset delta and CR fitted; "
      "docs/analysis.md";
  j["window_deg"] = Window(f.window);
  j["samples"] = f.samples;
  j["iterations"] = f.iterations;
  j["rms_bar"] = NumberOrNull(PaToBar(f.rms_pa));
  j["tdc_offset_deg"] = NumberOrNull(f.tdc_offset_deg);
  j["tdc_offset_se_deg"] = NumberOrNull(f.tdc_offset_se_deg);
  j["compression_ratio"] = NumberOrNull(f.compression_ratio);
  j["compression_ratio_se"] = NumberOrNull(f.compression_ratio_se);
  j["compression_ratio_geometric"] = e.geometry.compression_ratio;
  j["peg_offset_bar"] = NumberOrNull(PaToBar(f.peg_offset_pa));
  j["peg_offset_se_bar"] = NumberOrNull(PaToBar(f.peg_offset_se_pa));
  j["correlation_tdc_cr"] = NumberOrNull(f.corr_tdc_cr);
  j["assumed"] = {{"heat_loss_factor", f.heat_loss_factor},
                  {"wall_temperature_K", f.wall_temperature_k},
                  {"t_ivc_K", f.t_ivc_k}};
  j["sensitivity"] = {{"heat_loss_plus_50pct", shift(f.heat_loss_plus_50pct)},
                      {"wall_temperature_plus_100K", shift(f.wall_plus_100k)},
                      {"t_ivc_plus_50K", shift(f.t_ivc_plus_50k)}};
  j["loss_angle_deg"] = NumberOrNull(f.loss_angle_deg);
  j["tdc_offset_from_compression_peak_deg"] = NumberOrNull(f.tdc_offset_from_peak_deg);
  j["heat_loss_free"] = {{"ok", f.free_ok},
                         {"heat_loss_factor", NumberOrNull(f.free_heat_loss_factor)},
                         {"heat_loss_factor_se", NumberOrNull(f.free_heat_loss_factor_se)},
                         {"tdc_offset_deg", NumberOrNull(f.free_tdc_offset_deg)},
                         {"compression_ratio", NumberOrNull(f.free_compression_ratio)},
                         {"compression_ratio_se", NumberOrNull(f.free_compression_ratio_se)},
                         {"correlation_cr_heat_loss", NumberOrNull(f.free_corr_cr_heat)},
                         {"rms_bar", NumberOrNull(PaToBar(f.free_rms_pa))}};
  j["polytropic_variant"] = {{"exponent", NumberOrNull(f.poly_exponent)},
                             {"tdc_offset_deg", NumberOrNull(f.poly_tdc_offset_deg)},
                             {"compression_ratio", NumberOrNull(f.poly_compression_ratio)},
                             {"peg_offset_bar", NumberOrNull(PaToBar(f.poly_peg_offset_pa))},
                             {"rms_bar", NumberOrNull(PaToBar(f.poly_rms_pa))}};
  return j;
}

Json SignalQualityJson(const analysis::SignalQuality& q) {
  return {{"verdict", q.verdict},
          {"noise_bar", PaToBar(q.noise_pa)},
          {"noise_fraction_of_peak", NumberOrNull(q.noise_fraction)},
          {"mean_cycle_noise_bar", PaToBar(q.mean_noise_pa)},
          {"longest_run_at_maximum_samples", q.clipped_run},
          {"longest_run_at_maximum_deg", q.clipped_run_deg},
          {"reasons", q.reasons}};
}

Json WarningsJson(const std::vector<analysis::Warning>& w) {
  Json a = Json::array();
  for (const auto& x : w)
    a.push_back({{"check", x.check},
                 {"message", x.message},
                 {"value", NumberOrNull(x.value)},
                 {"limit", NumberOrNull(x.limit)}});
  return a;
}

io::CsvTable TraceTable(const analysis::CycleTrace& t) {
  io::CsvTable c({"theta_deg", "v_cm3", "p_main_bar", "p_pre_bar", "dp_dtheta_bar_deg", "T_mean_K",
                  "gamma", "hrr_J_deg", "q_cum_J", "mfb", "wall_heat_J_deg", "hrr_gross_J_deg",
                  "q_gross_cum_J"});
  const double nan = std::nan("");
  for (std::size_t j = 0; j < t.theta_deg.size(); ++j)
    c.AddRow({t.theta_deg[j], t.volume_m3[j] / units::kM3PerCm3, PaToBar(t.p_pa[j]),
              t.p_pre_pa.empty() ? nan : PaToBar(t.p_pre_pa[j]), PaToBar(t.dpdtheta_pa_deg[j]),
              t.temperature_k[j], t.gamma[j], t.hrr_j_deg[j], t.q_cum_j[j], t.mfb[j],
              t.wall_heat_j_deg[j], t.hrr_gross_j_deg[j], t.q_gross_cum_j[j]});
  return c;
}

io::CsvTable CyclesTable(const std::vector<analysis::CycleResult>& c,
                         const std::vector<analysis::CompressionFit>& fits,
                         const analysis::CycleStatistics& st) {
  io::CsvTable t({"cycle",
                  "imep_net_bar",
                  "imep_net_next_bar",
                  "imep_gross_bar",
                  "imep_pumping_bar",
                  "pmax_bar",
                  "pmax_deg",
                  "max_dp_dtheta_bar_deg",
                  "heat_release_J",
                  "soc_deg",
                  "ca10_deg",
                  "ca50_deg",
                  "ca90_deg",
                  "polytropic_compression",
                  "polytropic_expansion",
                  "loss_angle_deg",
                  "class_0normal_1partial_2misfire",
                  "tdc_offset_deg",
                  "compression_ratio_eff",
                  "fit_peg_offset_bar"});
  const double nan = std::nan("");
  for (std::size_t i = 0; i < c.size(); ++i) {
    const auto& r = c[i];
    const bool ok = i < fits.size() && fits[i].ok;
    t.AddRow({static_cast<double>(i + 1),
              PaToBar(r.imep_net_pa),
              i + 1 < c.size() ? PaToBar(c[i + 1].imep_net_pa) : nan,
              PaToBar(r.imep_gross_pa),
              PaToBar(r.imep_pumping_pa),
              PaToBar(r.pmax_pa),
              r.pmax_deg,
              PaToBar(r.dpdtheta_max_pa_deg),
              r.q_cum_max_j,
              r.soc_deg,
              r.ca10_deg,
              r.ca50_deg,
              r.ca90_deg,
              r.n_compression,
              r.n_expansion,
              r.loss_angle_deg,
              static_cast<double>(st.cycle_class[i]),
              ok ? fits[i].tdc_offset_deg : nan,
              ok ? fits[i].compression_ratio : nan,
              ok ? PaToBar(fits[i].peg_offset_pa) : nan});
  }
  return t;
}

// Mean and σ (N − 1) over the cycles whose fit is ok.
void FitSpread(const std::vector<analysis::CompressionFit>& fits,
               double analysis::CompressionFit::*field, double* mean, double* sd, int* n) {
  double sum = 0, sq = 0;
  *n = 0;
  for (const auto& f : fits)
    if (f.ok) {
      sum += f.*field;
      ++*n;
    }
  *mean = *n ? sum / *n : std::nan("");
  for (const auto& f : fits)
    if (f.ok) sq += (f.*field - *mean) * (f.*field - *mean);
  *sd = *n > 1 ? std::sqrt(sq / (*n - 1)) : std::nan("");
}

const char* kPressurePlot = R"(# gnuplot script written by idisim analyze; data: %CSV%
set datafile separator ','
f = %CSVQ%
set terminal pngcairo size 1000,700 noenhanced
set output %PNG%
set title %TITLE%
set grid
set key top right
set xlabel 'crank angle [deg], 0 = firing TDC'
set ylabel 'pressure [bar]'
set xrange [-180:180]
plot f using "theta_deg":"p_main_bar" with lines lw 2 title 'main chamber'%PRE%
)";

const char* kLogPlot = R"(# gnuplot script written by idisim analyze; data: %CSV%
set datafile separator ','
f = %CSVQ%
set terminal pngcairo size 900,700 noenhanced
set output %PNG%
set title %TITLE%
set grid
set logscale xy
set key bottom left
set xlabel 'volume [cm3] (log)'
set ylabel 'pressure [bar] (log)'
plot f using "v_cm3":"p_main_bar" with lines lw 2 title 'cycle'
)";

const char* kHeatPlot = R"(# gnuplot script written by idisim analyze; data: %CSV%
set datafile separator ','
f = %CSVQ%
set terminal pngcairo size 1000,700 noenhanced
set output %PNG%
set title %TITLE%
set grid
set key right center
set xlabel 'crank angle [deg], 0 = firing TDC'
set ylabel 'heat-release rate [J/deg]'
set y2label 'mass fraction burned [-]'
set y2range [-0.1:1.1]
set y2tics
set xrange [%XLO%:%XHI%]
%MARKERS%plot f using "theta_deg":"hrr_J_deg" with lines lw 2 title 'net (apparent) dQ/dtheta', \
     f using "theta_deg":"hrr_gross_J_deg" with lines lw 1.5 dt 3 lc rgb '#d95f02' title 'gross dQ/dtheta (net + wall heat)'%MFB%
)";

const char* kHistPlot = R"(# gnuplot script written by idisim analyze; data: %CSV%
set datafile separator ','
f = %CSVQ%
set terminal pngcairo size 900,600 noenhanced
set output %PNG%
set title %TITLE%
set grid
set style fill solid 0.5
set xlabel 'net IMEP [bar]'
set ylabel 'cycles'
set xrange %RANGE%
w = %BIN%
set boxwidth w
bin(x) = w * floor(x / w) + w / 2
plot f using (bin(column("imep_net_bar"))):(1.0) smooth freq with boxes title 'cycles'
)";

const char* kReturnPlot = R"(# gnuplot script written by idisim analyze; data: %CSV%
set datafile separator ','
f = %CSVQ%
set terminal pngcairo size 700,700 noenhanced
set output %PNG%
set title %TITLE%
set grid
set size square
set xlabel 'net IMEP of cycle i [bar]'
set ylabel 'net IMEP of cycle i+1 [bar]'
set xrange %RANGE%
set yrange %YRANGE%
plot f using "imep_net_bar":"imep_net_next_bar" with points pt 7 ps 1 title 'cycles', x with lines dt 2 title ''
)";

// The options' ranges (before any file is read).
void CheckOptions(const AnalyzeArgs* o) {
  auto check_window = [](const std::vector<double>& w, const char* opt) {
    if (w.empty()) return;
    if (!(std::isfinite(w[0]) && std::isfinite(w[1]) && w[0] < w[1] && w[0] >= -360 && w[1] <= 360))
      throw ConfigError(std::string(opt) + " " + io::FormatG(w[0], 6) + " " + io::FormatG(w[1], 6) +
                        ": violated constraint -360 <= LO < HI <= 360 (degrees, 0 = firing TDC)");
  };
  check_window(o->comp, "--compression-window-deg");
  check_window(o->expn, "--expansion-window-deg");
  check_window(o->fit_window, "--compression-fit-window-deg");
  check_window(o->soc_range, "--soc-range-deg");
  if (!o->exponent_range.empty() &&
      !(o->exponent_range[0] >= 1.0 && o->exponent_range[0] < o->exponent_range[1] &&
        o->exponent_range[1] <= 2.0))
    throw ConfigError("--compression-exponent-range " + io::FormatG(o->exponent_range[0], 6) + " " +
                      io::FormatG(o->exponent_range[1], 6) +
                      ": violated constraint 1 <= LO < HI <= 2");
  auto check_value = [](double v, double lo, double hi, const char* opt, const char* unit) {
    if (std::isnan(v)) return;  // not given
    if (!(v >= lo && v <= hi))
      throw ConfigError(std::string(opt) + " " + io::FormatG(v, 6) + ": violated constraint " +
                        io::FormatG(lo, 6) + " <= value <= " + io::FormatG(hi, 6) + " " + unit);
  };
  check_value(o->wall_temperature_k, 250, 1000, "--wall-temperature-k", "K");
  check_value(o->peg_tolerance_bar, 0, 10, "--peg-tolerance-bar", "bar");
  check_value(o->max_ignition_delay_deg, 0, 180, "--max-ignition-delay-deg", "deg");
  check_value(o->tdc_tolerance_deg, 0, 10, "--tdc-tolerance-deg", "deg");
  check_value(o->cr_tolerance, 0, 50, "--cr-tolerance", "(compression ratio)");
  if (!std::isnan(o->t_ivc_k) && !(o->t_ivc_k >= 150 && o->t_ivc_k <= 1500))
    throw ConfigError("--t-ivc-k " + io::FormatG(o->t_ivc_k, 6) +
                      ": violated constraint 150 <= T <= 1500 K");
}

// The warning thresholds the options set (the same for every point).
void ApplyThresholdOptions(const AnalyzeArgs* o, analysis::Settings* s) {
  if (!std::isnan(o->peg_tolerance_bar)) s->peg_tolerance_pa = units::BarToPa(o->peg_tolerance_bar);
  if (!o->exponent_range.empty()) {
    s->n_compression_min = o->exponent_range[0];
    s->n_compression_max = o->exponent_range[1];
  }
  if (!std::isnan(o->max_ignition_delay_deg)) s->max_ignition_delay_deg = o->max_ignition_delay_deg;
  if (!o->soc_range.empty()) s->soc_range = {o->soc_range[0], o->soc_range[1]};
  if (!std::isnan(o->tdc_tolerance_deg)) s->tdc_tolerance_deg = o->tdc_tolerance_deg;
  if (!std::isnan(o->cr_tolerance)) s->cr_tolerance = o->cr_tolerance;
}

// The analysis settings of a point: its defaults and the options.
analysis::Settings PointSettings(const AnalyzeArgs* o, const analysis::EngineData& eng,
                                 const analysis::OperatingData& op) {
  analysis::Settings s = analysis::DefaultSettings(eng, op);
  if (!o->comp.empty()) s.compression = {o->comp[0], o->comp[1]};
  if (!o->expn.empty()) s.expansion = {o->expn[0], o->expn[1]};
  if (!std::isnan(o->t_ivc_k)) s.t_ivc_k = s.compression_fit_t_ivc_k = o->t_ivc_k;
  if (!o->fit_window.empty()) {
    s.compression_fit = {o->fit_window[0], o->fit_window[1]};
    s.compression_fit_cut_at_soc = false;
  }
  if (!std::isnan(o->wall_temperature_k)) s.wall_temperature_k = o->wall_temperature_k;
  s.wall_heat = o->wall_heat == "hohenberg" ? analysis::WallHeat::kHohenberg
                : o->wall_heat == "none"    ? analysis::WallHeat::kNone
                                            : analysis::WallHeat::kWoschni;
  ApplyThresholdOptions(o, &s);
  s.use_prechamber = !o->main_only;
  return s;
}

// summary.json /warning_thresholds: the thresholds (the same for every point: options or
// defaults).
Json ThresholdsJson(const AnalyzeArgs* o, const analysis::EngineData& eng) {
  analysis::Settings d = analysis::DefaultSettings(eng, analysis::OperatingData{});
  ApplyThresholdOptions(o, &d);
  return Json{
      {"peg_tolerance_bar", PaToBar(d.peg_tolerance_pa)},
      {"compression_exponent_range", Json::array({d.n_compression_min, d.n_compression_max})},
      {"max_ignition_delay_deg", d.max_ignition_delay_deg},
      {"soc_range_deg", Window(d.soc_range)},
      {"tdc_tolerance_deg", d.tdc_tolerance_deg},
      {"cr_tolerance", d.cr_tolerance},
      {"noise_marginal_fraction_of_peak", d.noise_marginal_fraction},
      {"noise_unusable_fraction_of_peak", d.noise_unusable_fraction},
      {"clipped_run_min_samples", d.clipped_run_samples},
      {"clipped_run_min_deg", d.clipped_run_deg},
      {"combustion_min_fraction_of_compression_work", d.combustion_min_fraction},
      {"combustion_min_noise_sigmas", d.combustion_min_noise_sigmas}};
}

// What the analysis of every point shares: options, inputs, the staged output and running totals.
struct AnalyzeRun {
  const AnalyzeArgs* o = nullptr;
  const engine::MeasurementSet* set = nullptr;
  const analysis::EngineData* eng = nullptr;
  std::string dir;
  io::OutputStage* stage = nullptr;
  CommandResult* result = nullptr;
  std::map<std::string, int> used;  ///< file names given to points
  std::string plot_warning;
  std::vector<std::string> all_warnings;
  double analysis_s = 0;  ///< AnalyseCycle and Statistics only (the benchmark's figure)
};

// A point's cycle_statistics (several cycles).
Json CycleStatisticsJson(const analysis::CycleStatistics& st,
                         const std::vector<analysis::CompressionFit>& per_fit,
                         const analysis::Settings& s, const std::string& base) {
  using namespace units;
  Json cj;
  cj["cycles"] = st.cycles;
  cj["imep_net_mean_bar"] = NumberOrNull(PaToBar(st.imep_net_mean_pa));
  cj["imep_net_std_bar"] = NumberOrNull(PaToBar(st.imep_net_std_pa));
  cj["imep_net_cov_pct"] = NumberOrNull(100 * st.imep_net_cov);
  cj["imep_net_lnv_pct"] = NumberOrNull(100 * st.imep_net_lnv);
  cj["imep_gross_mean_bar"] = NumberOrNull(PaToBar(st.imep_gross_mean_pa));
  cj["imep_gross_cov_pct"] = NumberOrNull(100 * st.imep_gross_cov);
  cj["pmax_mean_bar"] = NumberOrNull(PaToBar(st.pmax_mean_pa));
  cj["pmax_std_bar"] = NumberOrNull(PaToBar(st.pmax_std_pa));
  cj["pmax_deg_mean"] = NumberOrNull(st.pmax_deg_mean);
  cj["pmax_deg_std"] = NumberOrNull(st.pmax_deg_std);
  cj["ca50_mean_deg"] = NumberOrNull(st.ca50_mean_deg);
  cj["ca50_std_deg"] = NumberOrNull(st.ca50_std_deg);
  cj["heat_release_median_J"] = NumberOrNull(st.q_median_j);
  cj["fired"] = st.fired;
  cj["misfires"] = st.fired ? Json(st.misfires) : Json(nullptr);
  cj["partial_burns"] = st.fired ? Json(st.partial_burns) : Json(nullptr);
  cj["misfire_below_fraction_of_median_heat_release"] = s.misfire_fraction;
  cj["partial_burn_below_fraction_of_median_heat_release"] = s.partial_burn_fraction;
  {
    double m = 0, sd = 0;
    int nf = 0;
    FitSpread(per_fit, &analysis::CompressionFit::tdc_offset_deg, &m, &sd, &nf);
    cj["compression_fits_ok"] = nf;
    cj["tdc_offset_mean_deg"] = NumberOrNull(m);
    cj["tdc_offset_std_deg"] = NumberOrNull(sd);
    FitSpread(per_fit, &analysis::CompressionFit::compression_ratio, &m, &sd, &nf);
    cj["compression_ratio_mean"] = NumberOrNull(m);
    cj["compression_ratio_std"] = NumberOrNull(sd);
    FitSpread(per_fit, &analysis::CompressionFit::peg_offset_pa, &m, &sd, &nf);
    cj["fit_peg_offset_mean_bar"] = NumberOrNull(PaToBar(m));
    cj["fit_peg_offset_std_bar"] = NumberOrNull(PaToBar(sd));
  }
  cj["csv"] = base + "_cycles.csv";
  return cj;
}

// A point's plots (each with its gnuplot script) under plots/; the earlier run's others removed
// at the commit. Returns the list of pictures drawn.
Json PointPlots(AnalyzeRun* run, const engine::MeasuredPoint& mp, const std::string& base,
                const analysis::Settings& s, const analysis::CycleResult& mean,
                const std::vector<analysis::CycleResult>& per) {
  using namespace units;
  const AnalyzeArgs* o = run->o;
  const std::string& dir = run->dir;
  const engine::MeasurementSet& set = *run->set;
  const std::size_t ncyc = mp.cycle_p_main_pa.size();
  const std::vector<std::string> names = {"_p_theta", "_logp_logv", "_heat_release",
                                          "_imep_histogram", "_return_map"};
  std::vector<std::string> stale;
  for (const auto& n : names) {
    stale.push_back("plots/" + base + n + ".gp");
    stale.push_back("plots/" + base + n + ".png");
  }
  Json plots = Json::array();
  if (!o->no_plot) {
    io::EnsureDirectory(dir + "plots");
    const std::string csv = "../" + base + ".csv", ccsv = "../" + base + "_cycles.csv";
    const std::string title = set.name + ": " + mp.name;
    auto plot = [&](const std::string& suffix, const char* tmpl, const std::string& data,
                    std::vector<std::pair<std::string, std::string>> extra) {
      const std::string png = base + suffix + ".png";
      extra.push_back({"%PNG%", io::GnuplotQuoted(png)});
      extra.push_back({"%CSV%", data});
      extra.push_back({"%CSVQ%", io::GnuplotQuoted(data)});
      extra.push_back({"%TITLE%", io::GnuplotQuoted(title)});
      const std::string w =
          io::WritePlot(dir + "plots", base + suffix + ".gp", io::FillTemplate(tmpl, extra), png);
      if (w.empty())
        plots.push_back("plots/" + png);
      else if (run->plot_warning.empty())
        run->plot_warning = w;
    };
    plot("_p_theta", kPressurePlot, csv,
         {{"%PRE%", mp.p_pre_pa.empty() ? std::string()
                                        : ", f using \"theta_deg\":\"p_pre_bar\" with lines lw 2 "
                                          "dt 2 title 'prechamber'"}});
    plot("_logp_logv", kLogPlot, csv, {});
    // SOC and the burn angles as labelled vertical lines (where they are).
    std::string markers;
    for (const auto& [label, deg] : {std::pair{"SOC", mean.soc_deg},
                                     {"CA10", mean.ca10_deg},
                                     {"CA50", mean.ca50_deg},
                                     {"CA90", mean.ca90_deg}}) {
      if (!mean.combustion || !std::isfinite(deg)) continue;
      const std::string x = io::FormatG(deg, 6);
      markers += "set arrow from " + x + ", graph 0 to " + x +
                 ", graph 1 nohead dt 4 lc rgb '#888888'\nset label '" + label + " " +
                 io::FormatG(deg, 3) + "' at " + x + ", graph 0.97 rotate by 90 right font ',9'\n";
    }
    plot("_heat_release", kHeatPlot, csv,
         {{"%XLO%", io::FormatG(std::max(s.heat_release.lo, -60.0), 6)},
          {"%XHI%", io::FormatG(s.heat_release.hi, 6)},
          // No MFB curve (an empty column) and no markers without combustion.
          {"%MFB%", mean.combustion ? ", \\\n     f using \"theta_deg\":\"mfb\" axes x1y2 with "
                                      "lines lw 2 dt 2 title 'MFB (net)'"
                                    : ""},
          {"%MARKERS%", markers}});
    if (ncyc > 1) {
      double lo = 1e300, hi = -1e300;
      for (const auto& r : per)
        if (std::isfinite(r.imep_net_pa)) {
          lo = std::min(lo, PaToBar(r.imep_net_pa));
          hi = std::max(hi, PaToBar(r.imep_net_pa));
        }
      const double bin = hi > lo ? (hi - lo) / 12.0 : 0.01;
      // An explicit range: equal IMEPs (a motored or noise-free set) have none of their own.
      const double pad = std::max(0.05 * (hi - lo), 0.05);
      const std::string range =
          hi >= lo ? "[" + io::FormatG(lo - pad, 6) + ":" + io::FormatG(hi + pad, 6) + "]"
                   : "[*:*]";
      plot("_imep_histogram", kHistPlot, ccsv,
           {{"%BIN%", io::FormatG(bin, 6)}, {"%RANGE%", range}});
      plot("_return_map", kReturnPlot, ccsv, {{"%RANGE%", range}, {"%YRANGE%", range}});
    }
  }
  {
    std::vector<std::string> produced;
    for (const auto& p : plots) {
      const std::string png = p.get<std::string>();
      produced.push_back(png);
      produced.push_back(png.substr(0, png.size() - 4) + ".gp");
    }
    std::vector<std::string> remove;
    for (const auto& n : stale)
      if (std::find(produced.begin(), produced.end(), n) == produced.end()) remove.push_back(n);
    run->stage->RemoveAtCommit(remove);
  }
  return plots;
}

// The point's lines on stderr.
void PrintPoint(const engine::MeasuredPoint& mp, std::size_t ncyc,
                const analysis::CycleStatistics& st, const analysis::CycleResult& mean,
                const analysis::CompressionFit& fit, const analysis::EngineData& eng,
                const std::vector<analysis::Warning>& warns) {
  using namespace units;
  if (ncyc > 1) {
    std::fprintf(stderr,
                 "idisim analyze:   %zu cycles: IMEP net %.3f bar, COV %.2f %%, LNV %.1f %%, "
                 "misfires %d, partial burns %d\n",
                 ncyc, PaToBar(st.imep_net_mean_pa), 100 * st.imep_net_cov, 100 * st.imep_net_lnv,
                 st.misfires, st.partial_burns);
  }
  std::fprintf(stderr,
               "idisim analyze:   mean cycle: IMEP net %.3f bar, p_max %.1f bar @ %.1f deg, "
               "CA10/50/90 %.1f/%.1f/%.1f deg, n_c %.3f, n_e %.3f, Q %.0f J\n",
               PaToBar(mean.imep_net_pa), PaToBar(mean.pmax_pa), mean.pmax_deg, mean.ca10_deg,
               mean.ca50_deg, mean.ca90_deg, mean.n_compression, mean.n_expansion,
               mean.q_cum_max_j);
  if (fit.ok)
    std::fprintf(stderr,
                 "idisim analyze:   compression fit [%.0f, %.0f] deg: thermodynamic TDC at "
                 "%+.2f deg (s.e. %.2f) of the trace's angle, CR %.2f (s.e. %.2f, geometric "
                 "%.2f), peg %+.3f bar, RMS %.4f bar; heat loss free: factor %.2f, CR %.2f, "
                 "TDC %+.2f deg\n",
                 fit.window.lo, fit.window.hi, fit.tdc_offset_deg, fit.tdc_offset_se_deg,
                 fit.compression_ratio, fit.compression_ratio_se, eng.geometry.compression_ratio,
                 PaToBar(fit.peg_offset_pa), PaToBar(fit.rms_pa), fit.free_heat_loss_factor,
                 fit.free_compression_ratio, fit.free_tdc_offset_deg);
  else
    std::fprintf(stderr, "idisim analyze:   %s\n", fit.note.c_str());
  for (const auto& w : warns)
    std::fprintf(stderr, "idisim analyze: warning: %s: %s\n", mp.name.c_str(), w.message.c_str());
}

// Analyses point `ip` of the set: its CSVs and plots into the staged output, its summary entry.
Json AnalysePoint(AnalyzeRun* run, std::size_t ip) {
  using namespace units;
  const AnalyzeArgs* o = run->o;
  const engine::MeasurementSet& set = *run->set;
  const analysis::EngineData& eng = *run->eng;
  const std::string& dir = run->dir;
  const engine::MeasuredPoint& mp = set.points[ip];
  analysis::OperatingData op = io::AnalysisOperating(mp);
  op.speed_rad_s = mp.speed_rad_s;
  const analysis::Settings s = PointSettings(o, eng, op);
  const bool two =
      s.use_prechamber && !mp.p_pre_pa.empty() && eng.geometry.prechamber_volume_m3 > 0;
  const std::string base = io::UniqueName(io::SafeFileName(mp.name), &run->used);
  const std::size_t ncyc = mp.cycle_p_main_pa.size();
  std::fprintf(stderr, "idisim analyze: point %zu/%zu %s: %zu cycle%s × %zu samples\n", ip + 1,
               set.points.size(), mp.name.c_str(), ncyc, ncyc == 1 ? "" : "s", mp.theta_rad.size());

  const auto ta = std::chrono::steady_clock::now();
  analysis::CycleTrace tr;
  const analysis::CycleResult mean =
      analysis::AnalyseCycle(mp.theta_rad, mp.p_main_pa, mp.p_pre_pa, eng, op, s, &tr);
  const analysis::CompressionFit fit =
      analysis::AnalyseCompression(mp.theta_rad, mp.p_main_pa, eng, op, s, mean);
  std::vector<analysis::Warning> warns = analysis::Checks(mean, fit, eng, op, s);
  const double step_deg = mp.theta_rad.size() > 1
                              ? units::RadToDeg(mp.theta_rad.back() - mp.theta_rad.front()) /
                                    static_cast<double>(mp.theta_rad.size() - 1)
                              : 0.0;
  const analysis::SignalQuality quality =
      analysis::AssessSignal(mp.cycle_p_main_pa, mp.p_main_pa, s, step_deg, mp.raw_noise_pa);
  if (quality.verdict != "good") {
    std::string why;
    for (const auto& x : quality.reasons) why += (why.empty() ? "" : "; ") + x;
    // Value and limit of the noise where it decides, else of the clipped run [deg].
    const bool noisy = quality.noise_fraction > s.noise_marginal_fraction;
    warns.push_back({"signal_quality", "the signal is " + quality.verdict + ": " + why,
                     noisy ? quality.noise_fraction : quality.clipped_run_deg,
                     !noisy                          ? s.clipped_run_deg
                     : quality.verdict == "unusable" ? s.noise_unusable_fraction
                                                     : s.noise_marginal_fraction});
  }
  run->analysis_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - ta).count();
  Json pj;
  pj["name"] = mp.name;
  pj["cycles"] = static_cast<int>(ncyc);
  pj["samples_per_cycle"] = mp.theta_rad.size();
  pj["chambers"] =
      two ? "main and prechamber (two-chamber form)"
          : (mp.p_pre_pa.empty() ? "main chamber" : "main chamber only (prechamber trace ignored)");
  pj["fuel_mg"] = mp.fuel_kg / units::kKgPerMg;
  pj["fuel_energy_J"] = mp.fuel_kg > 0 ? Json(mp.fuel_kg * eng.lhv_j_kg) : Json(nullptr);
  pj["apparent_heat_release_over_fuel_energy"] =
      mp.fuel_kg > 0 ? NumberOrNull(mean.q_cum_max_j / (mp.fuel_kg * eng.lhv_j_kg)) : Json(nullptr);
  Json sj;
  sj["compression_deg"] = Window(s.compression);
  sj["expansion_deg"] = Window(s.expansion);
  sj["heat_release_deg"] = Window(s.heat_release);
  sj["peg_intake_deg"] = Window(s.peg_intake);
  sj["peg_polytropic_deg"] = Json::array({Window(s.peg_poly_a), Window(s.peg_poly_b)});
  sj["t_ivc_K"] = s.t_ivc_k;
  sj["compression_fit_deg"] = Window(fit.window);
  sj["compression_fit_t_ivc_K"] = s.compression_fit_t_ivc_k;
  sj["wall_temperature_K"] = s.wall_temperature_k;
  sj["wall_heat"] = o->wall_heat;
  pj["windows"] = sj;
  pj["mean_cycle"] = CycleJson(mean);
  pj["mean_cycle"]["compression_fit"] = FitJson(fit, eng);
  pj["signal_quality"] = SignalQualityJson(quality);
  pj["warnings"] = WarningsJson(warns);
  for (const auto& w : warns) run->all_warnings.push_back(mp.name + ": " + w.message);
  pj["csv"] = base + ".csv";
  const io::CsvTable trace_table = TraceTable(tr);
  io::WriteFileAtomic(dir + base + ".csv", trace_table.ToString());
  if (run->result) run->result->tables.emplace(base + ".csv", trace_table);

  std::vector<analysis::CycleResult> per;
  std::vector<analysis::CompressionFit> per_fit;
  analysis::CycleStatistics st;
  const auto tc = std::chrono::steady_clock::now();
  if (ncyc > 1) {
    per.reserve(ncyc);
    // Each cycle's compression fit over the mean cycle's window, started from its solution.
    analysis::Settings sc = s;
    sc.compression_fit = fit.window;
    sc.compression_fit_cut_at_soc = false;
    analysis::OperatingData op_cycle = op;  // one cycle carries the whole noise of a cycle
    op_cycle.noise_floor_pa = mp.raw_noise_pa;
    op_cycle.noise_floor_pre_pa = mp.raw_noise_pre_pa;
    for (std::size_t k = 0; k < ncyc; ++k) {
      per.push_back(analysis::AnalyseCycle(
          mp.theta_rad, mp.cycle_p_main_pa[k],
          mp.cycle_p_pre_pa.empty() ? std::vector<double>() : mp.cycle_p_pre_pa[k], eng, op_cycle,
          s));
      if (fit.ok)
        per_fit.push_back(analysis::AnalyseCompression(mp.theta_rad, mp.cycle_p_main_pa[k], eng, op,
                                                       sc, per.back(), &fit.parameters));
    }
    st = analysis::Statistics(per, s, mean.combustion);
  }
  run->analysis_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
  if (ncyc > 1) {
    pj["cycle_statistics"] = CycleStatisticsJson(st, per_fit, s, base);
    const io::CsvTable cycles_table = CyclesTable(per, per_fit, st);
    io::WriteFileAtomic(dir + base + "_cycles.csv", cycles_table.ToString());
    if (run->result) run->result->tables.emplace(base + "_cycles.csv", cycles_table);
  } else {
    pj["cycle_statistics"] = nullptr;
    run->stage->RemoveAtCommit({base + "_cycles.csv"});
  }
  const Json plots = PointPlots(run, mp, base, s, mean, per);
  pj["plots"] = plots;
  PrintPoint(mp, ncyc, st, mean, fit, eng, warns);
  return pj;
}

std::string AnalyzeHtml(const AnalyzeArgs* o, const engine::MeasurementSet& set,
                        const engine::ModelConfig& cfg, const Json& j, const Json& points,
                        const std::vector<io::InputFile>& inputs,
                        const std::vector<std::string>& all_warnings, const std::string& dir) {
  using io::CellText;
  io::HtmlReport h("idisim analyze: " + set.name);
  h.Status("analysed " + std::to_string(set.points.size()) + " point" +
               (set.points.size() == 1 ? "" : "s") + ", " + std::to_string(all_warnings.size()) +
               " warning" + (all_warnings.size() == 1 ? "" : "s"),
           true);
  h.Heading("Inputs");
  std::string overrides;
  for (const auto& item : o->sets) overrides += (overrides.empty() ? "" : "; ") + item;
  std::vector<io::HtmlReport::KeyValue> kv{{"measurement set", set.name},
                                           {"model", cfg.name},
                                           {"overrides", overrides.empty() ? "none" : overrides},
                                           {"method", j["method"].get<std::string>()}};
  for (const auto& b : io::BuildRows()) kv.push_back(b);
  h.KeyValues(kv);
  h.Inputs(inputs);
  h.Heading("Key figures (mean cycle of each point)");
  std::vector<std::vector<std::string>> rows;
  for (const auto& pj : points) {
    const Json& m = pj["mean_cycle"];
    const Json& cs = pj["cycle_statistics"];
    const Json& q = pj["signal_quality"];
    rows.push_back(
        {CellText(pj["name"]), CellText(pj["cycles"]), CellText(pj["fuel_mg"]),
         CellText(m["imep_net_bar"]), CellText(m["imep_gross_bar"]),
         CellText(m["imep_pumping_bar"]), cs.is_null() ? "n/a" : CellText(cs["imep_net_cov_pct"]),
         CellText(m["pmax_bar"]), CellText(m["pmax_deg"]), CellText(m["max_dp_dtheta_bar_deg"]),
         CellText(q["verdict"]) + " (" + CellText(q["noise_bar"]) + " bar)"});
  }
  h.Table({"point", "cycles", "fuel [mg]", "IMEP net [bar]", "IMEP gross [bar]",
           "IMEP pumping [bar]", "IMEP COV [%]", "p_max [bar]", "p_max angle [deg]",
           "max dp/dθ [bar/deg]", "signal (noise σ)"},
          rows, "Work and pressure");
  rows.clear();
  for (const auto& pj : points) {
    const Json& m = pj["mean_cycle"];
    rows.push_back({CellText(pj["name"]), m["combustion"].get<bool>() ? "yes" : "no",
                    CellText(m["soc_deg"]), CellText(m["ignition_delay_deg"]),
                    CellText(m["ca10_deg"]), CellText(m["ca50_deg"]), CellText(m["ca90_deg"]),
                    CellText(m["heat_release_J"]), CellText(m["gross_heat_release_J"]),
                    CellText(m["wall_heat_J"]), CellText(m["polytropic_compression"]),
                    CellText(m["polytropic_expansion"]), CellText(m["tdc_check"])});
  }
  h.Table({"point", "burns", "SOC [deg]", "ignition delay [deg]", "CA10 [deg]", "CA50 [deg]",
           "CA90 [deg]", "net heat release [J]", "gross heat release [J]", "wall heat IVC-EVO [J]",
           "n compression", "n expansion", "TDC check"},
          rows, "Combustion (net: apparent; gross: net plus the wall heat of --wall-heat)");
  h.Heading("Compression fit: thermodynamic TDC and effective compression ratio");
  rows.clear();
  for (const auto& pj : points) {
    const Json& f = pj["mean_cycle"]["compression_fit"];
    const Json& m = pj["mean_cycle"];
    rows.push_back({CellText(pj["name"]), f["ok"].get<bool>() ? "yes" : "no",
                    CellText(f["window_deg"]), CellText(f["tdc_offset_deg"]),
                    CellText(f["tdc_offset_se_deg"]),
                    CellText(f["tdc_offset_from_compression_peak_deg"]),
                    CellText(f["compression_ratio"]), CellText(f["compression_ratio_se"]),
                    CellText(f["compression_ratio_geometric"]), CellText(f["peg_offset_bar"]),
                    CellText(m["peg_intake_offset_bar"]), CellText(m["peg_polytropic_offset_bar"]),
                    CellText(f["heat_loss_free"]["heat_loss_factor"]),
                    CellText(f["heat_loss_free"]["compression_ratio"]), CellText(f["rms_bar"])});
  }
  h.Table({"point", "fit ok", "window [deg]", "TDC offset [deg]", "s.e. [deg]",
           "from peak + loss angle [deg]", "CR effective", "s.e.", "CR geometric", "fit peg [bar]",
           "intake peg [bar]", "two-window peg [bar]", "heat loss free: factor",
           "heat loss free: CR", "RMS [bar]"},
          rows,
          "TDC offset: the thermodynamic TDC on the trace's crank angle (processing."
          "tdc_offset_deg should be larger by this); pegs: what each method would still add");
  h.Heading("Warnings");
  h.Warnings(all_warnings);
  h.Heading("Plots");
  if (o->no_plot) {
    h.Note("no plots: the run was made with --no-plot");
  } else {
    for (const auto& pj : points) {
      if (pj["plots"].empty()) h.Note("no plots for " + pj["name"].get<std::string>());
      for (const auto& png : pj["plots"])
        h.Image(dir + png.get<std::string>(),
                png.get<std::string>() + ": " + pj["name"].get<std::string>());
    }
  }
  return h.ToString();
}

}  // namespace

int RunAnalyze(const AnalyzeArgs& args, CommandResult* result) {
  const AnalyzeArgs* o = &args;
  const auto t0 = std::chrono::steady_clock::now();
  CheckOptions(o);
  const io::LoadedModel model = io::LoadModel(o->model);
  const engine::MeasurementSet set = io::LoadMeasurementSet(o->set_path, o->sets);
  const auto& cfg = model.model.config;
  const analysis::EngineData eng = io::AnalysisEngine(model.model);
  std::vector<io::InputFile> inputs;  // provenance (SHA-256 of every file read)
  inputs.push_back({"measurement_set", o->set_path, io::Sha256File(o->set_path)});
  inputs.push_back({"model", o->model, io::Sha256File(o->model)});
  io::AppendTraceInputs(set, &inputs);

  const auto t_read = std::chrono::steady_clock::now();
  io::OutputStage stage(o->out);  // checked and locked now; outputs appear at Commit
  stage.ProtectInputs(io::PathsOf(inputs));
  for (const char* f : {"/summary.json", "/report.html"})
    io::RefuseOverwritingInput(o->out + f, o->set_path, "measurement set");
  if (!o->no_plot) {
    std::error_code ec;  // an existing non-directory "plots" in --out would block the move
    const auto st = std::filesystem::symlink_status(o->out + "/plots", ec);
    if (std::filesystem::exists(st) && !std::filesystem::is_directory(st))
      throw ConfigError(o->out + "/plots: exists and is not a directory");
  }
  const std::string dir = stage.dir();
  std::fprintf(stderr, "idisim analyze: %s: %zu point%s, model %s\n", o->set_path.c_str(),
               set.points.size(), set.points.size() == 1 ? "" : "s", o->model.c_str());

  AnalyzeRun run;
  run.o = o;
  run.set = &set;
  run.eng = &eng;
  run.dir = dir;
  run.stage = &stage;
  run.result = result;
  Json points = Json::array();
  for (std::size_t ip = 0; ip < set.points.size(); ++ip) points.push_back(AnalysePoint(&run, ip));
  if (!run.plot_warning.empty())
    std::fprintf(stderr, "idisim analyze: warning: plots skipped: %s\n", run.plot_warning.c_str());

  Json j;
  j["measurement_set"] = set.name;
  j["model"] = cfg.name;
  j["ivc_deg"] = eng.ivc_deg;
  j["evo_deg"] = eng.evo_deg;
  j["method"] =
      "single-zone apparent (net) heat release dQ = g/(g-1) p dV + V/(g-1) dp (+ V_pc/(g-1) "
      "dp_pc with a prechamber trace), g(T, Y) of the model's gas law, T = p V/(m R), m from "
      "p(IVC) V(IVC)/(R T_IVC); docs/analysis.md";
  j["warning_thresholds"] = ThresholdsJson(o, eng);
  j["warnings"] = run.all_warnings.size();
  j["points"] = points;
  Json in = Json::array();
  for (const auto& f : inputs)
    in.push_back({{"role", f.role}, {"path", f.path}, {"sha256", f.sha256}});
  j["inputs"] = in;
  j["overrides"] = o->sets;
  j["idisim_version"] = IDISIM_VERSION;
  j["git_revision"] = io::GitRevision();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  j["timing"] = {{"wall_s", wall},
                 {"read_s", std::chrono::duration<double>(t_read - t0).count()},
                 {"analysis_s", run.analysis_s}};
  io::WriteFileAtomic(dir + "summary.json", j.dump(2) + "\n");
  io::WriteFileAtomic(dir + "report.html",
                      AnalyzeHtml(o, set, cfg, j, points, inputs, run.all_warnings, dir));
  stage.Commit();
  if (result) {
    result->exit_code = 0;
    result->out = o->out;
    result->documents.emplace("summary.json", j);
  }
  std::fprintf(stderr,
               "idisim analyze: wrote %ssummary.json (%.2f s: reading %.2f s, analysis %.3f s)\n",
               stage.final_dir().c_str(), wall, std::chrono::duration<double>(t_read - t0).count(),
               run.analysis_s);
  return 0;
}

Runner RegisterAnalyze(CLI::App& app) {
  auto o = std::make_shared<AnalyzeArgs>();
  auto* cmd = app.add_subcommand(
      "analyze", "analyse measured pressure traces: IMEP, heat release, burn fractions, checks");
  cmd->add_option("set", o->set_path, "measurement set (JSON, docs/measurements.md)")->required();
  cmd->add_option("--model", o->model, "model file giving the geometry, valve events, gas law")
      ->required();
  cmd->add_option("--out", o->out, "output directory")->required();
  cmd->add_option("--set", o->sets, "override a value of the measurement set: /json/pointer=value");
  cmd->add_option("--compression-window-deg", o->comp, "polytropic compression window: LO HI")
      ->expected(2);
  cmd->add_option("--expansion-window-deg", o->expn, "polytropic expansion window: LO HI")
      ->expected(2);
  cmd->add_option("--t-ivc-k", o->t_ivc_k, "gas temperature at IVC [K] (default: intake)");
  cmd->add_flag("--main-chamber-only", o->main_only,
                "ignore a prechamber trace (single zone on the main-chamber pressure)");
  cmd->add_option("--compression-fit-window-deg", o->fit_window,
                  "compression fit (thermodynamic TDC, effective CR): LO HI")
      ->expected(2);
  cmd->add_option("--wall-temperature-k", o->wall_temperature_k,
                  "wall temperature of the compression fit's heat loss and of the gross heat "
                  "release [K] (default 450)");
  cmd->add_option("--wall-heat", o->wall_heat,
                  "wall-heat correlation of the gross heat release (default woschni)")
      ->check(CLI::IsMember({"woschni", "hohenberg", "none"}));
  cmd->add_option("--peg-tolerance-bar", o->peg_tolerance_bar,
                  "warn if the two pegs differ by more [bar] (default 0.2)");
  cmd->add_option("--compression-exponent-range", o->exponent_range,
                  "warn if the compression exponent is outside: LO HI (default 1.30 1.37)")
      ->expected(2);
  cmd->add_option("--max-ignition-delay-deg", o->max_ignition_delay_deg,
                  "warn if SOC is later than SOI + this [deg] (default 40)");
  cmd->add_option("--soc-range-deg", o->soc_range,
                  "warn if SOC is outside: LO HI [deg ATDC] (default -30 40)")
      ->expected(2);
  cmd->add_option("--tdc-tolerance-deg", o->tdc_tolerance_deg,
                  "warn if the thermodynamic TDC is further from the trace's [deg] (default 0.5)");
  cmd->add_option("--cr-tolerance", o->cr_tolerance,
                  "warn if the effective CR differs more from the geometric (default 1)");
  cmd->add_flag("--no-plot", o->no_plot, "do not run gnuplot");
  return [o]() -> int { return RunAnalyze(*o); };
}

}  // namespace idisim::cli
