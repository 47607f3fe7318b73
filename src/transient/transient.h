// Load-acceptance transient of a single-cylinder engine: thermodynamics, crank-train dynamics,
// governor and fuel pump solved together, cycle by cycle (spec sections 3, 4, 6, 7).
// SPDX-License-Identifier: MIT
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "engine/model.h"
#include "transient/hardware.h"
#include "transient/scenario.h"

namespace idisim::transient {

/// Cycle means of one engine cycle (IVC to IVC), SI.
struct CycleRecord {
  int cycle = 0;                ///< 1 = first cycle after the load change started
  double t_start_s = 0;         ///< time at the start of the cycle, from the load change
  double t_end_s = 0;           ///< time at the end of the cycle, from the load change
  double speed_rad_s = 0;       ///< time-mean speed over the cycle
  double speed_end_rad_s = 0;   ///< speed at the end of the cycle
  double fuel_kg = 0;           ///< fuel per cylinder this cycle (mean over the cylinders)
  double total_fuel_kg = 0;     ///< fuel of all cylinders this cycle
  double engine_torque_nm = 0;  ///< mean brake torque of the engine (gas + inertia − friction)
  double indicated_torque_nm = 0;
  double load_torque_nm = 0;  ///< mean load torque
  double bmep_pa = 0;
  double fmep_pa = 0;
  double sleeve_m = 0;           ///< governor sleeve z at the end of the cycle
  double servo_m = 0;            ///< servo-piston travel y at the end of the cycle
  double rack_m = 0;             ///< rack position h at the end of the cycle
  double mean_accel_rad_s2 = 0;  ///< (ω_end − ω_start)/cycle time
  double bsfc_kg_j = 0;          ///< fuel per brake work (NaN if brake work ≤ 0)
  double pmax_main_pa = 0, pmax_pre_pa = 0;
  double k1_factor = 1;  ///< K1 correction applied this cycle (SMD and eq. 5)
  /// Fuel burned by EVO / fuel injected this cycle; the lowest cylinder's in a multi-cylinder
  /// engine (NaN without fuel). In a multi-cylinder engine each cylinder's figure is that of its
  /// EVO within this cycle's window, i.e. of the cylinder cycle whose EVO falls in the window
  /// (for a cylinder that injects late in a window, the injection of the window before).
  double combustion_efficiency_evo = std::numeric_limits<double>::quiet_NaN();
  /// Multi-cylinder engine: per-cylinder values of the cycle (by cylinder index), and the
  /// cycle-mean manifold pressures.
  struct Cylinder {
    double fuel_kg = 0, imep_pa = 0, bmep_pa = 0;
    double brake_efficiency = 0;  ///< bmep V_s/(M_f LHV); negative when motored; NaN without fuel
    double pmax_main_pa = 0, pmax_pre_pa = 0;
    double combustion_efficiency_evo = std::numeric_limits<double>::quiet_NaN();  ///< NaN: no fuel
  };
  std::vector<Cylinder> cylinders;
  double intake_manifold_pa = 0, exhaust_manifold_pa = 0;
};

/// Summary of a transient run.
struct TransientResult {
  std::vector<CycleRecord> cycles;         ///< after the load change started
  std::vector<CycleRecord> settle_cycles;  ///< dynamic-equilibrium cycles before it
  double initial_speed_rad_s = 0;
  double full_load_torque_nm = 0;  ///< reference of the load fractions
  double initial_fuel_kg = 0;
  double initial_rack_m = 0;
  double speed_droop = 0;        ///< max |ω − ω0|/ω0 over the run
  double recovery_period_s = 0;  ///< NaN if not recovered
  double min_speed_rad_s = 0;
  int min_speed_cycle = 0;
  double final_speed_rad_s = 0;
  double final_fuel_kg = 0;        ///< per cylinder (mean) in the last cycle
  double final_total_fuel_kg = 0;  ///< all cylinders in the last cycle
  double final_load_fraction = 0;  ///< final load torque / full-load torque
  bool converged = false;
  /// The equilibrium of a converged run (spec §6 step 4): the first cycle of the final run of
  /// /stop/converged_cycles cycles that pass the stop test, i.e. the cycle from which on every
  /// cycle-to-cycle change is within the tolerances (0 if not converged), and its end time.
  int equilibrium_cycle = 0;
  double equilibrium_time_s = 0;
  bool stalled = false;
  /// No load acceptance to compute: the engine gives no positive brake torque at its full-load
  /// fuel at the initial speed (it does not fire, or friction exceeds its work), so the load
  /// fractions have no scale; stop_reason says so. No cycles, every figure NaN.
  bool cannot_start = false;
  bool diverged =
      false;  ///< a non-finite state (in the steady start or a cycle); stop_reason says where
  bool time_limit = false;
  std::string stop_reason;
  double simulated_time_s = 0;        ///< from the load change to the end
  int thermo_cycles = 0;              ///< cycles of the initial thermodynamic equilibrium
  std::vector<std::string> warnings;  ///< e.g. leaving the pump-map range
  /// Per-crank-angle record (only with record_per_degree), at the end of every crank step after
  /// the settling cycles: t, θ (the reference cylinder's cycle angle, 0 at its firing TDC; the
  /// grid restarts each cycle), ω, p_main, p_pre, torques (multi-cylinder: summed), fuel rate.
  struct Sample {
    double t_s, theta_rad, omega, p_main, p_pre, gas_torque, inertia_torque, load_torque, fuel_rate;
  };
  std::vector<Sample> samples;
  /// Multi-cylinder runs: the main-chamber pressure of every cylinder (by number) at each sample
  /// [Pa], samples.size() × cylinders, row by row. Sample::p_main is the reference cylinder's (the
  /// first of the firing order), whose frame θ is.
  std::vector<double> sample_cylinder_pressures;
};

struct TransientOptions {
  bool record_per_degree = false;
  bool progress = true;  ///< progress lines on stderr
};

/// Runs the scenario on the model with its transient hardware.
TransientResult RunTransient(const engine::EngineModel& model, const Hardware& hardware,
                             const Scenario& scenario, const TransientOptions& options = {});

/// Recovery period (spec §7): from the start of the load change to the first instant after the
/// speed minimum at which the speed has made up 98 % of the difference between its minimum and
/// its final value; without undershoot, the time at which 98 % of the total change is complete.
/// Uses cycle-mean speeds at the cycle mid-times, linearly interpolated. Returns NaN when never
/// reached.
double RecoveryPeriod(const std::vector<CycleRecord>& cycles, double initial_speed);

}  // namespace idisim::transient
