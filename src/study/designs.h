// Designs of experiments and ensemble statistics for `idisim study` (docs/studies.md): a portable
// random-number generator, Latin-hypercube and Sobol points on the unit cube, draws from a
// multivariate normal, and sample statistics. No file formats.
// SPDX-License-Identifier: MIT
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace idisim::study {

/// Random numbers that are the same on every platform and standard library for a given seed:
/// std::mt19937_64 (its sequence is fixed by the standard) with our own transforms (the standard
/// distributions are implementation-defined).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}
  /// Uniform on [0, 1) with 53 random bits.
  double Uniform();
  /// Uniform integer in [0, n), n > 0, without modulo bias (rejection).
  std::uint64_t Below(std::uint64_t n);
  /// Standard normal (Box-Muller from two uniforms; each call uses two uniforms).
  double Normal();

 private:
  std::mt19937_64 engine_;
};

/// `n` points of a Latin hypercube in [0, 1)^d: in every dimension each of the n strata
/// [k/n, (k+1)/n) holds exactly one point, at a uniform position inside it; the strata are matched
/// across dimensions by independent random permutations. points[i][j], i < n, j < d.
std::vector<std::vector<double>> LatinHypercube(int n, int d, std::uint64_t seed);

/// The largest dimension Sobol supports (direction numbers of Joe and Kuo's new-joe-kuo-6.21201
/// table, dimensions 1-16).
constexpr int kSobolMaxDimension = 16;

/// Points 1 .. n of the (unscrambled) Sobol sequence in [0, 1)^d, d <= kSobolMaxDimension, point
/// 0 (the origin) skipped. Gray-code order, 52-bit direction numbers. points[i][j].
std::vector<std::vector<double>> Sobol(int n, int d);

/// The points of starts 1 .. n − 1 of a multi-start search in [0, 1)^d (start 0 is the caller's
/// own values): "sobol" (Sobol points 1 .. n − 1) or "lhs" (a Latin hypercube from `seed`). Throws
/// std::invalid_argument for "sobol" with d > kSobolMaxDimension, with a message that says so.
std::vector<std::vector<double>> StartDesign(int n, int d, const std::string& design,
                                             std::uint64_t seed);

/// A unit-cube coordinate x in [0, 1) mapped onto [lower, upper]: uniform, or log-uniform when
/// `log_scale` (lower > 0); clamped to the bounds. The start designs of calibrate and fit-targets.
inline double FromUnit(double x, double lower, double upper, bool log_scale) {
  const double v = log_scale ? std::exp(std::log(lower) + x * (std::log(upper) - std::log(lower)))
                             : lower + x * (upper - lower);
  return std::clamp(v, lower, upper);
}

/// Draws from N(mean, cov). cov must be symmetric positive semi-definite (checked; a negative
/// eigenvalue below -1e-10 of the largest is an error thrown as std::invalid_argument naming it).
/// Factorization: Cholesky when cov is positive definite, else the symmetric eigen-decomposition
/// with the eigenvalues clipped at 0 (`factorization` says which). Sample i is mean + L z_i with
/// z_i the next d standard normals of Rng(seed).
struct NormalDraws {
  std::vector<std::vector<double>> samples;  ///< samples[i][j]
  std::string factorization;                 ///< "cholesky" or "eigen (clipped at 0)"
};
NormalDraws DrawMultivariateNormal(const std::vector<double>& mean,
                                   const std::vector<std::vector<double>>& cov, int n,
                                   std::uint64_t seed);

/// Sample statistics of a set of values (non-finite values are left out and counted).
struct SampleStats {
  int n = 0;        ///< finite values used
  int missing = 0;  ///< non-finite values (a figure that was not computed)
  double mean = 0, std = 0, min = 0, max = 0;
  double q05 = 0, q50 = 0, q95 = 0;  ///< NaN when n = 0
};
/// Mean, standard deviation with n - 1 (0 for n = 1), and the 5, 50 and 95 % quantiles by linear
/// interpolation between order statistics (position p (n - 1), numpy's default).
SampleStats Describe(const std::vector<double>& values);

/// The p-quantile (0 <= p <= 1) of sorted values by the same rule; NaN if empty.
double Quantile(const std::vector<double>& sorted, double p);

/// Φ⁻¹(p) of the standard normal, for the quantiles of the linearised estimate (1.6449 at 0.95).
double NormalQuantile(double p);

/// J Σ Jᵀ for one output: the variance of Σ_i g_i θ_i with θ ~ N(., cov).
double LinearisedVariance(const std::vector<double>& gradient,
                          const std::vector<std::vector<double>>& cov);

}  // namespace idisim::study
