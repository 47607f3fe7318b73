// The E-6 combustion figures of issue 12 (docs/validation.md, "Combustion"): the shipped defaults
// of models/ricardo-e6/engine.json (law whitehouse_way_flame, fitted by
// calibration/ricardo-e6/published.json) against the published ranges, the figures they reach and,
// as a known failure, those they miss; and the publication-form defaults they replace.
// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "core/units.h"
#include "engine/steady.h"
#include "io/model_json.h"
#include "support/e6_params.h"
#include "support/format1.h"

namespace {

using idisim::engine::EngineModel;
using idisim::engine::SteadySummary;

const std::string kE6 = std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json";

EngineModel Load() { return idisim::io::LoadModel(kE6).model; }

/// The E-6 as shipped before issue 12: the publication's single-zone law with its hand-set
/// constants (tests/support/format1.h) and a 1.5 ms injection delay.
EngineModel LoadPublicationForm() {
  auto j = idisim::test::WithPublicationCombustion(idisim::io::LoadJsonFile(kE6));
  j["injection"]["delay_ms"] = 1.5;
  return idisim::io::ModelFromJson(j, "publication-form E-6").model;
}

SteadySummary Run(EngineModel m, double fuel_mg, double static_btdc = 38.0) {
  m.config.operating.fuel_kg = fuel_mg * 1e-6;
  m.config.injection.static_timing_rad = -static_btdc * idisim::units::kRadPerDeg;
  return idisim::engine::RunSteady(m).summary;
}

double Deg(double rad) { return rad * idisim::units::kDegPerRad; }
double BarPerDeg(double pa_per_rad) { return pa_per_rad / 1e5 * idisim::units::kRadPerDeg; }

/// ∂ ln IMEP / ∂ ln K1 of both chambers at full load (K1 × 0.7).
double K1Sensitivity(EngineModel m) {
  const double base = Run(m, 30).imep_net_pa;
  idisim::test::MainWw(m).k1_per_deg *= 0.7;
  idisim::test::PreWw(m).k1_per_deg *= 0.7;
  return (std::log(base) - std::log(Run(m, 30).imep_net_pa)) / -std::log(0.7);
}

}  // namespace

TEST_CASE("E-6 combustion, shipped defaults: full-load pressures, soft burn, late injection fires",
          "[physics][combustion][e6]") {
  const EngineModel m = Load();
  const auto full = Run(m, 30);
  INFO("p_max " << full.pmax_main_pa / 1e5 << " bar at " << Deg(full.pmax_main_rad)
                << " deg, dp/dtheta " << BarPerDeg(full.max_dp_dtheta_pa_rad) << " bar/deg, CA50 "
                << Deg(full.ca50_rad) << ", efficiency " << full.combustion_efficiency
                << ", at EVO " << full.combustion_efficiency_evo << ", lead "
                << full.pre_lead_max_pa / 1e5 << " bar");
  CHECK(full.pmax_main_pa / 1e5 >= 60.0);
  CHECK(full.pmax_main_pa / 1e5 <= 95.0);
  CHECK(BarPerDeg(full.max_dp_dtheta_pa_rad) <= 8.0);
  CHECK(Deg(full.ca50_rad) >= 3.0);
  CHECK(Deg(full.ca50_rad) <= 15.0);
  CHECK(Deg(full.ca90_rad - full.ca10_rad) >= 40.0);
  CHECK(Deg(full.ca90_rad - full.ca10_rad) <= 60.0);
  // Combustion efficiency of the cycle (in a steady run: 1 - the unburned fraction that leaves).
  CHECK(full.combustion_efficiency >= 0.98);
  // The prechamber leads the main chamber while it burns.
  CHECK(full.pre_lead_max_pa > 0.0);
  // Late injection: static 10 deg BTDC (dynamic start after TDC) fires with at least half the
  // nominal IMEP; the efficiency falls with retard; 5 deg ATDC is reported, neither forced to
  // fire nor to misfire (here it fires, later and less completely).
  const auto late = Run(m, 30, 10.0), later = Run(m, 30, -5.0);
  INFO("IMEP nominal " << full.imep_net_pa / 1e5 << ", 10 BTDC " << late.imep_net_pa / 1e5
                       << ", 5 ATDC " << later.imep_net_pa / 1e5 << " bar");
  CHECK(late.imep_net_pa >= 0.5 * full.imep_net_pa);
  CHECK(late.combustion_efficiency_evo > 0.9);
  CHECK(full.indicated_efficiency > late.indicated_efficiency);
  CHECK(late.indicated_efficiency > later.indicated_efficiency);
  // Light load burns its fuel.
  CHECK(Run(m, 8).combustion_efficiency_evo >= 0.97);
  // IMEP depends on the preparation constant (0.002 with the publication-form defaults).
  CHECK(K1Sensitivity(m) > 0.04);
}

TEST_CASE("E-6 combustion, publication-form defaults: the premixed explosion",
          "[physics][combustion][e6]") {
  // What the derived defaults replace (issue 12, "Why"): a ~2 deg spike, p_max 132 bar, 32 bar/deg;
  // late injection does not ignite.
  const EngineModel m = LoadPublicationForm();
  const auto full = Run(m, 30);
  CHECK(full.pmax_main_pa / 1e5 > 120.0);
  CHECK(BarPerDeg(full.max_dp_dtheta_pa_rad) > 20.0);
  CHECK(Run(m, 30, 10.0).combustion_efficiency_evo < 0.05);
  CHECK(K1Sensitivity(m) < 0.01);
}

// The figures that the shipped defaults do not reach, one known failure each (docs/validation.md,
// "Combustion"; causes in docs/model.md, "Investigation"). When the model reaches one, its test
// reports an unexpected pass: remove its [!shouldfail] then.
TEST_CASE(
    "E-6 combustion, shipped defaults: combustion efficiency at EVO >= 0.97 (known failure: 0.968)",
    "[physics][combustion][e6][!shouldfail]") {
  CHECK(Run(Load(), 30).combustion_efficiency_evo >= 0.97);
}

TEST_CASE(
    "E-6 combustion, shipped defaults: the prechamber leads by 5 bar or more (known failure: "
    "0.85)",
    "[physics][combustion][e6][!shouldfail]") {
  CHECK(Run(Load(), 30).pre_lead_max_pa / 1e5 >= 5.0);
}

TEST_CASE("E-6 combustion, shipped defaults: dlnIMEP/dlnK1 >= 0.1 (known failure: 0.057)",
          "[physics][combustion][e6][!shouldfail]") {
  CHECK(K1Sensitivity(Load()) >= 0.1);
}
