// Error-controlled steps of the cycle (engine::IntegrateCycleAdaptive, numerics.step_tolerance):
// accuracy against the fine fixed grid on the shipped models, convergence in the tolerance, the
// observers' points and the events the steps land on.
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <string>
#include <vector>

#include "core/cycle_angle.h"
#include "core/units.h"
#include "engine/cycle.h"
#include "engine/integrate.h"
#include "engine/steady.h"
#include "io/model_json.h"

namespace {

using idisim::engine::CycleState;
using idisim::engine::EngineModel;
using idisim::engine::SteadySummary;

EngineModel Shipped(const std::string& name) {
  return idisim::io::LoadModel(std::string(IDISIM_SOURCE_DIR) + "/models/" + name + "/engine.json")
      .model;
}

SteadySummary Steady(EngineModel m, double tolerance) {
  m.config.numerics.step_tolerance = tolerance;
  idisim::engine::SteadyOptions opt;  // the trace recorded: CA50 comes from it
  return idisim::engine::RunSteady(m, opt).summary;
}

// The fixed grid four times finer than the models' default (0.1° in the window, 0.25° outside).
SteadySummary FineReference(EngineModel m) {
  m.config.numerics.step_rad /= 4.0;
  m.config.numerics.coarse_step_rad /= 4.0;
  return Steady(m, 0.0);
}

struct Errors {
  double imep, pmax, ca50_deg, trapped;
};
Errors ErrorsOf(const SteadySummary& s, const SteadySummary& ref) {
  auto rel = [](double a, double b) { return std::fabs(a - b) / std::fabs(b); };
  return Errors{rel(s.imep_net_pa, ref.imep_net_pa), rel(s.pmax_main_pa, ref.pmax_main_pa),
                std::fabs(idisim::units::RadToDeg(s.ca50_rad - ref.ca50_rad)),
                rel(s.trapped_mass_kg, ref.trapped_mass_kg)};
}

// One cycle of a model from the usual start at IVC (intake pressure, T_intake + 40 K).
struct OneCycle {
  explicit OneCycle(const EngineModel& em)
      : m(em),
        gas(m.config.gas),
        model(m.cylinder, m.config, gas),
        cond(idisim::engine::MakeConditions(m.config, m.config.operating.speed_rad_s,
                                            m.config.operating.fuel_kg, m.config.operating.fuel_kg,
                                            0.0)),
        grid(idisim::engine::CycleGrid(m.config)),
        y0(idisim::engine::InitialState<double>(model, grid.front(), m.config.boundary.p_intake_pa,
                                                m.config.boundary.t_intake_k + 40.0, 0.0)) {}
  OneCycle(const OneCycle&) = delete;
  OneCycle& operator=(const OneCycle&) = delete;
  /// Main-chamber pressure of state s at φ [Pa].
  double Pressure(double phi, const CycleState<double>& s) const {
    return model
        .Props(s, idisim::engine::kMain, idisim::geometry::MainVolume(m.cylinder.geometry, phi))
        .p;
  }
  const EngineModel m;
  const idisim::thermo::GasModel gas;
  const idisim::engine::CycleModel<double> model;
  const idisim::engine::CycleConditions cond;
  const std::vector<double> grid;
  const CycleState<double> y0;
};

}  // namespace

TEST_CASE("error-controlled steps: steady cycles of the shipped models against the fine grid",
          "[numerics][adaptive]") {
  for (const std::string name : {"ricardo-e6", "di-example"}) {
    const EngineModel m = Shipped(name);
    const SteadySummary ref = FineReference(m);
    const SteadySummary fixed = Steady(m, 0.0);
    const SteadySummary a = Steady(m, 1e-4);
    const Errors e = ErrorsOf(a, ref);
    INFO(name << ": " << a.steps_per_cycle << " steps (" << a.steps_rejected
              << " rejected) against " << fixed.steps_per_cycle << " fixed; errors IMEP " << e.imep
              << ", p_max " << e.pmax << ", CA50 " << e.ca50_deg << " deg, trapped mass "
              << e.trapped);
    CHECK(a.adaptive_steps);
    CHECK_FALSE(fixed.adaptive_steps);
    CHECK(a.converged);
    CHECK(a.energy_closure_rel < 1e-3);
    CHECK(a.mass_closure_rel < 1e-9);
    // Measured: E-6 512 steps, IMEP 3e-4, p_max 3.2e-3, CA50 0.03°, trapped 5e-4.
    CHECK(e.imep < 2e-3);
    CHECK(e.pmax < 5e-3);
    CHECK(e.ca50_deg < 0.1);
    CHECK(e.trapped < 2e-3);
    CHECK(a.steps_per_cycle < fixed.steps_per_cycle);
    CHECK(a.steps_rejected < a.steps_per_cycle / 5);
  }
}

TEST_CASE("error-controlled steps converge as the tolerance is tightened", "[numerics][adaptive]") {
  const EngineModel m = Shipped("ricardo-e6");
  const SteadySummary ref = FineReference(m);
  const SteadySummary loose = Steady(m, 1e-3), tight = Steady(m, 1e-5);
  const Errors el = ErrorsOf(loose, ref), et = ErrorsOf(tight, ref);
  INFO("1e-3: " << loose.steps_per_cycle << " steps, p_max " << el.pmax << ", IMEP " << el.imep
                << "; 1e-5: " << tight.steps_per_cycle << " steps, p_max " << et.pmax << ", IMEP "
                << et.imep);
  CHECK(tight.steps_per_cycle > 2 * loose.steps_per_cycle);
  CHECK(et.pmax < 0.5 * el.pmax);
  CHECK(et.imep < 1e-3);
  CHECK(et.ca50_deg < 0.05);
}

TEST_CASE("error-controlled steps: the observers see every point of the fixed grid in order",
          "[numerics][adaptive]") {
  const OneCycle c(Shipped("ricardo-e6"));
  const std::vector<double>& grid = c.grid;
  CycleState<double> y = c.y0;
  std::vector<int> seen;
  std::vector<double> angles;
  double p_max = 0;
  idisim::engine::AdaptiveStepStats st;
  idisim::engine::IntegrateCycleAdaptive(
      c.model, c.cond, grid, 1e-3, &y,
      [&](int i, double phi, const CycleState<double>& s, const auto&) {
        seen.push_back(i);
        angles.push_back(phi);
        p_max = std::max(p_max, c.Pressure(phi, s));
      },
      &st);
  REQUIRE(seen.size() == grid.size());
  for (std::size_t i = 0; i < seen.size(); ++i) {
    CHECK(seen[i] == static_cast<int>(i));
    CHECK(angles[i] == grid[i]);
  }
  INFO(st.accepted << " accepted, " << st.rejected << " rejected, steps "
                   << idisim::units::RadToDeg(st.min_step_rad) << "…"
                   << idisim::units::RadToDeg(st.max_step_rad) << " deg");
  CHECK(st.accepted < static_cast<int>(grid.size()) - 1);
  CHECK(st.max_step_rad <= idisim::engine::kMaxAdaptiveStepRad * (1 + 1e-12));
  CHECK(st.min_step_rad >= idisim::engine::kMinAdaptiveStepRad);
  // The first cycle from the estimate fires: the interpolated points show the combustion peak.
  CHECK(p_max > 60e5);
}

TEST_CASE("error-controlled steps land on the valve events and the start of injection",
          "[numerics][adaptive]") {
  const EngineModel m = Shipped("ricardo-e6");
  const auto& p = m.config;
  auto cond = idisim::engine::MakeConditions(p, p.operating.speed_rad_s, p.operating.fuel_kg,
                                             p.operating.fuel_kg, 0.0);
  const double phi0 = idisim::engine::IvcAngle(p);
  const std::vector<double> b = idisim::engine::CycleBreakpoints(p, cond, phi0);
  CHECK(std::is_sorted(b.begin(), b.end()));
  CHECK(b.back() == phi0 + 4.0 * idisim::kPi);
  auto has = [&](double phi) {
    const double w = idisim::WrapToCycle(phi, phi0);
    return std::any_of(b.begin(), b.end(), [&](double x) { return std::fabs(x - w) < 1e-12; });
  };
  CHECK(has(p.intake.Opens()));
  CHECK(has(p.exhaust.Opens()));
  CHECK(has(p.exhaust.Closes()));
  CHECK(has(cond.injection.start_rad));
  // IVC is the cycle's start, not inside it: 4 events of the exhaust valve, 3 of the intake
  // (its closing is the start), the start of injection and the end.
  CHECK(b.size() == 9);
  // A cycle's accepted steps end exactly on each of them.
  const OneCycle c(m);
  CycleState<double> y = c.y0;
  idisim::engine::AdaptiveStepStats st;
  st.record_ends = true;
  idisim::engine::IntegrateCycleAdaptive(
      c.model, c.cond, c.grid, 1e-3, &y, [](int, double, const auto&, const auto&) {}, &st);
  REQUIRE(st.ends.size() == static_cast<std::size_t>(st.accepted));
  for (double x : b) {
    INFO("event at " << idisim::units::RadToDeg(x) << " deg");
    CHECK(std::count(st.ends.begin(), st.ends.end(), x) == 1);
  }
  cond.gas_exchange = false;
  cond.fuel_kg = 0.0;
  CHECK(idisim::engine::CycleBreakpoints(p, cond, phi0).size() == 1);
}

TEST_CASE("error-controlled steps: the interpolated points follow the fine fixed grid",
          "[numerics][adaptive]") {
  // The observers' points between step ends come from each step's cubic Hermite interpolant: at
  // every point of the fine grid the main-chamber pressure of one cycle from the same start
  // against the fine fixed grid's own.
  EngineModel fine = Shipped("ricardo-e6");
  fine.config.numerics.step_rad /= 4.0;
  fine.config.numerics.coarse_step_rad /= 4.0;
  const OneCycle c(fine);
  const auto& model = c.model;
  const auto& cond = c.cond;
  const std::vector<double>& grid = c.grid;
  const CycleState<double>& y0 = c.y0;
  using idisim::engine::kMain;
  using idisim::engine::kTemp;
  std::vector<double> p_fixed(grid.size()), p_adaptive(grid.size());
  std::vector<double> t_fixed(grid.size()), t_adaptive(grid.size());
  CycleState<double> y = y0;
  idisim::engine::IntegrateCycle(model, cond, grid, &y,
                                 [&](int i, double phi, const CycleState<double>& s, const auto&) {
                                   p_fixed[i] = c.Pressure(phi, s);
                                   t_fixed[i] = s[kMain + kTemp];
                                 });
  y = y0;
  idisim::engine::AdaptiveStepStats st;
  st.record_ends = true;
  idisim::engine::IntegrateCycleAdaptive(
      model, cond, grid, 1e-4, &y,
      [&](int i, double phi, const CycleState<double>& s, const auto&) {
        p_adaptive[i] = c.Pressure(phi, s);
        t_adaptive[i] = s[kMain + kTemp];
      },
      &st);
  REQUIRE(st.ends.size() == static_cast<std::size_t>(st.accepted));
  REQUIRE(st.ends.back() == grid.back());
  double worst = 0, peak = 0;
  for (std::size_t i = 0; i < grid.size(); ++i) {
    worst = std::max(worst, std::fabs(p_adaptive[i] - p_fixed[i]));
    peak = std::max(peak, p_fixed[i]);
  }
  INFO(st.accepted << " steps for " << grid.size() - 1 << " points; largest difference "
                   << worst / 1e5 << " bar of a " << peak / 1e5 << " bar peak");
  CHECK(st.accepted * 4 < static_cast<int>(grid.size()));
  CHECK(worst < 0.01 * peak);

  // In the compression (IVC to 40° BTDC), where the steps are long and the integration error is
  // small, much of the points' error is the interpolant's: there the cubic Hermite points' gas
  // temperature is closer to the fine grid's than a straight line between the same steps' ends.
  // The steps do not depend on where the observers look, so a second run observed at the step
  // ends gives those.
  std::vector<double> ends{grid.front()};
  ends.insert(ends.end(), st.ends.begin(), st.ends.end());
  std::vector<double> t_ends(ends.size());
  y = y0;
  idisim::engine::AdaptiveStepStats st2;
  st2.record_ends = true;
  idisim::engine::IntegrateCycleAdaptive(
      model, cond, ends, 1e-4, &y,
      [&](int i, double, const CycleState<double>& s, const auto&) {
        t_ends[i] = s[kMain + kTemp];
      },
      &st2);
  REQUIRE(st2.ends == st.ends);
  const double end_compression = idisim::WrapToCycle(idisim::units::DegToRad(-40.0), grid.front());
  double worst_hermite = 0, worst_line = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < grid.size() && grid[i] < end_compression; ++i) {
    while (k + 2 < ends.size() && ends[k + 1] < grid[i]) ++k;
    const double t = (grid[i] - ends[k]) / (ends[k + 1] - ends[k]);
    const double line = (1 - t) * t_ends[k] + t * t_ends[k + 1];
    worst_hermite = std::max(worst_hermite, std::fabs(t_adaptive[i] - t_fixed[i]));
    worst_line = std::max(worst_line, std::fabs(line - t_fixed[i]));
  }
  INFO("compression: Hermite points within " << worst_hermite << " K, straight lines " << worst_line
                                             << " K");
  CHECK(worst_hermite < 0.6 * worst_line);
}

TEST_CASE("error-controlled steps end a cycle whose state is not finite", "[numerics][adaptive]") {
  const OneCycle c(Shipped("ricardo-e6"));
  CycleState<double> y = c.y0;
  y[idisim::engine::kMain + idisim::engine::kTemp] = std::nan("");
  idisim::engine::AdaptiveStepStats st;
  idisim::engine::IntegrateCycleAdaptive(
      c.model, c.cond, c.grid, 1e-3, &y, [](int, double, const auto&, const auto&) {}, &st);
  // Retried down to the smallest step, accepted there, and the cycle ends with that state.
  CHECK(st.accepted == 1);
  CHECK(st.rejected >= 3);
  CHECK(st.rejected < 50);
  CHECK_FALSE(std::isfinite(y[idisim::engine::kMain + idisim::engine::kTemp]));
}

TEST_CASE("error-controlled steps: fixed_steps keeps a steady run on the fixed grid",
          "[numerics][adaptive]") {
  // What a calibration residual, the governor fit and a transient's start rely on.
  EngineModel m = Shipped("ricardo-e6");
  const auto fixed = idisim::engine::RunSteady(m);
  m.config.numerics.step_tolerance = 1e-4;
  idisim::engine::SteadyOptions opt;
  opt.fixed_steps = true;
  const auto kept = idisim::engine::RunSteady(m, opt);
  const auto adaptive = idisim::engine::RunSteady(m);
  CHECK_FALSE(kept.summary.adaptive_steps);
  CHECK(kept.summary.imep_net_pa == fixed.summary.imep_net_pa);
  CHECK(kept.summary.pmax_main_pa == fixed.summary.pmax_main_pa);
  CHECK(kept.end_state == fixed.end_state);
  CHECK(adaptive.summary.adaptive_steps);
  CHECK(adaptive.summary.imep_net_pa != fixed.summary.imep_net_pa);
}
