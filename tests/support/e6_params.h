// Ricardo E-6 / Comet Mk V test model (double), built in code so tests do not depend on io/.
// SPDX-License-Identifier: MIT
//
// Values: physics.md §0 (geometry, timing), §2.2 (Whitehouse–Way ranges), §3 (Annand, walls),
// §4.1 (throat), §5.3 (valves), §9 (friction). Angles in the cycle frame, 0 = firing TDC.
#pragma once

#include "core/units.h"
#include "engine/engine_params.h"

namespace idisim::test {

inline engine::EngineParams<double> E6Params() {
  using units::DegToRad;
  engine::EngineParams<double> p;
  p.name = "e6-test";
  p.description = "Ricardo E-6 IDI test fixture (tests/support/e6_params.h)";
  p.system = engine::CombustionSystem::kIdi;
  auto& c = p.cal;
  c.geometry = {0.0762, 0.1112, 0.2405, 21.29, 11.5e-6};
  c.throat_area_m2 = 68.4e-6;
  c.throat_cd_in = 0.85;
  c.throat_cd_out = 0.8;
  c.prechamber_ht_length_m = 0.028;
  c.prechamber_ht_area_m2 = 24.6e-4;
  c.swirl_velocity_ratio = 0.4;
  c.wall_liner_k = 420;
  c.wall_head_k = 500;
  c.wall_piston_k = 575;
  c.wall_prechamber_k = 650;
  c.annand_main = {0.35, 0.7, 3.27e-8};
  c.annand_pre = {0.35, 0.7, 3.27e-8};
  c.ww_main = {0.03, 1e8, 12000, 0.4, 0.4};
  c.ww_pre = {0.012, 1e7, 12000, 0.4, 0.4};
  c.lhv_j_kg = 42.5e6;
  c.friction = {0.123e5, 4.774e-4 * 1e5 / (2.0 * kPi / 60.0), 0.0};
  p.intake = {DegToRad(352.0), DegToRad(576.0), 0.032, 0.0085, 1.0};
  p.exhaust = {DegToRad(137.0), DegToRad(367.0), 0.029, 0.0085, 1.0};
  p.injection.delay_s = 1.5e-3;
  p.injection.duration_full_load_rad = DegToRad(26.0);
  p.operating.speed_rad_s = units::RpmToRadS(1500.0);
  p.operating.fuel_kg = 30e-6;
  p.numerics.step_rad = DegToRad(0.5);
  return p;
}

}  // namespace idisim::test
