// `idisim bench`: cycles per second of the cycle model (double and ceres::Jet) and the accuracy of
// the default step against a four-times-finer reference.
// SPDX-License-Identifier: MIT
#include <ceres/jet.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <type_traits>
#include <vector>

#include "cli/commands.h"
#include "core/units.h"
#include "engine/integrate.h"
#include "engine/steady.h"
#include "io/model_json.h"

namespace idisim::cli {
namespace {

using Clock = std::chrono::steady_clock;

// Runs `cycles` cycles at the model's operating point from the periodic state `y0`; returns
// wall-clock seconds.
template <typename T>
double TimeCycles(const engine::EngineModel& pd, const engine::CycleState<double>& y0, int cycles) {
  const engine::CylinderParams<T> cyl = pd.cylinder.template Cast<T>();
  const engine::ModelConfig& p = pd.config;
  thermo::GasModel gas(p.gas);
  engine::CycleModel<T> model(cyl, p, gas);
  const std::vector<double> grid = engine::CycleGrid(p);
  engine::CycleState<T> y;
  for (int i = 0; i < engine::kStateSize; ++i) y[i] = T(y0[i]);
  const auto cond = engine::MakeConditions(p, p.operating.speed_rad_s, p.operating.fuel_kg,
                                           p.operating.fuel_kg, 0.0);
  // Error-controlled steps for double when the model asks for them (Jets, as in calibrations,
  // always step on the fixed grid).
  const double rtol = std::is_same_v<T, double> ? p.numerics.step_tolerance : 0.0;
  const auto t0 = Clock::now();
  for (int c = 0; c < cycles; ++c) {
    engine::ResetForNewCycle(&y);
    auto none = [](int, double, const auto&, const auto&) {};
    if constexpr (std::is_same_v<T, double>) {
      if (rtol > 0) {
        engine::IntegrateCycleAdaptive(model, cond, grid, rtol, &y, none);
        continue;
      }
    }
    engine::IntegrateCycle(model, cond, grid, &y, none);
  }
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

Runner RegisterBench(CLI::App& app) {
  struct Opts {
    std::string model;
    std::vector<std::string> sets;
    int cycles = 200;
  };
  auto o = std::make_shared<Opts>();
  auto* cmd = app.add_subcommand("bench", "benchmark the cycle model (double and Jet)");
  cmd->add_option("model", o->model, "engine model file (JSON)")->required();
  cmd->add_option("--set", o->sets, "override a model value: /json/pointer=value (repeatable)");
  cmd->add_option("--cycles", o->cycles,
                  "cycles to time (double, in 5 repetitions; Jets run a tenth)")
      ->check(CLI::Range(1, 1000000));
  return [o]() -> int {
    const io::LoadedModel m = io::LoadModel(o->model, o->sets);
    const engine::EngineModel& em = m.model;
    const engine::ModelConfig& p = em.config;
    engine::SteadyOptions opt;
    opt.record_trace = false;
    const auto t0 = Clock::now();
    const engine::SteadyResult ref = engine::RunSteady(em, opt);
    const double steady_s = std::chrono::duration<double>(Clock::now() - t0).count();
    if (ref.summary.diverged) {
      std::fprintf(stderr,
                   "idisim bench: the steady run of %s diverged (non-finite state) in cycle %d; "
                   "nothing to time\n",
                   o->model.c_str(), ref.summary.cycles_simulated);
      return 3;
    }
    // Periodic state at IVC of the default step.
    thermo::GasModel gas(p.gas);
    engine::CycleModel<double> model(em.cylinder, p, gas);
    const double phi0 = engine::IvcAngle(p);
    auto y0 = engine::InitialState<double>(model, phi0, p.boundary.p_intake_pa,
                                           p.boundary.t_intake_k + 40.0, 0.0);
    // A few settling cycles from the initial estimate so the timed cycles are representative.
    {
      const std::vector<double> grid = engine::CycleGrid(p);
      const auto cond = engine::MakeConditions(p, p.operating.speed_rad_s, p.operating.fuel_kg,
                                               p.operating.fuel_kg, 0.0);
      for (int c = 0; c < 4; ++c) {
        engine::ResetForNewCycle(&y0);
        engine::IntegrateCycle(model, cond, grid, &y0,
                               [](int, double, const auto&, const auto&) {});
      }
    }
    // Best of five repetitions (wall-clock time on a shared VM is noisy upwards only).
    auto best = [&](auto timer, int cycles) {
      double t = 1e300;
      for (int r = 0; r < 5; ++r) t = std::min(t, timer(cycles));
      return t;
    };
    const int reps_cycles = std::max(1, o->cycles / 5);
    const double t_double = best([&](int c) { return TimeCycles<double>(em, y0, c); }, reps_cycles);
    const int jet_cycles = std::max(1, o->cycles / 50);
    const double t_jet =
        best([&](int c) { return TimeCycles<ceres::Jet<double, 8>>(em, y0, c); }, jet_cycles);
    // Accuracy against a 4x finer fixed step (CA50 needs the recorded trace).
    engine::EngineModel fine = em;
    fine.config.numerics.step_rad = p.numerics.step_rad / 4.0;
    fine.config.numerics.coarse_step_rad = p.numerics.coarse_step_rad / 4.0;
    fine.config.numerics.step_tolerance = 0.0;
    engine::SteadyOptions rec;
    const engine::SteadyResult rf = engine::RunSteady(fine, rec);
    const engine::SteadyResult rr = engine::RunSteady(em, rec);
    const auto rel = [](double a, double b) { return std::fabs(a - b) / std::fabs(b); };
    io::Json j;
    j["model"] = p.name;
    j["step_deg"] = units::RadToDeg(p.numerics.step_rad);
    j["coarse_step_deg"] = units::RadToDeg(p.numerics.coarse_step_rad);
    j["step_tolerance"] = p.numerics.step_tolerance;
    j["steps_per_cycle"] = rr.summary.steps_per_cycle;
    j["steps_rejected_per_cycle"] = rr.summary.steps_rejected;
    j["timing"] = "best of 5 repetitions, one core";
    j["cycles_per_second_double"] = reps_cycles / t_double;
    j["cycles_per_second_jet8"] = jet_cycles / t_jet;
    j["steady_run_wall_s"] = steady_s;
    j["steady_cycles"] = ref.summary.cycles_simulated;
    j["pmax_bar"] = units::PaToBar(ref.summary.pmax_main_pa);
    j["pmax_bar_fine"] = io::NumberOrNull(units::PaToBar(rf.summary.pmax_main_pa));
    j["imep_bar"] = units::PaToBar(ref.summary.imep_net_pa);
    j["imep_bar_fine"] = io::NumberOrNull(units::PaToBar(rf.summary.imep_net_pa));
    j["pmax_rel_error_vs_fine"] =
        io::NumberOrNull(rel(ref.summary.pmax_main_pa, rf.summary.pmax_main_pa));
    j["imep_rel_error_vs_fine"] =
        io::NumberOrNull(rel(ref.summary.imep_net_pa, rf.summary.imep_net_pa));
    j["ca50_deg"] = io::NumberOrNull(units::RadToDeg(rr.summary.ca50_rad));
    j["ca50_error_deg_vs_fine"] =
        io::NumberOrNull(units::RadToDeg(rr.summary.ca50_rad - rf.summary.ca50_rad));
    j["trapped_mass_rel_error_vs_fine"] =
        io::NumberOrNull(rel(rr.summary.trapped_mass_kg, rf.summary.trapped_mass_kg));
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  };
}

}  // namespace idisim::cli
