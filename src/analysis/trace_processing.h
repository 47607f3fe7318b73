// Pre-processing of measured pressure cycles, before analysis or calibration: the crank angle in
// the firing-TDC frame, smoothing, pegging (absolute pressure), the mean over the cycles and its σ.
// The functions take plain numbers, not file formats: io/measurements.cpp reads a set's trace
// files and names the file and key when one of these reports a problem (docs/measurements.md).
// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <vector>

namespace idisim::analysis {

/// Pressure samples of several cycles on one crank-angle grid [Pa]: cycles[k][j].
using Cycles = std::vector<std::vector<double>>;

/// θ − tdc_offset wrapped into [−360°, 360°) and rotated so that it increases: the angles [deg]
/// in the firing-TDC frame and, in `order`, the input sample each comes from. `theta_deg` is one
/// cycle's angles, increasing, spanning less than 720°.
std::vector<double> TdcFrameAngles(const std::vector<double>& theta_deg, double tdc_offset_deg,
                                   std::vector<std::size_t>* order);

/// The smallest and largest step of an increasing grid [deg].
struct GridSteps {
  double min_deg = 0, max_deg = 0;
  /// Equal steps to 1e-3 of the step (what Savitzky–Golay smoothing needs).
  bool Uniform() const { return max_deg - min_deg <= 1e-3 * max_deg + 1e-6; }
};
GridSteps StepsOf(const std::vector<double>& theta_deg);

/// Whether a uniform grid repeats over the 720° cycle (n steps of its mean step make 720° to half
/// a step): a smoothing window may then wrap around.
bool CoversCycle(const std::vector<double>& theta_deg);

/// Savitzky–Golay smoothing of every cycle in place (savitzky_golay.h), periodic or with the ends
/// fitted by the first and last window.
void SmoothCycles(int window, int order, bool periodic, Cycles* cycles);

/// Mean of p over the samples with lo ≤ θ ≤ hi [deg]; `count` gets their number.
double WindowMean(const std::vector<double>& theta_deg, const std::vector<double>& p, double lo_deg,
                  double hi_deg, int* count);

/// The geometry and window of a polytropic peg with a given exponent.
struct PolytropicPeg {
  double stroke_m = 0, con_rod_m = 0, compression_ratio = 0;
  double exponent = 1.35;
  double window_lo_deg = -100, window_hi_deg = -60;
};
/// Smallest number of samples a pegging window must hold.
inline constexpr int kMinPegSamples = 3;

/// The offset Δ for which p + Δ = C V^−n over the window (linear least squares in C and Δ; the
/// volume of the slider-crank geometry, any bore). False when the window holds fewer than
/// kMinPegSamples samples, the volume changes by less than 5 % over it, or the fit is singular.
bool FixedExponentPegOffset(const std::vector<double>& theta_deg, const std::vector<double>& p,
                            const PolytropicPeg& peg, double* offset_pa);

/// Mean over the cycles at each sample, σ = max(standard deviation, floor), and the standard
/// deviation itself (0 for a single cycle, whose σ is the floor).
struct CycleMean {
  std::vector<double> mean, sigma, std_dev;
};
CycleMean MeanOverCycles(const Cycles& cycles, double sigma_floor_pa);

/// The median over the cycles of NoiseEstimate (analysis.h); 0 without cycles.
double MedianNoise(const Cycles& cycles);

}  // namespace idisim::analysis
