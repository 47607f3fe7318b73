// Tests of numerics/ros2.h: ROS2 order with a low-rank Jacobian and the forcing term, the
// Woodbury solve, and the RK4 reference integrator.
// SPDX-License-Identifier: MIT
#include "numerics/ros2.h"

#include <Eigen/Dense>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

namespace {

using idisim::numerics::LowRankJacobian;
using idisim::numerics::Rk4Step;
using idisim::numerics::Ros2Step;
using idisim::numerics::WoodburySolver;

// Prothero–Robinson-type test problem y' = −λ (y − cos t). Written as one rate r = y − cos t with
// Jacobian u vᵀ, u = −λ, v = ∂r/∂y = 1, and explicit derivative ∂r/∂t = sin t (the forcing term).
struct Forced {
  double lambda;
  bool with_forcing;
  int evaluations = 0;
  void operator()(double t, const std::array<double, 1>& y, std::array<double, 1>* dy,
                  LowRankJacobian<double, 1, 1>* jac) {
    ++evaluations;
    const double r = y[0] - std::cos(t);
    (*dy)[0] = -lambda * r;
    if (jac) {
      auto& term = jac->Add();
      term.u = {-lambda};
      term.AddV(0, 1.0);
      term.rate_dphi = with_forcing ? std::sin(t) : 0.0;
    }
  }
};

// Exact solution with y(0) = y0.
double Exact(double lambda, double y0, double t) {
  const double l2 = lambda * lambda;
  const double a = l2 / (1 + l2), b = lambda / (1 + l2);
  return (y0 - a) * std::exp(-lambda * t) + a * std::cos(t) + b * std::sin(t);
}

double Ros2Error(double lambda, bool forcing, double y0, double t_end, int n) {
  Forced f{lambda, forcing};
  std::array<double, 1> y = {y0};
  const double h = t_end / n;
  for (int i = 0; i < n; ++i) Ros2Step<double, 1, 1>(f, i * h, h, &y);
  return std::fabs(y[0] - Exact(lambda, y0, t_end));
}

double ObservedOrder(double e_coarse, double e_fine) { return std::log2(e_coarse / e_fine); }

}  // namespace

// Observed orders log2(e(h)/e(h/2)) of the end-point error for the step counts n, 2n, 4n, ...
void CheckOrders(double lambda, bool forcing, double t_end, int n0, int doublings, double lo,
                 double hi) {
  const double y0 = 0.3;  // off the slow manifold: includes the fast transient
  double prev = Ros2Error(lambda, forcing, y0, t_end, n0);
  for (int k = 1; k <= doublings; ++k) {
    const int n = n0 << k;
    const double e = Ros2Error(lambda, forcing, y0, t_end, n);
    INFO("lambda = " << lambda << ", forcing = " << forcing << ", h = " << t_end / n
                     << ", lambda h = " << lambda * t_end / n << ", errors " << prev << " -> "
                     << e);
    CHECK(ObservedOrder(prev, e) > lo);
    CHECK(ObservedOrder(prev, e) < hi);
    prev = e;
  }
}

TEST_CASE("ROS2 is second order on y' = -lambda (y - cos t)", "[numerics][ros2]") {
  SECTION("lambda = 1 (non-stiff)") { CheckOrders(1.0, true, 1.0, 20, 4, 1.8, 2.3); }
  SECTION("lambda = 100, stiff regime (lambda h = 20, 10, 5)") {
    CheckOrders(100.0, true, 2.0, 10, 2, 1.8, 2.3);
  }
  SECTION("lambda = 100, asymptotic regime (lambda h <= 0.04)") {
    CheckOrders(100.0, true, 1.0, 2560, 3, 1.8, 2.3);
  }
  SECTION("lambda = 1e4, stiff over the whole range (lambda h = 1000 ... 16)") {
    CheckOrders(1e4, true, 2.0, 20, 6, 1.8, 2.3);
  }
}

TEST_CASE("ROS2 without the forcing term drops to first order on the stiff problem",
          "[numerics][ros2]") {
  // Order reduction (Hairer & Wanner II, IV.7): rate_dphi = 0 leaves an O(h) error for λh ≫ 1.
  CheckOrders(1e4, false, 2.0, 20, 6, 0.9, 1.2);
  const double with = Ros2Error(100.0, true, 0.3, 1.0, 40);
  const double without = Ros2Error(100.0, false, 0.3, 1.0, 40);
  INFO("with " << with << ", without " << without);
  CHECK(without > 10.0 * with);
}

TEST_CASE("ROS2 uses two right-hand-side evaluations per step", "[numerics][ros2]") {
  Forced f{1.0, true};
  std::array<double, 1> y = {0.0};
  Ros2Step<double, 1, 1>(f, 0.0, 0.1, &y);
  CHECK(f.evaluations == 2);
}

TEST_CASE("Woodbury solve equals a dense solve of (I - gamma h sum u v^T) x = b",
          "[numerics][ros2]") {
  constexpr int N = 6, K = 3;
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> dist(-1.0, 1.0);
  for (int trial = 0; trial < 5; ++trial) {
    LowRankJacobian<double, N, K> jac;
    Eigen::Matrix<double, N, N> j = Eigen::Matrix<double, N, N>::Zero();
    const int nz[K] = {4, 2, 3};
    for (int k = 0; k < K; ++k) {
      auto& t = jac.Add();
      for (int i = 0; i < N; ++i) t.u[i] = 3.0 * dist(rng);
      // Distinct sparse v entries.
      std::array<int, N> perm = {0, 1, 2, 3, 4, 5};
      std::shuffle(perm.begin(), perm.end(), rng);
      for (int q = 0; q < nz[k]; ++q) t.AddV(perm[q], 3.0 * dist(rng));
      for (int q = 0; q < t.nz; ++q)
        for (int i = 0; i < N; ++i) j(i, t.idx[q]) += t.u[i] * t.val[q];
    }
    const double gh = 0.7 * idisim::numerics::kRos2Gamma;
    const Eigen::Matrix<double, N, N> w = Eigen::Matrix<double, N, N>::Identity() - gh * j;
    Eigen::Matrix<double, N, 1> b;
    std::array<double, N> x;
    for (int i = 0; i < N; ++i) x[i] = b[i] = dist(rng);
    const Eigen::Matrix<double, N, 1> ref = w.fullPivLu().solve(b);
    WoodburySolver<double, N, K> solver;
    solver.Factor(jac, gh);
    solver.Solve(&x);
    INFO("trial " << trial << ", cond " << w.norm() * w.inverse().norm());
    for (int i = 0; i < N; ++i) CHECK(x[i] == Approx(ref[i]).epsilon(1e-10).margin(1e-12));
    // And the residual of the original system.
    Eigen::Matrix<double, N, 1> xv;
    for (int i = 0; i < N; ++i) xv[i] = x[i];
    CHECK((w * xv - b).norm() < 1e-11 * b.norm() * w.norm() * 10);
  }
}

TEST_CASE("Woodbury solve with no terms is the identity", "[numerics][ros2]") {
  LowRankJacobian<double, 3, 2> jac;
  WoodburySolver<double, 3, 2> solver;
  solver.Factor(jac, 0.1);
  std::array<double, 3> b = {1.0, -2.0, 3.5};
  solver.Solve(&b);
  CHECK(b[0] == 1.0);
  CHECK(b[1] == -2.0);
  CHECK(b[2] == 3.5);
}

TEST_CASE("RK4 is fourth order on y' = y", "[numerics][rk4]") {
  auto rhs = [](double, const std::array<double, 1>& y, std::array<double, 1>* dy) {
    (*dy)[0] = y[0];
  };
  auto err = [&](int n) {
    std::array<double, 1> y = {1.0};
    const double h = 1.0 / n;
    for (int i = 0; i < n; ++i) Rk4Step<double, 1>(rhs, i * h, h, &y);
    return std::fabs(y[0] - std::exp(1.0));
  };
  for (int n : {5, 10, 20, 40}) {
    const double p = ObservedOrder(err(n), err(2 * n));
    INFO("n = " << n << ", order " << p);
    CHECK(p > 3.8);
    CHECK(p < 4.2);
  }
  // Exact on a cubic in t: y' = 3t² + 1.
  auto cubic = [](double t, const std::array<double, 1>&, std::array<double, 1>* dy) {
    (*dy)[0] = 3 * t * t + 1;
  };
  std::array<double, 1> y = {0.0};
  for (int i = 0; i < 4; ++i) Rk4Step<double, 1>(cubic, 0.25 * i, 0.25, &y);
  CHECK(y[0] == Approx(2.0).epsilon(1e-14));
}
