// Fixed-size-Jet cost function of a point's pressure residual.
// SPDX-License-Identifier: MIT
#include "calibration/residual.h"

#include <ceres/jet.h>

#include <algorithm>

namespace idisim::calibration {
namespace {

bool IsModelSide(InputRole r) {
  return r == InputRole::kModel || r == InputRole::kIvcPressure ||
         r == InputRole::kIvcTemperature || r == InputRole::kConfig;
}

/// The values (with_values) and the Jacobian columns of the active inputs first … first + count of
/// the model pressures `pmj` (main) and `ppj` (prechamber; used where `pre`, its trace is fitted)
/// as Jets.
template <typename J>
void SplitJets(const std::vector<J>& pmj, const std::vector<J>& ppj, bool pre,
               const std::vector<int>& active, int first, int count, std::vector<double>* pm,
               std::vector<double>* pp, double** jacobians, bool with_values) {
  const size_t n = pmj.size();
  if (with_values) {
    pm->resize(n);
    for (size_t i = 0; i < n; ++i) (*pm)[i] = pmj[i].a;
    if (pre) {
      pp->resize(n);
      for (size_t i = 0; i < n; ++i) (*pp)[i] = ppj[i].a;
    }
  }
  for (int j = 0; j < count; ++j) {
    double* jac = jacobians[active[first + j]];
    for (size_t i = 0; i < n; ++i) jac[i] = pmj[i].v[j];
    if (pre)
      for (size_t i = 0; i < n; ++i) jac[n + i] = ppj[i].v[j];
  }
}

}  // namespace

template <int N>
bool PointCostFunction::ModelJets(const std::vector<double>& v, const std::vector<int>& active,
                                  int first, std::vector<double>* pm, std::vector<double>* pp,
                                  double** jacobians, bool with_values) const {
  using J = ceres::Jet<double, N>;
  const int n_in = static_cast<int>(v.size());
  std::vector<J> vj(n_in);
  for (int k = 0; k < n_in; ++k) vj[k] = J(v[k]);
  const int count = std::min<int>(N, static_cast<int>(active.size()) - first);
  for (int j = 0; j < count; ++j) {
    const int k = active[first + j];
    const auto& in = d_->inputs[k];
    // d(file value)/d(stored value): v for log storage, 1 for linear.
    const bool log_scale =
        in.role == InputRole::kModel && (*d_->model_inputs)[in.model_input].scale == Scale::kLog;
    vj[k].v[j] = log_scale ? v[k] : 1.0;
  }
  std::vector<J> pmj, ppj;
  if (!f_.Model(vj, &pmj, &ppj)) return false;
  SplitJets(pmj, ppj, !d_->w_pre.empty(), active, first, count, pm, pp, jacobians, with_values);
  return true;
}

template <int N>
bool PointCostFunction::LiveJets(const std::vector<double>& v, const std::vector<int>& active,
                                 int first, std::vector<double>* pm, std::vector<double>* pp,
                                 double** jacobians, bool with_values) const {
  using J = ceres::Jet<double, N>;
  const auto s0 = d_->Live(v);
  if (!s0) return false;
  const int n_in = static_cast<int>(v.size());
  std::vector<J> vj(n_in);
  for (int k = 0; k < n_in; ++k) vj[k] = J(v[k]);
  engine::CycleState<J> y0 = LiveInitialState<J>(*s0);
  const int count = std::min<int>(N, static_cast<int>(active.size()) - first);
  for (int j = 0; j < count; ++j) {
    const int k = active[first + j];
    const auto& in = d_->inputs[k];
    const double dstored =
        in.role == InputRole::kModel && (*d_->model_inputs)[in.model_input].scale == Scale::kLog
            ? v[k]
            : 1.0;
    vj[k].v[j] = dstored;
    // d(IVC state)/d(input) by central differences of the steady run.
    const double h = (*d_->model_inputs)[in.model_input].live_step;
    std::vector<double> vp = v, vm = v;
    vp[k] += h;
    vm[k] -= h;
    ClosedCycleSetup sp, sm;
    if (!d_->live(vp, &sp) || !d_->live(vm, &sm)) return false;
    for (int i = 0; i < engine::kStateSize; ++i)
      y0[i].v[j] = (sp.ivc_ref[i] - sm.ivc_ref[i]) / (2 * h) * dstored;
  }
  std::vector<J> pmj, ppj;
  if (!ClosedCyclePressuresFrom(*s0, f_.Cylinder(vj), y0, &pmj, &ppj)) return false;
  d_->filter.Apply(&pmj);
  d_->filter.Apply(&ppj);
  SplitJets(pmj, ppj, !d_->w_pre.empty(), active, first, count, pm, pp, jacobians, with_values);
  return true;
}

bool PointCostFunction::LiveConfigColumn(const std::vector<double>& v, int k, double* jac) const {
  const auto& in = d_->inputs[k];
  const ModelInput& mi = (*d_->model_inputs)[in.model_input];
  const double dstored = mi.scale == Scale::kLog ? v[k] : 1.0;
  const double h = mi.live_step;
  std::vector<double> vp = v, vm = v;
  vp[k] += h;
  vm[k] -= h;
  ClosedCycleSetup sp, sm;
  if (!d_->live(vp, &sp) || !d_->live(vm, &sm)) return false;
  const engine::CylinderParams<double> p = f_.Cylinder(v);
  std::vector<double> pmp, ppp, pmm, ppm;
  if (!ClosedCyclePressuresFrom(sp, p, LiveInitialState<double>(sp), &pmp, &ppp) ||
      !ClosedCyclePressuresFrom(sm, p, LiveInitialState<double>(sm), &pmm, &ppm))
    return false;
  for (auto* x : {&pmp, &ppp, &pmm, &ppm}) d_->filter.Apply(x);
  const size_t n = d_->sample_phi.size();
  for (size_t i = 0; i < n; ++i) jac[i] = (pmp[i] - pmm[i]) / (2 * h) * dstored;
  if (!d_->w_pre.empty())
    for (size_t i = 0; i < n; ++i) jac[n + i] = (ppp[i] - ppm[i]) / (2 * h) * dstored;
  return true;
}

bool PointCostFunction::Evaluate(double const* const* parameters, double* residuals,
                                 double** jacobians) const {
  const int n_in = static_cast<int>(d_->inputs.size());
  std::vector<double> v(n_in);
  for (int k = 0; k < n_in; ++k) v[k] = f_.InputValue(k, parameters[k][0]);
  std::vector<int> active, config;
  if (jacobians)
    for (int k = 0; k < n_in; ++k)
      if (jacobians[k] && IsModelSide(d_->inputs[k].role))
        (d_->inputs[k].role == InputRole::kConfig ? config : active).push_back(k);
  std::vector<double> pm, pp;
  const bool live = static_cast<bool>(d_->live);
  if (active.empty()) {
    if (!f_.Model(v, &pm, &pp)) return false;
  } else {
    const int na = static_cast<int>(active.size());
    for (int first = 0; first < na; first += 32) {
      const int cnt = std::min(32, na - first);
      const bool values = first == 0;
      bool ok;
      if (cnt <= 4)
        ok = live ? LiveJets<4>(v, active, first, &pm, &pp, jacobians, values)
                  : ModelJets<4>(v, active, first, &pm, &pp, jacobians, values);
      else if (cnt <= 8)
        ok = live ? LiveJets<8>(v, active, first, &pm, &pp, jacobians, values)
                  : ModelJets<8>(v, active, first, &pm, &pp, jacobians, values);
      else if (cnt <= 12)
        ok = live ? LiveJets<12>(v, active, first, &pm, &pp, jacobians, values)
                  : ModelJets<12>(v, active, first, &pm, &pp, jacobians, values);
      else if (cnt <= 16)
        ok = live ? LiveJets<16>(v, active, first, &pm, &pp, jacobians, values)
                  : ModelJets<16>(v, active, first, &pm, &pp, jacobians, values);
      else if (cnt <= 24)
        ok = live ? LiveJets<24>(v, active, first, &pm, &pp, jacobians, values)
                  : ModelJets<24>(v, active, first, &pm, &pp, jacobians, values);
      else
        ok = live ? LiveJets<32>(v, active, first, &pm, &pp, jacobians, values)
                  : ModelJets<32>(v, active, first, &pm, &pp, jacobians, values);
      if (!ok) return false;
    }
  }
  for (int k : config)
    if (!LiveConfigColumn(v, k, jacobians[k])) return false;
  active.insert(active.end(), config.begin(), config.end());

  const Nuisances<double> nu = NuisancesOf(*d_, v);
  const double peg = nu.peg, peg_pre = nu.peg_pre, tdc = nu.tdc;
  const int k_peg = nu.k_peg, k_peg_pre = nu.k_peg_pre, k_tdc = nu.k_tdc;
  const bool shares = k_peg_pre < 0 && d_->peg_pre_shares_main;
  const size_t n = d_->sample_phi.size();
  const bool use_pre = !d_->w_pre.empty();
  auto jac = [&](int k) -> double* { return (jacobians && k >= 0) ? jacobians[k] : nullptr; };
  double* j_peg = jac(k_peg);
  double* j_peg_pre = jac(k_peg_pre);
  double* j_tdc = jac(k_tdc);
  for (size_t i = 0; i < n; ++i) {
    double f, df;
    d_->main.At(d_->sample_phi[i] + tdc, &f, &df);
    const double w = d_->w_main[i];
    residuals[i] = SampleResidual(pm[i], f, peg, w);
    if (j_peg) j_peg[i] = -w * units::kPaPerBar;
    if (j_peg_pre) j_peg_pre[i] = 0.0;
    if (j_tdc) j_tdc[i] = -w * df * units::kRadPerDeg;
  }
  if (use_pre) {
    for (size_t i = 0; i < n; ++i) {
      double f, df;
      d_->pre.At(d_->sample_phi[i] + tdc, &f, &df);
      const double w = d_->w_pre[i];
      residuals[n + i] = SampleResidual(pp[i], f, peg_pre, w);
      if (j_peg) j_peg[n + i] = shares ? -w * units::kPaPerBar : 0.0;
      if (j_peg_pre) j_peg_pre[n + i] = -w * units::kPaPerBar;
      if (j_tdc) j_tdc[n + i] = -w * df * units::kRadPerDeg;
    }
  }
  // Weights on the model-side rows (ModelJets wrote ∂p/∂u).
  for (int k : active) {
    double* jk = jacobians[k];
    for (size_t i = 0; i < n; ++i) jk[i] *= d_->w_main[i];
    if (use_pre)
      for (size_t i = 0; i < n; ++i) jk[n + i] *= d_->w_pre[i];
  }
  const int m = d_->NumResiduals();
  for (int i = 0; i < m; ++i)
    if (!std::isfinite(residuals[i])) return false;
  if (jacobians)
    for (int k = 0; k < n_in; ++k)
      if (jacobians[k])
        for (int i = 0; i < m; ++i)
          if (!std::isfinite(jacobians[k][i])) return false;
  return true;
}

}  // namespace idisim::calibration
