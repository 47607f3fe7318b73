// In-process synthetic measured points for the calibration tests: engine::TraceSynthesizer
// (engine/synthetic_trace.h) over a steady run of a "truth" model, as an engine::MeasuredPoint.
// SPDX-License-Identifier: MIT
//
// Conventions (those of the calibration residual): the sample at measured angle θ_m holds the true
// pressure at θ_m − tdc_shift plus sensor_offset. The calibration then fits tdc_offset_deg = +shift
// and peg_offset_bar = −offset. Catmull–Rom interpolation (the calibration's own scheme), so the
// truth model's trace rows must be uniform (numerics step = coarse step, e.g. FastE6); noise from
// std::normal_distribution (the sequence these tests' figures were measured with).
#pragma once

#include <string>

#include "core/units.h"
#include "engine/measurement.h"
#include "engine/steady.h"
#include "engine/synthetic_trace.h"

namespace idisim::test {

struct SyntheticOptions {
  double sensor_offset_bar = 0;
  double tdc_shift_deg = 0;
  double noise_bar = 0;
  double step_deg = 0.2;  ///< sample spacing of the written trace
  unsigned seed = 1;
  bool prechamber = true;  ///< write the prechamber trace (IDI)
};

/// One cycle of the truth at `fuel_kg`; σ of every sample the noise (0.05 bar if none).
inline engine::MeasuredPoint SyntheticPoint(const engine::EngineModel& truth,
                                            const std::string& name, double fuel_kg,
                                            const SyntheticOptions& o = {}) {
  engine::EngineModel model = truth;
  model.config.operating.fuel_kg = fuel_kg;
  const engine::ModelConfig& p = model.config;
  engine::SyntheticTraceOptions so;
  so.step_deg = o.step_deg;
  so.tdc_shift_deg = o.tdc_shift_deg;
  so.offset_pa = o.sensor_offset_bar * units::kPaPerBar;
  so.noise_pa = o.noise_bar * units::kPaPerBar;
  so.interpolation = engine::TraceInterpolation::kCatmullRom;
  const engine::TraceSynthesizer synth(engine::RunSteady(model), nullptr, so);
  engine::StandardNormal normal(o.seed, engine::StandardNormal::Sequence::kStdLibrary);
  const engine::SyntheticCycle c = synth.Cycle(1.0, normal);
  engine::MeasuredPoint m;
  m.name = name;
  m.speed_rad_s = p.operating.speed_rad_s;
  m.fuel_kg = fuel_kg;
  m.p_intake_pa = p.boundary.p_intake_pa;
  m.t_intake_k = p.boundary.t_intake_k;
  const double sigma = o.noise_bar > 0 ? so.noise_pa : 0.05 * units::kPaPerBar;
  for (double a : synth.angles_deg()) m.theta_rad.push_back(units::DegToRad(a));
  m.p_main_pa = c.p_main_pa;
  m.sigma_pa.assign(c.p_main_pa.size(), sigma);
  if (o.prechamber && truth.HasPrechamber()) {
    m.p_pre_pa = c.p_pre_pa;
    m.sigma_pre_pa.assign(c.p_pre_pa.size(), sigma);
  }
  return m;
}

}  // namespace idisim::test
