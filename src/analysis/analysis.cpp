// Pressure-trace analysis (docs/analysis.md).
// SPDX-License-Identifier: MIT
#include "analysis/analysis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/errors.h"
#include "core/units.h"

namespace idisim::analysis {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool In(double x, WindowDeg w) { return x >= w.lo && x <= w.hi; }

double TotalVolume(const geometry::CylinderGeometry<double>& g, double theta_rad) {
  return geometry::MainVolume(g, theta_rad) + g.prechamber_volume_m3;
}

// p linearly interpolated at angle t (deg); NaN outside the samples.
double Interp(const std::vector<double>& th, const std::vector<double>& p, double t) {
  if (t < th.front() || t > th.back()) return kNaN;
  const auto it = std::lower_bound(th.begin(), th.end(), t);
  const std::size_t j = static_cast<std::size_t>(it - th.begin());
  if (j == 0) return p[0];
  const double f = (t - th[j - 1]) / (th[j] - th[j - 1]);
  return p[j - 1] + f * (p[j] - p[j - 1]);
}

// ∫ p dV from lo to hi (deg) by the trapezoid in V, p linear between samples, V exact at the clip
// points. NaN if [lo, hi] is not inside the samples.
double WorkBetween(const std::vector<double>& th, const std::vector<double>& p,
                   const std::vector<double>& v, const geometry::CylinderGeometry<double>& g,
                   double lo, double hi) {
  if (lo < th.front() || hi > th.back()) return kNaN;
  double w = 0;
  for (std::size_t j = 0; j + 1 < th.size(); ++j) {
    const double a = std::max(th[j], lo), b = std::min(th[j + 1], hi);
    if (b <= a) continue;
    const double pa = a == th[j] ? p[j] : Interp(th, p, a);
    const double pb = b == th[j + 1] ? p[j + 1] : Interp(th, p, b);
    const double va = a == th[j] ? v[j] : TotalVolume(g, units::DegToRad(a));
    const double vb = b == th[j + 1] ? v[j + 1] : TotalVolume(g, units::DegToRad(b));
    w += 0.5 * (pa + pb) * (vb - va);
  }
  return w;
}

// Central difference dp/dθ [per deg]; one-sided at the ends, or across the wrap when periodic.
std::vector<double> Derivative(const std::vector<double>& th, const std::vector<double>& p,
                               bool periodic) {
  const std::size_t n = th.size();
  std::vector<double> d(n);
  for (std::size_t j = 1; j + 1 < n; ++j) d[j] = (p[j + 1] - p[j - 1]) / (th[j + 1] - th[j - 1]);
  if (periodic) {
    d[0] = (p[1] - p[n - 1]) / (th[1] - (th[n - 1] - 720.0));
    d[n - 1] = (p[0] - p[n - 2]) / (th[0] + 720.0 - th[n - 2]);
  } else {
    d[0] = (p[1] - p[0]) / (th[1] - th[0]);
    d[n - 1] = (p[n - 1] - p[n - 2]) / (th[n - 1] - th[n - 2]);
  }
  return d;
}

// Angle at which y (rising through the samples j0…j1) first reaches `level`; NaN if never.
double Crossing(const std::vector<double>& th, const std::vector<double>& y, std::size_t j0,
                std::size_t j1, double level) {
  if (y[j0] >= level) return th[j0];
  for (std::size_t j = j0; j + 1 <= j1; ++j)
    if (y[j] < level && y[j + 1] >= level)
      return th[j] + (level - y[j]) / (y[j + 1] - y[j]) * (th[j + 1] - th[j]);
  return kNaN;
}

struct LogFit {
  double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  int n = 0;
  void Add(double x, double y) {
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    syy += y * y;
    ++n;
  }
  // Slope of y on x; NaN if degenerate.
  double Slope(double* r2) const {
    if (n < 3) return kNaN;
    const double cxx = sxx - sx * sx / n, cxy = sxy - sx * sy / n, cyy = syy - sy * sy / n;
    if (!(cxx > 1e-12)) return kNaN;
    if (r2) *r2 = cyy > 0 ? cxy * cxy / (cxx * cyy) : 1.0;
    return cxy / cxx;
  }
};

}  // namespace

Settings DefaultSettings(const EngineData& e, const OperatingData& op) {
  Settings s;
  const double comp_end = op.has_injection ? std::min(-30.0, op.injection_deg - 5.0) : -30.0;
  s.compression = {std::max(e.ivc_deg + 15.0, -90.0), comp_end};
  s.expansion = {e.evo_deg - 60.0, e.evo_deg - 10.0};
  s.heat_release = {e.ivc_deg, e.evo_deg};
  s.t_ivc_k = op.t_intake_k;
  const double fit_end = op.has_injection ? std::min(-3.0, op.injection_deg - 1.0) : -3.0;
  s.compression_fit = {std::max(e.ivc_deg + 15.0, -120.0), fit_end};
  s.compression_fit_t_ivc_k = op.t_intake_k + 40.0;
  return s;
}

double PolytropicExponent(const std::vector<double>& theta_deg, const std::vector<double>& p,
                          const std::vector<double>& volume, WindowDeg w, double* r2) {
  LogFit f;
  for (std::size_t j = 0; j < theta_deg.size(); ++j) {
    if (!In(theta_deg[j], w)) continue;
    if (!(p[j] > 0)) return kNaN;
    f.Add(std::log(volume[j]), std::log(p[j]));
  }
  double r = kNaN;
  const double slope = f.Slope(&r);
  if (r2) *r2 = r;
  return -slope;
}

double PolytropicPegOffset(const std::vector<double>& theta_deg, const std::vector<double>& p,
                           const std::vector<double>& volume, WindowDeg a, WindowDeg b,
                           double* n_out) {
  if (n_out) *n_out = kNaN;
  std::vector<double> la, lb, pa, pb;
  for (std::size_t j = 0; j < theta_deg.size(); ++j) {
    if (In(theta_deg[j], a)) {
      la.push_back(std::log(volume[j]));
      pa.push_back(p[j]);
    }
    if (In(theta_deg[j], b)) {
      lb.push_back(std::log(volume[j]));
      pb.push_back(p[j]);
    }
  }
  if (la.size() < 3 || lb.size() < 3) return kNaN;
  double pmin = std::numeric_limits<double>::infinity();
  for (double x : pa) pmin = std::min(pmin, x);
  for (double x : pb) pmin = std::min(pmin, x);
  auto slope = [](const std::vector<double>& lv, const std::vector<double>& pp, double d) {
    LogFit f;
    for (std::size_t i = 0; i < lv.size(); ++i) f.Add(lv[i], std::log(pp[i] + d));
    return -f.Slope(nullptr);
  };
  auto diff = [&](double d) { return slope(la, pa, d) - slope(lb, pb, d); };
  const double lo = -pmin + 1e-3 * std::max(1.0, std::fabs(pmin)), hi = 20e5;
  if (!(hi > lo)) return kNaN;
  // Scan a grid for sign changes, keep the one nearest Δ = 0 (where a peg error lies), bisect.
  const int m = 80;
  std::vector<double> grid;
  for (int i = 0; i <= m; ++i) grid.push_back(lo + (hi - lo) * static_cast<double>(i) / m);
  grid.push_back(0.0);
  std::sort(grid.begin(), grid.end());
  double best_a = kNaN, best_b = kNaN, fa_best = 0;
  double prev = grid[0], fprev = diff(prev);
  for (std::size_t i = 1; i < grid.size(); ++i) {
    const double x = grid[i], fx = diff(x);
    if (std::isfinite(fprev) && std::isfinite(fx) && (fprev <= 0) != (fx <= 0)) {
      const double mid = 0.5 * (prev + x);
      if (std::isnan(best_a) || std::fabs(mid) < std::fabs(0.5 * (best_a + best_b))) {
        best_a = prev;
        best_b = x;
        fa_best = fprev;
      }
    }
    prev = x;
    fprev = fx;
  }
  if (std::isnan(best_a)) return kNaN;
  double x0 = best_a, x1 = best_b, f0 = fa_best;
  for (int it = 0; it < 60; ++it) {
    const double xm = 0.5 * (x0 + x1), fm = diff(xm);
    if ((fm <= 0) == (f0 <= 0)) {
      x0 = xm;
      f0 = fm;
    } else {
      x1 = xm;
    }
  }
  const double d = 0.5 * (x0 + x1);
  if (n_out) *n_out = 0.5 * (slope(la, pa, d) + slope(lb, pb, d));
  return d;
}

double WoschniCoefficient(double bore_m, double p_pa, double t_k, double w_m_s) {
  return 3.26 * std::pow(bore_m, -0.2) * std::pow(p_pa / 1e3, 0.8) * std::pow(t_k, -0.55) *
         std::pow(w_m_s, 0.8);
}

double HohenbergCoefficient(double v_m3, double p_pa, double t_k, double mean_piston_speed_m_s) {
  return 130.0 * std::pow(v_m3, -0.06) * std::pow(p_pa / 1e5, 0.8) * std::pow(t_k, -0.4) *
         std::pow(mean_piston_speed_m_s + 1.4, 0.8);
}

CycleResult AnalyseCycle(const std::vector<double>& theta_rad, const std::vector<double>& p,
                         const std::vector<double>& p_pre_in, const EngineData& e,
                         const OperatingData& op, const Settings& s, CycleTrace* trace) {
  const std::size_t n = theta_rad.size();
  IDISIM_DEMAND(n >= 10 && p.size() == n);
  IDISIM_DEMAND(p_pre_in.empty() || p_pre_in.size() == n);
  const auto& g = e.geometry;
  const bool two = s.use_prechamber && !p_pre_in.empty() && g.prechamber_volume_m3 > 0;
  const std::vector<double>& p_pre = p_pre_in;
  std::vector<double> th(n), v(n), dv(n);
  for (std::size_t j = 0; j < n; ++j) {
    th[j] = units::RadToDeg(theta_rad[j]);
    if (j) IDISIM_DEMAND(th[j] > th[j - 1]);
    v[j] = TotalVolume(g, theta_rad[j]);
    dv[j] = geometry::MainVolumeRate(g, theta_rad[j]) * units::kRadPerDeg;  // m³/deg
  }
  const double vs = g.SweptVolume();
  const double step_end = th[n - 1] - th[n - 2];
  const bool periodic = std::fabs(th[n - 1] + step_end - (th[0] + 720.0)) < 0.5 * step_end;

  CycleResult r;
  r.noise_pa = std::max(NoiseEstimate(p), op.noise_floor_pa);
  r.noise_pre_pa = two ? std::max(NoiseEstimate(p_pre), op.noise_floor_pre_pa) : 0.0;
  // Work.
  r.imep_gross_pa = WorkBetween(th, p, v, g, -180.0, 180.0) / vs;
  if (periodic) {
    double w = WorkBetween(th, p, v, g, th[0], th[n - 1]);
    w += 0.5 * (p[n - 1] + p[0]) * (v[0] - v[n - 1]);
    r.imep_net_pa = w / vs;
  } else {
    r.imep_net_pa = kNaN;
  }
  r.imep_pumping_pa = r.imep_net_pa - r.imep_gross_pa;
  r.compression_work_j = -WorkBetween(th, p, v, g, std::max(e.ivc_deg, th[0]), 0.0);

  // Peaks and rise rate.
  const std::size_t jmax =
      static_cast<std::size_t>(std::max_element(p.begin(), p.end()) - p.begin());
  r.pmax_pa = p[jmax];
  r.pmax_deg = th[jmax];
  r.pmax_pre_pa = r.pmax_pre_deg = kNaN;
  if (!p_pre.empty()) {
    const std::size_t k =
        static_cast<std::size_t>(std::max_element(p_pre.begin(), p_pre.end()) - p_pre.begin());
    r.pmax_pre_pa = p_pre[k];
    r.pmax_pre_deg = th[k];
  }
  const std::vector<double> dp = Derivative(th, p, periodic);
  const std::vector<double> dpp =
      p_pre.empty() ? std::vector<double>() : Derivative(th, p_pre, periodic);
  r.dpdtheta_max_pa_deg = -std::numeric_limits<double>::infinity();
  r.dpdtheta_max_deg = kNaN;
  for (std::size_t j = 0; j < n; ++j)
    if (In(th[j], s.heat_release) && dp[j] > r.dpdtheta_max_pa_deg) {
      r.dpdtheta_max_pa_deg = dp[j];
      r.dpdtheta_max_deg = th[j];
    }
  if (std::isnan(r.dpdtheta_max_deg)) r.dpdtheta_max_pa_deg = kNaN;

  // Polytropic exponents.
  r.n_compression = PolytropicExponent(th, p, v, s.compression, &r.r2_compression);
  r.n_expansion = PolytropicExponent(th, p, v, s.expansion, &r.r2_expansion);

  // Pegging check.
  {
    double sum = 0;
    int cnt = 0;
    for (std::size_t j = 0; j < n; ++j)
      if (In(th[j], s.peg_intake)) {
        sum += p[j];
        ++cnt;
      }
    r.peg_intake_offset_pa = cnt >= 3 ? op.p_intake_pa - sum / cnt : kNaN;
    r.peg_poly_offset_pa =
        PolytropicPegOffset(th, p, v, s.peg_poly_a, s.peg_poly_b, &r.peg_poly_exponent);
  }

  // Single-zone apparent heat release over the window (docs/analysis.md).
  const thermo::GasModel gas(e.gas);
  const double r_air = gas.GasConstant(0.0);
  double p_ivc = 0;
  {
    double sum = 0;
    int cnt = 0;
    for (std::size_t j = 0; j < n; ++j)
      if (std::fabs(th[j] - e.ivc_deg) <= 1.0) {
        sum += p[j];
        ++cnt;
      }
    p_ivc = cnt ? sum / cnt : Interp(th, p, e.ivc_deg);
  }
  if (!(p_ivc > 0)) p_ivc = op.p_intake_pa;  // documented fallback
  const double v_ivc = TotalVolume(g, units::DegToRad(e.ivc_deg));
  const double mass = p_ivc * v_ivc / (r_air * s.t_ivc_k);
  r.trapped_mass_kg = mass;
  std::size_t j0 = n, j1 = 0;
  for (std::size_t j = 0; j < n; ++j)
    if (In(th[j], s.heat_release)) {
      j0 = std::min(j0, j);
      j1 = std::max(j1, j);
    }
  std::vector<double> temp(n, kNaN), gam(n, kNaN), hrr(n, kNaN), q(n, kNaN), mfb(n, kNaN);
  r.soc_deg = r.ca5_deg = r.ca10_deg = r.ca50_deg = r.ca90_deg = kNaN;
  r.burn_0_10_deg = r.burn_10_50_deg = r.burn_10_90_deg = r.burn_5_90_deg = kNaN;
  r.ignition_delay_deg = kNaN;
  r.q_cum_max_j = r.q_cum_end_j = r.hrr_max_j_deg = r.hrr_max_deg = kNaN;
  r.q_gross_max_j = r.q_wall_j = r.gross_release_fraction = kNaN;
  std::vector<double> qw(n, kNaN), hrr_g(n, kNaN), q_g(n, kNaN);
  if (j0 < n && j1 > j0 + 2) {
    const double afr1 = gas.StoichiometricAfr() + 1.0;
    std::vector<double> y(n, 0.0);
    std::size_t jsoc = j0;
    auto pass = [&]() {
      for (std::size_t j = j0; j <= j1; ++j) {
        const double rr = gas.GasConstant(y[j]);
        temp[j] = p[j] * v[j] / (mass * rr);
        const double tc = std::clamp(temp[j], 200.0, 3500.0);
        gam[j] = gas.Gamma(tc, y[j]);
        const double k = 1.0 / (gam[j] - 1.0);
        if (two) {
          const double vm = v[j] - g.prechamber_volume_m3;
          hrr[j] = gam[j] * k * p[j] * dv[j] + k * vm * dp[j] + k * g.prechamber_volume_m3 * dpp[j];
        } else {
          hrr[j] = gam[j] * k * p[j] * dv[j] + k * v[j] * dp[j];
        }
      }
      q[j0] = 0;
      for (std::size_t j = j0 + 1; j <= j1; ++j)
        q[j] = q[j - 1] + 0.5 * (hrr[j] + hrr[j - 1]) * (th[j] - th[j - 1]);
      // SOC: the minimum of Q before the largest rate after the compression window.
      std::size_t js = j0;
      while (js < j1 && th[js] < s.compression.hi) ++js;
      std::size_t jh = js;
      for (std::size_t j = js; j <= j1; ++j)
        if (hrr[j] > hrr[jh]) jh = j;
      jsoc = js;
      for (std::size_t j = js; j <= jh; ++j)
        if (q[j] < q[jsoc]) jsoc = j;
      r.hrr_max_j_deg = hrr[jh];
      r.hrr_max_deg = th[jh];
    };
    pass();
    // Second pass: products fraction from the burned fuel Q/LHV of the first pass.
    for (std::size_t j = j0; j <= j1; ++j)
      y[j] = j <= jsoc
                 ? 0.0
                 : std::clamp(std::max(0.0, q[j] - q[jsoc]) / e.lhv_j_kg * afr1 / mass, 0.0, 1.0);
    pass();
    std::size_t jq = jsoc;
    for (std::size_t j = jsoc; j <= j1; ++j)
      if (q[j] > q[jq]) jq = j;
    const double dq = q[jq] - q[jsoc];
    r.q_cum_max_j = dq;
    r.q_cum_end_j = q[j1];
    // The noise part of Q: the trapezoid of k V dp with central differences telescopes to
    // k V (ε_j−1/4 + ε_j/2 + ε_j+1/4) at each end of the interval (the p dV term adds a small
    // random walk), so ΔQ = Q(jq) − Q(jsoc) carries σ² = Σ_ends (3/8) k² (V_main² σ_main² +
    // V_pre² σ_pre²).
    auto end_var = [&](std::size_t j) {
      const double k = 1.0 / (gam[j] - 1.0);
      const double vm = two ? v[j] - g.prechamber_volume_m3 : v[j];
      const double vp = two ? g.prechamber_volume_m3 : 0.0;
      return 0.375 * k * k *
             (vm * vm * r.noise_pa * r.noise_pa + vp * vp * r.noise_pre_pa * r.noise_pre_pa);
    };
    r.q_noise_j = std::sqrt(end_var(jsoc) + end_var(jq));
    r.combustion = dq >= s.combustion_min_fraction * std::fabs(r.compression_work_j) && dq > 0 &&
                   dq >= s.combustion_min_noise_sigmas * r.q_noise_j;
    if (r.combustion) {
      r.soc_deg = th[jsoc];
      for (std::size_t j = j0; j <= j1; ++j)
        mfb[j] = j <= jsoc ? 0.0 : j >= jq ? 1.0 : (q[j] - q[jsoc]) / dq;
      r.ca5_deg = Crossing(th, mfb, jsoc, jq, 0.05);
      r.ca10_deg = Crossing(th, mfb, jsoc, jq, 0.10);
      r.ca50_deg = Crossing(th, mfb, jsoc, jq, 0.50);
      r.ca90_deg = Crossing(th, mfb, jsoc, jq, 0.90);
      r.burn_0_10_deg = r.ca10_deg - r.soc_deg;
      r.burn_10_50_deg = r.ca50_deg - r.ca10_deg;
      r.burn_10_90_deg = r.ca90_deg - r.ca10_deg;
      r.burn_5_90_deg = r.ca90_deg - r.ca5_deg;
      if (op.has_injection) r.ignition_delay_deg = r.soc_deg - op.injection_deg;
    }
    // Gross heat release: the net release plus the heat the gas gives the walls, h A (T − T_w),
    // A = 2 A_p + 4 V_main/B (head, piston, liner of the main chamber; the prechamber's walls of
    // an IDI engine are not in it), at the analysis' mean temperature.
    if (op.speed_rad_s > 0) {
      const double cm = g.stroke_m * op.speed_rad_s / kPi;  // mean piston speed 2 S n
      const double n_mot = std::isfinite(r.n_compression) ? r.n_compression : 1.35;
      const double p_r = p[j0], v_r = v[j0], t_r = temp[j0];
      // Woschni's C2: 3.24e-3 m/(s K) for direct injection, 6.22e-3 for a prechamber engine.
      const double c2 = g.prechamber_volume_m3 > 0 ? 6.22e-3 : 3.24e-3;
      for (std::size_t j = j0; j <= j1; ++j) {
        const double tc = std::clamp(temp[j], 200.0, 3500.0);
        double h = 0;
        if (s.wall_heat == WallHeat::kHohenberg) {
          h = HohenbergCoefficient(v[j], std::max(p[j], 1.0), tc, cm);
        } else if (s.wall_heat == WallHeat::kWoschni) {
          // w = 2.28 c_m + 3.24e-3 V_s T_r/(p_r V_r) (p − p_mot) after SOC (compression: c_m only).
          const double p_mot = p_r * std::pow(v_r / v[j], n_mot);
          const double comb = r.combustion && j > jsoc
                                  ? c2 * g.SweptVolume() * t_r / (p_r * v_r) * (p[j] - p_mot)
                                  : 0.0;
          h = WoschniCoefficient(g.bore_m, std::max(p[j], 1.0), tc,
                                 2.28 * cm + std::max(0.0, comb));
        }
        const double area = 2.0 * g.PistonArea() + 4.0 * (v[j] - g.prechamber_volume_m3) / g.bore_m;
        qw[j] = h * area * (tc - s.wall_temperature_k) / op.speed_rad_s * units::kRadPerDeg;
        hrr_g[j] = hrr[j] + qw[j];
      }
      q_g[j0] = 0;
      double w_total = 0;
      for (std::size_t j = j0 + 1; j <= j1; ++j) {
        q_g[j] = q_g[j - 1] + 0.5 * (hrr_g[j] + hrr_g[j - 1]) * (th[j] - th[j - 1]);
        w_total += 0.5 * (qw[j] + qw[j - 1]) * (th[j] - th[j - 1]);
      }
      if (s.wall_heat != WallHeat::kNone) r.q_wall_j = w_total;
      if (r.combustion) {
        double qmax = q_g[jsoc];
        for (std::size_t j = jsoc; j <= j1; ++j) qmax = std::max(qmax, q_g[j]);
        r.q_gross_max_j = qmax - q_g[jsoc];
        if (op.fuel_kg > 0 && s.wall_heat != WallHeat::kNone)
          r.gross_release_fraction = r.q_gross_max_j / (op.fuel_kg * e.lhv_j_kg);
      }
    }
  }

  // TDC check: the compression peak near TDC, before combustion.
  r.compression_peak_deg = r.loss_angle_deg = kNaN;
  {
    std::size_t jp = n;
    for (std::size_t j = 0; j < n; ++j)
      if (std::fabs(th[j]) <= s.tdc_search_deg && (jp == n || p[j] > p[jp])) jp = j;
    if (jp == n) {
      r.tdc_check = "no samples near TDC";
    } else if (std::fabs(th[jp]) >= s.tdc_search_deg - 1e-9 ||
               (jp > 0 && th[jp] - th[jp - 1] > 1.0)) {
      r.tdc_check = "no pressure peak within the search window about TDC";
    } else {
      // Least-squares parabola through the samples within ±2° of the largest sample.
      double s0 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0, t0 = 0, t1 = 0, t2 = 0;
      for (std::size_t j = 0; j < n; ++j) {
        const double x = th[j] - th[jp];
        if (std::fabs(x) > 2.0) continue;
        const double yv = (p[j] - p[jp]) / std::max(1.0, p[jp]);
        s0 += 1;
        s1 += x;
        s2 += x * x;
        s3 += x * x * x;
        s4 += x * x * x * x;
        t0 += yv;
        t1 += x * yv;
        t2 += x * x * yv;
      }
      // Normal equations [s4 s3 s2; s3 s2 s1; s2 s1 s0] [a b c] = [t2 t1 t0] (Cramer's rule).
      auto det3 = [](double a11, double a12, double a13, double a21, double a22, double a23,
                     double a31, double a32, double a33) {
        return a11 * (a22 * a33 - a23 * a32) - a12 * (a21 * a33 - a23 * a31) +
               a13 * (a21 * a32 - a22 * a31);
      };
      const double d = det3(s4, s3, s2, s3, s2, s1, s2, s1, s0);
      const double a = det3(t2, s3, s2, t1, s2, s1, t0, s1, s0) / d;
      const double b = det3(s4, t2, s2, s3, t1, s1, s2, t0, s0) / d;
      const double peak = (s0 >= 5 && a < 0) ? th[jp] - b / (2.0 * a) : th[jp];
      // A compression peak only while (almost) nothing has burned: MFB(peak) < 2 %.
      const double burned_at_peak = r.combustion ? Interp(th, mfb, peak) : 0.0;
      if (r.combustion && !(burned_at_peak < 0.02)) {
        r.tdc_check = "combustion starts before the compression peak: no thermodynamic TDC check";
      } else {
        r.compression_peak_deg = peak;
        r.loss_angle_deg = -peak;
        r.tdc_check =
            r.combustion ? "compression peak before the start of combustion" : "motored peak";
      }
    }
  }

  if (trace) {
    trace->theta_deg = th;
    trace->volume_m3 = v;
    trace->p_pa = p;
    trace->p_pre_pa = p_pre;
    trace->dpdtheta_pa_deg = dp;
    trace->temperature_k = temp;
    trace->gamma = gam;
    trace->hrr_j_deg = hrr;
    trace->q_cum_j = q;
    trace->mfb = mfb;
    trace->wall_heat_j_deg = qw;
    trace->hrr_gross_j_deg = hrr_g;
    trace->q_gross_cum_j = q_g;
  }
  return r;
}

double NoiseEstimate(const std::vector<double>& p) {
  if (p.size() < 5) return 0.0;
  std::vector<double> d(p.size() - 2);
  for (std::size_t j = 1; j + 1 < p.size(); ++j) d[j - 1] = p[j + 1] - 2.0 * p[j] + p[j - 1];
  auto median = [](std::vector<double> x) {
    const std::size_t m = x.size() / 2;
    std::nth_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(m), x.end());
    const double hi = x[m];
    if (x.size() % 2) return hi;
    return 0.5 * (hi + *std::max_element(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(m)));
  };
  const double med = median(d);
  for (double& x : d) x = std::fabs(x - med);
  return 1.4826 * median(d) / std::sqrt(6.0);
}

SignalQuality AssessSignal(const std::vector<std::vector<double>>& cycles,
                           const std::vector<double>& mean_p, const Settings& s, double step_deg,
                           double raw_noise_pa) {
  SignalQuality q;
  const std::vector<std::vector<double>>& raw =
      cycles.empty() ? std::vector<std::vector<double>>{mean_p} : cycles;
  std::vector<double> noise;
  for (const auto& c : raw) {
    noise.push_back(NoiseEstimate(c));
    if (c.empty()) continue;
    // The longest run of samples equal to the cycle's maximum.
    const double mx = *std::max_element(c.begin(), c.end());
    int run = 0;
    for (double x : c) {
      run = x == mx ? run + 1 : 0;
      q.clipped_run = std::max(q.clipped_run, run);
    }
  }
  std::sort(noise.begin(), noise.end());
  const std::size_t m = noise.size();
  q.noise_pa =
      std::max(m % 2 ? noise[m / 2] : 0.5 * (noise[m / 2 - 1] + noise[m / 2]), raw_noise_pa);
  q.clipped_run_deg = q.clipped_run > 1 ? (q.clipped_run - 1) * step_deg : 0.0;
  q.mean_noise_pa = NoiseEstimate(mean_p);
  const double peak = mean_p.empty() ? 0.0 : *std::max_element(mean_p.begin(), mean_p.end());
  q.noise_fraction = peak > 0 ? q.noise_pa / peak : kNaN;
  auto pct = [](double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.2g %%", 100.0 * x);
    return std::string(b);
  };
  q.verdict = "good";
  if (!(q.noise_fraction <= s.noise_unusable_fraction)) {
    q.verdict = "unusable";
    q.reasons.push_back("sample noise " + pct(q.noise_fraction) +
                        " of the peak pressure (unusable above " + pct(s.noise_unusable_fraction) +
                        ")");
  } else if (q.noise_fraction > s.noise_marginal_fraction) {
    q.verdict = "marginal";
    q.reasons.push_back("sample noise " + pct(q.noise_fraction) +
                        " of the peak pressure (marginal above " + pct(s.noise_marginal_fraction) +
                        ")");
  }
  if (q.clipped_run >= s.clipped_run_samples && q.clipped_run_deg >= s.clipped_run_deg) {
    if (q.verdict == "good") q.verdict = "marginal";
    char deg[32];
    std::snprintf(deg, sizeof deg, "%.3g", q.clipped_run_deg);
    q.reasons.push_back(std::to_string(q.clipped_run) + " equal samples (" + deg +
                        " deg) at a cycle's maximum (a clipped sensor or ADC?)");
  }
  return q;
}

CycleStatistics Statistics(const std::vector<CycleResult>& c, const Settings& s, bool mean_burns) {
  CycleStatistics st;
  st.cycles = static_cast<int>(c.size());
  if (c.empty()) return st;
  auto mean_std = [&](auto get, double* mean, double* sd) {
    double sum = 0;
    int k = 0;
    for (const auto& x : c)
      if (std::isfinite(get(x))) {
        sum += get(x);
        ++k;
      }
    *mean = k ? sum / k : kNaN;
    double q = 0;
    for (const auto& x : c)
      if (std::isfinite(get(x))) q += (get(x) - *mean) * (get(x) - *mean);
    *sd = k > 1 ? std::sqrt(q / (k - 1)) : kNaN;
  };
  double sd_g = 0;
  mean_std([](const CycleResult& x) { return x.imep_net_pa; }, &st.imep_net_mean_pa,
           &st.imep_net_std_pa);
  mean_std([](const CycleResult& x) { return x.imep_gross_pa; }, &st.imep_gross_mean_pa, &sd_g);
  st.imep_net_cov = st.imep_net_std_pa / std::fabs(st.imep_net_mean_pa);
  st.imep_gross_cov = sd_g / std::fabs(st.imep_gross_mean_pa);
  double mn = std::numeric_limits<double>::infinity();
  for (const auto& x : c)
    if (std::isfinite(x.imep_net_pa)) mn = std::min(mn, x.imep_net_pa);
  st.imep_net_lnv = std::isfinite(mn) ? mn / st.imep_net_mean_pa : kNaN;
  mean_std([](const CycleResult& x) { return x.pmax_pa; }, &st.pmax_mean_pa, &st.pmax_std_pa);
  mean_std([](const CycleResult& x) { return x.pmax_deg; }, &st.pmax_deg_mean, &st.pmax_deg_std);
  mean_std([](const CycleResult& x) { return x.ca50_deg; }, &st.ca50_mean_deg, &st.ca50_std_deg);
  std::vector<double> qs;
  int burning = 0;
  for (const auto& x : c) {
    qs.push_back(std::isfinite(x.q_cum_max_j) ? x.q_cum_max_j : 0.0);
    burning += x.combustion ? 1 : 0;
  }
  std::vector<double> sorted = qs;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t m = sorted.size();
  st.q_median_j = m % 2 ? sorted[m / 2] : 0.5 * (sorted[m / 2 - 1] + sorted[m / 2]);
  st.fired = mean_burns || 2 * burning > st.cycles;
  st.cycle_class.assign(c.size(), 0);
  if (st.fired) {
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (qs[i] < s.misfire_fraction * st.q_median_j) {
        st.cycle_class[i] = 2;
        ++st.misfires;
      } else if (qs[i] < s.partial_burn_fraction * st.q_median_j) {
        st.cycle_class[i] = 1;
        ++st.partial_burns;
      }
    }
  }
  return st;
}

double ExhaustCombustionEfficiency(double co, double co2, double hc, int hc_carbon_atoms,
                                   double lhv_j_kg, double fuel_h_to_c) {
  const double hc_carbon = hc_carbon_atoms * hc;
  const double carbon = co2 + co + hc_carbon;
  if (!(carbon > 0) || !(lhv_j_kg > 0)) return std::numeric_limits<double>::quiet_NaN();
  constexpr double kCoHeatingValueJMol = 283.0e3;
  const double fuel_j_per_mol_c = lhv_j_kg * (12.011e-3 + 1.008e-3 * fuel_h_to_c);
  return 1.0 - (co * kCoHeatingValueJMol / fuel_j_per_mol_c + hc_carbon) / carbon;
}

}  // namespace idisim::analysis
