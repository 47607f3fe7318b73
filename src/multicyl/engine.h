// Multi-cylinder engine: per-cylinder thermodynamics on a shared crank angle, shared manifolds
// (spec §5). Double precision; the cycle model of each cylinder is the scalar-generic one.
// SPDX-License-Identifier: MIT
//
// Crank-angle frame: the global angle Φ is the angle of the reference cylinder (the first of the
// firing order); cylinder i runs at ψ_i = Φ − θ_i with θ_i its firing-TDC offset. One engine cycle
// is N base steps of H = 4π/N from the reference cylinder's IVC, N a multiple of the cylinder
// count so that every firing offset and every cylinder's IVC fall on a step boundary. A cylinder
// inside its combustion window (numerics fine window) divides a base step into `substeps` ROS2
// steps of H/substeps (at most the model's fine step); outside it takes one step of H (at most the
// coarse step).
//
// Per base step: (1) the cylinders are advanced one by one at the current ω; each sees the
// manifolds as its valve reservoirs, frozen over its step, and what its valve accumulators
// report is then moved into or out of the manifolds (exactly conservative), so the next cylinder
// sees the updated manifolds; (2) each manifold exchanges gas with the ambient through its
// restriction (linearly implicit); (3) the caller advances crankshaft and governor over the
// substeps with GasTorque()/Inertia() at the substep points (pressures of cylinders that took a
// single step are interpolated linearly within it).
//
// Single-cylinder philosophy: only the reference cylinder is integrated; every other cylinder
// repeats the reference cylinder's record of the same local step (pressures, valve flows, work,
// fuel) from its last cycle, i.e. phase-shifted by its firing offset.
#pragma once

#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "engine/integrate.h"
#include "multicyl/config.h"
#include "multicyl/manifold.h"
#include "transient/hardware.h"

namespace idisim::multicyl {

/// Per-cylinder totals over one engine cycle (the window of N base steps).
struct CylinderTotals {
  double work_j = 0;   ///< ∫ p dV of the main chamber over the window [J]
  double fuel_kg = 0;  ///< fuel of the injection event in the window [kg]
  double pmax_main_pa = 0;
  double pmax_pre_pa = 0;
  double k1_factor = 1;        ///< K1 factor of the cycle that injected in the window
  double trapped_mass_kg = 0;  ///< gas mass at its IVC in the window
  /// Fuel burned by its EVO in the window / fuel of that cycle (NaN: no fuel or no EVO)
  double combustion_efficiency_evo = std::numeric_limits<double>::quiet_NaN();
  bool injected = false;  ///< its injection event lay in the window
};

/// Mass bookkeeping of one manifold over one engine cycle [kg].
struct ManifoldTotals {
  double mass_start_kg = 0, mass_end_kg = 0;
  double from_cylinders_kg = 0;  ///< net mass received through the cylinders' valves
  double from_ambient_kg = 0;    ///< net mass received through the ambient restriction
  double mean_pressure_pa = 0;   ///< step-mean pressure
  double mean_temperature_k = 0;
};

/// Reads the pump: fuel [kg] for cylinder `index` at its static injection event at ω.
using FuelAtEvent = std::function<double(int index, double omega)>;

class MultiCylinderEngine {
 public:
  /// `base` holds every single-cylinder value, `hw` the crank train of each cylinder and the
  /// crankcase pressure; the configuration's per-cylinder overrides are applied on top of `base`
  /// (unless `apply_overrides` is false: the healthy reference engine).
  MultiCylinderEngine(const engine::EngineModel& base, const transient::Hardware& hw,
                      const EngineConfig& cfg, bool apply_overrides = true);
  MultiCylinderEngine(const MultiCylinderEngine&) = delete;
  MultiCylinderEngine& operator=(const MultiCylinderEngine&) = delete;

  int cylinders() const { return static_cast<int>(cyl_.size()); }
  int steps_per_cycle() const { return n_steps_; }
  int substeps() const { return n_sub_; }
  double base_step_rad() const { return h_; }
  /// Global angle at the start of base step k of the current cycle.
  double Angle(int k) const { return phi0_ + k * h_; }
  int step() const { return k_; }  ///< base step of the current cycle about to be taken
  const EngineConfig& config() const { return cfg_; }
  /// The fixed configuration of cylinder i (its own injection timing).
  const engine::ModelConfig& config(int i) const { return cyl_[i]->cfg; }
  const engine::EngineModel& base_model() const { return base_; }
  bool single_cylinder_philosophy() const { return scp_; }
  /// Switches the single-cylinder philosophy on or off (from the next step).
  void SetSingleCylinderPhilosophy(bool on) { scp_ = on; }

  /// Every cylinder at IVC-like conditions for speed ω and the manifolds at ambient state.
  void Initialize(double omega);

  /// Takes over the state of another engine of the same arrangement and grid (cylinder states,
  /// manifolds, position in the cycle): a warm start, e.g. of a faulty engine from the healthy
  /// one's equilibrium. Each cylinder keeps its own fuel-system values.
  void CopyStateFrom(const MultiCylinderEngine& other);
  /// Starts an engine cycle: clears the per-cycle totals.
  void BeginCycle();
  /// Advances the thermodynamics of every cylinder and the manifolds over base step k (the
  /// current one) at speed ω; the pump is read through `fuel` at each static injection event.
  /// `dt_s` is the duration of the step (for the manifold–ambient exchange).
  void ThermoStep(double omega, double dt_s, const FuelAtEvent& fuel);
  /// Gas torque of all cylinders at substep point j ∈ [0, substeps] of the step just advanced
  /// (pressures at the end of ThermoStep), Σ (p_i − p_cc) A_p r R_1(ψ_i) [N m].
  double GasTorque(int j) const;
  /// Cylinder i's part of GasTorque(j) [N m].
  double CylinderGasTorque(int i, int j) const;
  /// Inertia torque terms of all cylinders' pistons and rods at substep point j at ω.
  dynamics::InertiaTorqueTerms<double> Inertia(int j, double omega) const;
  /// Ends the base step (k → k + 1). Returns true when the engine cycle is complete.
  bool FinishStep();

  const std::vector<CylinderTotals>& cylinder_totals() const { return totals_; }
  const ManifoldTotals& intake_totals() const { return tot_in_; }
  const ManifoldTotals& exhaust_totals() const { return tot_ex_; }
  const ManifoldState& intake() const { return man_in_; }
  const ManifoldState& exhaust() const { return man_ex_; }
  /// Gas mass of every cylinder (both chambers) [kg].
  double CylinderMass(int i) const;
  /// Main-chamber pressure of cylinder i at substep point j of the last step [Pa].
  double Pressure(int i, int j) const { return cyl_[i]->p_sub[j]; }
  /// Fuel of cylinder i's current cycle [kg] (0 before its injection event).
  double CurrentFuel(int i) const { return cyl_[i]->fuel; }
  /// Sets the "previous cycle" fuel of every cylinder (K1 correction (5)) e.g. after a steady run.
  void SetPreviousFuel(double fuel_kg);
  /// Swept volume of one cylinder [m³].
  double SweptVolume() const { return base_.cylinder.geometry.SweptVolume(); }

 private:
  struct StepRecord {           ///< what one cylinder did over one local base step
    std::vector<double> p_sub;  ///< main pressure at the substep points
    double pmax_pre = 0, dwork = 0;
    double dm_in = 0, dh_in = 0, dmb_in = 0, dm_ex = 0, dh_ex = 0, dmb_ex = 0;
    double fuel = -1;  ///< fuel set at this step's injection event, −1: no event
    double k1 = 1;
    double ivc_mass = -1;  ///< mass at IVC if the step starts the cylinder's cycle
    double q_evo = -1;     ///< heat released this cycle [J] if the step holds EVO
    double fuel_evo = 0;   ///< fuel of the cycle whose EVO the step holds [kg]
  };
  struct Cylinder {
    engine::ModelConfig cfg;
    std::unique_ptr<engine::CycleModel<double>> model;
    std::unique_ptr<engine::CycleStepper<double>> stepper;
    engine::CycleState<double> y{};
    int ivc_step = 0;    ///< global base step at which its cycle starts
    int event_step = 0;  ///< local base step of its static injection event
    double fuel = 0, prev_fuel = 0;
    double fuel_factor = 1.0;  ///< delivery factor of its pump element / injector
    std::vector<double> p_sub;
    StepRecord last;  ///< record of its last step
  };
  struct LocalTables {  ///< per local base step kk and substep point j (same for all cylinders)
    std::vector<char> fine;
    std::vector<double> lever, j, dj, vol;  ///< [kk * (n_sub + 1) + j]
  };

  int LocalStep(int i) const;
  double MainPressure(const engine::CycleState<double>& y, double vol) const;
  void AdvanceCylinder(int i, double omega, const FuelAtEvent& fuel, StepRecord* rec);
  void ApplyRecord(const StepRecord& rec, int i);
  void RefreshReservoirs();

  engine::EngineModel base_;
  transient::Hardware hw_;
  EngineConfig cfg_;
  thermo::GasModel gas_;
  std::vector<std::unique_ptr<Cylinder>> cyl_;
  int ref_ = 0;
  int evo_step_ = 0;  ///< local base step that holds EVO
  bool scp_ = false;
  int n_steps_ = 0, n_sub_ = 1;
  double h_ = 0, phi0_ = 0;
  int k_ = 0;
  LocalTables tab_;
  std::vector<StepRecord> replay_;  ///< the reference cylinder's last cycle, by local step
  ManifoldState man_in_, man_ex_;
  engine::ReservoirState res_in_, res_ex_, amb_in_, amb_ex_;
  std::vector<CylinderTotals> totals_;
  ManifoldTotals tot_in_, tot_ex_;
  double afr1_ = 15.5;
};

}  // namespace idisim::multicyl
