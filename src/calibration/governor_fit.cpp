// Governor-constant fit (see governor_fit.h).
// SPDX-License-Identifier: MIT
#include "calibration/governor_fit.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <thread>
#include <utility>

#include "core/errors.h"
#include "core/units.h"
#include "study/designs.h"
#include "transient/common.h"

namespace idisim::calibration {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Num(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.12g", v);
  return buf;
}

/// f(value, row) for every scalar of a model and its hardware.
template <typename F>
void VisitAll(engine::EngineModel* m, transient::Hardware* h, F&& f) {
  engine::VisitFields(*m, f);
  transient::VisitHardwareFields(*h, f);
}

}  // namespace

void SetGovernorFitValue(GovernorFitProblem* p, const std::string& pointer, double file_value) {
  bool found = false;
  VisitAll(&p->model, &p->hardware, [&](double& v, const FieldInfo& f) {
    if (f.Pointer() == pointer) {
      v = ToSi(file_value, f);
      found = true;
    }
  });
  IDISIM_DEMAND(found);
}

double GovernorFitValue(const GovernorFitProblem& p, const std::string& pointer) {
  GovernorFitProblem copy = p;
  double out = kNaN;
  VisitAll(&copy.model, &copy.hardware, [&](double& v, const FieldInfo& f) {
    if (f.Pointer() == pointer) out = ToFileUnits(v, f);
  });
  return out;
}

namespace {

struct Problem {
  const GovernorRecipe& recipe;
  const GovernorFitProblem& base;
  int* simulations;

  GovernorFitProblem Params(const double* theta) const {
    GovernorFitProblem p = base;
    for (std::size_t i = 0; i < recipe.free.size(); ++i)
      SetGovernorFitValue(&p, recipe.free[i].pointer, theta[i]);
    return p;
  }

  /// The recipe's target quantities at θ: one transient if a target needs it, one steady run per
  /// operating point that a target names.
  std::vector<double> Outputs(const double* theta,
                              transient::TransientResult* run = nullptr) const {
    const GovernorFitProblem p = Params(theta);
    bool transient_needed = false;
    for (const auto& t : recipe.targets) transient_needed = transient_needed || t.point.empty();
    transient::TransientResult r;
    if (transient_needed) {
      transient::TransientOptions opt;
      opt.progress = false;
      ++*simulations;
      r = transient::RunTransient(p.model, p.hardware, base.scenario, opt);
    }
    std::vector<std::optional<std::pair<engine::SteadyResult, engine::EngineModel>>> steady(
        recipe.points.size());
    auto steady_value = [&](const std::string& point, const std::string& name) {
      for (std::size_t i = 0; i < recipe.points.size(); ++i) {
        if (recipe.points[i].name != point) continue;
        if (!steady[i]) {
          engine::EngineModel m = PointModel(p, recipe.points[i]);
          ++*simulations;
          engine::SteadyOptions so;
          so.fixed_steps = true;  // a fit target: smooth in the constants
          steady[i].emplace(engine::RunSteady(m, so), m);
        }
        return SteadyQuantity(steady[i]->first, steady[i]->second, name);
      }
      return kNaN;
    };
    std::vector<double> y;
    for (const auto& t : recipe.targets) {
      if (t.point.empty()) {
        y.push_back(TargetQuantity(r, t.name, &base.scenario, &p.hardware.governor));
      } else {
        double v = steady_value(t.point, t.name);
        if (!t.relative_to.empty()) v /= steady_value(t.relative_to, t.name);
        y.push_back(v);
      }
    }
    if (run) *run = r;
    return y;
  }
};

/// Residuals (y_k − target_k)/tol_k; a stall or an undefined output gives a large finite residual
/// so that the line search backs off instead of failing.
struct TargetsCost {
  const Problem* problem;
  bool operator()(double const* const* params, double* residuals) const {
    const std::vector<double> y = problem->Outputs(params[0]);
    const auto& t = problem->recipe.targets;
    for (std::size_t k = 0; k < t.size(); ++k)
      residuals[k] = std::isfinite(y[k]) ? (y[k] - t[k].value) / t[k].tolerance : 1e3;
    return true;
  }
};

class Progress : public ceres::IterationCallback {
 public:
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    std::fprintf(stderr, "fit-targets: iteration %d, cost %.6g, step %.3g\n", s.iteration, s.cost,
                 s.step_norm);
    return ceres::SOLVER_CONTINUE;
  }
};

}  // namespace

double StopCriterionRatio(const transient::CycleRecord& rec, const transient::CycleRecord& last,
                          const transient::Scenario& sc, double t_full,
                          const governor::GovernorParams<double>& gov) {
  auto rel = [](double a, double b, double scale) { return std::fabs(a - b) / scale; };
  return std::max({rel(rec.speed_rad_s, last.speed_rad_s, last.speed_rad_s) / sc.speed_tolerance,
                   rel(rec.engine_torque_nm, last.engine_torque_nm, t_full) / sc.speed_tolerance,
                   rel(rec.load_torque_nm, last.load_torque_nm, t_full) / sc.speed_tolerance,
                   rel(rec.sleeve_m, last.sleeve_m, gov.sleeve_ref_m) / sc.governor_tolerance,
                   rel(rec.servo_m, last.servo_m, gov.servo_ref_m) / sc.governor_tolerance});
}

double EquilibriumCycle(const transient::TransientResult& r, const transient::Scenario& sc,
                        const governor::GovernorParams<double>& gov) {
  const auto& c = r.cycles;
  if (r.stalled || c.size() < 2) return kNaN;
  auto ratio = [&](std::size_t k) {
    return StopCriterionRatio(c[k], c[k - 1], sc, r.full_load_torque_nm, gov);
  };
  // Walk back from the end to the last cycle that fails the test (or is not tested).
  std::size_t k = c.size() - 1;
  while (k >= 1 && c[k].t_end_s > sc.schedule_s && ratio(k) < 1.0) --k;
  double frac = 0;
  if (k >= 1 && k + 1 < c.size() && c[k].t_end_s > sc.schedule_s) {
    const double l0 = std::log(ratio(k)), l1 = std::log(std::max(ratio(k + 1), 1e-300));
    frac = std::clamp(l0 / (l0 - l1), 0.0, 1.0);
  }
  return c[k].cycle + frac + 1.0;
}

namespace {

/// The steady quantities a target may name, each with its value in file units.
using SteadyFigure = double (*)(const engine::SteadySummary&, const engine::EngineModel&);
struct SteadyQuantityRow {
  const char* name;
  SteadyFigure value;
};
constexpr double kBarPerPa = 1.0 / units::kPaPerBar;
const SteadyQuantityRow kSteadyQuantities[] = {
    {"imep_net_bar", [](const auto& s, const auto&) { return s.imep_net_pa * kBarPerPa; }},
    {"pmax_main_bar", [](const auto& s, const auto&) { return s.pmax_main_pa * kBarPerPa; }},
    {"pmax_main_deg", [](const auto& s, const auto&) { return units::RadToDeg(s.pmax_main_rad); }},
    {"pmax_pre_bar",
     [](const auto& s, const auto& m) {
       return m.HasPrechamber() ? s.pmax_pre_pa * kBarPerPa : kNaN;
     }},
    {"pre_lead_max_bar", [](const auto& s, const auto&) { return s.pre_lead_max_pa * kBarPerPa; }},
    {"max_dp_dtheta_bar_deg",
     [](const auto& s, const auto&) {
       return s.max_dp_dtheta_pa_rad * kBarPerPa * units::kRadPerDeg;
     }},
    {"max_dp_dtheta_deg",
     [](const auto& s, const auto&) { return units::RadToDeg(s.max_dp_dtheta_rad); }},
    {"pre_lag_max_bar", [](const auto& s, const auto&) { return s.pre_lag_max_pa * kBarPerPa; }},
    {"pre_lead_over_lag",
     [](const auto& s, const auto&) { return s.pre_lead_max_pa / s.pre_lag_max_pa; }},
    {"max_hrr_step_j_deg",
     [](const auto& s, const auto&) { return s.max_hrr_step_j_rad * units::kRadPerDeg; }},
    {"ignition_lw_delay_deg",
     [](const auto& s, const auto&) {
       return units::RadToDeg(s.ignition_rad - s.soi_dynamic_rad);
     }},
    {"injected_at_ignition", [](const auto& s, const auto&) { return s.injected_at_ignition; }},
    {"prepared_at_ignition", [](const auto& s, const auto&) { return s.prepared_at_ignition; }},
    {"ca5_deg", [](const auto& s, const auto&) { return units::RadToDeg(s.ca5_rad); }},
    {"ca10_deg", [](const auto& s, const auto&) { return units::RadToDeg(s.ca10_rad); }},
    {"ca50_deg", [](const auto& s, const auto&) { return units::RadToDeg(s.ca50_rad); }},
    {"ca90_deg", [](const auto& s, const auto&) { return units::RadToDeg(s.ca90_rad); }},
    {"burn_duration_10_90_deg",
     [](const auto& s, const auto&) { return units::RadToDeg(s.ca90_rad - s.ca10_rad); }},
    {"combustion_efficiency_evo",
     [](const auto& s, const auto&) { return s.combustion_efficiency_evo; }},
    {"indicated_efficiency", [](const auto& s, const auto&) { return s.indicated_efficiency; }},
    {"bsfc_g_kwh", [](const auto& s, const auto&) { return s.bsfc_kg_j * 1e3 * 3.6e6; }},
    // CA5 after the dynamic start of injection (static timing + ω · delay).
    {"ignition_delay_deg",
     [](const auto& s, const auto& m) {
       const auto& inj = m.config.injection;
       const double soi = inj.static_timing_rad + m.config.operating.speed_rad_s * inj.delay_s;
       return units::RadToDeg(s.ca5_rad - soi);
     }},
};

}  // namespace

const std::vector<std::string>& SteadyQuantityNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& q : kSteadyQuantities) n.emplace_back(q.name);
    return n;
  }();
  return names;
}

double SteadyQuantity(const engine::SteadyResult& r, const engine::EngineModel& m,
                      const std::string& name) {
  if (r.summary.diverged) return kNaN;
  for (const auto& q : kSteadyQuantities)
    if (name == q.name) return q.value(r.summary, m);
  return kNaN;
}

engine::EngineModel PointModel(const GovernorFitProblem& p, const SteadyPoint& point) {
  GovernorFitProblem q = p;
  for (const auto& [pointer, value] : point.values) SetGovernorFitValue(&q, pointer, value);
  q.model.config.operating.speed_rad_s = units::RpmToRadS(point.speed_rpm);
  q.model.config.operating.fuel_kg = point.fuel_mg * units::kKgPerMg;
  return q.model;
}

double TargetQuantity(const transient::TransientResult& r, const std::string& name,
                      const transient::Scenario* sc, const governor::GovernorParams<double>* gov) {
  if (r.stalled || r.diverged || r.cycles.size() < 3) return kNaN;
  if (name == "equilibrium_cycle") return sc && gov ? EquilibriumCycle(r, *sc, *gov) : kNaN;
  if (name == "speed_droop_pct") return 100.0 * r.speed_droop;
  if (name == "final_fuel_mg") return r.final_fuel_kg * 1e6;
  if (name == "recovery_period_s") return r.recovery_period_s;
  if (name == "settling_time_s") {
    // Last time the cycle-mean speed is outside ±0.1 % of its final value (interpolated between
    // cycle mid-times): a continuous stand-in for the cycle at which the stop criteria hold.
    const auto& c = r.cycles;
    const double wf = c.back().speed_rad_s, band = 1e-3 * wf;
    auto tm = [&](std::size_t k) { return 0.5 * (c[k].t_start_s + c[k].t_end_s); };
    for (std::size_t k = c.size() - 1; k > 0; --k) {
      const double e1 = std::fabs(c[k].speed_rad_s - wf), e0 = std::fabs(c[k - 1].speed_rad_s - wf);
      if (e0 > band && e1 <= band) return tm(k - 1) + (tm(k) - tm(k - 1)) * (e0 - band) / (e0 - e1);
    }
    return tm(0);
  }
  if (name == "min_speed_time_s") {
    // Time of the speed minimum: vertex of the parabola through the cycle-mean speeds around the
    // discrete minimum (continuous in the parameters, unlike the cycle index).
    const auto& c = r.cycles;
    std::size_t i = 0;
    for (std::size_t k = 1; k < c.size(); ++k)
      if (c[k].speed_rad_s < c[i].speed_rad_s) i = k;
    auto tm = [&](std::size_t k) { return 0.5 * (c[k].t_start_s + c[k].t_end_s); };
    if (i == 0 || i + 1 >= c.size()) return tm(i);
    const double t0 = tm(i - 1), t1 = tm(i), t2 = tm(i + 1);
    const double y0 = c[i - 1].speed_rad_s, y1 = c[i].speed_rad_s, y2 = c[i + 1].speed_rad_s;
    const double d = (t0 - t1) * (t0 - t2) * (t1 - t2);
    const double a = (t2 * (y1 - y0) + t1 * (y0 - y2) + t0 * (y2 - y1)) / d;
    const double b = (t2 * t2 * (y0 - y1) + t1 * t1 * (y2 - y0) + t0 * t0 * (y1 - y2)) / d;
    if (!(a > 0)) return t1;
    return std::clamp(-b / (2 * a), t0, t2);
  }
  return kNaN;
}

namespace {

/// The recipe's initial values (the model's where the recipe gives none), each checked against its
/// bounds.
std::vector<double> InitialValues(const GovernorRecipe& recipe, const GovernorFitProblem& base) {
  std::vector<double> theta(recipe.free.size());
  for (std::size_t i = 0; i < theta.size(); ++i) {
    const double init = std::isnan(recipe.free[i].initial)
                            ? GovernorFitValue(base, recipe.free[i].pointer)
                            : recipe.free[i].initial;
    if (!(init >= recipe.free[i].lower && init <= recipe.free[i].upper))
      throw ConfigError(recipe.path + ": /free/" + std::to_string(i) + ": initial value " +
                        Num(init) + ": violated constraint lower <= initial <= upper (" +
                        Num(recipe.free[i].lower) + ", " + Num(recipe.free[i].upper) + ")");
    theta[i] = init;
  }
  return theta;
}

}  // namespace

GovernorFitResult FitGovernor(const GovernorRecipe& recipe, const GovernorFitProblem& base) {
  const auto t0 = std::chrono::steady_clock::now();
  GovernorFitResult out;
  Problem prob{recipe, base, &out.simulations};
  const std::size_t n = recipe.free.size();
  std::vector<double> theta = InitialValues(recipe, base);
  out.initial_outputs = prob.Outputs(theta.data());
  ceres::Problem problem;
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = recipe.relative_step;
  auto* cost = new ceres::DynamicNumericDiffCostFunction<TargetsCost, ceres::CENTRAL>(
      new TargetsCost{&prob}, ceres::TAKE_OWNERSHIP, nd);
  cost->AddParameterBlock(static_cast<int>(n));
  cost->SetNumResiduals(static_cast<int>(recipe.targets.size()));
  problem.AddResidualBlock(cost, nullptr, theta.data());
  for (std::size_t i = 0; i < n; ++i) {
    problem.SetParameterLowerBound(theta.data(), static_cast<int>(i), recipe.free[i].lower);
    problem.SetParameterUpperBound(theta.data(), static_cast<int>(i), recipe.free[i].upper);
  }
  ceres::Solver::Options so;
  so.max_num_iterations = recipe.max_iterations;
  so.linear_solver_type = ceres::DENSE_QR;
  so.num_threads = 1;
  so.function_tolerance = 1e-6;
  so.parameter_tolerance = 1e-6;
  Progress progress;
  if (recipe.progress) so.callbacks.push_back(&progress);
  so.update_state_every_iteration = true;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  out.values = theta;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.termination = ceres::TerminationTypeToString(summary.termination_type);
  out.full_report = summary.BriefReport();
  out.fitted = base;
  for (std::size_t i = 0; i < n; ++i)
    SetGovernorFitValue(&out.fitted, recipe.free[i].pointer, theta[i]);
  out.outputs = prob.Outputs(theta.data(), &out.final_run);
  if (summary.termination_type == ceres::FAILURE) {
    out.failure = "the solver failed: " + summary.message;
  } else {
    for (std::size_t k = 0; k < recipe.targets.size(); ++k)
      if (!std::isfinite(out.outputs[k])) {
        const auto& t = recipe.targets[k];
        out.failure = "target " + t.Label() + " is undefined at the end point (" +
                      (!t.point.empty() ? std::string("steady run at \"") + t.point +
                                              "\" diverged, is motored or has no such figure"
                       : out.final_run.stop_reason.empty() ? std::string("no run")
                                                           : out.final_run.stop_reason) +
                      ")";
        break;
      }
  }
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

GovernorFitResult FitTargets(const GovernorRecipe& recipe, const GovernorFitProblem& base) {
  const int n = std::max(1, recipe.multistart.starts);
  if (n == 1) return FitGovernor(recipe, base);
  const auto t0 = std::chrono::steady_clock::now();
  const int d = static_cast<int>(recipe.free.size());
  std::vector<std::vector<double>> u;
  try {
    u = study::StartDesign(n, d, recipe.multistart.design, recipe.multistart.seed);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(recipe.path + ": /multistart/design: " + e.what());
  }
  // Start 0 is checked (and its model values filled in) before any start runs.
  const std::vector<double> initial0 = InitialValues(recipe, base);
  std::vector<GovernorRecipe> recipes(n, recipe);
  for (int s = 0; s < n; ++s) {
    recipes[s].progress = false;
    if (s == 0) {
      for (int i = 0; i < d; ++i) recipes[0].free[i].initial = initial0[i];
      continue;
    }
    for (int i = 0; i < d; ++i) {
      GovernorFree& f = recipes[s].free[i];
      f.initial = study::FromUnit(u[s - 1][i], f.lower, f.upper, f.log_scale);
    }
  }
  std::vector<GovernorFitResult> runs(n);
  std::vector<std::exception_ptr> errors(n);
  std::atomic<int> next{0};
  std::mutex mu;
  int done = 0;
  const int threads = std::clamp(recipe.multistart.threads > 0
                                     ? recipe.multistart.threads
                                     : static_cast<int>(std::thread::hardware_concurrency()),
                                 1, n);
  std::fprintf(stderr, "fit-targets: %d starts (%s) on %d thread(s)\n", n,
               recipe.multistart.design.c_str(), threads);
  auto worker = [&] {
    for (int s; (s = next.fetch_add(1)) < n;) {
      try {
        runs[s] = FitGovernor(recipes[s], base);
      } catch (const std::exception& e) {
        // A start that throws is a failed start; the fit fails only if every start does.
        errors[s] = std::current_exception();
        runs[s].failure = std::string("the start threw: ") + e.what();
      } catch (...) {
        errors[s] = std::current_exception();
        runs[s].failure = "the start threw";
      }
      const std::lock_guard<std::mutex> lock(mu);
      ++done;
      if (errors[s])
        std::fprintf(stderr, "fit-targets: %d/%d done (start %d): error\n", done, n, s);
      else
        std::fprintf(stderr,
                     "fit-targets: %d/%d done (start %d): cost %.6g -> %.6g, %s%s, %.1f s\n", done,
                     n, s, runs[s].initial_cost, runs[s].final_cost, runs[s].termination.c_str(),
                     runs[s].failure.empty() ? "" : (", failed: " + runs[s].failure).c_str(),
                     runs[s].wall_time_s);
    }
  };
  std::vector<std::thread> pool;
  try {
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  } catch (...) {
    // No more threads: the calling thread takes the rest of the starts.
    worker();
  }
  for (auto& t : pool) t.join();
  bool all_threw = true;
  for (const auto& e : errors) all_threw = all_threw && e != nullptr;
  if (all_threw) std::rethrow_exception(errors.front());
  int best = -1;
  for (int s = 0; s < n; ++s)
    if (runs[s].failure.empty() && (best < 0 || runs[s].final_cost < runs[best].final_cost))
      best = s;
  if (best < 0) best = 0;  // every start failed: report the recipe's own start
  GovernorFitResult out = runs[best];
  out.best_start = best;
  out.simulations = 0;
  for (int s = 0; s < n; ++s) {
    GovernorFitResult::Start st;
    for (const auto& f : recipes[s].free) st.initial.push_back(f.initial);
    st.values = runs[s].values;
    st.outputs = runs[s].outputs;
    st.initial_cost = runs[s].initial_cost;
    st.final_cost = runs[s].final_cost;
    st.iterations = runs[s].iterations;
    st.simulations = runs[s].simulations;
    st.termination = runs[s].termination;
    st.failure = runs[s].failure;
    out.simulations += runs[s].simulations;
    out.starts.push_back(std::move(st));
  }
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace idisim::calibration
