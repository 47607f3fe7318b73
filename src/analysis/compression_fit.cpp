// The compression fit (thermodynamic TDC, effective compression ratio, peg) and the plausibility
// warnings of the pressure-trace analysis (docs/analysis.md).
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "analysis/analysis.h"
#include "core/units.h"

namespace idisim::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kBar = 1e5;  // residuals and pressure parameters in bar (conditioning)

std::string Fmt(const char* f, double x) {
  char b[64];
  std::snprintf(b, sizeof b, f, x);
  return b;
}

// Solves the n×n system a x = b (row-major) by Gaussian elimination with partial pivoting.
bool SolveDense(std::vector<double> a, std::vector<double> b, std::vector<double>* x) {
  const int n = static_cast<int>(b.size());
  for (int i = 0; i < n; ++i) {
    int piv = i;
    for (int k = i + 1; k < n; ++k)
      if (std::fabs(a[k * n + i]) > std::fabs(a[piv * n + i])) piv = k;
    if (!(std::fabs(a[piv * n + i]) > 0) || !std::isfinite(a[piv * n + i])) return false;
    if (piv != i) {
      for (int j = 0; j < n; ++j) std::swap(a[i * n + j], a[piv * n + j]);
      std::swap(b[i], b[piv]);
    }
    for (int k = i + 1; k < n; ++k) {
      const double f = a[k * n + i] / a[i * n + i];
      for (int j = i; j < n; ++j) a[k * n + j] -= f * a[i * n + j];
      b[k] -= f * b[i];
    }
  }
  x->assign(n, 0.0);
  for (int i = n - 1; i >= 0; --i) {
    double t = b[i];
    for (int j = i + 1; j < n; ++j) t -= a[i * n + j] * (*x)[j];
    (*x)[i] = t / a[i * n + i];
  }
  return true;
}

// Levenberg–Marquardt over a few parameters with box bounds and a central-difference Jacobian.
struct LmProblem {
  std::function<bool(const std::vector<double>&, std::vector<double>*)> residuals;
  std::vector<double> step, lo, hi;
  std::vector<bool> fixed;  ///< held at the start value (empty: all free)
  bool forward = false;     ///< forward differences (half the evaluations) instead of central
  bool Fixed(std::size_t a) const { return a < fixed.size() && fixed[a]; }
};

struct LmResult {
  std::vector<double> x, r;
  std::vector<double> jac;  // m × n at x, row-major (a fixed parameter's column is zero)
  std::vector<double> jtj;  // at x, row-major (a fixed parameter: unit row and column)
  std::vector<bool> free;
  double ssr = kNaN;
  int iterations = 0;
  bool converged = false, evaluable = false;
};

bool Jacobian(const LmProblem& p, const std::vector<double>& x, const std::vector<double>& r,
              std::vector<double>* jac) {
  const std::size_t n = x.size(), m = r.size();
  jac->assign(m * n, 0.0);
  std::vector<double> rp, rm;
  for (std::size_t a = 0; a < n; ++a) {
    if (p.Fixed(a)) continue;
    std::vector<double> xp = x, xm = x;
    xp[a] += p.step[a];
    xm[a] -= p.step[a];
    if (!p.residuals(xp, &rp)) return false;
    if (p.forward) {
      for (std::size_t j = 0; j < m; ++j) (*jac)[j * n + a] = (rp[j] - r[j]) / p.step[a];
      continue;
    }
    if (!p.residuals(xm, &rm)) return false;
    for (std::size_t j = 0; j < m; ++j) (*jac)[j * n + a] = (rp[j] - rm[j]) / (2 * p.step[a]);
  }
  return true;
}

LmResult Minimise(const LmProblem& p, std::vector<double> x, int max_iterations) {
  LmResult out;
  const std::size_t n = x.size();
  for (std::size_t a = 0; a < n; ++a) x[a] = std::clamp(x[a], p.lo[a], p.hi[a]);
  std::vector<double> r;
  if (!p.residuals(x, &r)) return out;
  const std::size_t m = r.size();
  auto ssr_of = [](const std::vector<double>& v) {
    double t = 0;
    for (double e : v) t += e * e;
    return t;
  };
  double ssr = ssr_of(r), lambda = 1e-3;
  std::vector<double> jac, jtj(n * n), g(n);
  if (!Jacobian(p, x, r, &jac)) return out;
  out.evaluable = true;
  int it = 0;
  for (; it < max_iterations; ++it) {
    std::fill(jtj.begin(), jtj.end(), 0.0);
    std::fill(g.begin(), g.end(), 0.0);
    for (std::size_t j = 0; j < m; ++j)
      for (std::size_t a = 0; a < n; ++a) {
        g[a] -= jac[j * n + a] * r[j];
        for (std::size_t b = 0; b < n; ++b) jtj[a * n + b] += jac[j * n + a] * jac[j * n + b];
      }
    for (std::size_t a = 0; a < n; ++a)
      if (p.Fixed(a)) jtj[a * n + a] = 1.0;  // its row and column are zero: dx_a = 0
    bool improved = false;
    while (lambda < 1e12) {
      std::vector<double> a = jtj, dx;
      for (std::size_t k = 0; k < n; ++k) a[k * n + k] *= 1.0 + lambda;
      for (std::size_t k = 0; k < n; ++k) a[k * n + k] += 1e-300;
      if (!SolveDense(a, g, &dx)) {
        lambda *= 10;
        continue;
      }
      std::vector<double> xn = x;
      for (std::size_t k = 0; k < n; ++k) xn[k] = std::clamp(x[k] + dx[k], p.lo[k], p.hi[k]);
      std::vector<double> rn;
      const double ssn = p.residuals(xn, &rn) ? ssr_of(rn) : kNaN;
      if (std::isfinite(ssn) && ssn < ssr) {
        const double rel = (ssr - ssn) / std::max(ssr, 1e-300);
        double move = 0;
        for (std::size_t k = 0; k < n; ++k)
          move = std::max(move, std::fabs(xn[k] - x[k]) / p.step[k]);
        x = xn;
        r = rn;
        ssr = ssn;
        lambda = std::max(lambda / 10, 1e-9);
        improved = true;
        if (!Jacobian(p, x, r, &jac)) return out;
        if (rel < 1e-12 || move < 1.0) out.converged = true;
        break;
      }
      lambda *= 10;
    }
    if (!improved) {
      out.converged = true;  // no descent left at this point: a minimum (to the step sizes)
      break;
    }
    if (out.converged) {
      ++it;
      break;
    }
  }
  std::fill(jtj.begin(), jtj.end(), 0.0);
  for (std::size_t j = 0; j < m; ++j)
    for (std::size_t a = 0; a < n; ++a)
      for (std::size_t b = 0; b < n; ++b) jtj[a * n + b] += jac[j * n + a] * jac[j * n + b];
  out.free.assign(n, true);
  for (std::size_t a = 0; a < n; ++a)
    if (p.Fixed(a)) {
      jtj[a * n + a] = 1.0;
      out.free[a] = false;
    }
  out.x = x;
  out.r = r;
  out.jac = jac;
  out.jtj = jtj;
  out.ssr = ssr;
  out.iterations = it;
  return out;
}

// Covariance s² (JᵀJ)⁻¹ with s² = SSR/(m − n); empty if singular.
// A fixed parameter has no variance (NaN in its row and column).
std::vector<double> Covariance(const LmResult& f) {
  const std::size_t n = f.x.size(), m = f.r.size();
  std::size_t k = 0;
  for (bool b : f.free) k += b ? 1 : 0;
  if (m <= k) return {};
  const double s2 = f.ssr / static_cast<double>(m - k);
  std::vector<double> cov(n * n);
  for (std::size_t c = 0; c < n; ++c) {
    std::vector<double> e(n, 0.0), col;
    e[c] = 1.0;
    if (!SolveDense(f.jtj, e, &col)) return {};
    for (std::size_t a = 0; a < n; ++a)
      cov[a * n + c] = f.free[a] && f.free[c] ? s2 * col[a] : kNaN;
  }
  return cov;
}

double Corr(const std::vector<double>& cov, std::size_t n, std::size_t a, std::size_t b) {
  if (cov.empty()) return kNaN;
  return cov[a * n + b] / std::sqrt(cov[a * n + a] * cov[b * n + b]);
}

double Se(const std::vector<double>& cov, std::size_t n, std::size_t a) {
  return cov.empty() || !(cov[a * n + a] >= 0) ? kNaN : std::sqrt(cov[a * n + a]);
}

// The single-zone compression of air with Hohenberg's wall heat on the crank angle φ.
class Compression {
 public:
  Compression(const EngineData& e, const OperatingData& op)
      : g_(e.geometry), gas_(e.gas), r_air_(gas_.GasConstant(0.0)), omega_(op.speed_rad_s) {
    cm_ = 2.0 * g_.stroke_m * omega_ / (2.0 * kPi);  // mean piston speed 2 S n
    c_hoh_ = 130.0 * std::pow(cm_ + 1.4, 0.8) * std::pow(kBar, -0.8);
  }

  double Volume(double phi_deg, double cr) const {
    return g_.SweptVolume() / (cr - 1.0) +
           g_.PistonArea() * geometry::PistonTravel(g_, units::DegToRad(phi_deg));
  }

  // p from (φ0, p) to φ1 by RK4 with steps of at most 0.25°.
  double Step(double phi0, double phi1, double p, double m, double cr, double hs, double tw) const {
    const int ns = Substeps(phi0, phi1);
    const double h = (phi1 - phi0) / ns;
    double phi = phi0;
    for (int k = 0; k < ns; ++k) {
      const Node a = At(phi), b = At(phi + h / 2), c = At(phi + h);
      p = Rk4(a, b, c, h, p, m, cr, hs, tw);
      phi += h;
    }
    return p;
  }

  // p_c at the trace angles tw (φ = θ − δ) from p0 at tw[0]; false where it leaves p > 0.
  bool Integrate(const std::vector<double>& tw, double delta, double p0, double m, double cr,
                 double hs, double t_wall, std::vector<double>* pc) const {
    const Nodes& n = NodesFor(tw, delta);
    pc->resize(tw.size());
    double p = p0;
    (*pc)[0] = p;
    std::size_t q = 0;
    for (std::size_t k = 1; k < tw.size(); ++k) {
      const int ns = Substeps(tw[k - 1], tw[k]);
      const double h = (tw[k] - tw[k - 1]) / ns;
      for (int i = 0; i < ns; ++i, ++q)
        p = Rk4(n.start[q], n.mid[q], n.start[q + 1], h, p, m, cr, hs, t_wall);
      if (!(p > 0) || !std::isfinite(p)) return false;
      (*pc)[k] = p;
    }
    return true;
  }

  double speed() const { return omega_; }
  double gas_constant() const { return r_air_; }

 private:
  struct Node {
    double x = 0, dx = 0;  // piston travel [m] and dx/dφ [m/rad]
  };
  struct Nodes {
    double delta = std::numeric_limits<double>::quiet_NaN();
    const std::vector<double>* tw = nullptr;
    std::vector<Node> start, mid;  // per substep; start has one more (the end)
  };

  static int Substeps(double a, double b) {
    return std::max(1, static_cast<int>(std::ceil(std::fabs(b - a) / 0.25 - 1e-9)));
  }

  Node At(double phi_deg) const {
    const double phi = units::DegToRad(phi_deg);
    return {geometry::PistonTravel(g_, phi), g_.CrankRadius() * geometry::KinematicR1(g_, phi)};
  }

  // The kinematics at the RK4 nodes for this δ (a few kept: the Jacobian alternates).
  const Nodes& NodesFor(const std::vector<double>& tw, double delta) const {
    for (const Nodes& c : cache_)
      if (c.tw == &tw && c.delta == delta) return c;
    Nodes& c = cache_[next_];
    next_ = (next_ + 1) % cache_.size();
    c.delta = delta;
    c.tw = &tw;
    c.start.clear();
    c.mid.clear();
    for (std::size_t k = 1; k < tw.size(); ++k) {
      const int ns = Substeps(tw[k - 1], tw[k]);
      const double h = (tw[k] - tw[k - 1]) / ns;
      for (int i = 0; i < ns; ++i) {
        const double phi = tw[k - 1] - delta + i * h;
        c.start.push_back(At(phi));
        c.mid.push_back(At(phi + h / 2));
      }
    }
    c.start.push_back(At(tw.back() - delta));
    return c;
  }

  // dp/dφ [Pa/deg] at a node for trapped mass m, ratio cr, heat-loss factor hs, wall tw.
  double Rate(const Node& nd, double p, double m, double cr, double hs, double tw) const {
    const double v = g_.SweptVolume() / (cr - 1.0) + g_.PistonArea() * nd.x;
    const double dv = g_.PistonArea() * nd.dx;
    const double t = p * v / (m * r_air_);
    const double tc = std::clamp(t, 200.0, 3500.0);
    const double gamma = gas_.Gamma(tc, 0.0);
    double dq = 0;  // wall heat into the gas [J/rad]
    if (hs != 0) {
      // Hohenberg (1979): h = 130 V^−0.06 p^0.8 T^−0.4 (c_m + 1.4)^0.8 [W/(m² K); m³, bar, K, m/s].
      const double h = c_hoh_ * std::exp(-0.06 * std::log(v) + 0.8 * std::log(std::max(p, 1.0)) -
                                         0.4 * std::log(tc));
      const double area = 2.0 * g_.PistonArea() + 4.0 * v / g_.bore_m;
      dq = hs * h * area * (tw - t) / omega_;
    }
    return (-gamma * p * dv / v + (gamma - 1.0) / v * dq) * units::kRadPerDeg;
  }

  double Rk4(const Node& a, const Node& b, const Node& c, double h, double p, double m, double cr,
             double hs, double tw) const {
    const double k1 = Rate(a, p, m, cr, hs, tw);
    const double k2 = Rate(b, p + h / 2 * k1, m, cr, hs, tw);
    const double k3 = Rate(b, p + h / 2 * k2, m, cr, hs, tw);
    const double k4 = Rate(c, p + h * k3, m, cr, hs, tw);
    return p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }

  geometry::CylinderGeometry<double> g_;
  thermo::GasModel gas_;
  double r_air_, omega_, cm_ = 0, c_hoh_ = 0;
  mutable std::array<Nodes, 3> cache_;
  mutable std::size_t next_ = 0;
};

double MeanAbout(const std::vector<double>& th, const std::vector<double>& p, double at) {
  double sum = 0;
  int cnt = 0;
  for (std::size_t j = 0; j < th.size(); ++j)
    if (std::fabs(th[j] - at) <= 1.0) {
      sum += p[j];
      ++cnt;
    }
  return cnt ? sum / cnt : kNaN;
}

}  // namespace

CompressionFit AnalyseCompression(const std::vector<double>& theta_rad,
                                  const std::vector<double>& p, const EngineData& e,
                                  const OperatingData& op, const Settings& s, const CycleResult& r,
                                  const std::vector<double>* start) {
  CompressionFit f;
  f.rms_pa = f.tdc_offset_deg = f.tdc_offset_se_deg = f.compression_ratio = kNaN;
  f.compression_ratio_se = f.peg_offset_pa = f.peg_offset_se_pa = f.corr_tdc_cr = kNaN;
  f.heat_loss_factor = s.heat_loss_factor;
  f.wall_temperature_k = s.wall_temperature_k;
  f.t_ivc_k = s.compression_fit_t_ivc_k;
  f.heat_loss_plus_50pct = f.wall_plus_100k = f.t_ivc_plus_50k = {kNaN, kNaN, kNaN};
  f.loss_angle_deg = f.tdc_offset_from_peak_deg = kNaN;
  f.free_heat_loss_factor = f.free_heat_loss_factor_se = f.free_tdc_offset_deg = kNaN;
  f.free_compression_ratio = f.free_compression_ratio_se = f.free_corr_cr_heat = kNaN;
  f.free_rms_pa = kNaN;
  f.poly_exponent = f.poly_tdc_offset_deg = f.poly_compression_ratio = kNaN;
  f.poly_peg_offset_pa = f.poly_rms_pa = kNaN;
  f.window = s.compression_fit;
  if (!start && s.compression_fit_cut_at_soc && r.combustion && std::isfinite(r.soc_deg))
    f.window.hi = std::min(f.window.hi, r.soc_deg - s.compression_fit_soc_margin_deg);
  std::vector<double> th(theta_rad.size());
  for (std::size_t j = 0; j < th.size(); ++j) th[j] = units::RadToDeg(theta_rad[j]);
  std::vector<double> tw, pw;
  for (std::size_t j = 0; j < th.size(); ++j)
    if (th[j] >= f.window.lo && th[j] <= f.window.hi) {
      tw.push_back(th[j]);
      pw.push_back(p[j]);
    }
  f.samples = static_cast<int>(tw.size());
  if (!(f.window.hi - f.window.lo >= 30.0) || f.samples < 50) {
    f.note = "no compression fit: the window [" + Fmt("%.1f", f.window.lo) + ", " +
             Fmt("%.1f", f.window.hi) + "] deg holds " + std::to_string(f.samples) +
             " samples (at least 30 deg and 50 samples needed)";
    return f;
  }
  for (double x : pw)
    if (!std::isfinite(x)) {
      f.note = "no compression fit: a non-finite pressure in the window";
      return f;
    }
  const Compression model(e, op);
  if (!(model.speed() > 0)) {
    f.note = "no compression fit: the engine speed is unknown (the wall heat needs it)";
    return f;
  }
  const double cr_geo = e.geometry.compression_ratio;
  const double p_ivc_meas = MeanAbout(th, p, e.ivc_deg);
  const double p_ivc = std::isfinite(p_ivc_meas) ? p_ivc_meas : op.p_intake_pa;

  // x = [p_c(φ0) bar, Δ bar, δ deg, CR, heat-loss factor]; assumptions: wall and IVC temperature.
  // The trapped mass follows from the pegged pressure at IVC: (p_IVC + Δ) V(IVC − δ)/(R T_IVC).
  auto residuals_at = [&](const std::vector<double>& x, double t_wall, double t_ivc,
                          std::vector<double>* res) {
    const double m = (p_ivc + x[1] * kBar) * model.Volume(e.ivc_deg - x[2], x[3]) /
                     (model.gas_constant() * t_ivc);
    if (!(m > 0) || !(x[0] > 0)) return false;
    std::vector<double> pc;
    if (!model.Integrate(tw, x[2], x[0] * kBar, m, x[3], x[4], t_wall, &pc)) return false;
    res->resize(tw.size());
    for (std::size_t k = 0; k < tw.size(); ++k) (*res)[k] = (pw[k] + x[1] * kBar - pc[k]) / kBar;
    return true;
  };
  const double t_wall = s.wall_temperature_k, t_ivc = s.compression_fit_t_ivc_k;
  LmProblem prob;
  prob.residuals = [&](const std::vector<double>& x, std::vector<double>* res) {
    return residuals_at(x, t_wall, t_ivc, res);
  };
  const double cr_lo = std::max(2.0, 0.5 * cr_geo), cr_hi = 1.5 * cr_geo;
  prob.lo = {1e-3, -5.0, -5.0, cr_lo, 0.0};
  prob.hi = {1e3, 5.0, 5.0, cr_hi, 20.0};
  prob.step = {1e-5 * std::max(1.0, pw[0] / kBar), 1e-5, 1e-4, 1e-4 * cr_geo, 1e-4};
  prob.fixed = {false, false, false, false, true};
  std::vector<double> x0 = {pw[0] / kBar, 0, 0, cr_geo, s.heat_loss_factor};
  if (start && start->size() == 5) {
    x0 = *start;
    x0[0] = pw[0] / kBar + x0[1];
    x0[4] = s.heat_loss_factor;
  }
  prob.forward = start != nullptr;  // a cycle of a stack, started at the mean cycle's solution
  const LmResult fit = Minimise(prob, x0, start ? 30 : 100);
  prob.forward = false;
  if (!fit.evaluable) {
    f.note =
        "no compression fit: the compression cannot be integrated from the start (a "
        "non-positive pressure or trapped mass)";
    return f;
  }
  const std::vector<double> cov = Covariance(fit);
  const std::vector<double>& x = fit.x;
  f.parameters = x;
  f.iterations = fit.iterations;
  f.rms_pa = std::sqrt(fit.ssr / static_cast<double>(fit.r.size())) * kBar;
  f.peg_offset_pa = x[1] * kBar;
  f.peg_offset_se_pa = Se(cov, 5, 1) * kBar;
  f.tdc_offset_deg = x[2];
  f.tdc_offset_se_deg = Se(cov, 5, 2);
  f.compression_ratio = x[3];
  f.compression_ratio_se = Se(cov, 5, 3);
  f.corr_tdc_cr = Corr(cov, 5, 2, 3);
  std::string bound;
  const char* names[] = {"start pressure", "peg offset", "TDC offset", "compression ratio"};
  for (std::size_t a = 1; a < 4; ++a) {
    const double tol = 10 * prob.step[a];
    if (x[a] <= prob.lo[a] + tol || x[a] >= prob.hi[a] - tol)
      bound += std::string(bound.empty() ? "" : ", ") + names[a];
  }
  f.ok = fit.converged && bound.empty() && std::isfinite(f.tdc_offset_se_deg) &&
         std::isfinite(f.compression_ratio_se);
  if (!fit.converged) {
    f.note =
        "the compression fit did not converge in " + std::to_string(fit.iterations) + " iterations";
  } else if (!bound.empty()) {
    f.note = "the compression fit ends at a bound (" + bound + "): no estimate";
  } else if (!f.ok) {
    f.note = "the compression fit is singular: no standard errors, no estimate";
  } else {
    f.note = "single-zone compression of air with Hohenberg's wall heat (x " +
             Fmt("%.2f", s.heat_loss_factor) + ", wall " + Fmt("%.0f", t_wall) + " K, T_IVC " +
             Fmt("%.0f", t_ivc) + " K) over [" + Fmt("%.1f", f.window.lo) + ", " +
             Fmt("%.1f", f.window.hi) + "] deg";
  }
  if (start) return f;  // a cycle of a stack: the main fit only

  // Sensitivities: the linearised refit dx = −(JᵀJ)⁻¹ Jᵀ ∂r/∂a · Δa for each assumption a.
  if (f.ok) {
    const std::size_t m = fit.r.size();
    auto shift = [&](auto&& residuals_with) {
      std::vector<double> rp, rm;
      if (!residuals_with(+1.0, &rp) || !residuals_with(-1.0, &rm))
        return CompressionFit::Shift{kNaN, kNaN, kNaN};
      std::vector<double> b(5, 0.0), dx;
      for (std::size_t j = 0; j < m; ++j)
        for (std::size_t a = 0; a < 5; ++a) b[a] -= fit.jac[j * 5 + a] * 0.5 * (rp[j] - rm[j]);
      if (!SolveDense(fit.jtj, b, &dx)) return CompressionFit::Shift{kNaN, kNaN, kNaN};
      return CompressionFit::Shift{dx[2], dx[3], dx[1] * kBar};
    };
    // Central differences over ±Δa: (r(a + Δa) − r(a − Δa))/2 is the change for +Δa.
    f.heat_loss_plus_50pct = shift([&](double sign, std::vector<double>* res) {
      std::vector<double> y = x;
      y[4] = x[4] * (1.0 + 0.5 * sign);
      return residuals_at(y, t_wall, t_ivc, res);
    });
    f.wall_plus_100k = shift([&](double sign, std::vector<double>* res) {
      return residuals_at(x, t_wall + 100.0 * sign, t_ivc, res);
    });
    f.t_ivc_plus_50k = shift([&](double sign, std::vector<double>* res) {
      return residuals_at(x, t_wall, t_ivc + 50.0 * sign, res);
    });
  }
  // The fitted compression continued past TDC: its peak lies the loss angle before TDC.
  if (f.ok) {
    const double m = (p_ivc + x[1] * kBar) * model.Volume(e.ivc_deg - x[2], x[3]) /
                     (model.gas_constant() * t_ivc);
    std::vector<double> path;
    model.Integrate(tw, x[2], x[0] * kBar, m, x[3], x[4], t_wall, &path);
    double pc = path.back();
    double phi = tw.back() - x[2];
    std::vector<double> ph, pp;
    while (phi < 15.0 && std::isfinite(pc)) {
      const double next = std::min(15.0, phi + 0.05);
      pc = model.Step(phi, next, pc, m, x[3], x[4], t_wall);
      phi = next;
      ph.push_back(phi);
      pp.push_back(pc);
    }
    const std::size_t k =
        static_cast<std::size_t>(std::max_element(pp.begin(), pp.end()) - pp.begin());
    if (!pp.empty() && k > 0 && k + 1 < pp.size()) {
      const double a = pp[k - 1], b = pp[k], c = pp[k + 1];
      const double den = a - 2 * b + c;
      const double peak = ph[k] + (den < 0 ? 0.5 * (a - c) / den * 0.05 : 0.0);
      f.loss_angle_deg = -peak;
      if (std::isfinite(r.compression_peak_deg))
        f.tdc_offset_from_peak_deg = r.compression_peak_deg + f.loss_angle_deg;
    }
  }
  // Identifiability check: the heat-loss factor free as well, started from the main fit.
  {
    LmProblem pf = prob;
    pf.fixed.clear();
    const LmResult ff = Minimise(pf, f.parameters.empty() ? x0 : f.parameters, 40);
    const std::vector<double> cf = ff.evaluable ? Covariance(ff) : std::vector<double>();
    if (ff.evaluable) {
      // Where it did not converge or ends at a bound the values show where the data lead.
      f.free_ok = ff.converged && !cf.empty() && ff.x[4] > pf.lo[4] + 1e-3 &&
                  ff.x[4] < pf.hi[4] - 1e-3 && ff.x[3] > cr_lo + 1e-3 && ff.x[3] < cr_hi - 1e-3;
      f.free_heat_loss_factor = ff.x[4];
      f.free_heat_loss_factor_se = Se(cf, 5, 4);
      f.free_tdc_offset_deg = ff.x[2];
      f.free_compression_ratio = ff.x[3];
      f.free_compression_ratio_se = Se(cf, 5, 3);
      f.free_corr_cr_heat = Corr(cf, 5, 3, 4);
      f.free_rms_pa = std::sqrt(ff.ssr / static_cast<double>(ff.r.size())) * kBar;
    }
  }
  // Polytropic variant: p + Δ = C V(θ − δ)^−n, y = [ln C, n, Δ bar, δ deg, CR].
  {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double nn = static_cast<double>(tw.size());
    bool positive = true;
    for (std::size_t k = 0; k < tw.size(); ++k) {
      if (!(pw[k] > 0)) positive = false;
      const double lx = std::log(model.Volume(tw[k], cr_geo)), ly = std::log(std::max(pw[k], 1.0));
      sx += lx;
      sy += ly;
      sxx += lx * lx;
      sxy += lx * ly;
    }
    const double slope = (sxy - sx * sy / nn) / (sxx - sx * sx / nn);
    if (positive && std::isfinite(slope)) {
      LmProblem pv;
      pv.residuals = [&](const std::vector<double>& y, std::vector<double>* res) {
        res->resize(tw.size());
        for (std::size_t k = 0; k < tw.size(); ++k) {
          const double v = model.Volume(tw[k] - y[3], y[4]);
          (*res)[k] = (pw[k] + y[2] * kBar - std::exp(y[0] - y[1] * std::log(v))) / kBar;
          if (!std::isfinite((*res)[k])) return false;
        }
        return true;
      };
      pv.lo = {-1e3, 1.0, -5.0, -5.0, cr_lo};
      pv.hi = {1e3, 1.8, 5.0, 5.0, cr_hi};
      pv.step = {1e-6, 1e-6, 1e-5, 1e-4, 1e-4 * cr_geo};
      const LmResult py = Minimise(pv, {(sy - slope * sx) / nn, -slope, 0.0, 0.0, cr_geo}, 100);
      if (py.evaluable && py.converged && py.x[4] > cr_lo + 1e-3 && py.x[4] < cr_hi - 1e-3) {
        f.poly_exponent = py.x[1];
        f.poly_peg_offset_pa = py.x[2] * kBar;
        f.poly_tdc_offset_deg = py.x[3];
        f.poly_compression_ratio = py.x[4];
        f.poly_rms_pa = std::sqrt(py.ssr / static_cast<double>(py.r.size())) * kBar;
      }
    }
  }
  return f;
}

std::vector<Warning> Checks(const CycleResult& r, const CompressionFit& f, const EngineData& e,
                            const OperatingData& op, const Settings& s) {
  std::vector<Warning> w;
  auto add = [&](const char* check, std::string msg, double value, double limit) {
    w.push_back({check, std::move(msg), value, limit});
  };
  const double bar = units::kPaPerBar;
  if (std::isfinite(r.peg_poly_offset_pa) && std::isfinite(r.peg_intake_offset_pa)) {
    const double d = r.peg_poly_offset_pa - r.peg_intake_offset_pa;
    if (std::fabs(d) > s.peg_tolerance_pa)
      add("peg_methods_disagree",
          "the two pegs disagree: the two-window polytropic peg would add " +
              Fmt("%+.3f", r.peg_poly_offset_pa / bar) + " bar, the intake-BDC peg " +
              Fmt("%+.3f", r.peg_intake_offset_pa / bar) + " bar (difference " +
              Fmt("%+.3f", d / bar) + " bar, tolerance " + Fmt("%.3g", s.peg_tolerance_pa / bar) +
              " bar)",
          d / bar, s.peg_tolerance_pa / bar);
  }
  if (std::isfinite(r.n_compression) &&
      (r.n_compression < s.n_compression_min || r.n_compression > s.n_compression_max))
    add("compression_exponent",
        "the compression polytropic exponent " + Fmt("%.4f", r.n_compression) + " over [" +
            Fmt("%.0f", s.compression.lo) + ", " + Fmt("%.0f", s.compression.hi) +
            "] deg is outside " + Fmt("%.2f", s.n_compression_min) + "-" +
            Fmt("%.2f", s.n_compression_max) + " (a peg or compression-ratio error?)",
        r.n_compression,
        r.n_compression < s.n_compression_min ? s.n_compression_min : s.n_compression_max);
  if (r.combustion && std::isfinite(r.soc_deg)) {
    const std::string soc = "the start of combustion " + Fmt("%+.1f", r.soc_deg) + " deg";
    if (op.has_injection && r.soc_deg < op.injection_deg)
      add("start_of_combustion",
          soc + " is before the start of injection " + Fmt("%+.1f", op.injection_deg) + " deg",
          r.soc_deg, op.injection_deg);
    if (op.has_injection && r.soc_deg > op.injection_deg + s.max_ignition_delay_deg)
      add("start_of_combustion",
          soc + " is " + Fmt("%.1f", r.soc_deg - op.injection_deg) +
              " deg after the start of injection " + Fmt("%+.1f", op.injection_deg) +
              " deg (more than " + Fmt("%.3g", s.max_ignition_delay_deg) + " deg)",
          r.soc_deg - op.injection_deg, s.max_ignition_delay_deg);
    if (r.soc_deg < s.soc_range.lo || r.soc_deg > s.soc_range.hi)
      add("start_of_combustion",
          soc + " is outside " + Fmt("%+.0f", s.soc_range.lo) + "..." +
              Fmt("%+.0f", s.soc_range.hi) + " deg ATDC",
          r.soc_deg, r.soc_deg < s.soc_range.lo ? s.soc_range.lo : s.soc_range.hi);
  }
  if (r.combustion && !(op.fuel_kg > 0))
    add("motored_combustion",
        "the trace shows combustion (apparent heat release " + Fmt("%.0f", r.q_cum_max_j) + " J, " +
            Fmt("%.0f", r.q_noise_j > 0 ? r.q_cum_max_j / r.q_noise_j : 0.0) +
            " times its noise) at a point given 0 mg of fuel: a motored point that burns, or a "
            "fired one whose fuel the set does not know",
        r.q_cum_max_j, 0.0);
  if (!r.combustion && op.fuel_kg > 0 && std::isfinite(r.q_cum_max_j))
    add("no_combustion",
        "no combustion found at a point given " + Fmt("%.3g", op.fuel_kg * 1e6) +
            " mg of fuel (apparent heat release " + Fmt("%.0f", r.q_cum_max_j) + " J, " +
            Fmt("%.1f", r.q_noise_j > 0 ? r.q_cum_max_j / r.q_noise_j : 0.0) +
            " times its noise; needs " + Fmt("%.3g", s.combustion_min_noise_sigmas) + " and " +
            Fmt("%.2g", s.combustion_min_fraction) +
            " of the compression work): a misfire, a motored trace, or one too noisy",
        r.q_cum_max_j,
        std::max(s.combustion_min_fraction * std::fabs(r.compression_work_j),
                 s.combustion_min_noise_sigmas * r.q_noise_j));
  // An estimate warns only where its deviation is also significant (more than 3 standard errors).
  if (f.ok && std::fabs(f.tdc_offset_deg) > s.tdc_tolerance_deg &&
      std::fabs(f.tdc_offset_deg) > 3.0 * f.tdc_offset_se_deg)
    add("tdc_offset",
        "the thermodynamic TDC lies at " + Fmt("%+.2f", f.tdc_offset_deg) +
            " deg of the trace's crank angle (compression fit, s.e. " +
            Fmt("%.2f", f.tdc_offset_se_deg) + " deg; tolerance " +
            Fmt("%.3g", s.tdc_tolerance_deg) + " deg): processing.tdc_offset_deg is off by that",
        f.tdc_offset_deg, s.tdc_tolerance_deg);
  const double dcr = f.compression_ratio - e.geometry.compression_ratio;
  if (f.ok && std::fabs(dcr) > s.cr_tolerance && std::fabs(dcr) > 3.0 * f.compression_ratio_se)
    add("compression_ratio",
        "the effective compression ratio " + Fmt("%.2f", f.compression_ratio) + " (s.e. " +
            Fmt("%.2f", f.compression_ratio_se) + ") differs from the geometric " +
            Fmt("%.2f", e.geometry.compression_ratio) + " by more than " +
            Fmt("%.3g", s.cr_tolerance),
        dcr, s.cr_tolerance);
  return w;
}

}  // namespace idisim::analysis
