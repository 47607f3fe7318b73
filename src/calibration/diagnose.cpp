// The faulty-cylinder fit (see diagnose.h).
// SPDX-License-Identifier: MIT
#include "calibration/diagnose.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <exception>
#include <functional>
#include <limits>
#include <memory>
#include <mutex>
#include <thread>

#include "core/errors.h"
#include "core/units.h"
#include "transient/wheel_signal.h"

namespace idisim::calibration {
namespace {

constexpr double kCycle = 4.0 * kPi;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Fmt(const char* f, double a, double b = 0) {
  char buf[160];
  std::snprintf(buf, sizeof buf, f, a, b);
  return buf;
}

/// The model of the signal for parameters x = [δ_1..δ_n (deg), q_1..q_n (mg)].
class SignalModel {
 public:
  SignalModel(const engine::EngineModel& base, const transient::Hardware& hw,
              const multicyl::EngineConfig& cfg, const SpeedSignal& sig, const DiagnoseOptions& o,
              const multicyl::MultiCylinderEngine& warm, double mean_speed)
      : base_(base), hw_(hw), cfg_(cfg), sig_(sig), o_(o), warm_(warm), w_(mean_speed) {}

  int cylinders() const { return cfg_.CylinderCount(); }

  multicyl::SpeedRipple Ripple(const double* x) const {
    multicyl::EngineConfig c = cfg_;
    const int n = cylinders();
    for (int i = 0; i < n; ++i) {
      c.cylinders[i].static_timing_rad += x[i] * units::kRadPerDeg;
      c.cylinders[i].fuel_delivery_factor = x[n + i] * units::kKgPerMg / o_.fuel_kg;
    }
    multicyl::MultiCylinderEngine e(base_, hw_, c);
    e.CopyStateFrom(warm_);
    return multicyl::SteadySpeedRipple(&e, w_, o_.fuel_kg, o_.cycles, o_.inertia_kg_m2);
  }

  /// Model speeds at the signal's intervals or angles.
  std::vector<double> Speeds(const multicyl::SpeedRipple& r) const {
    std::vector<double> out(sig_.speed_rad_s.size());
    for (std::size_t k = 0; k < out.size(); ++k)
      out[k] = r.MeanSpeed(sig_.from_rad[k], sig_.to_rad[k]);
    return out;
  }

 private:
  const engine::EngineModel& base_;
  const transient::Hardware& hw_;
  const multicyl::EngineConfig& cfg_;
  const SpeedSignal& sig_;
  const DiagnoseOptions& o_;
  const multicyl::MultiCylinderEngine& warm_;
  double w_;
};

/// Residuals: (model − measured)/scale per signal sample, then δ_i / prior σ.
struct Residual {
  const SignalModel* model;
  const SpeedSignal* sig;
  double scale, prior_deg;
  bool common_fuel;  ///< one parameter: the fuel of every cylinder, timing 0
  bool operator()(double const* const* p, double* r) const {
    const int n = model->cylinders();
    std::vector<double> x(2 * n, 0.0);
    if (common_fuel) {
      for (int i = 0; i < n; ++i) x[n + i] = p[0][0];
    } else {
      std::copy(p[0], p[0] + 2 * n, x.begin());
    }
    const std::vector<double> s = model->Speeds(model->Ripple(x.data()));
    for (std::size_t k = 0; k < s.size(); ++k) {
      if (!std::isfinite(s[k])) return false;
      r[k] = (s[k] - sig->speed_rad_s[k]) / scale;
    }
    if (!common_fuel)
      for (int i = 0; i < n; ++i) r[s.size() + i] = x[i] / prior_deg;
    return true;
  }
};

struct StartResult {
  std::string name;
  std::vector<double> x;
  ceres::Solver::Summary summary;
};

/// The normal deviate z with the tail probability P(|N(0,1)| > z) of a χ² with 2 degrees of
/// freedom above `chi2`, exp(−χ²/2): a likelihood ratio of two parameters on the scale of a σ.
double NormalDeviateOfChi2Dof2(double chi2) {
  if (!(chi2 > 0)) return 0.0;
  const double log_p = -0.5 * chi2;
  if (log_p < -650) return std::sqrt(chi2);  // erfc underflows; the deviates agree to < 2 %
  double lo = 0, hi = 40;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (std::log(std::erfc(mid / std::sqrt(2.0))) > log_p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

ceres::Solver::Options SolverOptions(const DiagnoseOptions& o) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = o.max_iterations;
  so.function_tolerance = 1e-7;
  so.parameter_tolerance = 1e-7;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  return so;
}

ceres::CostFunction* MakeCost(const Residual& r, int params, int residuals) {
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-3;  // δ in degrees (0.001° at 0), q in mg (0.1 %)
  auto* c = new ceres::DynamicNumericDiffCostFunction<Residual, ceres::FORWARD>(
      new Residual(r), ceres::TAKE_OWNERSHIP, nd);
  c->AddParameterBlock(params);
  c->SetNumResiduals(residuals);
  return c;
}

}  // namespace

double SpeedSignal::MeanSpeed() const {
  double angle = 0, time = 0;
  std::size_t m = speed_rad_s.size();
  // Whole engine cycles from the first sample only: a part cycle would weigh its part of the
  // ripple more than the rest.
  if (m > 1) {
    const double start = from_rad.front();
    const double whole = std::floor((to_rad.back() - start) / kCycle + 1e-9) * kCycle;
    std::size_t k = 0;
    while (k < m && (intervals ? to_rad[k] : from_rad[k]) <= start + whole + 1e-9) ++k;
    if (whole > 0 && k >= 2) m = k;
  }
  for (std::size_t k = 0; k < m; ++k) {
    double d = 0;
    if (intervals) {
      d = to_rad[k] - from_rad[k];
    } else {  // the half-way angles between samples bound each sample's share
      const double lo = k > 0 ? 0.5 * (from_rad[k] - from_rad[k - 1]) : 0.0;
      const double hi = k + 1 < speed_rad_s.size() ? 0.5 * (from_rad[k + 1] - from_rad[k]) : 0.0;
      d = lo + hi;
    }
    angle += d;
    time += d / speed_rad_s[k];
  }
  return angle / time;
}

SpeedSignal ModelSignal(const multicyl::SpeedRipple& ripple, int teeth, int missing, int cycles) {
  SpeedSignal s;
  if (teeth <= 0) {
    for (int d = 0; d < 720 * cycles; ++d) {
      const double a = d * units::kRadPerDeg;
      s.from_rad.push_back(a);
      s.to_rad.push_back(a);
      s.speed_rad_s.push_back(ripple.MeanSpeed(a, a));
    }
    return s;
  }
  s.intervals = true;
  // The same edges as a wheel's signal file (transient::WheelEdges; the first edge of the next
  // cycle closes it).
  std::vector<double> edges;
  for (const auto& e : transient::WheelEdges(transient::Wheel{teeth, missing}, cycles))
    edges.push_back(e.angle_rad);
  for (std::size_t j = 0; j + 1 < edges.size(); ++j) {
    s.from_rad.push_back(edges[j]);
    s.to_rad.push_back(edges[j + 1]);
    s.speed_rad_s.push_back(ripple.MeanSpeed(edges[j], edges[j + 1]));
  }
  return s;
}

namespace {

/// Runs `f(k)` for k = 0 .. n − 1 on `threads` threads; the first exception is rethrown after all
/// have joined.
void ParallelFor(std::size_t n, int threads, const std::function<void(std::size_t)>& f) {
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    for (std::size_t k = next++; k < n; k = next++) {
      try {
        f(k);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  const int t = std::max(1, std::min<int>(threads, static_cast<int>(n)));
  if (t == 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (int i = 0; i < t; ++i) pool.emplace_back(work);
    for (auto& th : pool) th.join();
  }
  if (error) std::rethrow_exception(error);
}

/// The median of v and the weights that make it (1 at the middle element for odd n, ½ at the two
/// middle ones for even n): the median as a linear combination, for the delta method.
double MedianWeights(const std::vector<double>& v, std::vector<double>* w) {
  const int n = static_cast<int>(v.size());
  std::vector<int> idx(n);
  for (int i = 0; i < n; ++i) idx[i] = i;
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return v[a] < v[b]; });
  w->assign(n, 0.0);
  if (n % 2) {
    (*w)[idx[n / 2]] = 1.0;
    return v[idx[n / 2]];
  }
  (*w)[idx[n / 2 - 1]] = (*w)[idx[n / 2]] = 0.5;
  return 0.5 * (v[idx[n / 2 - 1]] + v[idx[n / 2]]);
}

double Quadratic(const std::vector<double>& g, const std::vector<double>& cov, int p, int offset) {
  double s = 0;
  const int k = static_cast<int>(g.size());
  for (int i = 0; i < k; ++i)
    for (int j = 0; j < k; ++j) s += g[i] * cov[(offset + i) * p + offset + j] * g[j];
  return s;
}

/// The signal's own noise σ, from the median absolute second difference of neighbouring samples of
/// equal spacing (the ripple's curvature over a tooth is small against it); 0 if too few.
double SignalNoise(const SpeedSignal& s) {
  std::vector<double> d2;
  const std::size_t m = s.speed_rad_s.size();
  for (std::size_t k = 1; k + 1 < m; ++k) {
    const double a = s.from_rad[k] - s.from_rad[k - 1], b = s.from_rad[k + 1] - s.from_rad[k];
    if (std::fabs(a - b) > 1e-9 * std::max(1.0, std::fabs(a))) continue;
    if (s.intervals && std::fabs((s.to_rad[k] - s.from_rad[k]) - a) > 1e-9) continue;
    d2.push_back(std::fabs(s.speed_rad_s[k + 1] - 2 * s.speed_rad_s[k] + s.speed_rad_s[k - 1]));
  }
  if (d2.size() < 8) return 0.0;
  std::nth_element(d2.begin(), d2.begin() + d2.size() / 2, d2.end());
  return 1.4826 * d2[d2.size() / 2] / std::sqrt(6.0);
}

}  // namespace

Diagnosis Diagnose(const engine::EngineModel& base, const transient::Hardware& hw,
                   const multicyl::EngineConfig& cfg, const SpeedSignal& sig,
                   const DiagnoseOptions& o) {
  const std::size_t m = sig.speed_rad_s.size();
  const int n = cfg.CylinderCount();
  if (n < 3)
    throw Error(
        "diagnose needs an engine of at least 3 cylinders (the healthy majority is the "
        "reference: timing and fuel are read relative to the median cylinder); this one "
        "has " +
        std::to_string(n));
  const std::size_t need = static_cast<std::size_t>(2 * n + 10);
  if (m < need)
    throw Error("the speed signal has " + std::to_string(m) + " samples; diagnose of " +
                std::to_string(n) + " cylinders fits " + std::to_string(2 * n) +
                " parameters and needs at least " + std::to_string(need));
  // Samples at angles cover their spacing beyond the last one.
  double span = sig.to_rad.back() - sig.from_rad.front();
  if (!sig.intervals) span *= static_cast<double>(m) / static_cast<double>(m - 1);
  if (span < kCycle * (1 - 1e-6))
    throw Error("the speed signal covers " + Fmt("%.1f", span / units::kRadPerDeg) +
                "° of crank angle; diagnose needs at least one engine cycle (720°)");
  Diagnosis d;
  d.mean_speed_rad_s = sig.MeanSpeed();
  const double w = d.mean_speed_rad_s;

  // The healthy engine's equilibrium at the start fuel: where every evaluation starts.
  multicyl::MultiCylinderEngine warm(base, hw, cfg);
  warm.Initialize(w);
  warm.SetPreviousFuel(o.fuel_kg);
  multicyl::RunFixedSpeed(&warm, w, o.fuel_kg, 40, 1e-7);

  const SignalModel model(base, hw, cfg, sig, o, warm, w);
  const double q0 = o.fuel_kg / units::kKgPerMg;
  {
    std::vector<double> x0(2 * n, 0.0);
    for (int i = 0; i < n; ++i) x0[n + i] = q0;
    for (double v : model.Speeds(model.Ripple(x0.data())))
      if (!std::isfinite(v) || v <= 0)
        throw Error("the engine cannot run steadily at the signal's mean speed " +
                    Fmt("%.1f rpm", w / units::kRadSPerRpm) + " with an inertia of " +
                    Fmt("%g kg m2", o.inertia_kg_m2) + " and " + Fmt("%g mg", q0) +
                    ": its speed would reach zero within the cycle");
  }
  // Residuals are scaled by the noise: the given one, else the signal's own estimate (refined from
  // the residual below), so that the timing prior weighs as its σ says.
  const double signal_noise = SignalNoise(sig);
  double scale = o.noise_rad_s > 0 ? o.noise_rad_s : signal_noise > 0 ? signal_noise : 1e-4 * w;

  // Stage 1: one fuel for all cylinders (the level of the ripple), timing as the file says.
  double q_common = q0;
  {
    ceres::Problem pb;
    pb.AddResidualBlock(
        MakeCost({&model, &sig, scale, o.timing_prior_deg, true}, 1, static_cast<int>(m)), nullptr,
        &q_common);
    pb.SetParameterLowerBound(&q_common, 0, 0.05 * q0);
    pb.SetParameterUpperBound(&q_common, 0, 3.0 * q0);
    ceres::Solver::Summary s;
    ceres::Solve(SolverOptions(o), &pb, &s);
  }

  // Stage 2: every cylinder's timing and fuel, from one or several starts.
  std::vector<StartResult> starts;
  {
    StartResult s0;
    s0.name = "equal cylinders";
    s0.x.assign(2 * n, 0.0);
    for (int i = 0; i < n; ++i) s0.x[n + i] = q_common;
    starts.push_back(s0);
    if (o.multistart)
      for (int i = 0; i < n; ++i) {
        StartResult s = s0;
        s.name = "cylinder " + std::to_string(i + 1) + " retarded 25°";
        s.x[i] = std::min(25.0, o.timing_bound_deg);
        starts.push_back(s);
      }
  }
  const int residuals = static_cast<int>(m) + n;
  const int p = 2 * n;
  // One fit from x (in place); `held` components stay where x has them.
  auto fit = [&](std::vector<double>* x, double sc, const std::vector<int>& held,
                 std::unique_ptr<ceres::Problem>* keep) {
    auto pb = std::make_unique<ceres::Problem>();
    pb->AddResidualBlock(MakeCost({&model, &sig, sc, o.timing_prior_deg, false}, p, residuals),
                         nullptr, x->data());
    for (int i = 0; i < n; ++i) {
      pb->SetParameterLowerBound(x->data(), i, -20.0);
      pb->SetParameterUpperBound(x->data(), i, o.timing_bound_deg);
      pb->SetParameterLowerBound(x->data(), n + i, 0.0);
      pb->SetParameterUpperBound(x->data(), n + i, 3.0 * q0);
    }
    if (!held.empty()) pb->SetManifold(x->data(), new ceres::SubsetManifold(p, held));
    ceres::Solver::Summary summary;
    ceres::Solve(SolverOptions(o), pb.get(), &summary);
    if (keep) *keep = std::move(pb);
    return summary;
  };
  ParallelFor(starts.size(), o.threads,
              [&](std::size_t k) { starts[k].summary = fit(&starts[k].x, scale, {}, nullptr); });
  std::size_t best = 0;
  for (std::size_t k = 0; k < starts.size(); ++k) {
    d.starts.push_back({starts[k].name, starts[k].summary.final_cost,
                        static_cast<int>(starts[k].summary.iterations.size()),
                        ceres::TerminationTypeToString(starts[k].summary.termination_type)});
    const auto& sk = starts[k].summary;
    const auto& sb = starts[best].summary;
    const bool usable_k = sk.IsSolutionUsable() && std::isfinite(sk.final_cost);
    const bool usable_b = sb.IsSolutionUsable() && std::isfinite(sb.final_cost);
    if (usable_k && (!usable_b || sk.final_cost < sb.final_cost)) best = k;
  }
  d.best_start = static_cast<int>(best);
  StartResult& b = starts[best];
  if (!b.summary.IsSolutionUsable() || !std::isfinite(b.summary.final_cost))
    throw Error("the fit failed (" +
                std::string(ceres::TerminationTypeToString(b.summary.termination_type)) +
                "): the model has no finite speed near the start; check the mean speed, the "
                "inertia and --fuel-mg");
  // Without a given noise, the residual's σ is only known now: refit on that scale, so that the
  // timing prior weighs as its σ says (a few iterations from the optimum).
  std::unique_ptr<ceres::Problem> final_problem;
  auto rss = [&](const std::vector<double>& x) {
    double ss = 0;
    const auto s = model.Speeds(model.Ripple(x.data()));
    for (std::size_t k = 0; k < m; ++k) ss += std::pow(s[k] - sig.speed_rad_s[k], 2);
    return ss;
  };
  if (o.noise_rad_s <= 0) {
    const double sigma = std::sqrt(rss(b.x) / static_cast<double>(m - p));
    if (sigma > 1.25 * scale || sigma < 0.8 * scale) scale = sigma;
  }
  b.summary = fit(&b.x, scale, {}, &final_problem);
  d.converged = b.summary.termination_type == ceres::CONVERGENCE;
  if (!d.converged)
    d.warnings.push_back("the fit ended by " +
                         std::string(ceres::TerminationTypeToString(b.summary.termination_type)) +
                         ", not by convergence");
  d.cost = b.summary.final_cost;
  d.residuals = residuals;

  // Figures of the optimum.
  d.model = model.Ripple(b.x.data());
  d.model_speed = model.Speeds(d.model);
  const double ss = rss(b.x);
  d.rms_rad_s = std::sqrt(ss / static_cast<double>(m));
  d.noise_rad_s = o.noise_rad_s > 0 ? o.noise_rad_s : std::sqrt(ss / static_cast<double>(m - p));
  // Residuals are (model − measured)/scale; the covariance is in units of scale² as the
  // residual's variance says (1 when the noise is given).
  const double s2 = o.noise_rad_s > 0 ? 1.0 : ss / static_cast<double>(m - p) / (scale * scale);
  std::vector<double> cov(static_cast<std::size_t>(p) * p, kNaN);
  {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;
    co.min_reciprocal_condition_number = 1e-14;
    ceres::Covariance c(co);
    std::vector<std::pair<const double*, const double*>> blocks{{b.x.data(), b.x.data()}};
    if (!c.Compute(blocks, final_problem.get()) ||
        !c.GetCovarianceBlock(b.x.data(), b.x.data(), cov.data())) {
      d.warnings.push_back("the covariance could not be computed (rank-deficient Jacobian)");
      std::fill(cov.begin(), cov.end(), kNaN);
    }
    for (double& v : cov) v *= s2;
  }
  const std::vector<double> delta(b.x.begin(), b.x.begin() + n), q(b.x.begin() + n, b.x.end());
  std::vector<double> wd, wq;
  const double delta_med = MedianWeights(delta, &wd);
  const double q_med = MedianWeights(q, &wq);
  auto chi2 = [&](const std::vector<double>& x, double sc) {
    std::vector<double> r(static_cast<std::size_t>(residuals));
    const double* px = x.data();
    const Residual full{&model, &sig, sc, o.timing_prior_deg, false};
    if (!full(&px, r.data())) return kNaN;
    double c2 = 0;
    for (double v : r) c2 += v * v;
    return c2 / s2;
  };
  const double chi2_best = chi2(b.x, scale);
  for (int i = 0; i < n; ++i) {
    CylinderDiagnosis c;
    c.cylinder = i + 1;
    c.timing_offset_deg = delta[i];
    c.timing_sigma_deg = std::sqrt(cov[i * p + i]);
    c.timing_relative_deg = delta[i] - delta_med;
    {
      std::vector<double> g(n);
      for (int j = 0; j < n; ++j) g[j] = (i == j ? 1.0 : 0.0) - wd[j];
      c.timing_relative_sigma_deg = std::sqrt(Quadratic(g, cov, p, 0));
    }
    c.fuel_mg = q[i];
    c.fuel_sigma_mg = std::sqrt(cov[(n + i) * p + n + i]);
    c.fuel_ratio = q_med > 0 ? q[i] / q_med : kNaN;
    {
      std::vector<double> g(n);
      for (int j = 0; j < n; ++j)
        g[j] = (i == j ? 1.0 / q_med : 0.0) - q[i] * wq[j] / (q_med * q_med);
      c.fuel_ratio_sigma = q_med > 0 ? std::sqrt(Quadratic(g, cov, p, n)) : kNaN;
    }
    double torque = 0;
    for (double t : d.model.cylinder_torque_nm[i]) torque += t;
    c.indicated_torque_nm = torque / static_cast<double>(d.model.cylinder_torque_nm[i].size());
    c.score = std::max(std::fabs(c.timing_relative_deg) / o.timing_threshold_deg,
                       std::fabs(c.fuel_ratio - 1.0) / o.fuel_threshold);
    d.cylinders.push_back(c);
  }
  // A suspect (score ≥ 1) is refitted with it held healthy (the median cylinder's timing and
  // fuel of the others) and the others free: the profile likelihood ratio of two parameters, as
  // the normal deviate of the same tail probability. It holds where the local σ does not: a
  // cylinder that does not fire sits on the fuel's bound, where its fuel has no effect.
  std::vector<int> suspects;
  for (int i = 0; i < n; ++i) {
    const auto& c = d.cylinders[i];
    const double st = std::fabs(c.timing_relative_deg) / o.timing_threshold_deg;
    const double sf = std::fabs(c.fuel_ratio - 1.0) / o.fuel_threshold;
    const double z_local = st >= sf ? std::fabs(c.timing_relative_deg) / c.timing_relative_sigma_deg
                                    : std::fabs(c.fuel_ratio - 1.0) / c.fuel_ratio_sigma;
    // Where the local σ is already conclusive (twice the threshold) the refit adds nothing.
    if (c.score >= 1 && !(z_local >= 2 * o.z_threshold)) suspects.push_back(i);
  }
  ParallelFor(suspects.size(), o.threads, [&](std::size_t k) {
    const int i = suspects[k];
    std::vector<double> others_d, others_q, ww;
    for (int j = 0; j < n; ++j)
      if (j != i) {
        others_d.push_back(delta[j]);
        others_q.push_back(q[j]);
      }
    std::vector<double> x = b.x;
    x[i] = MedianWeights(others_d, &ww);
    x[n + i] = MedianWeights(others_q, &ww);
    const ceres::Solver::Summary s = fit(&x, scale, {i, n + i}, nullptr);
    const double c2 = s.IsSolutionUsable() ? chi2(x, scale) : kNaN;
    d.cylinders[i].z_healthy = std::isfinite(c2) ? NormalDeviateOfChi2Dof2(c2 - chi2_best) : kNaN;
  });
  for (auto& c : d.cylinders) {
    const double st = std::fabs(c.timing_relative_deg) / o.timing_threshold_deg;
    const double sf = std::fabs(c.fuel_ratio - 1.0) / o.fuel_threshold;
    const double zt = std::fabs(c.timing_relative_deg) / c.timing_relative_sigma_deg;
    const double zf = std::fabs(c.fuel_ratio - 1.0) / c.fuel_ratio_sigma;
    const auto sure = [&](double z) { return std::isfinite(z) && z >= o.z_threshold; };
    const double z_local = st >= sf ? zt : zf;
    c.z = std::isfinite(c.z_healthy) ? std::max(z_local, c.z_healthy) : z_local;
    // A component is named where it departs by its threshold with confidence: by its own σ, or,
    // as the larger departure, by the likelihood ratio.
    const bool timing = st >= 1 && (sure(zt) || (st >= sf && sure(c.z_healthy)));
    const bool fuel = sf >= 1 && (sure(zf) || (sf > st && sure(c.z_healthy)));
    std::vector<std::string> parts;
    if (c.fuel_ratio < 0.1 && fuel)  // its timing is then not seen at all
      parts.push_back(Fmt("does not fire (fuel %.1f mg: ", c.fuel_mg) +
                      Fmt("%.0f %% less than the median cylinder)", (1 - c.fuel_ratio) * 100));
    else if (timing)
      parts.push_back(
          std::string("timing ") + (c.timing_relative_deg > 0 ? "retarded" : "advanced") + " by " +
          Fmt("%.1f° ± %.1f°", std::fabs(c.timing_relative_deg), c.timing_relative_sigma_deg) +
          " against the median cylinder");
    if (fuel && c.fuel_ratio >= 0.1)
      parts.push_back(Fmt("%.0f %% ", std::fabs(c.fuel_ratio - 1.0) * 100) +
                      (c.fuel_ratio < 1 ? "less" : "more") +
                      Fmt(" fuel than the median cylinder (± %.0f %%)", c.fuel_ratio_sigma * 100));
    c.flagged = !parts.empty();
    if (c.flagged) {
      c.finding = parts[0];
      for (std::size_t k = 1; k < parts.size(); ++k) c.finding += ", " + parts[k];
    } else {
      c.finding = "healthy";
    }
  }
  for (int i = 0; i < n; ++i) d.ranking.push_back(i + 1);
  std::stable_sort(d.ranking.begin(), d.ranking.end(), [&](int a, int c) {
    return d.cylinders[a - 1].score > d.cylinders[c - 1].score;
  });
  for (int c : d.ranking)
    if (d.cylinders[c - 1].flagged) {
      d.faulty_cylinder = c;
      break;
    }
  if (!(q_med >= 0.1 * q_common)) {
    d.conclusive = false;
    d.faulty_cylinder = 0;
    d.verdict = "inconclusive: at the optimum the median cylinder gets " + Fmt("%.2f mg", q_med) +
                " of fuel (no cylinder fires): the signal does not look like this engine at " +
                Fmt("%.0f rpm", w / units::kRadSPerRpm) + " with " +
                Fmt("%g kg m2", o.inertia_kg_m2) + "; check the speed signal and the inertia";
    d.warnings.push_back(d.verdict);
  } else if (d.faulty_cylinder == 0) {
    const auto& top = d.cylinders[d.ranking[0] - 1];
    d.verdict = "healthy: no cylinder departs by " + Fmt("%g°", o.timing_threshold_deg) +
                " of timing or " + Fmt("%g %%", o.fuel_threshold * 100) +
                " of fuel from the median cylinder with confidence (most suspect: cylinder " +
                std::to_string(top.cylinder) + Fmt(", score %.2f, z %.1f)", top.score, top.z);
  } else {
    const auto& f = d.cylinders[d.faulty_cylinder - 1];
    d.verdict =
        "cylinder " + std::to_string(f.cylinder) + ": " + f.finding + Fmt(" (z = %.1f)", f.z);
    for (int c : d.ranking)
      if (c != d.faulty_cylinder && d.cylinders[c - 1].flagged)
        d.verdict += "; also cylinder " + std::to_string(c) + ": " + d.cylinders[c - 1].finding;
  }
  for (int i = 0; i < n; ++i) {
    if (b.x[i] >= o.timing_bound_deg - 1e-6 || b.x[i] <= -20.0 + 1e-6)
      d.warnings.push_back("cylinder " + std::to_string(i + 1) + ": its timing offset " +
                           Fmt("%+.1f°", b.x[i]) + " is at a bound (-20°, " +
                           Fmt("+%g°", o.timing_bound_deg) + ")");
    if (b.x[n + i] <= 1e-9)
      d.warnings.push_back("cylinder " + std::to_string(i + 1) +
                           ": its fuel is at 0 (a cylinder that does not fire)");
    if (b.x[n + i] >= 3.0 * q0 - 1e-9)
      d.warnings.push_back("cylinder " + std::to_string(i + 1) + ": its fuel is at the bound " +
                           Fmt("%g mg (3x --fuel-mg)", 3.0 * q0));
  }
  if (o.noise_rad_s > 0 && d.rms_rad_s > 3 * o.noise_rad_s)
    d.warnings.push_back(
        Fmt("the residual RMS %.3g rad/s is %.1f times the given noise: the "
            "model does not explain the signal",
            d.rms_rad_s, d.rms_rad_s / o.noise_rad_s));
  return d;
}

}  // namespace idisim::calibration
