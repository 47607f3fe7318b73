// Designs of experiments and ensemble statistics of `idisim study` (src/study/designs.h): the
// Sobol points against the published start of the sequence, the stratification of Sobol and
// Latin-hypercube points, draws of a multivariate normal against their covariance, quantiles,
// the normal quantile and the linearised variance.
// SPDX-License-Identifier: MIT
#include "study/designs.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <set>
#include <stdexcept>
#include <vector>

using namespace idisim::study;

TEST_CASE("study designs: Sobol points start as the published sequence", "[study]") {
  // Points 1-7 of the unscrambled three-dimensional Sobol sequence (Joe-Kuo direction numbers,
  // the values every implementation gives, e.g. scipy.stats.qmc.Sobol(3, scramble=False)).
  const double ref[7][3] = {{0.5, 0.5, 0.5},       {0.75, 0.25, 0.25},    {0.25, 0.75, 0.75},
                            {0.375, 0.375, 0.625}, {0.875, 0.875, 0.125}, {0.625, 0.125, 0.875},
                            {0.125, 0.625, 0.375}};
  const auto x = Sobol(7, 3);
  REQUIRE(x.size() == 7);
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 3; ++j) {
      INFO("point " << i + 1 << " dimension " << j + 1);
      CHECK(x[i][j] == ref[i][j]);
    }
  CHECK_THROWS_AS(Sobol(4, kSobolMaxDimension + 1), std::invalid_argument);
  CHECK_THROWS_AS(Sobol(4, 0), std::invalid_argument);
}

TEST_CASE("study designs: Sobol points are stratified in every dimension and pair", "[study]") {
  // With point 0 (the origin) added, the first 2^m points hold one point in each interval
  // [k/2^m, (k+1)/2^m) of every dimension (a (0, m, 1)-net), for direction numbers of any degree.
  const int m = 8, n = 1 << m;
  const auto x = Sobol(n - 1, kSobolMaxDimension);
  for (int j = 0; j < kSobolMaxDimension; ++j) {
    std::set<int> cells = {0};
    for (const auto& p : x) {
      CHECK(p[j] >= 0.0);
      CHECK(p[j] < 1.0);
      cells.insert(static_cast<int>(std::floor(p[j] * n)));
    }
    INFO("dimension " << j + 1);
    CHECK(cells.size() == static_cast<std::size_t>(n));
  }
  // Dimensions 1 and 2 form a (0, m, 2)-net: every 2^a x 2^(m-a) box holds one point.
  for (int a = 0; a <= m; ++a) {
    std::set<std::pair<int, int>> boxes = {{0, 0}};
    for (const auto& p : x)
      boxes.insert({static_cast<int>(std::floor(p[0] * (1 << a))),
                    static_cast<int>(std::floor(p[1] * (1 << (m - a))))});
    CHECK(boxes.size() == static_cast<std::size_t>(n));
  }
}

TEST_CASE("study designs: a Latin hypercube has one point per stratum", "[study]") {
  const int n = 37, d = 5;
  const auto x = LatinHypercube(n, d, 7);
  REQUIRE(x.size() == static_cast<std::size_t>(n));
  for (int j = 0; j < d; ++j) {
    std::set<int> strata;
    for (const auto& p : x) strata.insert(static_cast<int>(std::floor(p[j] * n)));
    CHECK(strata.size() == static_cast<std::size_t>(n));
  }
  // The seed decides, and nothing else.
  CHECK(LatinHypercube(n, d, 7) == x);
  CHECK(LatinHypercube(n, d, 8) != x);
  // Dimensions are not matched in order (independent permutations).
  int same = 0;
  for (const auto& p : x) same += std::floor(p[0] * n) == std::floor(p[1] * n) ? 1 : 0;
  CHECK(same < n / 2);
}

TEST_CASE("study designs: the generator is the same on every platform", "[study]") {
  // std::mt19937_64's 10000th output for the default seed is fixed by the C++ standard; our
  // uniform takes its 53 high bits.
  std::mt19937_64 e;
  e.discard(9999);
  CHECK(e() == 9981545732273789042ULL);
  Rng a(5489), b(5489);
  for (int i = 0; i < 100; ++i) CHECK(a.Uniform() == b.Uniform());
  Rng c(1);
  for (int i = 0; i < 1000; ++i) {
    const double u = c.Uniform();
    CHECK(u >= 0.0);
    CHECK(u < 1.0);
    CHECK(c.Below(7) < 7);
  }
}

TEST_CASE("study designs: multivariate normal draws have the given mean and covariance",
          "[study]") {
  const std::vector<double> mean = {1.0, -2.0, 10.0};
  const std::vector<std::vector<double>> cov = {
      {4.0, 1.2, 0.0}, {1.2, 1.0, -0.3}, {0.0, -0.3, 0.25}};
  const int n = 20000;
  const NormalDraws d = DrawMultivariateNormal(mean, cov, n, 3);
  CHECK(d.factorization == "cholesky");
  REQUIRE(d.samples.size() == static_cast<std::size_t>(n));
  for (int i = 0; i < 3; ++i) {
    double m = 0;
    for (const auto& s : d.samples) m += s[i];
    m /= n;
    // The mean of n draws has sigma sqrt(cov_ii / n): within 4 of them.
    CHECK(std::fabs(m - mean[i]) < 4 * std::sqrt(cov[i][i] / n));
    for (int k = 0; k < 3; ++k) {
      double c = 0, mk = 0;
      for (const auto& s : d.samples) mk += s[k];
      mk /= n;
      for (const auto& s : d.samples) c += (s[i] - m) * (s[k] - mk);
      c /= n - 1;
      INFO(i << "," << k);
      // Sampling error of a covariance ~ sqrt((cov_ii cov_kk + cov_ik^2) / n): within 5.
      CHECK(std::fabs(c - cov[i][k]) <
            5 * std::sqrt((cov[i][i] * cov[k][k] + cov[i][k] * cov[i][k]) / n));
    }
  }
  // Reproducible from the seed; another seed gives other draws.
  CHECK(DrawMultivariateNormal(mean, cov, 10, 3).samples ==
        std::vector<std::vector<double>>(d.samples.begin(), d.samples.begin() + 10));
  CHECK(DrawMultivariateNormal(mean, cov, 10, 4).samples[0] != d.samples[0]);

  // A singular covariance (a parameter fixed, two perfectly correlated) is drawn through the
  // eigen-decomposition: the fixed one never moves, the pair moves together.
  const std::vector<std::vector<double>> sing = {{1, 1, 0}, {1, 1, 0}, {0, 0, 0}};
  const NormalDraws s = DrawMultivariateNormal({0, 0, 5}, sing, 200, 1);
  CHECK(s.factorization == "eigen (clipped at 0)");
  for (const auto& x : s.samples) {
    CHECK(x[0] == Approx(x[1]).margin(1e-12));
    CHECK(x[2] == Approx(5.0).margin(1e-12));
  }
  // Not a covariance: refused.
  CHECK_THROWS_AS(DrawMultivariateNormal({0, 0}, {{1, 2}, {2, 1}}, 5, 1), std::invalid_argument);
  CHECK_THROWS_AS(DrawMultivariateNormal({0, 0}, {{1, 0.5}, {0.4, 1}}, 5, 1),
                  std::invalid_argument);
}

TEST_CASE("study designs: quantiles and sample statistics and the linearised variance", "[study]") {
  // numpy.quantile([1, 2, 3, 4, 10], [0.05, 0.5, 0.95]) = 1.2, 3, 8.8
  const SampleStats s = Describe({4, 1, 10, 3, 2, std::nan("")});
  CHECK(s.n == 5);
  CHECK(s.missing == 1);
  CHECK(s.mean == Approx(4.0));
  CHECK(s.std == Approx(std::sqrt(50.0 / 4)));
  CHECK(s.q05 == Approx(1.2));
  CHECK(s.q50 == Approx(3.0));
  CHECK(s.q95 == Approx(8.8));
  CHECK(s.min == 1.0);
  CHECK(s.max == 10.0);
  CHECK(std::isnan(Describe({}).mean));
  CHECK(Describe({7}).std == 0.0);
  CHECK(NormalQuantile(0.95) == Approx(1.6448536269514722).epsilon(1e-12));
  CHECK(NormalQuantile(0.5) == Approx(0.0).margin(1e-14));
  CHECK(NormalQuantile(0.025) == Approx(-1.959963984540054).epsilon(1e-12));
  // Var(2 a - b) with Var a = 1, Var b = 4, Cov = 1: 4 + 4 - 4 = 4.
  CHECK(LinearisedVariance({2, -1}, {{1, 1}, {1, 4}}) == Approx(4.0));
}
