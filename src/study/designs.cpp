// Designs of experiments and ensemble statistics (study/designs.h).
// SPDX-License-Identifier: MIT
#include "study/designs.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace idisim::study {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

double Rng::Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

std::uint64_t Rng::Below(std::uint64_t n) {
  // The largest multiple of n that fits: values at or above it are drawn again.
  const std::uint64_t limit =
      std::numeric_limits<std::uint64_t>::max() - std::numeric_limits<std::uint64_t>::max() % n;
  for (;;) {
    const std::uint64_t x = engine_();
    if (x < limit) return x % n;
  }
}

double Rng::Normal() {
  const double u1 = 1.0 - Uniform();  // (0, 1]: the logarithm stays finite
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

std::vector<std::vector<double>> LatinHypercube(int n, int d, std::uint64_t seed) {
  std::vector<std::vector<double>> x(static_cast<std::size_t>(std::max(n, 0)),
                                     std::vector<double>(static_cast<std::size_t>(d)));
  Rng rng(seed);
  std::vector<int> perm(static_cast<std::size_t>(std::max(n, 0)));
  for (int j = 0; j < d; ++j) {
    std::iota(perm.begin(), perm.end(), 0);
    for (int i = n - 1; i > 0; --i)  // Fisher-Yates
      std::swap(perm[i], perm[rng.Below(static_cast<std::uint64_t>(i) + 1)]);
    for (int i = 0; i < n; ++i) x[i][j] = (perm[i] + rng.Uniform()) / n;
  }
  return x;
}

namespace {
// Joe and Kuo (2008), new-joe-kuo-6.21201, dimensions 2-16: degree s of the primitive
// polynomial, its coefficients a (s - 1 bits) and the initial direction numbers m_1..m_s.
struct SobolInit {
  int s, a;
  int m[6];
};
constexpr SobolInit kSobolInit[kSobolMaxDimension - 1] = {
    {1, 0, {1}},
    {2, 1, {1, 3}},
    {3, 1, {1, 3, 1}},
    {3, 2, {1, 1, 1}},
    {4, 1, {1, 1, 3, 3}},
    {4, 4, {1, 3, 5, 13}},
    {5, 2, {1, 1, 5, 5, 17}},
    {5, 4, {1, 1, 5, 5, 5}},
    {5, 7, {1, 1, 7, 11, 19}},
    {5, 11, {1, 1, 5, 1, 1}},
    {5, 13, {1, 1, 1, 3, 11}},
    {5, 14, {1, 3, 5, 5, 31}},
    {6, 1, {1, 3, 3, 9, 7, 49}},
    {6, 13, {1, 1, 1, 15, 21, 21}},
    {6, 16, {1, 3, 1, 13, 27, 49}},
};
constexpr int kSobolBits = 52;
}  // namespace

std::vector<std::vector<double>> Sobol(int n, int d) {
  if (d < 1 || d > kSobolMaxDimension)
    throw std::invalid_argument("Sobol: dimension " + std::to_string(d) + " outside 1.." +
                                std::to_string(kSobolMaxDimension));
  if (n < 0 || static_cast<double>(n) >= std::ldexp(1.0, kSobolBits))
    throw std::invalid_argument("Sobol: too many points");
  // Direction numbers V[j][k] = m_k 2^(B - k), k = 1..B (index k - 1).
  std::vector<std::vector<std::uint64_t>> v(static_cast<std::size_t>(d),
                                            std::vector<std::uint64_t>(kSobolBits));
  for (int k = 1; k <= kSobolBits; ++k) v[0][k - 1] = std::uint64_t{1} << (kSobolBits - k);
  for (int j = 1; j < d; ++j) {
    const SobolInit& in = kSobolInit[j - 1];
    const int s = in.s;
    for (int k = 1; k <= std::min(s, kSobolBits); ++k)
      v[j][k - 1] = static_cast<std::uint64_t>(in.m[k - 1]) << (kSobolBits - k);
    for (int k = s + 1; k <= kSobolBits; ++k) {
      std::uint64_t x = v[j][k - s - 1] ^ (v[j][k - s - 1] >> s);
      for (int l = 1; l <= s - 1; ++l)
        if ((in.a >> (s - 1 - l)) & 1) x ^= v[j][k - l - 1];
      v[j][k - 1] = x;
    }
  }
  std::vector<std::vector<double>> out(static_cast<std::size_t>(n),
                                       std::vector<double>(static_cast<std::size_t>(d)));
  std::vector<std::uint64_t> x(static_cast<std::size_t>(d), 0);
  for (int i = 1; i <= n; ++i) {
    // Gray-code step from point i - 1 to point i: the lowest zero bit of i - 1.
    int c = 0;
    for (std::uint64_t b = static_cast<std::uint64_t>(i - 1); b & 1; b >>= 1) ++c;
    for (int j = 0; j < d; ++j) {
      x[j] ^= v[j][c];
      out[i - 1][j] = std::ldexp(static_cast<double>(x[j]), -kSobolBits);
    }
  }
  return out;
}

NormalDraws DrawMultivariateNormal(const std::vector<double>& mean,
                                   const std::vector<std::vector<double>>& cov, int n,
                                   std::uint64_t seed) {
  const int d = static_cast<int>(mean.size());
  if (static_cast<int>(cov.size()) != d)
    throw std::invalid_argument("covariance: " + std::to_string(cov.size()) + " rows for " +
                                std::to_string(d) + " parameters");
  Eigen::MatrixXd c(d, d);
  for (int i = 0; i < d; ++i) {
    if (static_cast<int>(cov[i].size()) != d)
      throw std::invalid_argument("covariance: row " + std::to_string(i) + " has " +
                                  std::to_string(cov[i].size()) + " entries, expected " +
                                  std::to_string(d));
    for (int j = 0; j < d; ++j) {
      if (!std::isfinite(cov[i][j]))
        throw std::invalid_argument("covariance: entry [" + std::to_string(i) + "][" +
                                    std::to_string(j) + "] is not finite");
      c(i, j) = cov[i][j];
    }
  }
  for (int i = 0; i < d; ++i)
    for (int j = i + 1; j < d; ++j)
      if (std::fabs(c(i, j) - c(j, i)) >
          1e-9 * std::max(1e-300, std::sqrt(std::fabs(c(i, i) * c(j, j)))))
        throw std::invalid_argument("covariance: not symmetric at [" + std::to_string(i) + "][" +
                                    std::to_string(j) + "]");
  NormalDraws out;
  Eigen::MatrixXd l = Eigen::MatrixXd::Zero(d, d);
  if (d > 0) {
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(c);
    const Eigen::VectorXd lambda = eig.eigenvalues();  // ascending
    const double top = std::max(0.0, lambda(d - 1));
    if (lambda(0) < -1e-10 * top || (top == 0.0 && lambda(0) < 0))
      throw std::invalid_argument("covariance: not positive semi-definite (eigenvalue " +
                                  std::to_string(lambda(0)) + ", largest " + std::to_string(top) +
                                  ")");
    const Eigen::LLT<Eigen::MatrixXd> llt(c);
    if (llt.info() == Eigen::Success && lambda(0) > 0) {
      l = llt.matrixL();
      out.factorization = "cholesky";
    } else {
      l = eig.eigenvectors() * lambda.cwiseMax(0.0).cwiseSqrt().asDiagonal();
      out.factorization = "eigen (clipped at 0)";
    }
  } else {
    out.factorization = "cholesky";
  }
  Rng rng(seed);
  out.samples.assign(static_cast<std::size_t>(std::max(n, 0)), mean);
  Eigen::VectorXd z(d);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < d; ++k) z(k) = rng.Normal();
    const Eigen::VectorXd dx = l * z;
    for (int k = 0; k < d; ++k) out.samples[i][k] = mean[k] + dx(k);
  }
  return out;
}

double Quantile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return kNaN;
  const double pos = p * static_cast<double>(sorted.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  const double f = pos - static_cast<double>(lo);
  return sorted[lo] + f * (sorted[hi] - sorted[lo]);
}

SampleStats Describe(const std::vector<double>& values) {
  SampleStats s;
  std::vector<double> v;
  for (double x : values) {
    if (std::isfinite(x))
      v.push_back(x);
    else
      ++s.missing;
  }
  s.n = static_cast<int>(v.size());
  if (v.empty()) {
    s.mean = s.std = s.min = s.max = s.q05 = s.q50 = s.q95 = kNaN;
    return s;
  }
  double sum = 0;
  for (double x : v) sum += x;
  s.mean = sum / s.n;
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0.0;
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  s.q05 = Quantile(v, 0.05);
  s.q50 = Quantile(v, 0.50);
  s.q95 = Quantile(v, 0.95);
  return s;
}

double NormalQuantile(double p) {
  if (!(p > 0 && p < 1)) return p == 0 ? -HUGE_VAL : (p == 1 ? HUGE_VAL : kNaN);
  double lo = -40, hi = 40;  // Φ(x) = erfc(-x/√2)/2 is monotone: bisection to the last bit
  for (int k = 0; k < 200 && hi - lo > 0; ++k) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    if (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

double LinearisedVariance(const std::vector<double>& g,
                          const std::vector<std::vector<double>>& cov) {
  double v = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = 0; j < g.size(); ++j) v += g[i] * cov[i][j] * g[j];
  return v;
}

std::vector<std::vector<double>> StartDesign(int n, int d, const std::string& design,
                                             std::uint64_t seed) {
  if (design == "sobol" && d > kSobolMaxDimension)
    throw std::invalid_argument("\"sobol\" supports at most " + std::to_string(kSobolMaxDimension) +
                                " free values (" + std::to_string(d) + " are free); use \"lhs\"");
  return design == "sobol" ? Sobol(n - 1, d) : LatinHypercube(n - 1, d, seed);
}

}  // namespace idisim::study
