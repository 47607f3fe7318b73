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
#include <type_traits>
#include <utility>

#include "core/scalar.h"

namespace idisim::numerics {

/// A rank-one Jacobian term u vᵀ; v is sparse with at most kMaxNz entries. u is a full vector;
/// optionally (ClearU/SetU) it also lists its nonzero entries, so that the solver visits only
/// those. A u written directly (u_nz = −1) is treated as dense.
template <typename T, int N>
struct RankOneTerm {
  std::array<T, N> u;
  T rate_dphi = T(0.0);  ///< explicit φ-derivative of the rate at fixed state (forcing term)
  static constexpr int kMaxNz = 4;
  int nz = 0;
  std::array<int, kMaxNz> idx{};
  std::array<T, kMaxNz> val{};
  int u_nz = -1;             ///< number of listed nonzero entries of u; −1: u is dense
  std::array<int, N> u_idx;  ///< indices of the nonzero entries of u (first u_nz)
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
  /// Sets u to zero and starts the list of its nonzero entries.
  void ClearU() {
    u.fill(T(0.0));
    u_nz = 0;
  }
  /// Starts the list of nonzero entries without zeroing u: the entries not set afterwards are
  /// unspecified, so such a term may only be used through AddScaledU (a scratch term that is not
  /// part of a Jacobian).
  void StartSparseU() { u_nz = 0; }
  /// Sets the entry i of u (after ClearU; each i at most once).
  void SetU(int i, const T& x) {
    u[i] = x;
    u_idx[u_nz++] = i;
  }
  /// u_i += x, listing entry i if it is not listed yet (after ClearU; a dense u just adds).
  void AddU(int i, const T& x) {
    if (u_nz < 0) {
      u[i] += x;
      return;
    }
    for (int k = 0; k < u_nz; ++k)
      if (u_idx[k] == i) {
        u[i] += x;
        return;
      }
    SetU(i, x);
  }
  /// b += c u, over the nonzero entries of u.
  void AddScaledU(const T& c, std::array<T, N>* b) const {
    if (u_nz < 0) {
      for (int i = 0; i < N; ++i) (*b)[i] += c * u[i];
      return;
    }
    for (int k = 0; k < u_nz; ++k) {
      const int i = u_idx[k];
      (*b)[i] += c * u[i];
    }
  }
};

/// Low-rank Jacobian approximation, up to K terms.
template <typename T, int N, int K>
struct LowRankJacobian {
  std::array<RankOneTerm<T, N>, K> terms;
  int count = 0;
  RankOneTerm<T, N>& Add() { return terms[count++]; }
  /// Empties it for another evaluation (as a new one: no term, each term's v and u lists empty).
  void Reset() {
    for (int k = 0; k < count; ++k) {
      terms[k].nz = 0;
      terms[k].u_nz = -1;
      terms[k].rate_dphi = T(0.0);
    }
    count = 0;
  }
};

/// Solver for W = I − γh Σ u_k v_kᵀ: the k×k capacitance matrix M = I − Vᵀ U is LU-factored
/// once per step (partial pivoting on value parts) and reused for both stages. The loops run
/// over a compile-time size (dispatched on k), so that they unroll.
template <typename T, int N, int K>
class WoodburySolver {
 public:
  void Factor(const LowRankJacobian<T, N, K>& jac, double gamma_h) {
    k_ = jac.count;
    jac_ = &jac;
    gh_ = gamma_h;
    if (k_ > 0) ForSize<1>([this](auto m) { FactorFixed<decltype(m)::value>(); });
  }

  /// Solves W x = b in place.
  void Solve(std::array<T, N>* b) const {
    if (k_ > 0) ForSize<1>([this, b](auto m) { SolveFixed<decltype(m)::value>(b, nullptr, 0.0); });
  }

  /// Solves W x = b + sign·U M d in place for coefficients d of the terms: since W U = U M,
  /// x = W⁻¹ b + sign·U d.
  void Solve(std::array<T, N>* b, const std::array<T, K>& d, double sign) const {
    if (k_ > 0)
      ForSize<1>([this, b, &d, sign](auto m) { SolveFixed<decltype(m)::value>(b, &d, sign); });
  }

  /// c ← M⁻¹ c for coefficients c of the terms (the first k entries).
  void SolveCapacitance(std::array<T, K>* c) const {
    if (k_ > 0)
      ForSize<1>([this, c](auto m) {
        constexpr int kM = decltype(m)::value;
        std::array<T, kM> z;
        for (int i = 0; i < kM; ++i) z[i] = (*c)[perm_[i]];
        LuSolve<kM>(&z);
        for (int i = 0; i < kM; ++i) (*c)[i] = z[i];
      });
  }

 private:
  // Calls f(std::integral_constant<int, k_>) for the current 1 ≤ k_ ≤ K.
  template <int M, typename F>
  void ForSize(const F& f) const {
    if constexpr (M < K) {
      if (k_ != M) {
        ForSize<M + 1>(f);
        return;
      }
    }
    f(std::integral_constant<int, M>());
  }

  template <int M>
  void FactorFixed() {
    const auto& t = jac_->terms;
    for (int i = 0; i < M; ++i) {
      // (Vᵀ U)_ij = v_i · u_j for all j at once, over the sparse v_i.
      std::array<T, M> d;
      d.fill(T(0.0));
      for (int q = 0; q < t[i].nz; ++q) {
        const int iq = t[i].idx[q];
        const T& vq = t[i].val[q];
        for (int j = 0; j < M; ++j) d[j] += vq * t[j].u[iq];
      }
      for (int j = 0; j < M; ++j) lu_[i][j] = (i == j ? T(1.0) : T(0.0)) - gh_ * d[j];
    }
    for (int i = 0; i < M; ++i) perm_[i] = i;
    for (int c = 0; c < M; ++c) {
      int piv = c;
      for (int r = c + 1; r < M; ++r)
        if (std::fabs(Value(lu_[r][c])) > std::fabs(Value(lu_[piv][c]))) piv = r;
      if (piv != c) {
        std::swap(lu_[piv], lu_[c]);
        std::swap(perm_[piv], perm_[c]);
      }
      inv_diag_[c] = 1.0 / lu_[c][c];
      for (int r = c + 1; r < M; ++r) {
        lu_[r][c] *= inv_diag_[c];
        for (int j = c + 1; j < M; ++j) lu_[r][j] -= lu_[r][c] * lu_[c][j];
      }
    }
  }

  // z ← U⁻¹ L⁻¹ z for a right-hand side already in pivot order.
  template <int M>
  void LuSolve(std::array<T, M>* z) const {
    for (int i = 0; i < M; ++i)
      for (int j = 0; j < i; ++j) (*z)[i] -= lu_[i][j] * (*z)[j];
    for (int i = M - 1; i >= 0; --i) {
      for (int j = i + 1; j < M; ++j) (*z)[i] -= lu_[i][j] * (*z)[j];
      (*z)[i] *= inv_diag_[i];
    }
  }

  // W⁻¹ b = b + γh U M⁻¹ Vᵀ b, plus sign·U d if d is given.
  template <int M>
  void SolveFixed(std::array<T, N>* b, const std::array<T, K>* d, double sign) const {
    std::array<T, M> z;
    for (int i = 0; i < M; ++i) z[i] = jac_->terms[perm_[i]].DotV(*b);
    LuSolve<M>(&z);
    for (int j = 0; j < M; ++j) {
      const T c = d ? gh_ * z[j] + sign * (*d)[j] : gh_ * z[j];
      jac_->terms[j].AddScaledU(c, b);
    }
  }

  int k_ = 0;
  double gh_ = 0;
  const LowRankJacobian<T, N, K>* jac_ = nullptr;
  std::array<std::array<T, K>, K> lu_;
  std::array<T, K> inv_diag_;  ///< reciprocals of the pivots (U's diagonal)
  std::array<int, K> perm_;
};

/// ROS2 constants.
constexpr double kRos2Gamma = 1.0 + 0.70710678118654752440;

/// One ROS2 step from a given f(φ_n, y_n) = `f0` and its low-rank Jacobian `jac` (neither depends
/// on h, so a rejected step's retry and the next step's start reuse them). The step's W is factored
/// into `w`, owned by the caller (it refers to `jac`), so that the caller can apply W⁻¹ to an error
/// estimate afterwards. rhs(phi, y, dydphi, nullptr) evaluates f at the second stage.
template <typename T, int N, int K, typename Rhs>
void Ros2StepFrom(Rhs& rhs, double phi, double h, std::array<T, N>* y, const std::array<T, N>& f0,
                  const LowRankJacobian<T, N, K>& jac, WoodburySolver<T, N, K>* w) {
  std::array<T, N> k1 = f0, k2, y1;
  const double gh = kRos2Gamma * h;
  w->Factor(jac, gh);
  // The forcing γh f_φ = U c, c_k = γh ∂r_k/∂φ, enters both stages as W⁻¹ U c = U M⁻¹ c = U d
  // (W U = U M), so it is carried as the k coefficients d and never formed as a vector.
  std::array<T, K> d;
  for (int k = 0; k < K; ++k) d[k] = k < jac.count ? gh * jac.terms[k].rate_dphi : T(0.0);
  w->SolveCapacitance(&d);
  w->Solve(&k1, d, 1.0);
  for (int i = 0; i < N; ++i) y1[i] = (*y)[i] + h * k1[i];
  rhs(phi + h, y1, &k2, static_cast<LowRankJacobian<T, N, K>*>(nullptr));
  for (int i = 0; i < N; ++i) k2[i] -= 2.0 * k1[i];
  w->Solve(&k2, d, -1.0);
  for (int i = 0; i < N; ++i) (*y)[i] += h * (1.5 * k1[i] + 0.5 * k2[i]);
}

/// One ROS2 step. rhs(phi, y, dydphi, jac_or_null) evaluates f and, if jac is non-null, its
/// low-rank Jacobian approximation.
template <typename T, int N, int K, typename Rhs>
void Ros2Step(Rhs& rhs, double phi, double h, std::array<T, N>* y) {
  std::array<T, N> f0;
  LowRankJacobian<T, N, K> jac;
  rhs(phi, *y, &f0, &jac);
  WoodburySolver<T, N, K> w;
  Ros2StepFrom<T, N, K>(rhs, phi, h, y, f0, jac, &w);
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
