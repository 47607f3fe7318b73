// Transient scenario: the load change, inertia and stop criteria (SI). The transient constants
// c_fr and c_comb are the model's (/friction/c_fr, /combustion/c_comb).
// SPDX-License-Identifier: MIT
#pragma once

#include <optional>
#include <string>

#include "core/document.h"
#include "core/units.h"

namespace idisim::transient {

/// Load law T_l = τ + k ω^s (11).
enum class LoadKind { kRigid, kLinear, kQuadratic };

/// A published figure of the case and its window: the transient summary and report compare the
/// run with it.
struct PublishedWindow {
  double low = 0, high = 0;  ///< in the unit of the summary figure the entry is named by
  std::string source;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Key("low").Doc("lower end of the window, in the summary figure's unit"), &low);
    a->Visit(Key("high").Doc("upper end of the window"), &high);
    a->Visit(Key("source").NonEmpty().Doc("where the window comes from"), &source);
  }
};

/// A load-acceptance scenario. Fractions are of the full-load brake torque at the initial speed.
struct Scenario {
  std::string name;
  std::string model_path;         ///< engine model file (resolved, absolute or cwd-relative)
  double speed_rad_s = 157.0796;  ///< initial speed ω0
  LoadKind load = LoadKind::kLinear;
  double initial_fraction = 0.15;    ///< load before the change [-]
  double final_fraction = 1.0;       ///< load after the change [-]
  double schedule_s = 0.2;           ///< ramp time of the change, 0 = step [s]
  double inertia_kg_m2 = 1.5;        ///< G_tot [kg m²]
  double max_time_s = 8.0;           ///< stop after this simulated time from the load change
  double stall_speed_rad_s = 31.4;   ///< stall floor
  int thermo_cycles_max = 30;        ///< limit of the initial thermodynamic equilibrium
  int dynamic_cycles = 2;            ///< cycles with dynamics on before the load change
  double speed_tolerance = 2e-4;     ///< convergence: cycle-mean speed and torques, relative
  double governor_tolerance = 1e-3;  ///< convergence: governor positions, relative
  int converged_cycles = 3;          ///< consecutive cycles that must meet the tolerances
  /// Windows of summary figures (speed_droop_pct, ...) that a publication gives for this case.
  std::optional<NamedList<PublishedWindow>> published;

  /// The keys of a scenario file (io/document.h; docs/transient.md's key table is generated from
  /// them). `model` is read as written; the loader resolves it against the scenario's folder.
  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Key("name").Doc("title of the run"), &name);
    a->Visit(Key("model").Doc("engine model file, relative to the scenario (--model replaces it)"),
             &model_path);
    a->Visit(
        Key("speed_rpm").Si(units::kRadSPerRpm).Range(100, 10000).Doc("initial engine speed [rpm]"),
        &speed_rad_s);
    a->Visit(Key("load/type")
                 .Choices({"rigid", "linear", "quadratic"})
                 .Doc("load law (11): rigid (tau), linear (k omega), quadratic (k omega^2)"),
             &load);
    a->Visit(
        Key("load/initial_fraction")
            .Range(0, 2)
            .Doc("load before the change, fraction of the full-load brake torque at the initial "
                 "speed"),
        &initial_fraction);
    a->Visit(Key("load/final_fraction")
                 .Range(0, 2)
                 .Doc("load after the change, fraction of the full-load brake torque"),
             &final_fraction);
    a->Visit(Key("load/schedule_s").Range(0, 100).Doc("ramp time of the load change, 0 = step [s]"),
             &schedule_s);
    a->Visit(Key("inertia_kg_m2")
                 .Range(1e-3, 1e3)
                 .Doc("total inertia G_tot of engine, flywheel and load [kg m^2]"),
             &inertia_kg_m2);
    a->Visit(Key("max_time_s")
                 .Range(0.01, 1000)
                 .Default(8)
                 .Doc("simulated-time limit after the load change [s]"),
             &max_time_s);
    a->Visit(Key("stop/stall_speed_rpm")
                 .Si(units::kRadSPerRpm)
                 .Range(0, 5000)
                 .Default(300)
                 .Doc("stall floor [rpm], below the initial speed"),
             &stall_speed_rad_s);
    a->Visit(
        Key("stop/speed_tolerance")
            .Range(0, 0.1)
            .Default(2e-4)
            .Doc("cycle-to-cycle tolerance of mean speed and torques, relative (spec 6: 0.02 %)"),
        &speed_tolerance);
    a->Visit(
        Key("stop/governor_tolerance")
            .Range(0, 0.1)
            .Default(1e-3)
            .Doc("cycle-to-cycle tolerance of the governor positions, relative (spec 6: 0.1 %)"),
        &governor_tolerance);
    a->Visit(Key("stop/converged_cycles")
                 .Range(1, 100)
                 .Default(3)
                 .Doc("consecutive cycles within the tolerances"),
             &converged_cycles);
    a->Visit(Key("settle/thermo_cycles_max")
                 .Range(1, 1000)
                 .Default(30)
                 .Doc("cycle limit of the initial thermodynamic equilibrium"),
             &thermo_cycles_max);
    a->Visit(Key("settle/dynamic_cycles")
                 .Range(0, 100)
                 .Default(2)
                 .Doc("cycles with the dynamics on before the load change"),
             &dynamic_cycles);
    a->Visit(Key("published")
                 .Doc("published windows of summary figures, by figure name "
                      "(speed_droop_pct: {low, high, source}); the summary and the "
                      "report say whether the run is inside each"),
             &published);
  }
};

}  // namespace idisim::transient
