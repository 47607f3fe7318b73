// The single-cylinder engine model: the cylinder (scalar-generic, calibratable), its fixed
// configuration and run settings (double), and the field registry over both.
// SPDX-License-Identifier: MIT
//
// CylinderParams<T> is what a calibration may free: geometry, the chambers with their submodels,
// the fuel's heating value and friction. Everything else a cycle needs (valve events, injection
// schedule, gas law, numerics, reservoirs, a default operating point) is ModelConfig, plain double.
// A DI model has no prechamber (std::nullopt): it carries no prechamber values at all. The
// transient hardware (crank train, governor, pump map) is not part of this model; it lives in the
// transient layer (transient/hardware.h).
//
// VisitFields(model, f) calls f(value, FieldInfo) for every scalar in model-file order; value is
// a T& for cylinder fields (FieldInfo::calibratable) and a double& for fixed ones. io/ builds
// strict loading, --set, docs/model_file.md and the calibration pointers from it.
// @tparam T double or ceres::Jet.
#pragma once

#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/field.h"
#include "core/units.h"
#include "engine/submodels.h"
#include "gas_exchange/valve.h"
#include "geometry/slider_crank.h"
#include "thermo/gas.h"

namespace idisim::engine {

/// Main chamber: wall temperatures, its submodels, its crevice and the blow-by orifice.
template <typename T>
struct MainChamberParams {
  T wall_liner_k, wall_head_k, wall_piston_k;  ///< mean wall temperatures [K]
  HeatTransferLaw<T> heat_transfer;
  CombustionLaw<T> combustion;
  /// V_cr [m³], ≥ 0: crevice (top land, ring pack) with its gas at the chamber pressure and at
  /// ½(T_piston + T_liner) (Gatowski et al. 1984); 0 = none (the term is skipped).
  T crevice_volume_m3 = T(0.0);
  /// A_bb [m²], ≥ 0: effective area of the blow-by orifice from the crevice to the crankcase;
  /// 0 = none (the term is skipped).
  T blow_by_area_m2 = T(0.0);

  template <typename U>
  MainChamberParams<U> Cast() const {
    return {U(wall_liner_k),
            U(wall_head_k),
            U(wall_piston_k),
            CastLaw<HeatTransferLaw, U>(heat_transfer),
            CastLaw<CombustionLaw, U>(combustion),
            U(crevice_volume_m3),
            U(blow_by_area_m2)};
  }
};

/// Swirl prechamber (IDI): throat, heat-transfer scales, wall and its submodels. Its volume is
/// geometry::CylinderGeometry::prechamber_volume_m3.
template <typename T>
struct PrechamberParams {
  T throat_area_m2;        ///< A_t [m²], > 0
  T throat_cd_in;          ///< C_d main → prechamber [-], (0, 1]
  T throat_cd_out;         ///< C_d prechamber → main [-], (0, 1]
  T ht_length_m;           ///< length scale of the prechamber heat transfer [m]
  T ht_area_m2;            ///< prechamber wall area [m²]
  T swirl_velocity_ratio;  ///< prechamber velocity / throat velocity [-]
  T wall_k;                ///< prechamber wall temperature [K]
  HeatTransferLaw<T> heat_transfer;
  CombustionLaw<T> combustion;
  /// V_cr [m³], ≥ 0: crevice with its gas at the prechamber pressure and wall temperature
  /// (Gatowski et al. 1984); 0 = none (the term is skipped).
  T crevice_volume_m3 = T(0.0);
  /// β [-], [0, 1]: share of the unprepared fuel leaving through the throat that the burning jet
  /// mixes with the main chamber's air on its way in (it arrives prepared); 0 = carried as it is.
  T jet_mixing = T(0.0);

  template <typename U>
  PrechamberParams<U> Cast() const {
    return {U(throat_area_m2),
            U(throat_cd_in),
            U(throat_cd_out),
            U(ht_length_m),
            U(ht_area_m2),
            U(swirl_velocity_ratio),
            U(wall_k),
            CastLaw<HeatTransferLaw, U>(heat_transfer),
            CastLaw<CombustionLaw, U>(combustion),
            U(crevice_volume_m3),
            U(jet_mixing)};
  }
};

/// The cylinder model: every parameter a calibration may free (scalar-generic).
template <typename T>
struct CylinderParams {
  geometry::CylinderGeometry<T> geometry;  ///< prechamber_volume_m3 = 0 without a prechamber
  MainChamberParams<T> main;
  std::optional<PrechamberParams<T>> prechamber;  ///< IDI only
  T lhv_j_kg;                                     ///< lower heating value [J/kg]
  FrictionModel<T> friction;

  bool HasPrechamber() const { return prechamber.has_value(); }

  template <typename U>
  CylinderParams<U> Cast() const {
    CylinderParams<U> o{geometry.template Cast<U>(), main.template Cast<U>(), std::nullopt,
                        U(lhv_j_kg), friction.template Cast<U>()};
    if (prechamber) o.prechamber = prechamber->template Cast<U>();
    return o;
  }
};

/// Injection system (fixed configuration).
struct InjectionConfig {
  double static_timing_rad = -38.0 * units::kRadPerDeg;  ///< static (spill) timing, 0 = firing TDC
  double delay_s = 0.8e-3;  ///< line + needle delay, dynamic SOI = static + ω·delay [s]
  /// Offset added to the static timing (the measured points' own static timings included): an
  /// encoder or spill-timing error, calibratable through the gas exchange; positive retards [rad]
  double timing_offset_rad = 0.0;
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
  double p_crankcase_pa =
      1.013e5;  ///< where the blow-by goes in steady runs (a transient: its hardware's)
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
  /// Relative local-error tolerance of error-controlled steps in steady runs (not in calibration
  /// residuals or transients: SteadyOptions::fixed_steps); 0: the fixed grid [-]
  double step_tolerance = 0.0;
};

/// Operating point of a steady run.
struct OperatingPoint {
  double speed_rad_s = units::RpmToRadS(1500.0);
  double fuel_kg = 30e-6;  ///< fuel per cycle [kg]
};

/// The fixed part of a model (never calibrated, never a Jet).
struct ModelConfig {
  std::string name;
  std::string description;
  gas_exchange::Valve intake, exhaust;
  InjectionConfig injection;
  thermo::GasSettings gas;
  NumericsConfig numerics;
  BoundaryConfig boundary;
  OperatingPoint operating;
};

/// A complete single-cylinder model (what a model file describes).
struct EngineModel {
  CylinderParams<double> cylinder;
  ModelConfig config;

  bool HasPrechamber() const { return cylinder.HasPrechamber(); }
};

// ---------------------------------------------------------------------------------------------
// Field registry

namespace internal {

/// Visits the fields of a cylinder (kCylinder) and of a fixed configuration (kConfig) in model-file
/// order; rows of the part not asked for are skipped (and not compiled).
template <bool kCylinder, bool kConfig, typename T, typename F>
void VisitModel(CylinderParams<T>* c, ModelConfig* m, F&& f) {
  (void)c;
  (void)m;
  using namespace units;
  constexpr double d2r = kRadPerDeg;
  auto cal = [&](const char* block) { return Block(f, block, true); };
  auto fix = [&](const char* block) { return Block(f, block, false); };
  if constexpr (kCylinder) {
    auto g = cal("/geometry");
    auto& geo = c->geometry;
    g(geo.bore_m, Field("bore_mm").Si(kMPerMm).Above(0).AtMost(1000).Doc("bore D [mm]"));
    g(geo.stroke_m, Field("stroke_mm").Si(kMPerMm).Above(0).AtMost(2000).Doc("stroke S = 2r [mm]"));
    g(geo.con_rod_m, Field("con_rod_mm")
                         .Si(kMPerMm)
                         .Above(0)
                         .AtMost(5000)
                         .Doc("con-rod length L (centres) [mm]; must exceed S/2"));
    g(geo.compression_ratio, Field("compression_ratio")
                                 .Above(1)
                                 .AtMost(60)
                                 .Doc("geometric (or effective) compression ratio CR [-]"));
    if (c->prechamber) {
      auto& pc = *c->prechamber;
      auto p = cal("/prechamber");
      p(geo.prechamber_volume_m3,
        Field("volume_cm3")
            .Si(kM3PerCm3)
            .Above(0)
            .Doc("prechamber volume V_pc [cm³]; main dead volume = V_s/(CR−1) − V_pc"));
      p(pc.throat_area_m2,
        Field("throat_area_mm2").Si(kM2PerMm2).Above(0).Doc("throat flow area A_t [mm²]"));
      p(pc.throat_cd_in, Field("throat_cd_in")
                             .Above(0)
                             .AtMost(1)
                             .Doc("throat discharge coefficient, main → prechamber [-]"));
      p(pc.throat_cd_out, Field("throat_cd_out")
                              .Above(0)
                              .AtMost(1)
                              .Doc("throat discharge coefficient, prechamber → main [-]"));
      p(pc.ht_length_m, Field("ht_length_mm")
                            .Si(kMPerMm)
                            .Above(0)
                            .Doc("heat-transfer length scale of the prechamber (equivalent-sphere "
                                 "diameter) [mm]"));
      p(pc.ht_area_m2, Field("ht_area_cm2")
                           .Si(kM2PerCm2)
                           .Above(0)
                           .Doc("prechamber wall area for heat transfer [cm²]"));
      p(pc.swirl_velocity_ratio, Field("swirl_velocity_ratio")
                                     .AtLeast(0)
                                     .AtMost(2)
                                     .Doc("prechamber gas velocity / throat velocity [-]"));
      p(pc.jet_mixing, Field("jet_mixing")
                           .AtLeast(0)
                           .AtMost(1)
                           .Optional(0)
                           .Doc("share β of the unprepared fuel leaving the prechamber that its "
                                "burning jet mixes with the main chamber's air (it arrives "
                                "prepared) [-]; 0 = carried unprepared"));
    }
    auto w = cal("/walls");
    auto wall = [](const char* key, const char* doc) {
      return Field(key).AtLeast(250).AtMost(1500).Doc(doc);
    };
    w(c->main.wall_liner_k, wall("liner_K", "liner wall temperature [K]"));
    w(c->main.wall_head_k, wall("head_K", "cylinder-head wall temperature [K]"));
    w(c->main.wall_piston_k, wall("piston_K", "piston-crown temperature [K]"));
    if (c->prechamber)
      w(c->prechamber->wall_k, wall("prechamber_K", "prechamber wall temperature [K]"));
    // Optional terms (docs/models/crevices.md): written only when switched on.
    auto cr = cal("/crevices");
    cr(c->main.crevice_volume_m3,
       Field("main_volume_mm3")
           .Si(kM3PerMm3)
           .AtLeast(0)
           .AtMost(1e5)
           .Optional(0)
           .Doc("main-chamber crevice volume V_cr (top land, ring pack; its gas at the chamber "
                "pressure and ½(piston_K + liner_K)), besides the clearance volume [mm³]; 0 = "
                "none"));
    if (c->prechamber)
      cr(c->prechamber->crevice_volume_m3,
         Field("prechamber_volume_mm3")
             .Si(kM3PerMm3)
             .AtLeast(0)
             .AtMost(1e5)
             .Optional(0)
             .Doc("prechamber crevice volume V_cr (its gas at the prechamber pressure and "
                  "prechamber_K), besides the prechamber volume [mm³]; 0 = none"));
    cal("/blow_by")(c->main.blow_by_area_m2,
                    Field("effective_area_mm2")
                        .Si(kM2PerMm2)
                        .AtLeast(0)
                        .AtMost(10)
                        .Optional(0)
                        .Doc("effective area C_d A of the blow-by orifice from the main chamber's "
                             "crevice to the crankcase [mm²]; 0 = none"));
    {
      auto hm = cal("/heat_transfer/main");
      VisitLawFields(c->main.heat_transfer, hm);
    }
    if (c->prechamber) {
      auto hp = cal("/heat_transfer/prechamber");
      VisitLawFields(c->prechamber->heat_transfer, hp);
    }
    {
      auto cm = cal("/combustion/main");
      VisitLawFields(c->main.combustion, cm);
    }
    if (c->prechamber) {
      auto cp = cal("/combustion/prechamber");
      VisitLawFields(c->prechamber->combustion, cp);
    }
  }
  if constexpr (kConfig) {
    fix("/combustion")(m->injection.c_comb,
                       Field("c_comb").AtLeast(0).AtMost(100).Doc(
                           "transient K1 correction constant c_comb of (5) [-]"));
  }
  if constexpr (kCylinder) {
    cal("/fuel")(
        c->lhv_j_kg,
        Field("lhv_MJ_kg").Si(kJPerMJ).AtLeast(30).AtMost(60).Doc("lower heating value [MJ/kg]"));
  }
  if constexpr (kConfig) {
    auto fu = fix("/fuel");
    fu(m->gas.fuel_h_to_c,
       Field("h_to_c_ratio").AtLeast(0).AtMost(4).Doc("fuel H/C atom ratio y of CH_y [-]"));
    fu(m->injection.fuel_density_kg_m3,
       Field("density_kg_m3").AtLeast(500).AtMost(1200).Doc("liquid fuel density [kg/m³]"));
    auto& inj = m->injection;
    auto in = fix("/injection");
    in(inj.static_timing_rad,
       Field("static_timing_deg_btdc")
           .Si(-d2r)
           .AtLeast(-90)
           .AtMost(90)
           .Doc("static injection timing, degrees before firing TDC (negative = after)"));
    in(inj.delay_s, Field("delay_ms")
                        .Si(kSPerMs)
                        .AtLeast(0)
                        .AtMost(10)
                        .CalibratableAsRun()
                        .Doc("injection delay (static → dynamic SOI) [ms]"));
    in(inj.timing_offset_rad,
       Field("timing_offset_deg")
           .Si(d2r)
           .AtLeast(-20)
           .AtMost(20)
           .Optional(0)
           .CalibratableAsRun()
           .Doc("offset added to the static timing, also to a measured point's (positive retards) "
                "[°CA]"));
    in(inj.duration_full_load_rad, Field("duration_full_load_deg")
                                       .Si(d2r)
                                       .Above(0)
                                       .AtMost(180)
                                       .Doc("99 % injection duration at full-load fuel [°CA]"));
    in(inj.duration_exponent,
       Field("duration_exponent").AtLeast(0).AtMost(2).Doc("duration ∝ (M/M_full)^e [-]"));
    in(inj.shape_n, Field("shape_n").Above(1).AtMost(20).Doc("gamma-law shape n of (1) [-]"));
    in(inj.full_load_fuel_kg, Field("full_load_fuel_mg")
                                  .Si(kKgPerMg)
                                  .Above(0)
                                  .AtMost(10000)
                                  .Doc("full-load fuel per cycle (M_tot)_max [mg]"));
    in(inj.delta_p_mpa, Field("pressure_difference_MPa")
                            .Above(0)
                            .AtMost(300)
                            .Doc("mean injection pressure difference Δp for the SMD [MPa]"));
    in(inj.smd_coefficient,
       Field("smd_coefficient").Above(0).AtMost(100).Doc("Hiroyasu–Kadota coefficient of (4) [-]"));
    in(inj.smd_reference_um,
       Field("smd_reference_um").Above(0).AtMost(1000).Doc("SMD_0 at which K1 = K1_0 [µm]"));
    // valves (crank angle 0 = firing TDC; gas-exchange TDC at 360°)
    auto angle = [&](const char* key, double scale, double offset_deg, const char* doc) {
      return Field(key).Si(scale, offset_deg * d2r).AtLeast(-90).AtMost(180).Doc(doc);
    };
    // A valve's effective timing offset (a cam phase), the same row for both valves.
    auto timing_offset = [&](const char* doc) {
      return Field("timing_offset_deg")
          .Si(d2r)
          .AtLeast(-30)
          .AtMost(30)
          .Optional(0)
          .CalibratableAsRun()
          .Doc(doc);
    };
    auto vi = fix("/valves/intake");
    vi(m->intake.open_rad,
       angle("opens_deg_btdc", -d2r, 360, "intake opening, ° before gas-exchange TDC"));
    vi(m->intake.close_rad, angle("closes_deg_abdc", d2r, 540, "intake closing, ° after BDC"));
    vi(m->intake.diameter_m, Field("diameter_mm")
                                 .Si(kMPerMm)
                                 .Above(0)
                                 .AtMost(500)
                                 .Doc("intake inner seat diameter [mm]"));
    vi(m->intake.max_lift_m,
       Field("max_lift_mm").Si(kMPerMm).Above(0).AtMost(100).Doc("intake maximum lift [mm]"));
    vi(m->intake.cd_scale, Field("cd_scale")
                               .Above(0)
                               .AtMost(1.5)
                               .CalibratableAsRun()
                               .Doc("multiplier on the intake flow-coefficient curve [-]"));
    vi(m->intake.timing_offset_rad,
       timing_offset("effective intake timing offset: shifts opening and closing (positive = "
                     "later) [°CA]"));
    auto ve = fix("/valves/exhaust");
    ve(m->exhaust.open_rad, angle("opens_deg_bbdc", -d2r, 180, "exhaust opening, ° before BDC"));
    ve(m->exhaust.close_rad,
       angle("closes_deg_atdc", d2r, 360, "exhaust closing, ° after gas-exchange TDC"));
    ve(m->exhaust.diameter_m, Field("diameter_mm")
                                  .Si(kMPerMm)
                                  .Above(0)
                                  .AtMost(500)
                                  .Doc("exhaust inner seat diameter [mm]"));
    ve(m->exhaust.max_lift_m,
       Field("max_lift_mm").Si(kMPerMm).Above(0).AtMost(100).Doc("exhaust maximum lift [mm]"));
    ve(m->exhaust.cd_scale, Field("cd_scale")
                                .Above(0)
                                .AtMost(1.5)
                                .CalibratableAsRun()
                                .Doc("multiplier on the exhaust flow-coefficient curve [-]"));
    ve(m->exhaust.timing_offset_rad,
       timing_offset("effective exhaust timing offset: shifts opening and closing (positive = "
                     "later) [°CA]"));
    auto b = fix("/boundary");
    b(m->boundary.p_intake_pa, Field("p_intake_bar")
                                   .Si(kPaPerBar)
                                   .Above(0)
                                   .AtMost(10)
                                   .CalibratableAsRun()
                                   .Doc("intake reservoir pressure [bar abs]"));
    b(m->boundary.t_intake_k, Field("T_intake_K")
                                  .AtLeast(200)
                                  .AtMost(600)
                                  .CalibratableAsRun()
                                  .Doc("intake reservoir temperature [K]"));
    b(m->boundary.p_exhaust_pa, Field("p_exhaust_bar")
                                    .Si(kPaPerBar)
                                    .Above(0)
                                    .AtMost(10)
                                    .CalibratableAsRun()
                                    .Doc("exhaust reservoir pressure [bar abs]"));
    b(m->boundary.t_exhaust_k, Field("T_exhaust_K")
                                   .AtLeast(250)
                                   .AtMost(1500)
                                   .CalibratableAsRun()
                                   .Doc("exhaust reservoir temperature (back-flow) [K]"));
    fix("/blow_by")(m->boundary.p_crankcase_pa,
                    Field("crankcase_pressure_bar")
                        .Si(kPaPerBar)
                        .Above(0)
                        .AtMost(10)
                        .Optional(1.013)
                        .Doc("crankcase pressure the blow-by flows to in steady runs and "
                             "calibrations [bar abs] (a transient uses "
                             "/mechanics/crankcase_pressure_bar)"));
  }
  if constexpr (kCylinder) {
    auto fr = cal("/friction");
    VisitLawFields(c->friction.law, fr);
    fr(c->friction.c_fr,
       Field("c_fr").AtLeast(0).AtMost(100).Doc("transient friction constant c_fr of (8) [-]"));
  }
  if constexpr (kConfig) {
    fix("/thermo")(m->gas.constant_gamma, Field("constant_gamma")
                                              .Above(1)
                                              .Below(2)
                                              .Doc("γ used when gas_law = \"constant_gamma\" [-]"));
    auto op = fix("/operating_point");
    op(m->operating.speed_rad_s,
       Field("speed_rpm").Si(kRadSPerRpm).Above(0).AtMost(20000).Doc("engine speed [rpm]"));
    op(m->operating.fuel_kg, Field("fuel_mg").Si(kKgPerMg).AtLeast(0).AtMost(10000).Doc(
                                 "fuel per cycle [mg] (0 = motored)"));
    auto& nm = m->numerics;
    auto n = fix("/numerics");
    // Steps below 0.01° (72 000 per cycle) buy nothing: the second-order step's error there is
    // near the round-off of a cycle's sums, and a run costs 80 times the default's or more.
    n(nm.step_rad, Field("step_deg")
                       .Si(d2r)
                       .AtLeast(0.01)
                       .AtMost(5)
                       .Doc("fixed integration step in the combustion window [°CA]"));
    n(nm.coarse_step_rad, Field("coarse_step_deg")
                              .Si(d2r)
                              .AtLeast(0.01)
                              .AtMost(5)
                              .Doc("fixed integration step outside the combustion window [°CA]"));
    n(nm.window_start_rad, Field("fine_window_start_deg")
                               .Si(d2r)
                               .AtLeast(-140)
                               .AtMost(0)
                               .Doc("start of the fine-step window, ° from firing TDC (negative = "
                                    "before)"));
    n(nm.window_end_rad, Field("fine_window_end_deg")
                             .Si(d2r)
                             .AtLeast(0)
                             .AtMost(130)
                             .Doc("end of the fine-step window, ° after firing TDC"));
    n(nm.steady_tolerance, Field("steady_tolerance")
                               .Above(0)
                               .AtMost(0.1)
                               .Doc("periodic-steady-state tolerance (relative) [-]"));
    n(nm.flow_band, Field("flow_band")
                        .AtLeast(1e-4)
                        .AtMost(0.2)
                        .Doc("low-Δp regularization band of the orifice law [-]"));
    n(nm.step_tolerance,
      Field("step_tolerance")
          .AtLeast(0)
          .AtMost(0.1)
          .Optional(0)
          .Doc("relative local-error tolerance of error-controlled steps in the steady runs of "
               "simulate, synthesize, bench and study sweeps (calibrations, the governor fit, "
               "transients and ensembles keep the fixed grid); 0: the fixed steps step_deg and "
               "coarse_step_deg [-]"));
  }
}

}  // namespace internal

/// Every scalar of the cylinder (calibratable; T&), in model-file order.
template <typename T, typename F>
void VisitCylinderFields(CylinderParams<T>& c, F&& f) {
  internal::VisitModel<true, false, T>(&c, nullptr, f);
}

/// Every scalar of the fixed configuration (double&), in model-file order.
template <typename F>
void VisitConfigFields(ModelConfig& m, F&& f) {
  internal::VisitModel<false, true, double>(nullptr, &m, f);
}

/// Every scalar of a model, cylinder and configuration interleaved in model-file order.
template <typename F>
void VisitFields(EngineModel& m, F&& f) {
  internal::VisitModel<true, true, double>(&m.cylinder, &m.config, f);
}

/// A cylinder with every law at its default alternative and defaults, an optional prechamber,
/// and every other value zero (the loader fills it in).
inline CylinderParams<double> BlankCylinder(bool prechamber) {
  CylinderParams<double> c{};
  c.main.heat_transfer = MakeLaw<HeatTransferLaw<double>>(0);
  c.main.combustion = MakeLaw<CombustionLaw<double>>(0);
  c.friction.law = MakeLaw<FrictionLaw<double>>(0);
  if (prechamber) {
    PrechamberParams<double> p{};
    p.heat_transfer = MakeLaw<HeatTransferLaw<double>>(0);
    p.combustion = MakeLaw<CombustionLaw<double>>(0);
    c.prechamber = p;
  }
  return c;
}

/// A place where a model file chooses a law: the JSON object whose "model" key names it.
struct LawSlot {
  const char* block;               ///< e.g. "/heat_transfer/main"
  const char* term;                ///< "heat-transfer", "combustion", "friction"
  bool prechamber;                 ///< exists only in a model with a prechamber
  std::vector<std::string> names;  ///< the laws it may hold, in variant order
  std::size_t (*get)(const EngineModel&);
  void (*set)(EngineModel*, std::size_t);  ///< the law with its defaults
};

namespace internal {
template <typename V>
std::vector<std::string> NameList() {
  std::vector<std::string> out;
  for (const char* n : LawNames<V>()) out.emplace_back(n);
  return out;
}
}  // namespace internal

/// Every law slot of a model, in model-file order.
inline const std::vector<LawSlot>& LawSlots() {
  using HT = HeatTransferLaw<double>;
  using CL = CombustionLaw<double>;
  using FL = FrictionLaw<double>;
  static const std::vector<LawSlot> slots = {
      {"/heat_transfer/main", "heat-transfer", false, internal::NameList<HT>(),
       [](const EngineModel& m) { return m.cylinder.main.heat_transfer.index(); },
       [](EngineModel* m, std::size_t i) { m->cylinder.main.heat_transfer = MakeLaw<HT>(i); }},
      {"/heat_transfer/prechamber", "heat-transfer", true, internal::NameList<HT>(),
       [](const EngineModel& m) { return m.cylinder.prechamber->heat_transfer.index(); },
       [](EngineModel* m, std::size_t i) {
         m->cylinder.prechamber->heat_transfer = MakeLaw<HT>(i);
       }},
      {"/combustion/main", "combustion", false, internal::NameList<CL>(),
       [](const EngineModel& m) { return m.cylinder.main.combustion.index(); },
       [](EngineModel* m, std::size_t i) { m->cylinder.main.combustion = MakeLaw<CL>(i); }},
      {"/combustion/prechamber", "combustion", true, internal::NameList<CL>(),
       [](const EngineModel& m) { return m.cylinder.prechamber->combustion.index(); },
       [](EngineModel* m, std::size_t i) { m->cylinder.prechamber->combustion = MakeLaw<CL>(i); }},
      {"/friction", "friction", false, internal::NameList<FL>(),
       [](const EngineModel& m) { return m.cylinder.friction.law.index(); },
       [](EngineModel* m, std::size_t i) { m->cylinder.friction.law = MakeLaw<FL>(i); }},
  };
  return slots;
}

/// The registry rows of a model (its laws, with or without a prechamber), by JSON pointer.
inline std::map<std::string, FieldInfo> FieldsOf(EngineModel m) {
  std::map<std::string, FieldInfo> out;
  VisitFields(m, [&](auto&, const FieldInfo& f) { out.emplace(f.Pointer(), f); });
  return out;
}

/// The rows any model may have: every law of every slot, with a prechamber. `owner` (optional)
/// receives, per pointer of a law's field, "<slot block> model \"<law>\"" (for messages).
inline const std::map<std::string, FieldInfo>& AllFields(
    const std::map<std::string, std::string>** owner = nullptr) {
  static std::map<std::string, std::string> owners;
  static const std::map<std::string, FieldInfo> all = [] {
    EngineModel base{BlankCylinder(true), {}};
    std::map<std::string, FieldInfo> out = FieldsOf(base);
    for (const LawSlot& s : LawSlots()) {
      for (std::size_t i = 0; i < s.names.size(); ++i) {
        EngineModel m = base;
        s.set(&m, i);
        for (const auto& [p, f] : FieldsOf(m)) {
          out.emplace(p, f);
          if (p.compare(0, std::string(s.block).size() + 1, std::string(s.block) + "/") == 0)
            owners[p] += std::string(owners[p].empty() ? "" : ", ") + "\"" + s.names[i] + "\"";
        }
      }
    }
    return out;
  }();
  if (owner) *owner = &owners;
  return all;
}

}  // namespace idisim::engine
