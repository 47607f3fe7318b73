// Synthetic "measured" pressure traces from a steady run (no file formats): the truth's trace of
// both chambers sampled at measured crank angles, with a TDC shift, a sensor offset, Gaussian noise
// from a seeded generator and, cycle by cycle, a factor on the combustion rise. `idisim synthesize`
// and `idisim init` write them as CSV with a measurement set (cli/synthesize.cpp); the calibration
// tests take them in process as engine::MeasuredPoint (tests/support/synthetic_points.h).
// SPDX-License-Identifier: MIT
//
// Conventions (those of the calibration residual): the sample at measured angle a holds the true
// pressure at a − D plus the offset, so a calibration fits tdc_offset_deg = +D and peg_offset_bar
// = −offset. For a cycle with factor f and sample j at a_j = −360° + j·step:
//   p_j = b(a_j − D) + f [p(a_j − D) − b(a_j − D)] + σ z_j + offset,
// p the run's trace, b the motored run's (b = p without one, so that f has no effect), z_j standard
// normals drawn main chamber then prechamber, sample by sample.
#pragma once

#include <cstddef>
#include <cstdint>
#include <random>
#include <vector>

#include "engine/steady.h"

namespace idisim::engine {

/// Standard normal deviates from a seed, in one of two sequences.
class StandardNormal {
 public:
  enum class Sequence {
    /// std::mt19937_64(seed) and the Box–Muller transform, both deviates of each pair (cosine
    /// first): the same numbers on every platform and standard library (`idisim synthesize`).
    kBoxMuller,
    /// std::mt19937(seed mod 2^32) through std::normal_distribution: the standard library's own
    /// transform, which the standard leaves open, so another library gives other numbers (the
    /// calibration tests' points, whose expected figures were measured with it).
    kStdLibrary,
  };
  explicit StandardNormal(std::uint64_t seed, Sequence sequence = Sequence::kBoxMuller);
  double operator()();

 private:
  Sequence sequence_;
  std::mt19937_64 gen64_;
  std::mt19937 gen32_;
  std::normal_distribution<double> std_normal_;
  bool has_spare_ = false;
  double spare_ = 0;
};

/// How a steady run's trace is evaluated between its rows.
enum class TraceInterpolation {
  kLinear,  ///< linear between neighbouring rows (rows at any spacing)
  /// Catmull–Rom over uniformly spaced rows (the scheme of the ceres::CubicInterpolator through
  /// which the calibration reads a measured trace); rows that are not uniform are an Error.
  kCatmullRom,
};

/// One chamber's pressure of a steady run's trace as a periodic function of the crank angle.
class PeriodicPressure {
 public:
  PeriodicPressure(const SteadyResult& run, bool prechamber, TraceInterpolation how);
  double operator()(double theta_rad) const;

 private:
  double Linear(double theta_rad) const;
  double CatmullRom(double theta_rad) const;

  TraceInterpolation how_;
  std::vector<double> theta_, p_;  ///< the rows (Catmull–Rom: p_ over three cycles, see .cpp)
  double theta0_ = 0, h_ = 0;      ///< Catmull–Rom: the angle of p_[0] and the row spacing
};

struct SyntheticTraceOptions {
  double step_deg = 0.2;  ///< spacing of the measured angles a_j = −360° + j·step, j < 720/step
  double tdc_shift_deg = 0;  ///< D: the sample at a holds the truth at a − D
  double offset_pa = 0;      ///< added to every sample (`synthesize`'s peg offset is −offset)
  double noise_pa = 0;       ///< σ of the Gaussian noise of every sample
  TraceInterpolation interpolation = TraceInterpolation::kLinear;
};

/// One cycle of samples at the measured angles, both chambers (the prechamber's is the run's
/// p_pre, whatever it holds for an engine without one).
struct SyntheticCycle {
  std::vector<double> p_main_pa, p_pre_pa;
};

/// The truth evaluated once at the shifted measured angles; cycles drawn from it.
class TraceSynthesizer {
 public:
  /// `motored`: the same engine motored, the base of the combustion rise a cycle's factor scales;
  /// null for none (the factor then has no effect).
  TraceSynthesizer(const SteadyResult& fired, const SteadyResult* motored,
                   const SyntheticTraceOptions& options);

  std::size_t samples() const { return angles_deg_.size(); }
  const std::vector<double>& angles_deg() const { return angles_deg_; }  ///< a_j

  /// One cycle with the factor `factor` on the combustion rise. Draws two deviates per sample from
  /// `normal`, main chamber then prechamber, also for σ = 0 and for an engine without a
  /// prechamber, so that the sequence a later cycle sees depends on neither.
  SyntheticCycle Cycle(double factor, StandardNormal& normal) const;

 private:
  SyntheticTraceOptions o_;
  std::vector<double> angles_deg_;
  std::vector<double> fired_main_, fired_pre_, base_main_, base_pre_;  ///< at a_j − D
};

}  // namespace idisim::engine
