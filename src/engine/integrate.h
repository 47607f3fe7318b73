// One engine cycle integrated at a fixed crank-angle step (scalar-generic).
// SPDX-License-Identifier: MIT
//
// The cycle starts at IVC and spans 4π. At the step that contains the dynamic start of injection
// the gas density of the injection chamber is sampled for the Hiroyasu SMD and held for the rest
// of the cycle: K1 = K1_0 (SMD_0/SMD)² · {transient factor} (eqs. 4–5).
// @tparam T double or ceres::Jet.
#pragma once

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "combustion/injection.h"
#include "combustion/whitehouse_way.h"
#include "core/cycle_angle.h"
#include "engine/cycle.h"

namespace idisim::engine {

/// Angle of IVC in the cycle frame [−2π, 2π) [rad].
inline double IvcAngle(const ModelConfig& p) { return ToTdcFrame(p.intake.Closes()); }

/// Number of fixed steps per cycle and the step [rad] (720° divided evenly).
inline int StepsPerCycle(double step_rad) {
  const int n = static_cast<int>(std::lround(4.0 * kPi / step_rad));
  return n < 8 ? 8 : n;
}

/// Uniform grid of n steps over one cycle from phi0.
inline std::vector<double> UniformGrid(double phi0, int n) {
  std::vector<double> g(n + 1);
  const double h = 4.0 * kPi / n;
  for (int i = 0; i <= n; ++i) g[i] = phi0 + i * h;
  return g;
}

/// The fixed crank-angle grid of one cycle from IVC: the fine step inside the combustion window
/// [window_start, window_end] and the coarse step elsewhere, each segment divided evenly. The grid
/// depends only on the numerics settings and valve timing, never on the state, so the residual of
/// a calibration stays smooth in the parameters.
/// `phi0` is where the cycle starts: IVC unless given (a later start with the valves closed, as a
/// calibration with a free intake timing offset uses).
inline std::vector<double> CycleGrid(const ModelConfig& p, double phi0) {
  const double phi_end = phi0 + 4.0 * kPi;
  const auto& nm = p.numerics;
  // Window in the cycle frame [phi0, phi0 + 4π).
  double ws = nm.window_start_rad, we = nm.window_end_rad;
  WrapIntervalToCycle(&ws, &we, phi0);
  std::vector<double> g{phi0};
  auto segment = [&](double a, double b, double step) {
    if (b <= a + 1e-12) return;
    const int n = std::max(1, static_cast<int>(std::lround((b - a) / step)));
    for (int i = 1; i <= n; ++i) g.push_back(i == n ? b : a + (b - a) * i / n);
  };
  if (we <= phi_end) {
    segment(phi0, ws, nm.coarse_step_rad);
    segment(ws, we, nm.step_rad);
    segment(we, phi_end, nm.coarse_step_rad);
  } else {  // window wraps over IVC: not expected for the usual timings
    segment(phi0, phi_end, nm.step_rad);
  }
  return g;
}
inline std::vector<double> CycleGrid(const ModelConfig& p) { return CycleGrid(p, IvcAngle(p)); }

/// Builds the per-cycle conditions: dynamic SOI = static timing + timing offset + ω·delay,
/// duration from fuel.
inline CycleConditions MakeConditions(const ModelConfig& p, double omega, double fuel_kg,
                                      double previous_fuel_kg, double exhaust_y) {
  CycleConditions c;
  c.omega_rad_s = omega;
  c.fuel_kg = fuel_kg;
  c.previous_fuel_kg = previous_fuel_kg;
  c.intake = ReservoirState{p.boundary.p_intake_pa, p.boundary.t_intake_k, 0.0};
  c.exhaust = ReservoirState{p.boundary.p_exhaust_pa, p.boundary.t_exhaust_k, exhaust_y};
  c.crankcase_pa = p.boundary.p_crankcase_pa;
  const auto& inj = p.injection;
  const double start = inj.static_timing_rad + inj.timing_offset_rad + omega * inj.delay_s;
  double frac = inj.full_load_fuel_kg > 0 ? fuel_kg / inj.full_load_fuel_kg : 1.0;
  if (frac < 1e-3) frac = 1e-3;
  const double duration = inj.duration_full_load_rad * std::pow(frac, inj.duration_exponent);
  c.injection = combustion::MakeInjectionEvent(start, duration, inj.shape_n);
  return c;
}

/// Advances the cycle state one fixed step at a time, holding what the cycle remembers
/// (CycleMemory: the K1 factor, with the SMD sampled at the start of injection, and the state at
/// IVC, taken at the first step). One stepper per cycle; the conditions may change between steps
/// (the transient sets the fuel at the static injection event and the speed every step), but
/// must not be changed by the caller after the start of injection has been passed in the same
/// cycle.
template <typename T>
class CycleStepper {
 public:
  CycleStepper(const CycleModel<T>& model, const CycleConditions& cond)
      : model_(model), cond_(cond) {
    Restart(cond);
  }

  /// A stepper of `model` in the state of `other` (same cycle position, conditions and memory):
  /// hands a running cycle over to another model of the same engine.
  CycleStepper(const CycleModel<T>& model, const CycleStepper& other)
      : model_(model),
        cond_(other.cond_),
        mem_(other.mem_),
        sampled_(other.sampled_),
        started_(other.started_) {}

  /// Sets new conditions for the following steps (e.g. a new ω); recomputes the transient K1
  /// factor from the fuel unless the start of injection has already been sampled.
  void SetConditions(const CycleConditions& cond) {
    cond_ = cond;
    model_.Prepare(&cond_);
    if (!sampled_) mem_.k1_factor = T(TransientFactor());
  }
  /// Sets ω only (the reservoirs and fuel stay): the per-step update of a transient.
  void SetSpeed(double omega_rad_s) { cond_.omega_rad_s = omega_rad_s; }
  /// Sets the reservoir states (a manifold's state at the start of a step).
  void SetReservoirs(const ReservoirState& intake, const ReservoirState& exhaust) {
    cond_.intake = intake;
    cond_.exhaust = exhaust;
    if (!cond_.intake.prepared) model_.Prepare(&cond_.intake);
    if (!cond_.exhaust.prepared) model_.Prepare(&cond_.exhaust);
  }
  /// Starts a new cycle (the next step is at IVC).
  void Restart(const CycleConditions& cond) {
    cond_ = cond;
    model_.Prepare(&cond_);
    sampled_ = false;
    started_ = false;
    mem_.k1_factor = T(TransientFactor());
  }

  const CycleConditions& conditions() const { return cond_; }
  const CycleMemory<T>& memory() const { return mem_; }
  const T& k1_factor() const { return mem_.k1_factor; }

  /// What a step changes besides the state (the memory and where the cycle is): saved before a
  /// trial step of the error-controlled integration and restored if the step is rejected.
  struct Checkpoint {
    CycleMemory<T> mem;
    bool sampled = false, started = false;
  };
  Checkpoint Save() const { return Checkpoint{mem_, sampled_, started_}; }
  void Restore(const Checkpoint& c) {
    mem_ = c.mem;
    sampled_ = c.sampled;
    started_ = c.started;
  }

  /// One ROS2 step from phi to phi + h.
  void Step(double phi, double h, CycleState<T>* y) {
    if (!started_) Start(phi, *y);
    CycleState<T> f0;
    CycleJacobian<T> jac;
    model_.Rhs(phi, *y, cond_, mem_, &f0, &jac, nullptr);
    numerics::WoodburySolver<T, kStateSize, kMaxJacobianTerms> w;
    StepFrom(phi, h, y, f0, jac, &w);
  }

  /// f(φ, y) and its low-rank Jacobian with the memory in force (the first call of a cycle takes
  /// the IVC state, as the first Step does).
  void Evaluate(double phi, const CycleState<T>& y, CycleState<T>* f, CycleJacobian<T>* jac) {
    if (!started_) Start(phi, y);
    jac->Reset();
    model_.Rhs(phi, y, cond_, mem_, f, jac, nullptr);
  }

  /// One ROS2 step from phi to phi + h from f0 = f(φ, y) and its Jacobian (Evaluate); the step's
  /// factored W is left in `w` (numerics::Ros2StepFrom).
  void StepFrom(double phi, double h, CycleState<T>* y, const CycleState<T>& f0,
                const CycleJacobian<T>& jac,
                numerics::WoodburySolver<T, kStateSize, kMaxJacobianTerms>* w) {
    const auto& inj = model_.config().injection;
    const double soi = cond_.injection.start_rad;
    const bool scale_smd = inj.smd_scaling && cond_.fuel_kg > 0;
    const bool crosses = !sampled_ && scale_smd && soi < phi + h && soi >= phi - 1e-12;
    T rho0 = T(0.0);
    if (crosses) rho0 = Density(phi, *y);
    auto rhs = [&](double ph, const CycleState<T>& s, CycleState<T>* dy, CycleJacobian<T>* jc) {
      model_.Rhs(ph, s, cond_, mem_, dy, jc, nullptr);
    };
    numerics::Ros2StepFrom<T, kStateSize, kMaxJacobianTerms>(rhs, phi, h, y, f0, jac, w);
    if (crosses) {
      // ρ_g at the start of injection, interpolated within the step (keeps the K1 factor
      // second-order accurate in h). The preparation rate in this first step is negligible
      // (M_i ∝ (φ − φ_s)^n), so applying the factor from the next step on is consistent.
      sampled_ = true;
      const T rho1 = Density(phi + h, *y);
      const T rho = rho0 + (rho1 - rho0) * ((soi - phi) / h);
      const double v_tot_mm3 = cond_.fuel_kg / inj.fuel_density_kg_m3 / units::kM3PerMm3;
      const T smd =
          combustion::SauterMeanDiameterUm(inj.smd_coefficient, inj.delta_p_mpa, rho, v_tot_mm3);
      const T ratio = inj.smd_reference_um / smd;
      mem_.k1_factor = mem_.k1_factor * ratio * ratio;
    }
  }

 private:
  double TransientFactor() const {
    const auto& inj = model_.config().injection;
    return combustion::TransientK1Factor(inj.c_comb, cond_.fuel_kg, cond_.previous_fuel_kg,
                                         inj.full_load_fuel_kg);
  }
  /// The cylinder state at the first step of the cycle (IVC): the motored reference.
  void Start(double phi, const CycleState<T>& y) {
    started_ = true;
    const T vm = geometry::MainVolume(model_.cylinder().geometry, phi);
    const ChamberProps<T> cm = model_.Props(y, kMain, vm);
    mem_.ivc_p = cm.p;
    mem_.ivc_temp = cm.temp;
    mem_.ivc_volume = vm + model_.PrechamberVolume();
  }
  T Density(double phi, const CycleState<T>& s) const {
    const bool pre = model_.HasPrechamber();
    const int base = pre ? kPre : kMain;
    const T vol =
        pre ? model_.PrechamberVolume() : geometry::MainVolume(model_.cylinder().geometry, phi);
    return s[base + kMass] * (1.0 / vol);
  }

  const CycleModel<T>& model_;
  CycleConditions cond_;
  CycleMemory<T> mem_;
  bool sampled_ = false;
  bool started_ = false;
};

/// Integrates one cycle over `grid`. obs(i, phi, y, memory) is called at every grid point,
/// i = 0..n, with the cycle memory in force from that point on (at i = 0 before the IVC state
/// is taken). Returns the K1 factor that was applied.
template <typename T, typename Obs>
T IntegrateCycle(const CycleModel<T>& model, const CycleConditions& cond,
                 const std::vector<double>& grid, CycleState<T>* y, Obs&& obs) {
  const int n = static_cast<int>(grid.size()) - 1;
  CycleStepper<T> stepper(model, cond);
  obs(0, grid[0], *y, stepper.memory());
  for (int i = 0; i < n; ++i) {
    stepper.Step(grid[i], grid[i + 1] - grid[i], y);
    obs(i + 1, grid[i + 1], *y, stepper.memory());
  }
  return stepper.k1_factor();
}

/// Uniform-step variant: n steps of h from phi0.
template <typename T, typename Obs>
T IntegrateCycle(const CycleModel<T>& model, const CycleConditions& cond, double phi0, int n,
                 double h, CycleState<T>* y, Obs&& obs) {
  std::vector<double> grid(n + 1);
  for (int i = 0; i <= n; ++i) grid[i] = phi0 + i * h;
  return IntegrateCycle(model, cond, grid, y, std::forward<Obs>(obs));
}

/// What the error-controlled integration of one cycle did.
struct AdaptiveStepStats {
  int accepted = 0;          ///< accepted steps
  int rejected = 0;          ///< rejected trial steps (each one more step's work)
  double min_step_rad = 0;   ///< smallest accepted step that was not cut by an event [rad]
  double max_step_rad = 0;   ///< largest accepted step [rad]
  bool record_ends = false;  ///< set by the caller: list every accepted step's end in `ends`
  std::vector<double> ends;  ///< the accepted steps' ends [rad], if record_ends
};

/// Limits of the error-controlled steps [rad]: the step never exceeds kMaxAdaptiveStepRad, so the
/// valve-lift and flow shapes between events are always sampled; below kMinAdaptiveStepRad a step
/// is accepted whatever its error estimate (a diverging cycle still ends, and is reported so by
/// its non-finite state).
constexpr double kMaxAdaptiveStepRad = 6.0 * kPi / 180.0;
constexpr double kMinAdaptiveStepRad = 1e-3 * kPi / 180.0;
constexpr double kFirstAdaptiveStepRad = 1.0 * kPi / 180.0;

/// The angles inside (phi0, phi0 + 4π) that an error-controlled step lands on exactly, sorted:
/// where the valve lifts start, change law (1/6 and 5/6 of the event) and end, and the dynamic
/// start of injection (the rate starts as (φ − φ_s)^n, and the spray's density is sampled there).
inline std::vector<double> CycleBreakpoints(const ModelConfig& p, const CycleConditions& cond,
                                            double phi0) {
  std::vector<double> b;
  const double end = phi0 + 4.0 * kPi;
  auto add = [&](double phi) {
    const double w = WrapToCycle(phi, phi0);
    if (w > phi0 + 1e-9 && w < end - 1e-9) b.push_back(w);
  };
  if (cond.gas_exchange)
    for (const gas_exchange::Valve* v : {&p.intake, &p.exhaust}) {
      const double dur = v->close_rad - v->open_rad;
      for (double f : {0.0, 1.0 / 6.0, 5.0 / 6.0, 1.0}) add(v->Opens() + f * dur);
    }
  if (cond.fuel_kg > 0) add(cond.injection.start_rad);
  std::sort(b.begin(), b.end());
  b.push_back(end);
  return b;
}

/// Integrates one cycle with error-controlled steps (double only: the steps follow the state's
/// values, so a Jet's derivatives would not be those of a smooth residual; calibrations keep the
/// fixed grid).
///
/// Error estimate: after a step [φ_n, φ_n + h], f_{n+1} = f(y_{n+1}) is evaluated (it is the next
/// step's first stage, so an accepted step costs what a fixed one does) and the step's defect
/// against the trapezoidal rule, d = y_{n+1} − y_n − h (f_n + f_{n+1})/2, which is O(h³) like
/// ROS2's local error, is filtered through the step's W = I − γhJ (Shampine's filter: est = W⁻¹ d,
/// so that the stiff components, where d overstates the error by |hλ|/2, do not force small
/// steps). Every component is held to |est_i| ≤ rtol (|y_i| + s_i), with s_i the scale of its
/// kind: the trapped mass, the fuel, the temperature and the internal energy at the cycle's start,
/// 1 for the ignition integrals. A failed step is retried with h · max(0.2, 0.9 err^(−1/3)); after
/// an accepted one the step grows by at most 2×. Steps land on CycleBreakpoints and never exceed
/// kMaxAdaptiveStepRad.
/// obs(i, phi, y, memory) is called at every point of `out_grid` as IntegrateCycle calls it; points
/// between step ends get the step's cubic Hermite interpolant (its ends and f at both), so the
/// observers (traces, p_max, the work at BDC) see the fixed grid's angles. Returns the K1 factor
/// that was applied.
template <typename Obs>
double IntegrateCycleAdaptive(const CycleModel<double>& model, const CycleConditions& cond,
                              const std::vector<double>& out_grid, double rtol,
                              CycleState<double>* y, Obs&& obs,
                              AdaptiveStepStats* stats = nullptr) {
  using State = CycleState<double>;
  const int n_out = static_cast<int>(out_grid.size()) - 1;
  const double phi0 = out_grid.front();
  const double phi_end = out_grid.back();
  const std::vector<double> breaks = CycleBreakpoints(model.config(), cond, phi0);
  CycleStepper<double> stepper(model, cond);

  // Error scales of each component's kind, from the state at the cycle's start.
  State scale;
  {
    const double vm = geometry::MainVolume(model.cylinder().geometry, phi0);
    const ChamberProps<double> c = model.Props(*y, kMain, vm);
    const double m = (*y)[kMain + kMass] + (model.HasPrechamber() ? (*y)[kPre + kMass] : 0.0);
    const double fuel = std::max(cond.fuel_kg, 1e-3 * m);
    const double energy = m * c.cv * c.temp;
    scale.fill(m);
    for (int b : {kMain, kPre}) {
      scale[b + kTemp] = c.temp;
      for (int i = kFuelIn; i <= kFuelPrep; ++i) scale[b + i] = fuel;
    }
    for (int i : {kWork, kHeatMain, kHeatPre, kCombMain, kCombPre, kEnthIn, kEnthEx, kCreviceEnth,
                  kBlowByEnth})
      scale[i] = energy;
    scale[kFuelInjected] = fuel;
    scale[kIgnitionMain] = scale[kIgnitionPre] = 1.0;
  }

  obs(0, phi0, *y, stepper.memory());
  int next_out = 1;
  // Output points in (phi_a, phi_b] of an accepted step, from its Hermite interpolant.
  auto emit = [&](double phi_a, const State& y_a, const State& f_a, const CycleMemory<double>& m_a,
                  double phi_b, const State& y_b, const State& f_b,
                  const CycleMemory<double>& m_b) {
    const double h = phi_b - phi_a;
    while (next_out <= n_out && out_grid[next_out] <= phi_b + 1e-12) {
      const double phi = out_grid[next_out];
      const double t = std::clamp((phi - phi_a) / h, 0.0, 1.0);
      if (t >= 1.0 - 1e-12) {
        obs(next_out, phi, y_b, m_b);
      } else {
        const double t2 = t * t, t3 = t2 * t;
        const double h00 = 2 * t3 - 3 * t2 + 1, h10 = t3 - 2 * t2 + t, h01 = -2 * t3 + 3 * t2,
                     h11 = t3 - t2;
        State yi;
        for (int i = 0; i < kStateSize; ++i)
          yi[i] = h00 * y_a[i] + h10 * h * f_a[i] + h01 * y_b[i] + h11 * h * f_b[i];
        obs(next_out, phi, yi, m_a);
      }
      ++next_out;
    }
  };

  AdaptiveStepStats st;
  st.record_ends = stats && stats->record_ends;
  double phi = phi0, h = kFirstAdaptiveStepRad;
  std::size_t ib = 0;
  State f, f_next, y_try, est;
  // The Jacobian at the step's start and at its end: the end's becomes the next start's by
  // swapping which is which (no copy on the step's path).
  CycleJacobian<double> jacs[2];
  int at_start = 0;
  numerics::WoodburySolver<double, kStateSize, kMaxJacobianTerms> w;
  stepper.Evaluate(phi, *y, &f, &jacs[at_start]);
  while (phi < phi_end - 1e-12) {
    while (ib + 1 < breaks.size() && breaks[ib] <= phi + 1e-12) ++ib;
    const double to_break = breaks[ib] - phi;
    h = std::min(h, kMaxAdaptiveStepRad);
    // A step the controller asks for beyond the next event ends on it (cut short); one that
    // would leave less than a fifth of itself before the event is split into two equal halves
    // of the rest instead (never longer than asked for).
    bool cut = false;
    double h_try = h;
    if (h >= to_break * (1.0 - 1e-9)) {
      cut = h > to_break;
      h_try = to_break;
    } else if (to_break < 1.2 * h) {
      h_try = 0.5 * to_break;
    }
    const bool on_break = h_try == to_break;
    const double phi_next = on_break ? breaks[ib] : phi + h_try;
    const auto saved = stepper.Save();
    y_try = *y;
    stepper.StepFrom(phi, phi_next - phi, &y_try, f, jacs[at_start], &w);
    stepper.Evaluate(phi_next, y_try, &f_next, &jacs[1 - at_start]);
    for (int i = 0; i < kStateSize; ++i)
      est[i] = y_try[i] - (*y)[i] - 0.5 * (phi_next - phi) * (f[i] + f_next[i]);
    w.Solve(&est);
    // A non-finite component (a trial step too long for the state, e.g. a negative temperature)
    // is a failed step, retried shorter.
    double err = 0;
    bool finite = true;
    for (int i = 0; i < kStateSize && finite; ++i) {
      const double r = std::fabs(est[i]) / (rtol * (std::fabs(y_try[i]) + scale[i]));
      finite = std::isfinite(r) && std::isfinite(y_try[i]);
      err = finite ? std::max(err, r) : 1e10;
    }
    const double factor = err > 0 ? 0.9 / std::cbrt(err) : 2.0;
    if (err > 1.0 && h_try > kMinAdaptiveStepRad) {
      stepper.Restore(saved);
      ++st.rejected;
      h = std::max(kMinAdaptiveStepRad, h_try * std::max(0.2, factor));
      continue;
    }
    ++st.accepted;
    if (st.record_ends) st.ends.push_back(phi_next);
    if (!cut) st.min_step_rad = st.min_step_rad == 0 ? h_try : std::min(st.min_step_rad, h_try);
    st.max_step_rad = std::max(st.max_step_rad, h_try);
    emit(phi, *y, f, saved.mem, phi_next, y_try, f_next, stepper.memory());
    phi = phi_next;
    *y = y_try;
    f = f_next;
    at_start = 1 - at_start;
    // A state that is not finite even at the smallest step: the cycle diverged. It ends here
    // with that state, as a fixed-grid cycle ends with it (the caller reports the divergence).
    if (!finite) break;
    // The next step: this one's grown by the controller (at most 2×, never below the smallest
    // step); after a step cut short by an event, the step the controller asked for.
    if (!cut) h = std::max(kMinAdaptiveStepRad, h_try * std::min(2.0, factor));
  }
  if (stats) *stats = std::move(st);
  return stepper.k1_factor();
}

/// Start of a cycle at IVC: the fuel pools of both chambers and the accumulators are reset; the
/// gas state carries over. Unburnt fuel left from the previous cycle is counted as combustion
/// inefficiency of that cycle.
template <typename T>
void ResetForNewCycle(CycleState<T>* y) {
  for (int b : {kMain, kPre})
    for (int i = kFuelIn; i <= kFuelPrep; ++i) (*y)[b + i] = T(0.0);
  for (int i = kWork; i < kStateSize; ++i) (*y)[i] = T(0.0);
}

/// Initial state at IVC: both chambers at (p, T) with products fraction y_res.
template <typename T>
CycleState<T> InitialState(const CycleModel<T>& model, double phi, const T& p_pa, const T& t_k,
                           const T& y_res) {
  CycleState<T> s;
  s.fill(T(0.0));
  const T r = model.gas().GasConstant(y_res);
  const T vm = geometry::MainVolume(model.cylinder().geometry, phi);
  s[kMain + kMass] = p_pa * vm * (1.0 / (r * t_k));
  s[kMain + kTemp] = t_k;
  s[kMain + kBurned] = y_res * s[kMain + kMass] * (1.0 / model.AfrPlusOne());
  if (model.HasPrechamber()) {
    const T vp = model.PrechamberVolume();
    s[kPre + kMass] = p_pa * vp * (1.0 / (r * t_k));
    s[kPre + kTemp] = t_k;
    s[kPre + kBurned] = y_res * s[kPre + kMass] * (1.0 / model.AfrPlusOne());
  } else {
    s[kPre + kMass] = T(1.0);
    s[kPre + kTemp] = t_k;
  }
  return s;
}

}  // namespace idisim::engine
