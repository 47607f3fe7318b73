// Pre-processing of measured pressure cycles (see trace_processing.h).
// SPDX-License-Identifier: MIT
#include "analysis/trace_processing.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "analysis/analysis.h"
#include "analysis/savitzky_golay.h"
#include "core/errors.h"
#include "core/units.h"
#include "geometry/slider_crank.h"

namespace idisim::analysis {
namespace {
constexpr double kCycleDeg = 720.0;
}  // namespace

std::vector<double> TdcFrameAngles(const std::vector<double>& theta_deg, double tdc_offset_deg,
                                   std::vector<std::size_t>* order) {
  const std::size_t n = theta_deg.size();
  std::vector<double> w(n);
  for (std::size_t j = 0; j < n; ++j) {
    const double t = theta_deg[j] - tdc_offset_deg;
    w[j] = t - kCycleDeg * std::floor((t + 360.0) / kCycleDeg);
  }
  std::size_t rot = 0;
  for (std::size_t j = 1; j < n; ++j)
    if (w[j] < w[j - 1]) {
      rot = j;
      break;
    }
  order->assign(n, 0);
  for (std::size_t j = 0; j < n; ++j) (*order)[j] = (j + rot) % n;
  std::vector<double> out(n);
  for (std::size_t j = 0; j < n; ++j) out[j] = w[(*order)[j]];
  for (std::size_t j = 1; j < n; ++j) IDISIM_DEMAND(out[j] > out[j - 1]);
  return out;
}

GridSteps StepsOf(const std::vector<double>& theta_deg) {
  GridSteps s{std::numeric_limits<double>::infinity(), 0};
  for (std::size_t j = 1; j < theta_deg.size(); ++j) {
    s.min_deg = std::min(s.min_deg, theta_deg[j] - theta_deg[j - 1]);
    s.max_deg = std::max(s.max_deg, theta_deg[j] - theta_deg[j - 1]);
  }
  return s;
}

bool CoversCycle(const std::vector<double>& theta_deg) {
  const std::size_t n = theta_deg.size();
  IDISIM_DEMAND(n >= 2);
  const double step = (theta_deg.back() - theta_deg.front()) / static_cast<double>(n - 1);
  return std::fabs(step * static_cast<double>(n) - kCycleDeg) < 0.5 * step;
}

void SmoothCycles(int window, int order, bool periodic, Cycles* cycles) {
  for (auto& c : *cycles) c = SmoothSavitzkyGolay(c, window, order, periodic);
}

double WindowMean(const std::vector<double>& theta_deg, const std::vector<double>& p, double lo_deg,
                  double hi_deg, int* count) {
  double s = 0;
  int n = 0;
  for (std::size_t j = 0; j < p.size(); ++j) {
    if (theta_deg[j] >= lo_deg - 1e-9 && theta_deg[j] <= hi_deg + 1e-9) {
      s += p[j];
      ++n;
    }
  }
  *count = n;
  return n > 0 ? s / n : 0.0;
}

bool FixedExponentPegOffset(const std::vector<double>& theta_deg, const std::vector<double>& p,
                            const PolytropicPeg& g, double* offset_pa) {
  geometry::CylinderGeometry<double> geo{0.1, g.stroke_m, g.con_rod_m, g.compression_ratio, 0.0};
  double sxx = 0, sx = 0, sxp = 0, sp = 0;
  int n = 0;
  double vmin = std::numeric_limits<double>::infinity(), vmax = 0;
  for (std::size_t j = 0; j < p.size(); ++j) {
    if (theta_deg[j] < g.window_lo_deg - 1e-9 || theta_deg[j] > g.window_hi_deg + 1e-9) continue;
    const double v = geometry::MainVolume(geo, units::DegToRad(theta_deg[j]));
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
    const double x = std::pow(v / geo.ClearanceVolume(), -g.exponent);
    sxx += x * x;
    sx += x;
    sxp += x * p[j];
    sp += p[j];
    ++n;
  }
  if (n < kMinPegSamples || vmax < 1.05 * vmin) return false;
  // Minimise Σ (C x − Δ − p)²:  [Σx² −Σx; −Σx n] [C; Δ] = [Σxp; −Σp].
  const double det = sxx * n - sx * sx;
  if (!(std::fabs(det) > 1e-12 * sxx * n)) return false;
  *offset_pa = (sxx * (-sp) + sx * sxp) / det;
  return std::isfinite(*offset_pa);
}

CycleMean MeanOverCycles(const Cycles& c, double sigma_floor_pa) {
  IDISIM_DEMAND(!c.empty());
  const std::size_t ncyc = c.size(), n = c[0].size();
  CycleMean m;
  m.mean.assign(n, 0.0);
  m.sigma.assign(n, sigma_floor_pa);
  m.std_dev.assign(n, 0.0);
  for (std::size_t j = 0; j < n; ++j) {
    double s = 0;
    for (std::size_t k = 0; k < ncyc; ++k) s += c[k][j];
    const double mean = s / static_cast<double>(ncyc);
    m.mean[j] = mean;
    if (ncyc > 1) {
      double q = 0;
      for (std::size_t k = 0; k < ncyc; ++k) q += (c[k][j] - mean) * (c[k][j] - mean);
      const double sd = std::sqrt(q / static_cast<double>(ncyc - 1));
      m.std_dev[j] = sd;
      m.sigma[j] = std::max(sd, sigma_floor_pa);
    }
  }
  return m;
}

double MedianNoise(const Cycles& cycles) {
  std::vector<double> v;
  for (const auto& c : cycles) v.push_back(NoiseEstimate(c));
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

}  // namespace idisim::analysis
