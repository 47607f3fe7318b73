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
};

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
  double misfire_fraction = 0.1;         ///< cycle statistics: Q < this × median Q: misfire
  double partial_burn_fraction = 0.7;    ///< … < this × median Q: partial burn
  bool use_prechamber = true;            ///< use p_pre where given (two-chamber form)
};

/// Defaults: compression [max(IVC + 15°, −90°), min(−30°, SOI − 5°)], expansion
/// [EVO − 60°, EVO − 10°], heat release [IVC, EVO], T_IVC = intake temperature.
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
  double hrr_max_j_deg = 0, hrr_max_deg = 0;
  bool combustion = false;  ///< ΔQ above combustion_min_fraction × compression work
  double soc_deg = 0;       ///< start of combustion: minimum of Q_cum before the HRR peak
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
  std::vector<double> temperature_k, gamma, hrr_j_deg, q_cum_j, mfb;  ///< NaN outside the window
};

/// Analyses one cycle. `p_pre` may be empty. Requires theta strictly increasing, p and p_pre of
/// the same length and at least 10 samples (IDISIM_DEMAND); pressures need not be positive (a
/// figure that would take the logarithm of a non-positive pressure is NaN).
CycleResult AnalyseCycle(const std::vector<double>& theta_rad, const std::vector<double>& p,
                         const std::vector<double>& p_pre, const EngineData& e,
                         const OperatingData& op, const Settings& s, CycleTrace* trace = nullptr);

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

CycleStatistics Statistics(const std::vector<CycleResult>& cycles, const Settings& s);

}  // namespace idisim::analysis
