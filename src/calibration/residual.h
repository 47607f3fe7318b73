// Pressure-trace residual of one operating point: functor (scalar-generic) and Ceres cost
// functions. SPDX-License-Identifier: MIT
//
// For the samples φ_i of the residual window (grid points of the model's fixed crank-angle grid):
//   r_i = √w_c · (p_c,model(φ_i; θ, p_ivc, T_ivc) − [p_c,meas(φ_i + δ) + Δp_c]) / σ_c(φ_i)
// for chamber c = main (and prechamber if its trace is used), with θ the free model parameters,
// δ the TDC offset (the measured trace is read at φ + δ), Δp_c the pegging offset (added to the
// measured pressure) and σ the per-sample standard deviation of the measurement. The measured
// trace is a ceres::CubicInterpolator (Catmull–Rom) over its uniform samples, so r is C¹ in δ.
// Every input is a parameter block of size 1. Model parameters are stored as their file-unit value
// v (scale "linear") or as ln v (scale "log"); the field's SI value is v·scale + offset.
//
// Three cost functions share the functor:
//   PointCostFunction     ("automatic"): the closed cycle with ceres::Jet<double, N>, N the
//                          smallest of {4, 8, 12, 16, 24, 32} ≥ the number of active model inputs
//                          (several passes above 32); peg and TDC offsets enter only the measured
//                          side and get their exact derivatives from the interpolator.
//   DynamicAutoDiffCostFunction<PointResidual, 8> ("automatic_dynamic"): every input carried as a
//                          Jet of stride 8 (kept for comparison; see docs/calibration.md).
//   DynamicNumericDiffCostFunction<PointResidual, CENTRAL> ("numeric").
// None of them throws: an infeasible state returns false.
// @tparam T double or ceres::Jet.
#pragma once

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <cmath>
#include <functional>
#include <memory>
#include <mutex>
#include <type_traits>
#include <vector>

#include "calibration/closed_cycle.h"
#include "calibration/types.h"
#include "core/cycle_angle.h"
#include "core/units.h"

namespace idisim::calibration {

/// What a parameter block of a residual is.
/// kConfig: a fixed (double) model field freed through the gas exchange (FieldInfo::
/// calibratable_as_run; only with a live IVC state, PointResidualData::live).
enum class InputRole { kModel, kIvcPressure, kIvcTemperature, kPeg, kPegPre, kTdc, kConfig };

/// A free model parameter as the residual applies it: the fields it sets (ordinals in
/// engine::VisitCylinderFields order of the model, with their file → SI conversion) and its
/// storage scale.
struct ModelInput {
  bool config = false;  ///< a fixed field (role kConfig): no ordinals, applied by `live`
  /// Central-difference step of the live IVC state's sensitivities [file units]: 1e-4 of the
  /// value (log scale) or of the larger of the value and the bounds' width (linear).
  double live_step = 1e-7;
  std::vector<int> ordinals;
  std::vector<double> si_scale, si_offset;
  Scale scale = Scale::kLinear;
};

/// One input (parameter block of size 1) of a point's residual.
struct ResidualInput {
  InputRole role = InputRole::kModel;
  int model_input = -1;  ///< index into the ModelInput list (role kModel)
};

/// A measured trace on a uniform grid: Catmull–Rom interpolation with its derivative.
class MeasuredTrace {
 public:
  MeasuredTrace() = default;
  /// theta0 and step in rad; values in Pa (at least 4 samples).
  MeasuredTrace(double theta0, double step, std::vector<double> values) {
    Reset(theta0, step, std::move(values));
  }
  MeasuredTrace(const MeasuredTrace&) = delete;
  MeasuredTrace& operator=(const MeasuredTrace&) = delete;
  void Reset(double theta0, double step, std::vector<double> values) {
    theta0_ = theta0;
    step_ = step;
    values_ = std::move(values);
    grid_ = std::make_unique<ceres::Grid1D<double>>(values_.data(), 0,
                                                    static_cast<int>(values_.size()));
    interp_ = std::make_unique<ceres::CubicInterpolator<ceres::Grid1D<double>>>(*grid_);
  }

  bool empty() const { return values_.empty(); }
  double theta0() const { return theta0_; }
  double step() const { return step_; }
  double theta_end() const { return theta0_ + step_ * (static_cast<double>(values_.size()) - 1); }

  /// Index coordinate of θ, wrapped by the 4π cycle into the sampled range (value-only branch).
  template <typename T>
  T Index(const T& theta) const {
    const T t = WrapTowards(theta, theta0_ - 0.5 * step_, theta_end() + 0.5 * step_);
    return (t - theta0_) / step_;
  }
  /// p(θ) [Pa] (double or Jet).
  template <typename T>
  T At(const T& theta) const {
    T f;
    interp_->Evaluate(Index(theta), &f);
    return f;
  }
  /// p(θ) and dp/dθ [Pa/rad].
  void At(double theta, double* f, double* dfdtheta) const {
    double dfdx;
    interp_->Evaluate(Index(theta), f, &dfdx);
    *dfdtheta = dfdx / step_;
  }

 private:
  double theta0_ = 0, step_ = 1;
  std::vector<double> values_;
  std::unique_ptr<ceres::Grid1D<double>> grid_;
  std::unique_ptr<ceres::CubicInterpolator<ceres::Grid1D<double>>> interp_;
};

/// A linear map of the model pressures at the samples: the filter the measured trace went
/// through (engine::MeasuredPoint::applied_filter_*), applied to the model trace so that the two
/// are compared alike. out_i = Σ_k w[i][k] · in[start[i] + k]; empty: the identity.
struct SampleFilter {
  std::vector<int> start;
  std::vector<std::vector<double>> w;
  bool empty() const { return start.empty(); }
  template <typename T>
  void Apply(std::vector<T>* p) const {
    if (empty() || p->size() != start.size()) return;
    std::vector<T> out(p->size());
    for (size_t i = 0; i < out.size(); ++i) {
      T s = T(0.0);
      for (size_t k = 0; k < w[i].size(); ++k) s += w[i][k] * (*p)[start[i] + k];
      out[i] = s;
    }
    *p = std::move(out);
  }
};

/// Everything a point's residual reads (owned by the calibration; the reference state and the
/// fixed IVC values may be refreshed between solves).
struct PointResidualData {
  ClosedCycleSetup setup;
  const std::vector<ModelInput>* model_inputs = nullptr;
  std::vector<ResidualInput> inputs;
  double p_ivc_fixed_pa = 1e5;  ///< used when p_ivc is not an input
  double t_ivc_fixed_k = 330;   ///< used when T_ivc is not an input
  double peg_fixed_pa = 0, peg_pre_fixed_pa = 0, tdc_fixed_rad = 0;
  bool peg_pre_shares_main = true;  ///< no own prechamber peg input: the main peg applies
  MeasuredTrace main, pre;
  std::vector<double> sample_phi;  ///< φ_i [rad]
  SampleFilter filter;             ///< applied to the model pressures (both chambers)
  std::vector<double> w_main;      ///< √w/σ per sample [1/Pa]
  std::vector<double> w_pre;       ///< empty: the prechamber trace is not used
  int num_fields = 0;              ///< number of VisitCylinderFields scalars
  std::vector<int> field_slot;     ///< per field ordinal: slot in the assignment list, or −1
  std::vector<int> slot_input;     ///< per slot: the input index
  std::vector<double> slot_scale, slot_offset;

  /// ivc_state "model": the closed cycle starts from the IVC state of the model's own full-cycle
  /// steady run at the current inputs (file-unit values of every input, in `inputs` order);
  /// `live` builds that setup (set by the calibration), Live() caches the last one.
  std::function<bool(const std::vector<double>& v, ClosedCycleSetup* out)> live;
  std::shared_ptr<const ClosedCycleSetup> Live(const std::vector<double>& v) const {
    // Keyed on the model-side inputs only: the measured-side nuisances (peg, TDC) do not change
    // the model, so a numeric derivative in them reuses the steady run.
    std::vector<double> key;
    for (size_t k = 0; k < inputs.size(); ++k)
      if (inputs[k].role == InputRole::kModel || inputs[k].role == InputRole::kConfig)
        key.push_back(v[k]);
    std::lock_guard<std::mutex> lock(live_mutex_);
    if (live_value_ && key == live_key_) return live_value_;
    auto s = std::make_shared<ClosedCycleSetup>();
    if (!live(v, s.get())) return nullptr;
    live_key_ = std::move(key);
    live_value_ = s;
    return live_value_;
  }
  void ClearLive() const {
    std::lock_guard<std::mutex> lock(live_mutex_);
    live_value_.reset();
  }

  int NumResiduals() const { return static_cast<int>(sample_phi.size() * (w_pre.empty() ? 1 : 2)); }
  /// Builds field_slot & co. from inputs and model_inputs.
  void IndexFields(int fields) {
    num_fields = fields;
    field_slot.assign(fields, -1);
    slot_input.clear();
    slot_scale.clear();
    slot_offset.clear();
    for (size_t k = 0; k < inputs.size(); ++k) {
      if (inputs[k].role != InputRole::kModel) continue;
      const ModelInput& mi = (*model_inputs)[inputs[k].model_input];
      if (mi.config) continue;
      for (size_t f = 0; f < mi.ordinals.size(); ++f) {
        field_slot[mi.ordinals[f]] = static_cast<int>(slot_input.size());
        slot_input.push_back(static_cast<int>(k));
        slot_scale.push_back(mi.si_scale[f]);
        slot_offset.push_back(mi.si_offset[f]);
      }
    }
  }

 private:
  mutable std::mutex live_mutex_;
  mutable std::vector<double> live_key_;
  mutable std::shared_ptr<const ClosedCycleSetup> live_value_;
};

/// The live IVC state of a setup as the initial state of a closed cycle (fuel pools and
/// accumulators zero, as the steady run leaves them at IVC).
template <typename T>
engine::CycleState<T> LiveInitialState(const ClosedCycleSetup& s) {
  engine::CycleState<T> y;
  for (int i = 0; i < engine::kStateSize; ++i) y[i] = T(s.ivc_ref[i]);
  return y;
}

/// The residual of one sample, the one formula of the functor, the analytic Jacobian's cost
/// function and the reported fit figures: the model pressure less the measured one, which is the
/// trace's value `trace` at the sample's angle plus the TDC offset, plus the peg; times the
/// sample's weight √w/σ (1 for the unweighted error in Pa).
template <typename T>
T SampleResidual(const T& model, const T& trace, const T& peg, double weight) {
  return (model - trace - peg) * weight;
}

/// The measured-side nuisances of a point: the pegging offsets of both traces [Pa] and the TDC
/// offset [rad], from the inputs `v` (file units) where they are free, else the fixed values; the
/// prechamber trace shares the main peg unless it has its own. `k_*` (optional) receive the
/// input index of each, −1 when fixed.
template <typename T>
struct Nuisances {
  T peg, peg_pre, tdc;
  int k_peg = -1, k_peg_pre = -1, k_tdc = -1;
};

template <typename T>
Nuisances<T> NuisancesOf(const PointResidualData& d, const std::vector<T>& v) {
  Nuisances<T> n{T(d.peg_fixed_pa), T(d.peg_pre_fixed_pa), T(d.tdc_fixed_rad)};
  for (int k = 0; k < static_cast<int>(d.inputs.size()); ++k) {
    switch (d.inputs[k].role) {
      case InputRole::kPeg:
        n.peg = v[k] * units::kPaPerBar;
        n.k_peg = k;
        break;
      case InputRole::kPegPre:
        n.peg_pre = v[k] * units::kPaPerBar;
        n.k_peg_pre = k;
        break;
      case InputRole::kTdc:
        n.tdc = v[k] * units::kRadPerDeg;
        n.k_tdc = k;
        break;
      default:
        break;
    }
  }
  if (n.k_peg_pre < 0 && d.peg_pre_shares_main) n.peg_pre = n.peg;
  return n;
}

/// The functor: templated operator() over the whole closed cycle (DynamicAutoDiff / NumericDiff).
class PointResidual {
 public:
  explicit PointResidual(const PointResidualData* d) : d_(d) {}

  /// File-unit value of input k from its stored value.
  template <typename T>
  T InputValue(int k, const T& stored) const {
    using std::exp;
    const auto& in = d_->inputs[k];
    if ((in.role == InputRole::kModel || in.role == InputRole::kConfig) &&
        (*d_->model_inputs)[in.model_input].scale == Scale::kLog)
      return exp(stored);
    return stored;
  }

  /// Model pressures at the samples for the given model-side inputs (file-unit values of every
  /// input; only the model-side ones are read).
  /// The cylinder with the model-side inputs applied (only the calibratable part is cast to T).
  template <typename T>
  engine::CylinderParams<T> Cylinder(const std::vector<T>& v) const {
    engine::CylinderParams<T> p = d_->setup.base.cylinder.template Cast<T>();
    int ordinal = 0;
    engine::VisitCylinderFields(p, [&](T& field, const FieldInfo&) {
      const int slot = d_->field_slot[ordinal++];
      if (slot >= 0) field = v[d_->slot_input[slot]] * d_->slot_scale[slot] + d_->slot_offset[slot];
    });
    return p;
  }

  template <typename T>
  bool Model(const std::vector<T>& v, std::vector<T>* pm, std::vector<T>* pp) const {
    const engine::CylinderParams<T> p = Cylinder(v);
    if (d_->live) {
      // The state at IVC is the model's own: only double evaluations come here (the fixed-size
      // Jet cost function differentiates the live state itself, PointCostFunction).
      if constexpr (std::is_same_v<T, double>) {
        const auto s = d_->Live(v);
        if (!s || !ClosedCyclePressuresFrom(*s, p, LiveInitialState<T>(*s), pm, pp)) return false;
        d_->filter.Apply(pm);
        d_->filter.Apply(pp);
        return true;
      } else {
        return false;
      }
    }
    T p_ivc = T(d_->p_ivc_fixed_pa), t_ivc = T(d_->t_ivc_fixed_k);
    for (size_t k = 0; k < d_->inputs.size(); ++k) {
      if (d_->inputs[k].role == InputRole::kIvcPressure) p_ivc = v[k] * units::kPaPerBar;
      if (d_->inputs[k].role == InputRole::kIvcTemperature) t_ivc = v[k];
    }
    if (!ClosedCyclePressures(d_->setup, p, p_ivc, t_ivc, pm, pp)) return false;
    d_->filter.Apply(pm);
    d_->filter.Apply(pp);
    return true;
  }

  template <typename T>
  bool operator()(T const* const* params, T* residuals) const {
    const int n_in = static_cast<int>(d_->inputs.size());
    std::vector<T> v(n_in);
    for (int k = 0; k < n_in; ++k) v[k] = InputValue(k, params[k][0]);
    std::vector<T> pm, pp;
    if (!Model(v, &pm, &pp)) return false;
    const Nuisances<T> nu = NuisancesOf(*d_, v);
    const T &peg = nu.peg, &peg_pre = nu.peg_pre, &tdc = nu.tdc;
    const size_t n = d_->sample_phi.size();
    for (size_t i = 0; i < n; ++i)
      residuals[i] =
          SampleResidual(pm[i], d_->main.At(T(d_->sample_phi[i]) + tdc), peg, d_->w_main[i]);
    if (!d_->w_pre.empty())
      for (size_t i = 0; i < n; ++i)
        residuals[n + i] =
            SampleResidual(pp[i], d_->pre.At(T(d_->sample_phi[i]) + tdc), peg_pre, d_->w_pre[i]);
    for (int i = 0; i < d_->NumResiduals(); ++i)
      if (!std::isfinite(Value(residuals[i]))) return false;
    return true;
  }

  const PointResidualData& data() const { return *d_; }

 private:
  const PointResidualData* d_;
};

/// "automatic": fixed-size Jets over the active model-side inputs only (see the header comment).
class PointCostFunction final : public ceres::CostFunction {
 public:
  explicit PointCostFunction(const PointResidualData* d) : d_(d), f_(d) {
    set_num_residuals(d->NumResiduals());
    for (size_t k = 0; k < d->inputs.size(); ++k) mutable_parameter_block_sizes()->push_back(1);
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  template <int N>
  bool ModelJets(const std::vector<double>& v, const std::vector<int>& active, int first,
                 std::vector<double>* pm, std::vector<double>* pp, double** jacobians,
                 bool with_values) const;
  /// Live IVC state: the Jets of the active cylinder inputs through the closed cycle, seeded at
  /// IVC with the state's central-difference sensitivities; kConfig inputs by central
  /// differences through steady run and closed cycle.
  template <int N>
  bool LiveJets(const std::vector<double>& v, const std::vector<int>& active, int first,
                std::vector<double>* pm, std::vector<double>* pp, double** jacobians,
                bool with_values) const;
  bool LiveConfigColumn(const std::vector<double>& v, int k, double* jac) const;
  const PointResidualData* d_;
  PointResidual f_;
};

/// Prior (θ − μ)/σ on one parameter block (file-unit value from the stored one).
struct PriorResidual {
  double mean, sigma;
  bool log_scale;
  template <typename T>
  bool operator()(const T* u, T* r) const {
    using std::exp;
    const T v = log_scale ? exp(u[0]) : u[0];
    r[0] = (v - mean) / sigma;
    return true;
  }
};

}  // namespace idisim::calibration
