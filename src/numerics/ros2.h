// Two-stage Rosenbrock-W method ROS2 (order 2 for any Jacobian approximation) with a
// low-rank-plus-identity Jacobian, solved by the Woodbury identity.
// SPDX-License-Identifier: MIT
//
//   W = I − γ h J,   J ≈ Σ_k u_k v_kᵀ  (rank ≤ K),   γ = 1 + 1/√2
//   W k1 = f(φ_n, y_n) + γ h f_φ
//   W k2 = f(φ_n + h, y_n + h k1) − 2 k1 − γ h f_φ
//   y_{n+1} = y_n + (3/2) h k1 + (1/2) h k2
// Ref: Verwer, Spee, Blom, Hundsdorfer, SIAM J. Sci. Comput. 20 (1999) 1456–1480 (ROS2).
// W⁻¹ b = b + U (I − Vᵀ U)⁻¹ Vᵀ b with U = γ h [u_k], V = [v_k] (Woodbury).
// The stiff couplings of idisim's cycle (throat and valve flows, the Whitehouse–Way reaction) each
// enter the right-hand side through one scalar rate, so their Jacobian is exactly such a sum.
// f_φ ≈ Σ_k u_k ∂r_k/∂φ is the explicit crank-angle derivative of those rates (the piston
// forcing of the throat and valve flows). Without it the method drops to first order on this
// forced stiff problem (order reduction; Hairer & Wanner, Solving ODEs II, §IV.7).
// @tparam T double or ceres::Jet.
#pragma once

#include <array>
#include <cmath>

#include "core/scalar.h"

namespace idisim::numerics {

/// A rank-one Jacobian term u vᵀ; v is sparse with at most kMaxNz entries.
template <typename T, int N>
struct RankOneTerm {
  std::array<T, N> u;
  T rate_dphi = T(0.0);  ///< explicit φ-derivative of the rate at fixed state (forcing term)
  static constexpr int kMaxNz = 4;
  int nz = 0;
  std::array<int, kMaxNz> idx{};
  std::array<T, kMaxNz> val{};
  void AddV(int i, const T& x) {
    idx[nz] = i;
    val[nz] = x;
    ++nz;
  }
  T DotV(const std::array<T, N>& b) const {
    T s = T(0.0);
    for (int k = 0; k < nz; ++k) s += val[k] * b[idx[k]];
    return s;
  }
};

/// Low-rank Jacobian approximation, up to K terms.
template <typename T, int N, int K>
struct LowRankJacobian {
  std::array<RankOneTerm<T, N>, K> terms;
  int count = 0;
  RankOneTerm<T, N>& Add() { return terms[count++]; }
};

/// Solver for W = I − γh Σ u_k v_kᵀ: the k×k capacitance matrix M = I − Vᵀ U is LU-factored
/// once per step (partial pivoting on value parts) and reused for both stages.
template <typename T, int N, int K>
class WoodburySolver {
 public:
  void Factor(const LowRankJacobian<T, N, K>& jac, double gamma_h) {
    k_ = jac.count;
    jac_ = &jac;
    gh_ = gamma_h;
    for (int i = 0; i < k_; ++i)
      for (int j = 0; j < k_; ++j)
        lu_[i][j] = (i == j ? T(1.0) : T(0.0)) - gamma_h * jac.terms[i].DotV(jac.terms[j].u);
    for (int i = 0; i < k_; ++i) perm_[i] = i;
    for (int c = 0; c < k_; ++c) {
      int piv = c;
      for (int r = c + 1; r < k_; ++r)
        if (std::fabs(Value(lu_[r][c])) > std::fabs(Value(lu_[piv][c]))) piv = r;
      if (piv != c) {
        std::swap(lu_[piv], lu_[c]);
        std::swap(perm_[piv], perm_[c]);
      }
      for (int r = c + 1; r < k_; ++r) {
        lu_[r][c] /= lu_[c][c];
        for (int j = c + 1; j < k_; ++j) lu_[r][j] -= lu_[r][c] * lu_[c][j];
      }
    }
  }

  /// Solves W x = b in place.
  void Solve(std::array<T, N>* b) const {
    if (k_ == 0) return;
    std::array<T, K> z;
    for (int i = 0; i < k_; ++i) z[i] = jac_->terms[perm_[i]].DotV(*b);
    for (int i = 0; i < k_; ++i)
      for (int j = 0; j < i; ++j) z[i] -= lu_[i][j] * z[j];
    for (int i = k_ - 1; i >= 0; --i) {
      for (int j = i + 1; j < k_; ++j) z[i] -= lu_[i][j] * z[j];
      z[i] /= lu_[i][i];
    }
    for (int j = 0; j < k_; ++j) {
      const T c = gh_ * z[j];
      const auto& u = jac_->terms[j].u;
      for (int i = 0; i < N; ++i) (*b)[i] += c * u[i];
    }
  }

 private:
  int k_ = 0;
  double gh_ = 0;
  const LowRankJacobian<T, N, K>* jac_ = nullptr;
  std::array<std::array<T, K>, K> lu_;
  std::array<int, K> perm_;
};

/// ROS2 constants.
constexpr double kRos2Gamma = 1.0 + 0.70710678118654752440;

/// One ROS2 step. rhs(phi, y, dydphi, jac_or_null) evaluates f and, if jac is non-null, its
/// low-rank Jacobian approximation.
template <typename T, int N, int K, typename Rhs>
void Ros2Step(Rhs& rhs, double phi, double h, std::array<T, N>* y) {
  std::array<T, N> k1, k2, y1;
  LowRankJacobian<T, N, K> jac;
  rhs(phi, *y, &k1, &jac);
  WoodburySolver<T, N, K> w;
  const double gh = kRos2Gamma * h;
  w.Factor(jac, gh);
  std::array<T, N> ft;
  ft.fill(T(0.0));
  for (int k = 0; k < jac.count; ++k) {
    const T c = gh * jac.terms[k].rate_dphi;
    for (int i = 0; i < N; ++i) ft[i] += c * jac.terms[k].u[i];
  }
  for (int i = 0; i < N; ++i) k1[i] += ft[i];
  w.Solve(&k1);
  for (int i = 0; i < N; ++i) y1[i] = (*y)[i] + h * k1[i];
  rhs(phi + h, y1, &k2, static_cast<LowRankJacobian<T, N, K>*>(nullptr));
  for (int i = 0; i < N; ++i) k2[i] -= 2.0 * k1[i] + ft[i];
  w.Solve(&k2);
  for (int i = 0; i < N; ++i) (*y)[i] += h * (1.5 * k1[i] + 0.5 * k2[i]);
}

/// Classical RK4 step (reference integrator for the convergence study and tests).
template <typename T, int N, typename Rhs>
void Rk4Step(Rhs& rhs, double phi, double h, std::array<T, N>* y) {
  std::array<T, N> k1, k2, k3, k4, t;
  rhs(phi, *y, &k1);
  for (int i = 0; i < N; ++i) t[i] = (*y)[i] + 0.5 * h * k1[i];
  rhs(phi + 0.5 * h, t, &k2);
  for (int i = 0; i < N; ++i) t[i] = (*y)[i] + 0.5 * h * k2[i];
  rhs(phi + 0.5 * h, t, &k3);
  for (int i = 0; i < N; ++i) t[i] = (*y)[i] + h * k3[i];
  rhs(phi + h, t, &k4);
  for (int i = 0; i < N; ++i) (*y)[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

}  // namespace idisim::numerics
