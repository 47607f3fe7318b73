// Load torque of the brake/driven machine with a scheduled load change (eq. 11).
// SPDX-License-Identifier: MIT
//
//   T_l(ω, t) = τ(t) + k(t) ω^s                                                             (11)
//   rigid (constant torque):           τ = f(t) T_full,          k = 0
//   linear (generator, electric brake): τ = 0, s = 1, k = f(t) T_full / ω0
//   quadratic (propeller, hydraulic):  τ = 0, s = 2, k = f(t) T_full / ω0²
// so that at the reference speed ω0 every type absorbs f(t) T_full. The load level f(t) goes from
// f0 to f1, starting at t_c: a step (schedule 0) or a ramp over Δt (linear, or smoothstep
// 3u² − 2u³ with zero slope at both ends).
// Ref: Rakopoulos, Giakoumis et al. (1997/98) eq. (11); physics.md §6.4.
// @tparam T double or ceres::Jet.
#pragma once

#include <cmath>
#include <optional>
#include <sstream>
#include <string>

#include "core/scalar.h"
#include "core/units.h"

namespace idisim::dynamics {

/// Load law of (11).
enum class LoadType {
  kRigid,      ///< τ ≠ 0, k = 0 (constant torque)
  kLinear,     ///< τ = 0, s = 1 (generator, electric/eddy-current brake)
  kQuadratic,  ///< τ = 0, s = 2 (propeller, hydraulic brake)
};

/// Shape of the load-level ramp between t_c and t_c + Δt.
enum class RampShape {
  kLinear,      ///< u = (t − t_c)/Δt
  kSmoothStep,  ///< 3u² − 2u³ (smooth start and end)
};

/// Load torque with a scheduled change of level. Time t is the transient's time [s].
template <typename T>
struct LoadParams {
  LoadType type;            ///< load law. Default kRigid [E].
  T full_load_torque_nm;    ///< T_full [N m], ≥ 0: full-load brake torque at ω0 (all cylinders).
                            ///< Default 24 N m [D] (physics.md §6.4, E-6 single cylinder).
  T reference_speed_rad_s;  ///< ω0 [rad/s], > 0: speed at which the level is defined.
                            ///< Default 157.08 rad/s = 1500 rpm [B].
  T initial_fraction;  ///< f0 [-], ≥ 0: level before the change. Default 0.15 [B] (spec §6).
  T final_fraction;    ///< f1 [-], ≥ 0: level after the change. Default 0.75 [E].
  T change_start_s;    ///< t_c [s]: time the change begins. Default 0.
  T schedule_s;        ///< Δt [s], ≥ 0: duration of the change; 0 = step. Default 0 [B].
  RampShape ramp;      ///< ramp shape for Δt > 0. Default kLinear.

  template <typename U>
  LoadParams<U> Cast() const {
    return {type,
            U(full_load_torque_nm),
            U(reference_speed_rad_s),
            U(initial_fraction),
            U(final_fraction),
            U(change_start_s),
            U(schedule_s),
            ramp};
  }
};

/// Defaults: rigid load, 24 N m full load at 1500 rpm, step 15 % → 75 % at t = 0.
template <typename T>
LoadParams<T> DefaultLoadParams() {
  return {LoadType::kRigid, T(24.0), T(units::RpmToRadS(1500.0)), T(0.15), T(0.75),
          T(0.0),           T(0.0),  RampShape::kLinear};
}

inline std::optional<std::string> Validate(const LoadParams<double>& l) {
  std::ostringstream m;
  auto nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  if (!nonneg(l.full_load_torque_nm)) {
    m << "full_load_torque_nm = " << l.full_load_torque_nm
      << ": violated constraint full_load_torque_nm >= 0";
  } else if (!(std::isfinite(l.reference_speed_rad_s) && l.reference_speed_rad_s > 0.0)) {
    m << "reference_speed_rad_s = " << l.reference_speed_rad_s
      << ": violated constraint reference_speed_rad_s > 0";
  } else if (!nonneg(l.initial_fraction)) {
    m << "initial_fraction = " << l.initial_fraction
      << ": violated constraint initial_fraction >= 0";
  } else if (!nonneg(l.final_fraction)) {
    m << "final_fraction = " << l.final_fraction << ": violated constraint final_fraction >= 0";
  } else if (!std::isfinite(l.change_start_s)) {
    m << "change_start_s = " << l.change_start_s << ": violated constraint finite";
  } else if (!nonneg(l.schedule_s)) {
    m << "schedule_s = " << l.schedule_s << ": violated constraint schedule_s >= 0";
  } else {
    return std::nullopt;
  }
  return m.str();
}

/// Load level f(t) [-]: f0 for t < t_c; f1 for t ≥ t_c + Δt (a step at t_c when Δt = 0);
/// in between the ramp (linear or smoothstep).
template <typename T>
T LoadFraction(const LoadParams<T>& l, double t_s) {
  if (t_s < Value(l.change_start_s)) return l.initial_fraction;
  if (!(Value(l.schedule_s) > 0.0) || t_s >= Value(l.change_start_s + l.schedule_s)) {
    return l.final_fraction;
  }
  T u = (t_s - l.change_start_s) / l.schedule_s;
  if (l.ramp == RampShape::kSmoothStep) u = u * u * (3.0 - 2.0 * u);
  return l.initial_fraction + (l.final_fraction - l.initial_fraction) * u;
}

/// Coefficients of (11) at time t: T_l = tau + k ω^s.
template <typename T>
struct LoadLaw {
  T tau_nm;  ///< τ [N m]
  T k;       ///< k [N m (s/rad)^s]
  int s;     ///< exponent s: 0 (rigid), 1, 2
};

template <typename T>
LoadLaw<T> LoadLawAt(const LoadParams<T>& l, double t_s) {
  const T level = LoadFraction(l, t_s) * l.full_load_torque_nm;
  switch (l.type) {
    case LoadType::kLinear:
      return {T(0.0), level / l.reference_speed_rad_s, 1};
    case LoadType::kQuadratic:
      return {T(0.0), level / (l.reference_speed_rad_s * l.reference_speed_rad_s), 2};
    case LoadType::kRigid:
    default:
      return {level, T(0.0), 0};
  }
}

/// Load torque T_l(ω, t) [N m] (11), opposing rotation; ω [rad/s], t [s]. For the quadratic law
/// ω² is evaluated as ω|ω| (identical for ω ≥ 0, keeps opposing rotation if ω < 0).
template <typename T, typename W>
W LoadTorque(const LoadParams<T>& l, const W& omega, double t_s) {
  using std::abs;
  const LoadLaw<T> law = LoadLawAt(l, t_s);
  switch (law.s) {
    case 1:
      return W(law.k) * omega;
    case 2:
      return W(law.k) * omega * abs(omega);
    default:
      return W(law.tau_nm);
  }
}

/// ∂T_l/∂ω [N m s/rad] (0, k, 2k|ω|): the load's contribution to the speed loop's damping.
template <typename T, typename W>
W LoadTorqueSlope(const LoadParams<T>& l, const W& omega, double t_s) {
  using std::abs;
  const LoadLaw<T> law = LoadLawAt(l, t_s);
  switch (law.s) {
    case 1:
      return W(law.k);
    case 2:
      return 2.0 * W(law.k) * abs(omega);
    default:
      return W(0.0);
  }
}

}  // namespace idisim::dynamics
