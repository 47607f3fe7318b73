// Engine model parameters (one cylinder, IDI or DI) and the field registry used by io/.
// SPDX-License-Identifier: MIT
//
// Parameters that a calibration may free are scalar-generic (T); fixed configuration (valve
// timing, numerics, injection schedule, tables) is double. VisitFields() lists every scalar with
// its JSON pointer, the file unit and its conversion to SI, the valid range and a one-line doc; io/
// uses it for strict loading, --set overrides, docs and calibration pointers.
// @tparam T double or ceres::Jet.
#pragma once

#include <limits>
#include <string>

#include "combustion/whitehouse_way.h"
#include "core/units.h"
#include "dynamics/crank_train.h"
#include "friction/millington_hartless.h"
#include "gas_exchange/valve.h"
#include "geometry/slider_crank.h"
#include "governor/governor.h"
#include "heat_transfer/annand.h"
#include "thermo/gas.h"

namespace idisim::engine {

enum class CombustionSystem { kIdi, kDi };

/// Parameters a calibration may free (scalar-generic).
template <typename T>
struct CalibratableParams {
  geometry::CylinderGeometry<T> geometry;
  T throat_area_m2;          ///< A_t [m²], > 0 (IDI)
  T throat_cd_in;            ///< C_d main → prechamber [-], (0, 1]
  T throat_cd_out;           ///< C_d prechamber → main [-], (0, 1]
  T prechamber_ht_length_m;  ///< length scale of Annand in the prechamber [m]
  T prechamber_ht_area_m2;   ///< prechamber wall area [m²]
  T swirl_velocity_ratio;    ///< prechamber velocity / throat velocity [-]
  T wall_liner_k, wall_head_k, wall_piston_k, wall_prechamber_k;  ///< wall temperatures [K]
  heat_transfer::AnnandParams<T> annand_main, annand_pre;
  combustion::WhitehouseWayParams<T> ww_main, ww_pre;
  T lhv_j_kg;  ///< lower heating value [J/kg]
  friction::FrictionParams<T> friction;

  template <typename U>
  CalibratableParams<U> Cast() const {
    CalibratableParams<U> o;
    o.geometry = geometry.template Cast<U>();
    o.throat_area_m2 = U(throat_area_m2);
    o.throat_cd_in = U(throat_cd_in);
    o.throat_cd_out = U(throat_cd_out);
    o.prechamber_ht_length_m = U(prechamber_ht_length_m);
    o.prechamber_ht_area_m2 = U(prechamber_ht_area_m2);
    o.swirl_velocity_ratio = U(swirl_velocity_ratio);
    o.wall_liner_k = U(wall_liner_k);
    o.wall_head_k = U(wall_head_k);
    o.wall_piston_k = U(wall_piston_k);
    o.wall_prechamber_k = U(wall_prechamber_k);
    o.annand_main = annand_main.template Cast<U>();
    o.annand_pre = annand_pre.template Cast<U>();
    o.ww_main = ww_main.template Cast<U>();
    o.ww_pre = ww_pre.template Cast<U>();
    o.lhv_j_kg = U(lhv_j_kg);
    o.friction = friction.template Cast<U>();
    return o;
  }
};

/// Injection system (fixed configuration).
struct InjectionConfig {
  double static_timing_rad = -38.0 * units::kRadPerDeg;  ///< static (spill) timing, 0 = firing TDC
  double delay_s = 0.8e-3;  ///< line + needle delay, dynamic SOI = static + ω·delay [s]
  double duration_full_load_rad = 20.0 * units::kRadPerDeg;  ///< 99 % duration at full-load fuel
  double duration_exponent = 0.5;                            ///< duration ∝ (M/M_full)^e [-]
  double shape_n = 3.6;                                      ///< gamma-law shape n [-]
  double full_load_fuel_kg = 30e-6;                          ///< (M_tot)_max [kg/cycle]
  double delta_p_mpa = 15.0;          ///< mean injection Δp for the SMD [MPa]
  double smd_coefficient = 25.1;      ///< Hiroyasu–Kadota coefficient (pintle) [-]
  double smd_reference_um = 38.5;     ///< SMD_0 at which K1 = K1_0 [µm]
  bool smd_scaling = true;            ///< apply K1 = K1_0 (SMD_0/SMD)²
  double c_comb = 0.0;                ///< transient K1 correction constant of (5) [-]
  double fuel_density_kg_m3 = 840.0;  ///< liquid density [kg/m³]
};

/// Reservoirs of a single cylinder.
struct BoundaryConfig {
  double p_intake_pa = 1.013e5;
  double t_intake_k = 298.0;
  double p_exhaust_pa = 1.04e5;
  double t_exhaust_k = 700.0;
};

/// Integrator and steady-state iteration settings.
struct NumericsConfig {
  double step_rad = 0.4 * units::kRadPerDeg;         ///< fixed step in the combustion window [rad]
  double coarse_step_rad = 1.0 * units::kRadPerDeg;  ///< fixed step outside the window [rad]
  double window_start_rad = -40.0 * units::kRadPerDeg;  ///< fine window start (0 = firing TDC)
  double window_end_rad = 100.0 * units::kRadPerDeg;    ///< fine window end
  int max_cycles = 40;                                  ///< cycle limit of the periodic iteration
  double steady_tolerance = 1e-4;  ///< max relative change of IVC state and IMEP
  double flow_band = 0.02;         ///< low-Δp band of the orifice law [-]
};

/// Crank-train masses and inertia (transient runs). Geometry comes from CylinderGeometry.
struct MechanicsConfig {
  dynamics::CrankTrainParams<double> crank = dynamics::DefaultCrankTrainParams<double>();
  double total_inertia_kg_m2 = 1.5;        ///< G_tot of engine + flywheel + load [kg m²] [B]
  double crankcase_pressure_pa = 1.013e5;  ///< p_cc of the gas torque (10) [Pa]
};

/// Operating point of a steady run.
struct OperatingPoint {
  double speed_rad_s = units::RpmToRadS(1500.0);
  double fuel_kg = 30e-6;  ///< fuel per cycle [kg]
};

/// A complete single-cylinder engine model.
template <typename T>
struct EngineParams {
  std::string name;
  std::string description;
  CombustionSystem system = CombustionSystem::kIdi;
  CalibratableParams<T> cal;
  gas_exchange::Valve intake, exhaust;
  InjectionConfig injection;
  BoundaryConfig boundary;
  thermo::GasSettings gas;
  NumericsConfig numerics;
  OperatingPoint operating;
  MechanicsConfig mechanics;
  /// Governor constants; preload_m (the speed setting) is set by the transient from its initial
  /// operating point and is not a model-file key.
  governor::GovernorParams<double> governor = governor::DefaultGovernorParams<double>();
  governor::PumpMap pump = governor::DefaultPumpMap();

  bool HasPrechamber() const { return system == CombustionSystem::kIdi; }

  template <typename U>
  EngineParams<U> Cast() const {
    EngineParams<U> o;
    o.name = name;
    o.description = description;
    o.system = system;
    o.cal = cal.template Cast<U>();
    o.intake = intake;
    o.exhaust = exhaust;
    o.injection = injection;
    o.boundary = boundary;
    o.gas = gas;
    o.numerics = numerics;
    o.operating = operating;
    o.mechanics = mechanics;
    o.governor = governor;
    o.pump = pump;
    return o;
  }
};

/// Description of one scalar field: value_si = value_file · scale + offset.
struct FieldInfo {
  const char* pointer;  ///< JSON pointer in the model file
  double scale;         ///< file unit → SI
  double offset;        ///< added after scaling (angles referred to an event)
  double min, max;      ///< valid range in file units
  bool min_inclusive, max_inclusive;
  bool idi_only;      ///< only present for combustion_system = "idi"
  bool calibratable;  ///< scalar-generic (T) field
  const char* doc;    ///< symbol, meaning, source
};

/// Calls f(value_ref, FieldInfo) for every scalar of the model. value_ref is a T& for calibratable
/// fields and a double& for fixed ones. Works on const and non-const models.
template <typename P, typename F>
void VisitFields(P& m, F&& f) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  using namespace units;
  constexpr double d2r = kRadPerDeg;
  auto& c = m.cal;
  // geometry
  f(c.geometry.bore_m,
    FieldInfo{"/geometry/bore_mm", kMPerMm, 0, 0, 1000, false, true, false, true, "bore D [mm]"});
  f(c.geometry.stroke_m, FieldInfo{"/geometry/stroke_mm", kMPerMm, 0, 0, 2000, false, true, false,
                                   true, "stroke S = 2r [mm]"});
  f(c.geometry.con_rod_m, FieldInfo{"/geometry/con_rod_mm", kMPerMm, 0, 0, 5000, false, true, false,
                                    true, "con-rod length L (centres) [mm]; must exceed S/2"});
  f(c.geometry.compression_ratio,
    FieldInfo{"/geometry/compression_ratio", 1, 0, 1, 60, false, true, false, true,
              "geometric (or effective) compression ratio CR [-]"});
  f(c.geometry.prechamber_volume_m3,
    FieldInfo{"/prechamber/volume_cm3", kM3PerCm3, 0, 0, inf, false, false, true, true,
              "prechamber volume V_pc [cm³]; main dead volume = V_s/(CR−1) − V_pc"});
  f(c.throat_area_m2, FieldInfo{"/prechamber/throat_area_mm2", kM2PerMm2, 0, 0, inf, false, false,
                                true, true, "throat flow area A_t [mm²]"});
  f(c.throat_cd_in, FieldInfo{"/prechamber/throat_cd_in", 1, 0, 0, 1, false, true, true, true,
                              "throat discharge coefficient, main → prechamber [-]"});
  f(c.throat_cd_out, FieldInfo{"/prechamber/throat_cd_out", 1, 0, 0, 1, false, true, true, true,
                               "throat discharge coefficient, prechamber → main [-]"});
  f(c.prechamber_ht_length_m,
    FieldInfo{"/prechamber/ht_length_mm", kMPerMm, 0, 0, inf, false, false, true, true,
              "Annand length scale of the prechamber (equivalent-sphere diameter) [mm]"});
  f(c.prechamber_ht_area_m2,
    FieldInfo{"/prechamber/ht_area_cm2", kM2PerCm2, 0, 0, inf, false, false, true, true,
              "prechamber wall area for heat transfer [cm²]"});
  f(c.swirl_velocity_ratio, FieldInfo{"/prechamber/swirl_velocity_ratio", 1, 0, 0, 2, true, true,
                                      true, true, "prechamber gas velocity / throat velocity [-]"});
  // walls
  f(c.wall_liner_k, FieldInfo{"/walls/liner_K", 1, 0, 250, 1500, true, true, false, true,
                              "liner wall temperature [K]"});
  f(c.wall_head_k, FieldInfo{"/walls/head_K", 1, 0, 250, 1500, true, true, false, true,
                             "cylinder-head wall temperature [K]"});
  f(c.wall_piston_k, FieldInfo{"/walls/piston_K", 1, 0, 250, 1500, true, true, false, true,
                               "piston-crown temperature [K]"});
  f(c.wall_prechamber_k, FieldInfo{"/walls/prechamber_K", 1, 0, 250, 1500, true, true, true, true,
                                   "prechamber wall temperature [K]"});
  // heat transfer
  f(c.annand_main.a, FieldInfo{"/heat_transfer/main/a", 1, 0, 0, 5, true, true, false, true,
                               "Annand a, main chamber [-]"});
  f(c.annand_main.b, FieldInfo{"/heat_transfer/main/b", 1, 0, 0.2, 1.2, true, true, false, true,
                               "Annand b (Reynolds exponent), main [-]"});
  f(c.annand_main.c_w_m2k4, FieldInfo{"/heat_transfer/main/c_W_m2K4", 1, 0, 0, 1e-6, true, true,
                                      false, true, "Annand c (radiation), main [W/(m² K⁴)]"});
  f(c.annand_pre.a, FieldInfo{"/heat_transfer/prechamber/a", 1, 0, 0, 5, true, true, true, true,
                              "Annand a, prechamber [-]"});
  f(c.annand_pre.b, FieldInfo{"/heat_transfer/prechamber/b", 1, 0, 0.2, 1.2, true, true, true, true,
                              "Annand b, prechamber [-]"});
  f(c.annand_pre.c_w_m2k4, FieldInfo{"/heat_transfer/prechamber/c_W_m2K4", 1, 0, 0, 1e-6, true,
                                     true, true, true, "Annand c, prechamber [W/(m² K⁴)]"});
  // combustion
  f(c.ww_main.k1_per_deg, FieldInfo{"/combustion/main/K1", 1, 0, 0, 100, false, true, false, true,
                                    "Whitehouse–Way K1, main [1/(°CA bar^y)]"});
  f(c.ww_main.k2_per_deg, FieldInfo{"/combustion/main/K2", 1, 0, 0, 1e12, false, true, false, true,
                                    "Whitehouse–Way K2, main [K^½ rpm/(°CA bar)]"});
  f(c.ww_main.act_k, FieldInfo{"/combustion/main/act_K", 1, 0, 0, 50000, true, true, false, true,
                               "reduced activation temperature, main [K]"});
  f(c.ww_main.x, FieldInfo{"/combustion/main/x", 1, 0, 0, 1, true, true, false, true,
                           "M_u exponent x, main [-]"});
  f(c.ww_main.y, FieldInfo{"/combustion/main/y", 1, 0, 0, 2, true, true, false, true,
                           "p_O2 exponent y, main [-]"});
  f(c.ww_pre.k1_per_deg, FieldInfo{"/combustion/prechamber/K1", 1, 0, 0, 100, false, true, true,
                                   true, "Whitehouse–Way K1, prechamber [1/(°CA bar^y)]"});
  f(c.ww_pre.k2_per_deg, FieldInfo{"/combustion/prechamber/K2", 1, 0, 0, 1e12, false, true, true,
                                   true, "Whitehouse–Way K2, prechamber [K^½ rpm/(°CA bar)]"});
  f(c.ww_pre.act_k, FieldInfo{"/combustion/prechamber/act_K", 1, 0, 0, 50000, true, true, true,
                              true, "reduced activation temperature, prechamber [K]"});
  f(c.ww_pre.x, FieldInfo{"/combustion/prechamber/x", 1, 0, 0, 1, true, true, true, true,
                          "M_u exponent x, prechamber [-]"});
  f(c.ww_pre.y, FieldInfo{"/combustion/prechamber/y", 1, 0, 0, 2, true, true, true, true,
                          "p_O2 exponent y, prechamber [-]"});
  f(m.injection.c_comb, FieldInfo{"/combustion/c_comb", 1, 0, 0, 100, true, true, false, false,
                                  "transient K1 correction constant c_comb of (5) [-]"});
  // fuel
  f(c.lhv_j_kg, FieldInfo{"/fuel/lhv_MJ_kg", kJPerMJ, 0, 30, 60, true, true, false, true,
                          "lower heating value [MJ/kg]"});
  f(m.gas.fuel_h_to_c, FieldInfo{"/fuel/h_to_c_ratio", 1, 0, 0, 4, true, true, false, false,
                                 "fuel H/C atom ratio y of CH_y [-]"});
  f(m.injection.fuel_density_kg_m3, FieldInfo{"/fuel/density_kg_m3", 1, 0, 500, 1200, true, true,
                                              false, false, "liquid fuel density [kg/m³]"});
  // injection
  f(m.injection.static_timing_rad,
    FieldInfo{"/injection/static_timing_deg_btdc", -d2r, 0, -90, 90, true, true, false, false,
              "static injection timing, degrees before firing TDC (negative = after)"});
  f(m.injection.delay_s, FieldInfo{"/injection/delay_ms", kSPerMs, 0, 0, 10, true, true, false,
                                   false, "injection delay (static → dynamic SOI) [ms]"});
  f(m.injection.duration_full_load_rad,
    FieldInfo{"/injection/duration_full_load_deg", d2r, 0, 0, 180, false, true, false, false,
              "99 % injection duration at full-load fuel [°CA]"});
  f(m.injection.duration_exponent, FieldInfo{"/injection/duration_exponent", 1, 0, 0, 2, true, true,
                                             false, false, "duration ∝ (M/M_full)^e [-]"});
  f(m.injection.shape_n, FieldInfo{"/injection/shape_n", 1, 0, 1, 20, false, true, false, false,
                                   "gamma-law shape n of (1) [-]"});
  f(m.injection.full_load_fuel_kg,
    FieldInfo{"/injection/full_load_fuel_mg", kKgPerMg, 0, 0, 10000, false, true, false, false,
              "full-load fuel per cycle (M_tot)_max [mg]"});
  f(m.injection.delta_p_mpa,
    FieldInfo{"/injection/pressure_difference_MPa", 1, 0, 0, 300, false, true, false, false,
              "mean injection pressure difference Δp for the SMD [MPa]"});
  f(m.injection.smd_coefficient, FieldInfo{"/injection/smd_coefficient", 1, 0, 0, 100, false, true,
                                           false, false, "Hiroyasu–Kadota coefficient of (4) [-]"});
  f(m.injection.smd_reference_um, FieldInfo{"/injection/smd_reference_um", 1, 0, 0, 1000, false,
                                            true, false, false, "SMD_0 at which K1 = K1_0 [µm]"});
  // valves (crank angle 0 = firing TDC; gas-exchange TDC at 360°)
  f(m.intake.open_rad, FieldInfo{"/valves/intake/opens_deg_btdc", -d2r, 360 * d2r, -90, 180, true,
                                 true, false, false, "intake opening, ° before gas-exchange TDC"});
  f(m.intake.close_rad, FieldInfo{"/valves/intake/closes_deg_abdc", d2r, 540 * d2r, -90, 180, true,
                                  true, false, false, "intake closing, ° after BDC"});
  f(m.intake.diameter_m, FieldInfo{"/valves/intake/diameter_mm", kMPerMm, 0, 0, 500, false, true,
                                   false, false, "intake inner seat diameter [mm]"});
  f(m.intake.max_lift_m, FieldInfo{"/valves/intake/max_lift_mm", kMPerMm, 0, 0, 100, false, true,
                                   false, false, "intake maximum lift [mm]"});
  f(m.intake.cd_scale, FieldInfo{"/valves/intake/cd_scale", 1, 0, 0, 1.5, false, true, false, false,
                                 "multiplier on the intake flow-coefficient curve [-]"});
  f(m.exhaust.open_rad, FieldInfo{"/valves/exhaust/opens_deg_bbdc", -d2r, 180 * d2r, -90, 180, true,
                                  true, false, false, "exhaust opening, ° before BDC"});
  f(m.exhaust.close_rad,
    FieldInfo{"/valves/exhaust/closes_deg_atdc", d2r, 360 * d2r, -90, 180, true, true, false, false,
              "exhaust closing, ° after gas-exchange TDC"});
  f(m.exhaust.diameter_m, FieldInfo{"/valves/exhaust/diameter_mm", kMPerMm, 0, 0, 500, false, true,
                                    false, false, "exhaust inner seat diameter [mm]"});
  f(m.exhaust.max_lift_m, FieldInfo{"/valves/exhaust/max_lift_mm", kMPerMm, 0, 0, 100, false, true,
                                    false, false, "exhaust maximum lift [mm]"});
  f(m.exhaust.cd_scale, FieldInfo{"/valves/exhaust/cd_scale", 1, 0, 0, 1.5, false, true, false,
                                  false, "multiplier on the exhaust flow-coefficient curve [-]"});
  // boundary
  f(m.boundary.p_intake_pa, FieldInfo{"/boundary/p_intake_bar", kPaPerBar, 0, 0, 10, false, true,
                                      false, false, "intake reservoir pressure [bar abs]"});
  f(m.boundary.t_intake_k, FieldInfo{"/boundary/T_intake_K", 1, 0, 200, 600, true, true, false,
                                     false, "intake reservoir temperature [K]"});
  f(m.boundary.p_exhaust_pa, FieldInfo{"/boundary/p_exhaust_bar", kPaPerBar, 0, 0, 10, false, true,
                                       false, false, "exhaust reservoir pressure [bar abs]"});
  f(m.boundary.t_exhaust_k, FieldInfo{"/boundary/T_exhaust_K", 1, 0, 250, 1500, true, true, false,
                                      false, "exhaust reservoir temperature (back-flow) [K]"});
  // friction
  f(c.friction.cr_coefficient_pa,
    FieldInfo{"/friction/cr_coefficient_bar", kPaPerBar, 0, 0, 10, true, true, false, true,
              "Millington–Hartless c0 of (7) [bar per unit CR]"});
  f(c.friction.speed_coefficient_pa_s,
    FieldInfo{"/friction/speed_coefficient_bar_per_rpm", kPaPerBar / kRadSPerRpm, 0, 0, 1, true,
              true, false, true, "Millington–Hartless c1 of (7) [bar/rpm]"});
  f(c.friction.c_fr, FieldInfo{"/friction/c_fr", 1, 0, 0, 100, true, true, false, true,
                               "transient friction constant c_fr of (8) [-]"});
  // thermo
  f(m.gas.constant_gamma, FieldInfo{"/thermo/constant_gamma", 1, 0, 1, 2, false, false, false,
                                    false, "γ used when gas_law = \"constant_gamma\" [-]"});
  // operating point
  f(m.operating.speed_rad_s, FieldInfo{"/operating_point/speed_rpm", kRadSPerRpm, 0, 0, 20000,
                                       false, true, false, false, "engine speed [rpm]"});
  f(m.operating.fuel_kg, FieldInfo{"/operating_point/fuel_mg", kKgPerMg, 0, 0, 10000, true, true,
                                   false, false, "fuel per cycle [mg] (0 = motored)"});
  // numerics
  f(m.numerics.step_rad, FieldInfo{"/numerics/step_deg", d2r, 0, 0.001, 5, true, true, false, false,
                                   "fixed integration step in the combustion window [°CA]"});
  f(m.numerics.coarse_step_rad,
    FieldInfo{"/numerics/coarse_step_deg", d2r, 0, 0.001, 5, true, true, false, false,
              "fixed integration step outside the combustion window [°CA]"});
  f(m.numerics.window_start_rad,
    FieldInfo{"/numerics/fine_window_start_deg", d2r, 0, -140, 0, true, true, false, false,
              "start of the fine-step window, ° from firing TDC (negative = before)"});
  f(m.numerics.window_end_rad,
    FieldInfo{"/numerics/fine_window_end_deg", d2r, 0, 0, 130, true, true, false, false,
              "end of the fine-step window, ° after firing TDC"});
  f(m.numerics.steady_tolerance,
    FieldInfo{"/numerics/steady_tolerance", 1, 0, 0, 0.1, false, true, false, false,
              "periodic-steady-state tolerance (relative) [-]"});
  f(m.numerics.flow_band, FieldInfo{"/numerics/flow_band", 1, 0, 1e-4, 0.2, true, true, false,
                                    false, "low-Δp regularization band of the orifice law [-]"});
  // mechanics (transient)
  auto& mc = m.mechanics;
  f(mc.total_inertia_kg_m2,
    FieldInfo{
        "/mechanics/total_inertia_kg_m2", 1, 0, 0, 1000, false, true, false, false,
        "G_tot, engine + flywheel + load [kg m²] (a scenario's /inertia_kg_m2 overrides it)"});
  f(mc.crank.piston_mass_kg, FieldInfo{"/mechanics/piston_mass_kg", 1, 0, 0, 100, true, true, false,
                                       false, "m_p, piston + rings + pin [kg]"});
  f(mc.crank.rod_mass_kg, FieldInfo{"/mechanics/rod_mass_kg", 1, 0, 0, 100, true, true, false,
                                    false, "m_rod, con-rod mass [kg]"});
  f(mc.crank.rod_cg_from_crankpin_m,
    FieldInfo{"/mechanics/rod_cg_from_crankpin_mm", kMPerMm, 0, 0, 5000, true, true, false, false,
              "x_rod, rod centre of gravity from the crankpin centre [mm]; <= con_rod_mm"});
  f(mc.crank.rod_inertia_kg_m2,
    FieldInfo{"/mechanics/rod_inertia_kg_m2", 1, 0, 0, 10, true, true, false, false,
              "G_rod, rod moment of inertia about its CG [kg m²]"});
  f(mc.crankcase_pressure_pa,
    FieldInfo{"/mechanics/crankcase_pressure_bar", kPaPerBar, 0, 0, 10, true, true, false, false,
              "crankcase pressure p_cc of the gas torque [bar abs]"});
  // governor (15)-(16) and linkage
  auto& gv = m.governor;
  f(gv.sleeve_mass_kg, FieldInfo{"/governor/sleeve_mass_kg", 1, 0, 0, 100, false, true, false,
                                 false, "m_gov, sleeve + flyweights referred to the sleeve [kg]"});
  f(gv.damping_n_s_m, FieldInfo{"/governor/damping_N_s_m", 1, 0, 0, 1e6, true, true, false, false,
                                "f, sleeve damping [N s/m]"});
  f(gv.spring_rate_n_m, FieldInfo{"/governor/spring_rate_N_m", 1, 0, 0, 1e7, false, true, false,
                                  false, "k, speeder-spring rate [N/m]"});
  f(gv.centrifugal_a_kg_m,
    FieldInfo{"/governor/centrifugal_a_kg_m", 1, 0, 0, 10, true, true, false, false,
              "a_gov, centrifugal force constant [kg m] (N per (rad/s)²)"});
  f(gv.centrifugal_b_kg,
    FieldInfo{"/governor/centrifugal_b_kg", 1, 0, 0, 100, true, true, false, false,
              "b_gov, centrifugal force slope [kg] (N per m per (rad/s)²)"});
  f(gv.drive_ratio, FieldInfo{"/governor/drive_ratio", 1, 0, 0, 10, false, true, false, false,
                              "i, governor shaft / crankshaft speed [-]"});
  f(gv.sleeve_min_m, FieldInfo{"/governor/sleeve_min_mm", kMPerMm, 0, -100, 100, true, true, false,
                               false, "z_min, inner sleeve stop [mm]"});
  f(gv.sleeve_max_m, FieldInfo{"/governor/sleeve_max_mm", kMPerMm, 0, -100, 100, true, true, false,
                               false, "z_max, outer sleeve stop [mm]"});
  f(gv.sleeve_ref_m, FieldInfo{"/governor/sleeve_ref_mm", kMPerMm, 0, 0, 100, false, true, false,
                               false, "z0, reference sleeve position of (16) [mm]"});
  f(gv.servo_ref_m, FieldInfo{"/governor/servo_ref_mm", kMPerMm, 0, 0, 100, false, true, false,
                              false, "y0, reference servo travel of (16) [mm]"});
  f(gv.servo_d_s,
    FieldInfo{"/governor/servo_D_s", 1, 0, 0, 100, false, true, false, false, "D of (16) [s]"});
  f(gv.servo_b, FieldInfo{"/governor/servo_B", 1, 0, 0, 100, false, true, false, false,
                          "B of (16) [-] (sets the droop)"});
  f(gv.servo_min_m, FieldInfo{"/governor/servo_min_mm", kMPerMm, 0, -100, 100, true, true, false,
                              false, "y_min, servo end stop [mm]"});
  f(gv.servo_max_m, FieldInfo{"/governor/servo_max_mm", kMPerMm, 0, -100, 100, true, true, false,
                              false, "y_max, servo end stop [mm]"});
  f(gv.rack_at_servo_min_m,
    FieldInfo{"/governor/rack_at_servo_min_mm", kMPerMm, 0, -100, 100, true, true, false, false,
              "rack h at y_min (full-fuel end of the linkage) [mm]"});
  f(gv.rack_at_servo_max_m, FieldInfo{"/governor/rack_at_servo_max_mm", kMPerMm, 0, -100, 100, true,
                                      true, false, false, "rack h at y_max (no-fuel end) [mm]"});
  f(gv.rack_min_m, FieldInfo{"/governor/rack_min_mm", kMPerMm, 0, -100, 100, true, true, false,
                             false, "h_min, rack stop [mm]"});
  f(gv.rack_max_m, FieldInfo{"/governor/rack_max_mm", kMPerMm, 0, -100, 100, true, true, false,
                             false, "h_max, full-load (smoke) stop [mm]"});
}

}  // namespace idisim::engine
