// Pressure-trace analysis as combustion engineers do it: work, peaks, apparent heat release, burn
// fractions, polytropic exponents, TDC and pegging checks, cycle statistics (docs/analysis.md).
// SPDX-License-Identifier: MIT
//
// Input: one cycle of cylinder pressure sampled on crank angle (0 = firing TDC, radians,
// increasing, within [−2π, 2π)), optionally the prechamber pressure on the same angles, and the
// engine (slider-crank geometry, gas law, valve events). No file formats: io/ reads the traces,
// cli/analyze.cpp writes the results. Every figure that cannot be formed (no combustion, a window
// without samples, a non-positive pressure under a logarithm) is NaN; nothing here throws on
// measured content, so one bad cycle never hides the others.
#pragma once

#include <string>
#include <vector>

#include "geometry/slider_crank.h"
#include "thermo/gas.h"

namespace idisim::analysis {

/// A crank-angle window [lo, hi] in degrees (0 = firing TDC).
struct WindowDeg {
  double lo = 0, hi = 0;
};

/// The engine the traces come from.
struct EngineData {
  geometry::CylinderGeometry<double> geometry;  ///< prechamber_volume_m3 = 0 for a DI engine
  thermo::GasSettings gas;                      ///< γ(T, Y) from thermo::GasModel
  double lhv_j_kg = 42.5e6;                     ///< for the burned-fuel estimate of Y
  double ivc_deg = -144;                        ///< intake valve closing, firing-TDC frame
  double evo_deg = 137;                         ///< exhaust valve opening
};

/// The operating data of the point.
struct OperatingData {
  double p_intake_pa = 1.013e5;
  double t_intake_k = 298;
  double fuel_kg = 0;  ///< 0 = motored or unknown (the analysis does not need it)
  bool has_injection = false;
  double injection_deg = 0;  ///< start of injection, firing-TDC frame (−15 = 15° BTDC)
  double speed_rad_s = 0;    ///< engine speed (the compression fit's heat loss; 0 = unknown)
  /// Sample noise known from before a smoothing of the trace [Pa] (0: none): a smoothed trace
  /// hides its noise from NoiseEstimate, so the noise test takes the larger of the two.
  double noise_floor_pa = 0, noise_floor_pre_pa = 0;
};

/// The wall-heat correlation of the gross heat release (docs/analysis.md, "Gross heat release").
enum class WallHeat { kNone, kWoschni, kHohenberg };

/// Heat-transfer coefficients [W/(m² K)] of the gross heat release, SI arguments.
/// Woschni (1967): h = 3.26 B^−0.2 p^0.8 T^−0.55 w^0.8 (B m, p kPa, T K, w m/s).
double WoschniCoefficient(double bore_m, double p_pa, double t_k, double w_m_s);
/// Hohenberg (1979): h = 130 V^−0.06 p^0.8 T^−0.4 (c_m + 1.4)^0.8 (V m³, p bar, T K, c_m m/s).
double HohenbergCoefficient(double v_m3, double p_pa, double t_k, double mean_piston_speed_m_s);

/// Windows and thresholds (docs/analysis.md); DefaultSettings fills them from the engine.
struct Settings {
  WindowDeg compression;             ///< polytropic fit of compression (log p vs log V)
  WindowDeg expansion;               ///< polytropic fit of expansion
  WindowDeg heat_release;            ///< single-zone analysis: IVC → EVO
  WindowDeg peg_intake{-190, -170};  ///< intake-pressure peg check (BDC)
  WindowDeg peg_poly_a{-100, -65}, peg_poly_b{-60, -30};  ///< two-window polytropic peg check
  double t_ivc_k = 298;                  ///< gas temperature at IVC for the trapped mass
  double tdc_search_deg = 10;            ///< compression peak searched within ±this of TDC
  double combustion_min_fraction = 0.1;  ///< burn figures need ΔQ ≥ this × compression work
  /// … and ΔQ ≥ this × the heat release that the trace's sample noise makes (q_noise_j)
  double combustion_min_noise_sigmas = 10;
  double misfire_fraction = 0.1;       ///< cycle statistics: Q < this × median Q: misfire
  double partial_burn_fraction = 0.7;  ///< … < this × median Q: partial burn
  bool use_prechamber = true;          ///< use p_pre where given (two-chamber form)
  // Compression fit (thermodynamic TDC and effective compression ratio).
  WindowDeg compression_fit;  ///< samples fitted (default in DefaultSettings)
  bool compression_fit_cut_at_soc =
      true;  ///< end it soc_margin_deg before SOC where SOC is earlier
  double compression_fit_soc_margin_deg = 3;
  double wall_temperature_k = 450;  ///< of the wall heat (compression fit, gross heat release)
  WallHeat wall_heat = WallHeat::kWoschni;  ///< the gross heat release's correlation
  double heat_loss_factor = 1;              ///< on that wall heat (1: as published)
  double compression_fit_t_ivc_k = 338;  ///< its gas temperature at IVC (default T_intake + 40 K)
  // Warning thresholds (docs/analysis.md, "Warnings").
  double peg_tolerance_pa = 0.2e5;  ///< |two-window peg − intake peg| above this warns
  double n_compression_min = 1.30, n_compression_max = 1.37;  ///< compression exponent range
  double max_ignition_delay_deg = 40;                         ///< SOC later than SOI + this warns
  WindowDeg soc_range{-30, 40};                               ///< SOC outside this warns
  double tdc_tolerance_deg = 0.5;  ///< |thermodynamic TDC offset| above this (and 3 s.e.) warns
  double cr_tolerance = 1.0;       ///< |effective − geometric CR| above this (and 3 s.e.) warns
  // Signal quality (AssessSignal): the raw cycles' sample noise over the mean cycle's peak, and
  // the longest run of equal samples at a cycle's maximum (a clipped sensor or ADC).
  double noise_marginal_fraction = 0.005, noise_unusable_fraction = 0.03;
  int clipped_run_samples = 5;   ///< a clip: at least this many equal samples at the maximum
  double clipped_run_deg = 2.0;  ///< … spanning at least this many degrees (not quantisation)
};

/// Defaults: compression [max(IVC + 15°, −90°), min(−30°, SOI − 5°)], expansion
/// [EVO − 60°, EVO − 10°], heat release [IVC, EVO], T_IVC = intake temperature, compression fit
/// [max(IVC + 15°, −120°), min(−3°, SOI − 1°)] (cut before SOC by AnalyseCompression) with
/// T_IVC = T_intake + 40 K.
Settings DefaultSettings(const EngineData& e, const OperatingData& op);

/// One analysed cycle. Angles in degrees (0 = firing TDC), pressures in Pa, energies in J. A
/// figure that cannot be formed is NaN.
struct CycleResult {
  double imep_gross_pa = 0;    ///< ∫ p dV over −180…180° / V_s
  double imep_net_pa = 0;      ///< ∮ p dV over the cycle / V_s (NaN if the cycle is not whole)
  double imep_pumping_pa = 0;  ///< net − gross (negative: pumping work done on the gas)
  double pmax_pa = 0, pmax_deg = 0;
  double pmax_pre_pa = 0, pmax_pre_deg = 0;              ///< NaN without a prechamber trace
  double dpdtheta_max_pa_deg = 0, dpdtheta_max_deg = 0;  ///< largest rise rate (IVC…EVO)
  double q_cum_max_j = 0;  ///< largest cumulative apparent heat release after SOC − Q(SOC)
  double q_cum_end_j = 0;  ///< cumulative apparent heat release at EVO (from IVC)
  /// Gross heat release (net + wall heat, Settings::wall_heat): from SOC to its largest value
  /// [J]; the wall heat over the window IVC → EVO [J]; the gross release over the fuel energy
  /// m_f LHV [-] (NaN without fuel or speed, or with WallHeat::kNone: gross = net then).
  double q_gross_max_j = 0, q_wall_j = 0, gross_release_fraction = 0;
  double hrr_max_j_deg = 0, hrr_max_deg = 0;
  /// Sample noise of p (NoiseEstimate; of p_pre too in the two-chamber form) [Pa], and the
  /// standard deviation it gives the heat release between SOC and the largest Q [J].
  double noise_pa = 0, noise_pre_pa = 0, q_noise_j = 0;
  /// ΔQ above combustion_min_fraction × compression work and above combustion_min_noise_sigmas
  /// × q_noise_j (no combustion found in noise)
  bool combustion = false;
  double soc_deg = 0;  ///< start of combustion: minimum of Q_cum before the HRR peak
  double ca5_deg = 0, ca10_deg = 0, ca50_deg = 0, ca90_deg = 0;
  double burn_0_10_deg = 0, burn_10_50_deg = 0, burn_10_90_deg = 0, burn_5_90_deg = 0;
  double ignition_delay_deg = 0;              ///< SOC − SOI (NaN without injection timing)
  double n_compression = 0, n_expansion = 0;  ///< polytropic exponents (slope of −ln p vs ln V)
  double r2_compression = 0, r2_expansion = 0;
  double compression_work_j = 0;  ///< −∫ p dV from IVC to TDC
  double trapped_mass_kg = 0;     ///< p(IVC) V(IVC) / (R T_IVC)
  // TDC check: the compression (motored) peak.
  double compression_peak_deg = 0;  ///< parabola through the samples about the peak near TDC
  double loss_angle_deg = 0;        ///< −compression_peak_deg (> 0: peak before TDC)
  std::string tdc_check;            ///< how the peak was found or why not
  // Pegging check (offsets that each peg would add to the trace as analysed).
  double peg_intake_offset_pa = 0;  ///< p_intake − mean p over peg_intake
  double peg_poly_offset_pa = 0;    ///< Δ with equal n over peg_poly_a and peg_poly_b
  double peg_poly_exponent = 0;     ///< that common n
};

/// Per-sample quantities of one analysed cycle (for CSVs and plots).
struct CycleTrace {
  std::vector<double> theta_deg, volume_m3, p_pa, p_pre_pa, dpdtheta_pa_deg;
  std::vector<double> temperature_k, gamma, hrr_j_deg, q_cum_j, mfb;    ///< NaN outside the window
  std::vector<double> wall_heat_j_deg, hrr_gross_j_deg, q_gross_cum_j;  ///< gross heat release
};

/// Analyses one cycle. `p_pre` may be empty. Requires theta strictly increasing, p and p_pre of
/// the same length and at least 10 samples (IDISIM_DEMAND); pressures need not be positive (a
/// figure that would take the logarithm of a non-positive pressure is NaN).
CycleResult AnalyseCycle(const std::vector<double>& theta_rad, const std::vector<double>& p,
                         const std::vector<double>& p_pre, const EngineData& e,
                         const OperatingData& op, const Settings& s, CycleTrace* trace = nullptr);

/// Sample noise σ [Pa] of a uniformly sampled trace: the robust spread of its second differences
/// d_j = p_{j+1} − 2 p_j + p_{j−1} (var d = 6 σ² for white noise), σ = 1.4826 MAD(d) / √6. The
/// median ignores the few samples where the signal itself bends (TDC, the start of combustion):
/// a noise-free trace gives a value far below any sensor's noise. 0 with fewer than 5 samples.
double NoiseEstimate(const std::vector<double>& p);

/// Polytropic fit over a window: least squares of ln p = c − n ln V. Returns n (NaN with fewer
/// than 3 samples, a non-positive pressure or no change of volume); *r2 the coefficient of
/// determination.
double PolytropicExponent(const std::vector<double>& theta_deg, const std::vector<double>& p,
                          const std::vector<double>& volume, WindowDeg w, double* r2 = nullptr);

/// Two-window polytropic peg: the offset Δ for which ln(p + Δ) vs ln V has the same slope over
/// both windows (bisection over Δ); *n the common exponent. NaN if no Δ in (−min p, 20 bar]
/// equalises them.
double PolytropicPegOffset(const std::vector<double>& theta_deg, const std::vector<double>& p,
                           const std::vector<double>& volume, WindowDeg a, WindowDeg b,
                           double* n = nullptr);

/// The compression fit (docs/analysis.md, "Thermodynamic TDC and effective compression ratio"):
/// over a window of the compression before injection and combustion, the trace as analysed,
/// shifted by Δ and read on a crank angle offset by δ, is fitted by least squares with a
/// single-zone compression of air (the model's gas law) with Hohenberg's wall heat:
///   p(θ) + Δ = p_c(θ − δ),  dp_c/dφ = −γ p_c V′/V + (γ − 1)/V · dQ_w/dφ,
///   V(φ) = V_s/(CR − 1) + A_p x(φ),
/// with p_c(φ_0), Δ, δ and CR free and the wall heat as published (times heat_loss_factor).
/// δ is the angle of the thermodynamic TDC on the trace's crank angle (the convention of the
/// calibration's tdc_offset_deg: the trace is read at φ + δ).
struct CompressionFit {
  /// The linearised change of the estimates when an assumption changes by the stated step.
  struct Shift {
    double tdc_deg = 0, cr = 0, peg_pa = 0;
  };
  bool ok = false;   ///< converged inside the bounds with at least 50 samples
  std::string note;  ///< why not, or what the estimate rests on
  WindowDeg window;  ///< the samples fitted
  int samples = 0, iterations = 0;
  double rms_pa = 0;                                 ///< RMS residual
  double tdc_offset_deg = 0, tdc_offset_se_deg = 0;  ///< δ and its standard error
  double compression_ratio = 0, compression_ratio_se = 0;
  double peg_offset_pa = 0, peg_offset_se_pa = 0;  ///< Δ (added to the trace as analysed)
  double corr_tdc_cr = 0;                          ///< correlation of the two estimates
  double heat_loss_factor = 1, wall_temperature_k = 0, t_ivc_k = 0;  ///< the assumptions
  Shift heat_loss_plus_50pct, wall_plus_100k, t_ivc_plus_50k;        ///< sensitivities
  double loss_angle_deg = 0;  ///< the fitted compression, continued past TDC, peaks this before it
  /// compression_peak_deg + loss_angle_deg: the loss-angle estimate of δ (only with a valid
  /// compression peak, CycleResult::compression_peak_deg).
  double tdc_offset_from_peak_deg = 0;
  // The same fit with the heat-loss factor free as well (identifiability check; NaN if it fails).
  bool free_ok = false;
  double free_heat_loss_factor = 0, free_heat_loss_factor_se = 0;
  double free_tdc_offset_deg = 0, free_compression_ratio = 0, free_compression_ratio_se = 0;
  double free_corr_cr_heat = 0, free_rms_pa = 0;
  // The polytropic variant p + Δ = C V(θ − δ)^−n, C, n, Δ, δ, CR free (NaN if it fails).
  double poly_exponent = 0, poly_tdc_offset_deg = 0, poly_compression_ratio = 0;
  double poly_peg_offset_pa = 0, poly_rms_pa = 0;
  /// The fitted parameters (p_c(φ_0) [bar], Δ [bar], δ [deg], CR, heat-loss factor): a start.
  std::vector<double> parameters;
};

/// The compression fit of one cycle (p main-chamber pressure on theta_rad, as AnalyseCycle).
/// `r` is that cycle's AnalyseCycle result (SOC, compression peak). With `start` (a previous
/// fit's parameters, e.g. of the mean cycle) the iteration starts there and only the main fit is
/// made (no sensitivities, no variants). Never throws on measured content: ok = false and a note
/// instead.
CompressionFit AnalyseCompression(const std::vector<double>& theta_rad,
                                  const std::vector<double>& p, const EngineData& e,
                                  const OperatingData& op, const Settings& s, const CycleResult& r,
                                  const std::vector<double>* start = nullptr);

/// A plausibility warning (docs/analysis.md, "Warnings").
struct Warning {
  std::string check;    ///< peg_methods_disagree, compression_exponent, start_of_combustion,
                        ///< tdc_offset, compression_ratio, motored_combustion, no_combustion,
                        ///< signal_quality
  std::string message;  ///< one sentence with the value and the threshold
  double value = 0, limit = 0;
};

/// The warnings of one analysed cycle and its compression fit.
std::vector<Warning> Checks(const CycleResult& r, const CompressionFit& f, const EngineData& e,
                            const OperatingData& op, const Settings& s);

/// The signal-quality verdict of a point (docs/analysis.md, "Signal quality").
struct SignalQuality {
  std::string verdict;               ///< "good", "marginal" or "unusable"
  double noise_pa = 0;               ///< median over the cycles of NoiseEstimate of each raw cycle
  double noise_fraction = 0;         ///< noise_pa over the mean cycle's p_max
  double mean_noise_pa = 0;          ///< NoiseEstimate of the mean cycle
  int clipped_run = 0;               ///< longest run of equal samples at a cycle's maximum
  double clipped_run_deg = 0;        ///< its width [deg]
  std::vector<std::string> reasons;  ///< one sentence each, empty when good
};

/// Grades the cycles `cycles` (main-chamber pressure, each on the same angles, `step_deg` apart)
/// and the mean cycle `mean_p`: noise above noise_unusable_fraction of the peak is unusable,
/// above noise_marginal_fraction marginal; a run of equal samples at a cycle's maximum of at
/// least clipped_run_samples and clipped_run_deg is marginal (a clipped sensor; a shorter run is
/// the file's quantisation). `raw_noise_pa`: one cycle's noise before a smoothing (the larger
/// of it and the cycles' own is graded).
SignalQuality AssessSignal(const std::vector<std::vector<double>>& cycles,
                           const std::vector<double>& mean_p, const Settings& s, double step_deg,
                           double raw_noise_pa = 0);

/// Statistics over the cycles of a point (stacked cycles).
struct CycleStatistics {
  int cycles = 0;
  double imep_net_mean_pa = 0, imep_net_std_pa = 0, imep_net_cov = 0;  ///< σ with N − 1
  double imep_net_lnv = 0;  ///< lowest normalised value min(IMEP)/mean
  double imep_gross_mean_pa = 0, imep_gross_cov = 0;
  double pmax_mean_pa = 0, pmax_std_pa = 0, pmax_deg_mean = 0, pmax_deg_std = 0;
  double ca50_mean_deg = 0, ca50_std_deg = 0;
  double q_median_j = 0;                ///< median of q_cum_max_j
  bool fired = false;                   ///< the median cycle burns (CycleResult::combustion)
  int misfires = 0, partial_burns = 0;  ///< only counted for a fired point
  std::vector<int> cycle_class;         ///< per cycle: 0 normal, 1 partial burn, 2 misfire
};

/// `mean_burns`: the mean cycle burns (a noisy single cycle may fail the noise test while the
/// mean of many passes it); the point is fired if it does or most cycles do.
CycleStatistics Statistics(const std::vector<CycleResult>& cycles, const Settings& s,
                           bool mean_burns = false);

/// Combustion efficiency from an exhaust-gas analysis by the carbon balance: the fuel's carbon
/// leaves as CO2, CO and unburned hydrocarbons (volume fractions co2, co, hc of an analyser
/// equivalent with n carbon atoms); the energy not released is CO's heating value, 283.0 kJ/mol
/// (CO + ½ O2 → CO2), and for the hydrocarbons the fuel's own per mole of carbon, LHV (12.011 +
/// 1.008 y) g/mol for a fuel CH_y (Heywood 1988, §4.9). NaN without carbon in the exhaust.
double ExhaustCombustionEfficiency(double co, double co2, double hc, int hc_carbon_atoms,
                                   double lhv_j_kg, double fuel_h_to_c);

}  // namespace idisim::analysis
