// Measured operating points as the calibration consumes them (plain structs, SI, no I/O).
// SPDX-License-Identifier: MIT
//
// io/measurements.{h,cpp} builds these from a measurement-set JSON and the bench files it names;
// calibration/ fits the model to them. Angles: 0 = firing TDC, radians, increasing; the cycle
// window is [−2π, 2π).
#pragma once

#include <string>
#include <vector>

namespace idisim::engine {

/// One pre-processing step that was applied, for the provenance record.
struct ProcessingStep {
  std::string name;    ///< "average", "smooth_savitzky_golay", "peg", "tdc_shift", ...
  std::string detail;  ///< human-readable parameters and result (e.g. "offset −0.312 bar")
};

/// One operating point: a (cycle-averaged) pressure trace and its operating data.
struct MeasuredPoint {
  std::string name;              ///< unique within the set
  std::string session;           ///< measurement session (engine build, encoder set-up, day)
  double speed_rad_s = 0;        ///< engine speed
  double fuel_kg = 0;            ///< fuel per cycle (0 = motored)
  double p_intake_pa = 1.013e5;  ///< intake pressure
  double t_intake_k = 298.0;     ///< intake temperature
  bool has_injection_timing = false;
  double static_injection_rad = 0;  ///< static (or measured start of) injection, 0 = firing TDC
  /// An exhaust-gas analysis of the point (the set's operating/exhaust): CO, CO2 and HC as volume
  /// fractions [-], HC counted as an analyser equivalent with `exhaust_hc_carbon_atoms` carbon
  /// atoms per molecule (6: n-hexane, 3: propane, 1: C1). has_exhaust false without one.
  bool has_exhaust = false;
  double exhaust_co = 0, exhaust_co2 = 0, exhaust_hc = 0;
  int exhaust_hc_carbon_atoms = 0;
  std::vector<double> theta_rad;     ///< crank angle of each sample, strictly increasing
  std::vector<double> p_main_pa;     ///< main-chamber (or only-chamber) pressure, absolute
  std::vector<double> sigma_pa;      ///< per-sample standard deviation (weights), > 0
  std::vector<double> p_pre_pa;      ///< prechamber pressure (empty if none measured)
  std::vector<double> sigma_pre_pa;  ///< its standard deviation (empty if none)
  int cycles_averaged = 1;           ///< number of cycles in the average
  /// A Savitzky–Golay filter the trace went through before it reached the set (e.g. the bench's
  /// own processing): window [rad] and polynomial order; 0 = none. The calibration passes the
  /// model trace through the same filter before it compares the two.
  double applied_filter_window_rad = 0;
  int applied_filter_order = 0;
  /// Sample noise of one cycle as read, before the set's own smoothing [Pa] (the median over the
  /// cycles of analysis' second-difference estimate; the analysis' noise test needs the noise a
  /// smoothing hides). 0 if not estimated.
  double raw_noise_pa = 0, raw_noise_pre_pa = 0;
  /// Each cycle after pre-processing (shift, smoothing, peg), in the order of theta_rad: one
  /// vector per cycle (one for an averaged file); p_main_pa is their mean. For cycle analysis.
  std::vector<std::vector<double>> cycle_p_main_pa;
  std::vector<std::vector<double>> cycle_p_pre_pa;  ///< the same for p_pre_pa (empty if none)
  std::vector<ProcessingStep> processing;
  std::vector<std::string> source_files;  ///< the files it was read from (for SHA-256)
};

/// A set of operating points.
struct MeasurementSet {
  std::string name;
  std::string description;
  std::string path;  ///< the measurement-set file
  std::vector<MeasuredPoint> points;
};

}  // namespace idisim::engine
