// Synthetic "measured" pressure traces from a steady run (see synthetic_trace.h).
// SPDX-License-Identifier: MIT
#include "engine/synthetic_trace.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/cycle_angle.h"
#include "core/errors.h"
#include "core/units.h"

namespace idisim::engine {

StandardNormal::StandardNormal(std::uint64_t seed, Sequence sequence)
    : sequence_(sequence), gen64_(seed), gen32_(static_cast<std::uint32_t>(seed)) {}

double StandardNormal::operator()() {
  if (sequence_ == Sequence::kStdLibrary) return std_normal_(gen32_);
  if (has_spare_) {
    has_spare_ = false;
    return spare_;
  }
  const double u1 = static_cast<double>((gen64_() >> 11) + 1) * 0x1.0p-53;  // (0, 1]
  const double u2 = static_cast<double>(gen64_() >> 11) * 0x1.0p-53;        // [0, 1)
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double t = 2.0 * kPi * u2;
  spare_ = r * std::sin(t);
  has_spare_ = true;
  return r * std::cos(t);
}

PeriodicPressure::PeriodicPressure(const SteadyResult& run, bool prechamber, TraceInterpolation how)
    : how_(how) {
  const auto& tr = run.trace;
  if (tr.size() < (how_ == TraceInterpolation::kLinear ? 1u : 4u))
    throw Error("synthetic trace: the run recorded too few trace rows (" +
                std::to_string(tr.size()) + ")");
  for (const auto& row : tr) theta_.push_back(row.theta_rad);
  if (how_ == TraceInterpolation::kLinear) {
    for (const auto& row : tr) p_.push_back(prechamber ? row.d.p_pre : row.d.p_main);
    return;
  }
  // Catmull–Rom: the rows must be θ_0 + i h, i < n, with n h one cycle.
  const std::size_t n = tr.size();
  h_ = tr[1].theta_rad - tr[0].theta_rad;
  const double tol = 1e-6 * h_;
  bool uniform = h_ > 0 && std::fabs(static_cast<double>(n) * h_ - kCycleRad) <= tol;
  for (std::size_t i = 1; uniform && i < n; ++i)
    uniform = std::fabs(tr[i].theta_rad - tr[i - 1].theta_rad - h_) <= tol;
  if (!uniform)
    throw Error(
        "synthetic trace: Catmull-Rom interpolation needs uniformly spaced trace rows (the same "
        "fine and coarse step, dividing the cycle); the run's first step is " +
        std::to_string(units::RadToDeg(h_)) + " deg");
  // The cycle once more either side, so that the interpolator never clamps inside the cycle.
  for (int rep = -1; rep <= 1; ++rep)
    for (const auto& row : tr) p_.push_back(prechamber ? row.d.p_pre : row.d.p_main);
  theta0_ = tr[0].theta_rad - kCycleRad;
}

double PeriodicPressure::operator()(double theta_rad) const {
  return how_ == TraceInterpolation::kLinear ? Linear(theta_rad) : CatmullRom(theta_rad);
}

double PeriodicPressure::Linear(double theta_rad) const {
  const double t = WrapToCycle(theta_rad, theta_.front());
  const std::size_t n = theta_.size();
  // Segment i: [θ_i, θ_{i+1}], the last one wraps to θ_0 + period.
  const std::size_t hi =
      static_cast<std::size_t>(std::upper_bound(theta_.begin(), theta_.end(), t) - theta_.begin());
  const std::size_t i = hi - 1;  // hi ≥ 1 since t ≥ θ_0
  const double t0 = theta_[i];
  const double t1 = i + 1 < n ? theta_[i + 1] : theta_[0] + kCycleRad;
  const double p1 = i + 1 < n ? p_[i + 1] : p_[0];
  const double w = (t - t0) / (t1 - t0);
  return p_[i] + w * (p1 - p_[i]);
}

double PeriodicPressure::CatmullRom(double theta_rad) const {
  // Angles within a cycle of the trace's own are taken as they are (the extension covers them);
  // others are wrapped into it first.
  double theta = theta_rad;
  if (theta < theta_.front() - 0.5 * kCycleRad || theta >= theta_.front() + 1.5 * kCycleRad)
    theta = WrapToCycle(theta, theta_.front());
  const double x = (theta - theta0_) / h_;  // index coordinate in p_
  const int n = static_cast<int>(p_.size());
  const int i = std::clamp(static_cast<int>(std::floor(x)), 1, n - 3);
  const double t = x - i;
  const double p0 = p_[i - 1], p1 = p_[i], p2 = p_[i + 1], p3 = p_[i + 2];
  return p1 + 0.5 * t * (p2 - p0) + t * t * (p0 - 2.5 * p1 + 2.0 * p2 - 0.5 * p3) +
         t * t * t * (1.5 * (p1 - p2) + 0.5 * (p3 - p0));
}

TraceSynthesizer::TraceSynthesizer(const SteadyResult& fired, const SteadyResult* motored,
                                   const SyntheticTraceOptions& options)
    : o_(options) {
  IDISIM_DEMAND(o_.step_deg > 0);
  const SteadyResult& base = motored ? *motored : fired;
  const PeriodicPressure fm(fired, false, o_.interpolation), fp(fired, true, o_.interpolation);
  const PeriodicPressure bm(base, false, o_.interpolation), bp(base, true, o_.interpolation);
  const std::size_t m = static_cast<std::size_t>(std::lround(720.0 / o_.step_deg));
  for (std::size_t j = 0; j < m; ++j) {
    const double a = -360.0 + static_cast<double>(j) * o_.step_deg;
    const double theta = units::DegToRad(a - o_.tdc_shift_deg);  // the truth's angle
    angles_deg_.push_back(a);
    fired_main_.push_back(fm(theta));
    fired_pre_.push_back(fp(theta));
    base_main_.push_back(bm(theta));
    base_pre_.push_back(bp(theta));
  }
}

SyntheticCycle TraceSynthesizer::Cycle(double factor, StandardNormal& normal) const {
  const std::size_t m = samples();
  SyntheticCycle c;
  c.p_main_pa.resize(m);
  c.p_pre_pa.resize(m);
  for (std::size_t j = 0; j < m; ++j) {
    const double zm = normal();
    const double zp = normal();
    c.p_main_pa[j] =
        base_main_[j] + factor * (fired_main_[j] - base_main_[j]) + o_.noise_pa * zm + o_.offset_pa;
    c.p_pre_pa[j] =
        base_pre_[j] + factor * (fired_pre_[j] - base_pre_[j]) + o_.noise_pa * zp + o_.offset_pa;
  }
  return c;
}

}  // namespace idisim::engine
