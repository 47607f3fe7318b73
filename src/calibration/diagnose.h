// Which cylinder is at fault, from the crankshaft's speed: the multi-cylinder engine fitted to a
// measured speed signal at a steady point (docs/diagnose.md).
// SPDX-License-Identifier: MIT
//
// Parameters, per cylinder i: its injection-timing offset δ_i (a retard is positive) and the fuel
// its injector delivers, q_i. The model is multicyl::SteadySpeedRipple at the signal's mean speed,
// each cylinder at its static timing + δ_i and delivery q_i, run for a fixed number of cycles from
// the healthy engine's equilibrium (smooth in the parameters). The load is not a parameter: at a
// steady point it equals the mean torque. Only the products "pump delivery × factor" are seen by
// the speed, so the fuel is reported absolutely and relative to the median cylinder (the verdict
// uses the relative value: most cylinders of an engine are healthy).
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "engine/model.h"
#include "multicyl/config.h"
#include "multicyl/speed_ripple.h"
#include "transient/hardware.h"

namespace idisim::calibration {

/// A measured crank-speed signal: mean speeds over crank-angle intervals (a toothed wheel: from
/// one tooth edge to the next) or at angles (an encoder's angular speed: from == to). Angles of
/// the reference cylinder (the first of the firing order), 0 at its firing TDC, ascending, over
/// one or more whole engine cycles.
struct SpeedSignal {
  std::vector<double> from_rad, to_rad, speed_rad_s;
  bool intervals = false;  ///< tooth intervals (from < to), else samples at angles
  /// Time-mean speed: total angle over total time.
  double MeanSpeed() const;
};

struct DiagnoseOptions {
  double inertia_kg_m2 = 4.0;  ///< G_tot: engine, flywheel and load [kg m²]
  double fuel_kg = 25e-6;      ///< the pump delivery the fit starts from [kg]
  int cycles = 3;              ///< engine cycles per model evaluation from the healthy equilibrium
  double timing_prior_deg = 15;  ///< σ of the prior δ_i ~ N(0, ·) (keeps a misfire's δ finite)
  double timing_bound_deg = 45;  ///< |δ_i| ≤ this (the retard side); advance ≤ 20°
  double noise_rad_s = 0;        ///< the signal's noise σ; 0: estimated from the residual
  // The verdict: a cylinder is flagged when its timing offset or its fuel relative to the median
  // cylinder departs by at least the threshold and by at least z_threshold of its σ.
  double timing_threshold_deg = 2.0;
  double fuel_threshold = 0.05;
  double z_threshold = 3.0;
  int max_iterations = 25;
  bool multistart = false;  ///< also start with each cylinder retarded by 25° (n more fits)
  int threads = 1;
};

struct CylinderDiagnosis {
  int cylinder = 0;                                    ///< 1-based
  double timing_offset_deg = 0, timing_sigma_deg = 0;  ///< from the file's static timing
  /// Against the median cylinder's offset (what the verdict reads: a common offset, e.g. an error
  /// of the signal's TDC reference, is no cylinder's fault)
  double timing_relative_deg = 0, timing_relative_sigma_deg = 0;
  double fuel_mg = 0, fuel_sigma_mg = 0;
  double fuel_ratio = 1, fuel_ratio_sigma = 0;  ///< relative to the median cylinder
  double indicated_torque_nm = 0;               ///< its mean gas torque over the cycle
  double score = 0;  ///< max(|δ|/threshold, |ratio − 1|/threshold): ≥ 1 is a departure
  double z = 0;      ///< confidence of that departure: the larger of |departure|/σ and z_healthy
  /// The profile likelihood ratio of the fit with this cylinder held healthy (the other cylinders'
  /// median timing and fuel) and the others refitted: Δχ² of 2 degrees of freedom as the normal
  /// deviate of the same tail probability; valid also at a bound. Computed only for a cylinder with
  /// score ≥ 1 whose local departure/σ is below twice the z threshold (NaN otherwise)
  double z_healthy = std::numeric_limits<double>::quiet_NaN();
  bool flagged = false;
  std::string finding;  ///< "healthy", "timing retarded by 5.1° ± 0.3°", ...
};

struct DiagnoseStart {
  std::string name;
  double cost = 0;
  int iterations = 0;
  std::string termination;
};

struct Diagnosis {
  std::vector<CylinderDiagnosis> cylinders;  ///< by cylinder number
  std::vector<int> ranking;                  ///< cylinder numbers, most suspect first
  int faulty_cylinder = 0;                   ///< the most suspect flagged cylinder, 0: none
  std::string verdict;
  double mean_speed_rad_s = 0;
  double rms_rad_s = 0;    ///< residual RMS at the optimum
  double noise_rad_s = 0;  ///< σ the uncertainties use (given, or the residual's)
  double cost = 0;
  int residuals = 0;
  std::vector<DiagnoseStart> starts;
  int best_start = 0;
  bool converged = false;
  /// False when the fit explains nothing a verdict could rest on (no cylinder fires at the
  /// optimum): the verdict then says "inconclusive"
  bool conclusive = true;
  multicyl::SpeedRipple model;      ///< the fitted engine's speed and torques
  std::vector<double> model_speed;  ///< at the signal's intervals or angles
  std::vector<std::string> warnings;
};

/// The fit. `cfg` is the engine as its file describes it (the healthy values the offsets are
/// measured from); throws Error if the signal does not cover an engine cycle.
Diagnosis Diagnose(const engine::EngineModel& base, const transient::Hardware& hw,
                   const multicyl::EngineConfig& cfg, const SpeedSignal& signal,
                   const DiagnoseOptions& options);

/// The model's signal of the engine `cfg` at a steady point (synthesis and tests): tooth intervals
/// of a wheel with `teeth` teeth and `missing` missing (0 teeth: 1° samples of the angular speed)
/// over `cycles` engine cycles, without noise.
SpeedSignal ModelSignal(const multicyl::SpeedRipple& ripple, int teeth, int missing, int cycles);

}  // namespace idisim::calibration
