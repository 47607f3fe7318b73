// Governor-constant fit (see governor_fit.h).
// SPDX-License-Identifier: MIT
#include "calibration/governor_fit.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>

#include "core/errors.h"
#include "io/text.h"
#include "transient/common.h"

namespace idisim::calibration {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const std::set<std::string> kTargetNames = {"speed_droop_pct",   "min_speed_time_s",
                                            "recovery_period_s", "settling_time_s",
                                            "equilibrium_cycle", "final_fuel_mg"};

/// Sets the model value at `pointer` (file units) through the field registry.
void SetModelValue(engine::EngineParams<double>* m, const std::string& pointer, double file_value) {
  bool found = false;
  engine::VisitFields(*m, [&](double& v, const engine::FieldInfo& f) {
    if (pointer == f.pointer) {
      v = io::ToSi(file_value, f);
      found = true;
    }
  });
  IDISIM_DEMAND(found);
}

double ModelValue(const engine::EngineParams<double>& m, const std::string& pointer) {
  double out = kNaN;
  engine::VisitFields(m, [&](const double& v, const engine::FieldInfo& f) {
    if (pointer == f.pointer) out = io::ToFileUnits(v, f);
  });
  return out;
}

struct Problem {
  const GovernorRecipe& recipe;
  io::LoadedScenario base;
  int* simulations;

  engine::EngineParams<double> Params(const double* theta) const {
    engine::EngineParams<double> p = base.model.params;
    for (std::size_t i = 0; i < recipe.free.size(); ++i)
      SetModelValue(&p, recipe.free[i].pointer, theta[i]);
    return p;
  }

  /// The recipe's target quantities of one transient at θ.
  std::vector<double> Outputs(const double* theta,
                              transient::TransientResult* run = nullptr) const {
    const engine::EngineParams<double> p = Params(theta);
    transient::TransientOptions opt;
    opt.progress = false;
    ++*simulations;
    const transient::TransientResult r = transient::RunTransient(p, base.scenario, opt);
    std::vector<double> y;
    for (const auto& t : recipe.targets)
      y.push_back(TargetQuantity(r, t.name, &base.scenario, &p.governor));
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
    std::fprintf(stderr, "fit-governor: iteration %d, cost %.6g, step %.3g\n", s.iteration, s.cost,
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

GovernorRecipe LoadGovernorRecipe(const std::string& path, const std::vector<std::string>& sets) {
  GovernorRecipe rec;
  rec.path = path;
  io::Json j = io::LoadJsonFile(path);
  io::ApplyOverrides(j, sets, path);
  rec.document = j;
  auto fail = [&](const std::string& what) { throw ConfigError(path + ": " + what); };
  // Checked reads: a wrong type names the pointer and the expected kind.
  auto number = [&](const io::Json& v, const std::string& where) {
    if (!v.is_number()) fail(where + " = " + v.dump() + ": expected a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) fail(where + ": violated constraint finite");
    return x;
  };
  const std::set<std::string> keys = {"scenario", "scenario_set", "free",
                                      "targets",  "solver",       "description"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!keys.count(it.key())) fail("unknown key /" + it.key());
  for (const char* k : {"scenario", "free", "targets"})
    if (!j.contains(k)) fail(std::string("missing key /") + k);
  if (!j["scenario"].is_string()) fail("/scenario: expected a string");
  if (j.contains("description") && !j["description"].is_string())
    fail("/description: expected a string, got " + j["description"].dump());
  fs::path sc = j["scenario"].get<std::string>();
  if (!sc.is_absolute()) sc = fs::path(path).parent_path() / sc;
  rec.scenario = sc.lexically_normal().string();
  if (j.contains("scenario_set")) {
    if (!j["scenario_set"].is_array()) fail("/scenario_set: expected an array of \"/ptr=value\"");
    for (std::size_t i = 0; i < j["scenario_set"].size(); ++i) {
      const auto& s = j["scenario_set"][i];
      if (!s.is_string())
        fail("/scenario_set/" + std::to_string(i) + " = " + s.dump() +
             ": expected a string \"/ptr=value\"");
      rec.scenario_sets.push_back(s.get<std::string>());
    }
  }
  if (!j["free"].is_array() || j["free"].empty()) fail("/free: expected a non-empty array");
  for (std::size_t i = 0; i < j["free"].size(); ++i) {
    const auto& f = j["free"][i];
    const std::string where = "/free/" + std::to_string(i);
    if (!f.is_object()) fail(where + ": expected an object {pointer, initial, lower, upper}");
    for (auto it = f.begin(); it != f.end(); ++it)
      if (it.key() != "pointer" && it.key() != "initial" && it.key() != "lower" &&
          it.key() != "upper")
        fail("unknown key " + where + "/" + it.key());
    GovernorFree g;
    if (!f.contains("pointer"))
      fail(where + "/pointer: missing (a model pointer, e.g. /governor/servo_B)");
    if (!f["pointer"].is_string())
      fail(where + "/pointer = " + f["pointer"].dump() + ": expected a string (a model pointer)");
    g.pointer = f["pointer"].get<std::string>();
    const auto field = io::FindField(g.pointer);
    if (!field) fail(where + "/pointer = \"" + g.pointer + "\": no such model value");
    for (const auto& other : rec.free)
      if (other.pointer == g.pointer)
        fail(where + "/pointer = \"" + g.pointer + "\": violated constraint each value free once");
    for (const char* k : {"lower", "upper"})
      if (!f.contains(k)) fail(where + "/" + k + ": missing (expected a number)");
    g.lower = number(f["lower"], where + "/lower");
    g.upper = number(f["upper"], where + "/upper");
    g.initial = f.contains("initial") ? number(f["initial"], where + "/initial") : kNaN;
    if (!(g.lower < g.upper)) fail(where + ": violated constraint lower < upper");
    // The bounds must lie in the model file's own range of the value, so that every point the
    // fit can reach (and the fitted model it writes) is a valid model.
    const bool lo_ok = field->min_inclusive ? g.lower >= field->min : g.lower > field->min;
    const bool hi_ok = field->max_inclusive ? g.upper <= field->max : g.upper < field->max;
    if (!lo_ok || !hi_ok)
      fail(where + ": bounds [" + io::FormatG(g.lower, 12) + ", " + io::FormatG(g.upper, 12) +
           "]: violated constraint within the model range of " + g.pointer + " " +
           (field->min_inclusive ? "[" : "(") + io::FormatG(field->min, 12) + ", " +
           io::FormatG(field->max, 12) + (field->max_inclusive ? "]" : ")"));
    rec.free.push_back(g);
  }
  if (!j["targets"].is_object() || j["targets"].empty()) fail("/targets: expected an object");
  for (auto it = j["targets"].begin(); it != j["targets"].end(); ++it) {
    if (!kTargetNames.count(it.key()))
      fail("/targets/" + it.key() +
           ": unknown target (speed_droop_pct, min_speed_time_s, recovery_period_s, "
           "settling_time_s, "
           "equilibrium_cycle, final_fuel_mg)");
    if (!it->is_object()) fail("/targets/" + it.key() + ": expected an object {value, tolerance}");
    GovernorTarget t;
    t.name = it.key();
    if (!it->contains("value") || !it->contains("tolerance"))
      fail("/targets/" + it.key() + ": needs value and tolerance");
    for (auto k = it->begin(); k != it->end(); ++k)
      if (k.key() != "value" && k.key() != "tolerance")
        fail("unknown key /targets/" + it.key() + "/" + k.key());
    t.value = number((*it)["value"], "/targets/" + it.key() + "/value");
    t.tolerance = number((*it)["tolerance"], "/targets/" + it.key() + "/tolerance");
    if (!(t.tolerance > 0)) fail("/targets/" + it.key() + "/tolerance: violated constraint > 0");
    rec.targets.push_back(t);
  }
  if (j.contains("solver")) {
    const auto& s = j["solver"];
    if (!s.is_object()) fail("/solver: expected an object");
    for (auto it = s.begin(); it != s.end(); ++it) {
      if (it.key() == "max_iterations") {
        const double m = number(*it, "/solver/max_iterations");
        if (!(m >= 0 && m <= 10000 && m == std::floor(m)))
          fail("/solver/max_iterations = " + it->dump() +
               ": violated constraint integer in [0, 10000]");
        rec.max_iterations = static_cast<int>(m);
      } else if (it.key() == "relative_step") {
        rec.relative_step = number(*it, "/solver/relative_step");
        if (!(rec.relative_step > 0 && rec.relative_step <= 0.5))
          fail("/solver/relative_step = " + it->dump() + ": violated constraint 0 < value <= 0.5");
      } else {
        fail("unknown key /solver/" + it.key());
      }
    }
  }
  return rec;
}

GovernorFitResult FitGovernor(const GovernorRecipe& recipe) {
  const auto t0 = std::chrono::steady_clock::now();
  GovernorFitResult out;
  Problem prob{recipe,
               io::LoadScenario(recipe.scenario, recipe.model_override, recipe.scenario_sets),
               &out.simulations};
  const std::size_t n = recipe.free.size();
  std::vector<double> theta(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double init = std::isnan(recipe.free[i].initial)
                            ? ModelValue(prob.base.model.params, recipe.free[i].pointer)
                            : recipe.free[i].initial;
    if (!(init >= recipe.free[i].lower && init <= recipe.free[i].upper))
      throw ConfigError(recipe.path + ": /free/" + std::to_string(i) + ": initial value " +
                        io::FormatG(init, 12) +
                        ": violated constraint lower <= initial <= upper (" +
                        io::FormatG(recipe.free[i].lower, 12) + ", " +
                        io::FormatG(recipe.free[i].upper, 12) + ")");
    theta[i] = init;
  }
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
  so.callbacks.push_back(&progress);
  so.update_state_every_iteration = true;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  out.values = theta;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.iterations = static_cast<int>(summary.iterations.size());
  out.termination = ceres::TerminationTypeToString(summary.termination_type);
  out.full_report = summary.BriefReport();
  out.model = prob.base.model;
  for (std::size_t i = 0; i < n; ++i)
    SetModelValue(&out.model.params, recipe.free[i].pointer, theta[i]);
  out.outputs = prob.Outputs(theta.data(), &out.final_run);
  if (summary.termination_type == ceres::FAILURE) {
    out.failure = "the solver failed: " + summary.message;
  } else {
    for (std::size_t k = 0; k < recipe.targets.size(); ++k)
      if (!std::isfinite(out.outputs[k])) {
        out.failure = "target " + recipe.targets[k].name + " is undefined at the end point (" +
                      (out.final_run.stop_reason.empty() ? std::string("no run")
                                                         : out.final_run.stop_reason) +
                      ")";
        break;
      }
  }
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace idisim::calibration
