// The compression fit (thermodynamic TDC, effective compression ratio, peg) and the plausibility
// warnings of the analysis (src/analysis/compression_fit.cpp, docs/analysis.md), on traces of the
// model itself with a known TDC shift, compression ratio and peg offset.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "analysis/analysis.h"
#include "core/units.h"
#include "engine/steady.h"
#include "io/analysis_overlay.h"
#include "io/model_json.h"

namespace an = idisim::analysis;

namespace {

// The truth of a synthetic trace: the TU/e DI model at this compression ratio, read on a crank
// angle late by shift_deg (the sample at θ holds the model's pressure at θ − shift, so the
// thermodynamic TDC lies at θ = +shift), with offset_bar added (the fit's peg is −offset).
struct Case {
  double cr = 21.5, shift_deg = 0, offset_bar = 0, fuel_mg = 0, noise_bar = 0;
  double constant_gamma = 0;  ///< 0: the model's NASA-7 gas law; else model and analysis at this γ
};

struct Run {
  std::vector<double> theta_rad, p;
  an::EngineData e;  ///< the analysis's engine: the model file's geometry (CR 21.5)
  an::OperatingData op;
  an::Settings s;
};

// The model's steady trace p(φ) at any angle: cubic Hermite interpolation over the periodic
// extension of its rows, the slopes by the three-point formula. (The rows are not on one uniform
// grid: the fine window is anchored at its own start, so tests/support/synthetic_points.h, which
// assumes a grid from the first row, does not apply to this model.)
class TraceInterpolator {
 public:
  explicit TraceInterpolator(const idisim::engine::SteadyResult& res) {
    const double cycle = 4.0 * idisim::kPi;
    for (int rep = -1; rep <= 1; ++rep)
      for (const auto& row : res.trace) {
        t_.push_back(row.theta_rad + rep * cycle);
        p_.push_back(row.d.p_main);
      }
  }
  double operator()(double theta_rad) const {
    const auto it = std::upper_bound(t_.begin(), t_.end(), theta_rad);
    const std::size_t i = static_cast<std::size_t>(it - t_.begin()) - 1;
    const double h = t_[i + 1] - t_[i], u = (theta_rad - t_[i]) / h;
    const double m0 = Slope(i) * h, m1 = Slope(i + 1) * h;
    const double u2 = u * u, u3 = u2 * u;
    return (2 * u3 - 3 * u2 + 1) * p_[i] + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p_[i + 1] +
           (u3 - u2) * m1;
  }

 private:
  double Slope(std::size_t i) const {
    const double h0 = t_[i] - t_[i - 1], h1 = t_[i + 1] - t_[i];
    const double d0 = (p_[i] - p_[i - 1]) / h0, d1 = (p_[i + 1] - p_[i]) / h1;
    return (h1 * d0 + h0 * d1) / (h0 + h1);
  }
  std::vector<double> t_, p_;
};

Run Make(const Case& c) {
  auto lm = idisim::io::LoadModel(std::string(IDISIM_SOURCE_DIR) + "/models/tue-1d90/engine.json");
  auto truth = lm.model;
  truth.cylinder.geometry.compression_ratio = c.cr;
  truth.config.operating.fuel_kg = c.fuel_mg * 1e-6;
  if (c.constant_gamma > 0) {
    truth.config.gas.law = idisim::thermo::GasLaw::kConstantGamma;
    truth.config.gas.constant_gamma = c.constant_gamma;
  }
  const auto res = idisim::engine::RunSteady(truth);
  const TraceInterpolator at(res);
  Run r;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int j = 0; j < 3600; ++j) {
    const double t = idisim::units::DegToRad(-360.0 + 0.2 * j);
    r.theta_rad.push_back(t);
    r.p.push_back(at(t - idisim::units::DegToRad(c.shift_deg)) + c.offset_bar * 1e5 +
                  c.noise_bar * 1e5 * noise(rng));
  }
  r.e = idisim::io::AnalysisEngine(lm.model);
  r.e.gas = truth.config.gas;
  r.op.p_intake_pa = truth.config.boundary.p_intake_pa;
  r.op.t_intake_k = truth.config.boundary.t_intake_k;
  r.op.speed_rad_s = truth.config.operating.speed_rad_s;
  r.op.fuel_kg = truth.config.operating.fuel_kg;
  if (c.fuel_mg > 0) {
    r.op.has_injection = true;
    r.op.injection_deg = idisim::units::RadToDeg(truth.config.injection.static_timing_rad);
  }
  r.s = an::DefaultSettings(r.e, r.op);
  return r;
}

struct Result {
  an::CycleResult c;
  an::CompressionFit f;
  std::vector<an::Warning> w;
};

Result Analyse(const Run& r, const an::Settings& s) {
  Result o;
  o.c = an::AnalyseCycle(r.theta_rad, r.p, {}, r.e, r.op, s);
  o.f = an::AnalyseCompression(r.theta_rad, r.p, r.e, r.op, s, o.c);
  o.w = an::Checks(o.c, o.f, r.e, r.op, s);
  return o;
}
Result Analyse(const Run& r) { return Analyse(r, r.s); }

bool Has(const std::vector<an::Warning>& w, const std::string& check) {
  return std::any_of(w.begin(), w.end(), [&](const an::Warning& x) { return x.check == check; });
}

std::string Describe(const an::CompressionFit& f) {
  return "ok " + std::to_string(f.ok) + ", window [" + std::to_string(f.window.lo) + ", " +
         std::to_string(f.window.hi) + "], TDC " + std::to_string(f.tdc_offset_deg) + " ± " +
         std::to_string(f.tdc_offset_se_deg) + ", CR " + std::to_string(f.compression_ratio) +
         " ± " + std::to_string(f.compression_ratio_se) + ", peg " +
         std::to_string(f.peg_offset_pa / 1e5) + " bar, from peak " +
         std::to_string(f.tdc_offset_from_peak_deg) + "; free heat loss " +
         std::to_string(f.free_heat_loss_factor) + " CR " +
         std::to_string(f.free_compression_ratio) + "; polytropic CR " +
         std::to_string(f.poly_compression_ratio) + "; " + f.note;
}

// Stated tolerances of the estimates on the model's own traces (docs/analysis.md: the bias of the
// Hohenberg compression against the model's Annand wall heat and its T_IVC is +0.1°, +0.1 CR).
constexpr double kTolTdcDeg = 0.2, kTolCr = 0.25, kTolPegBar = 0.03;

}  // namespace

TEST_CASE("compression fit: the model's motored trace gives its TDC shift, CR and peg",
          "[analysis]") {
  for (const Case& c : {Case{21.5, 0.0, 0.0}, Case{20.0, 0.8, -0.3}, Case{21.5, -0.6, 0.4}}) {
    const Result o = Analyse(Make(c));
    const auto& f = o.f;
    INFO("truth CR " << c.cr << ", shift " << c.shift_deg << " deg, offset " << c.offset_bar
                     << " bar: " << Describe(f));
    REQUIRE(f.ok);
    CHECK(f.window.lo == Approx(-120.0));  // max(IVC + 15, −120) with IVC −135
    CHECK(f.window.hi == Approx(-3.0));    // motored: up to 3° before TDC
    CHECK(f.tdc_offset_deg == Approx(c.shift_deg).margin(kTolTdcDeg));
    CHECK(f.compression_ratio == Approx(c.cr).margin(kTolCr));
    CHECK(f.peg_offset_pa / 1e5 == Approx(-c.offset_bar).margin(kTolPegBar));
    CHECK(f.tdc_offset_se_deg < 0.01);  // noise-free: the s.e. is the model error's, small
    // The loss-angle estimate: the trace's compression peak plus the fit's loss angle.
    REQUIRE(std::isfinite(o.c.compression_peak_deg));
    CHECK(f.loss_angle_deg > 0.2);
    CHECK(f.loss_angle_deg < 1.0);
    CHECK(f.tdc_offset_from_peak_deg == Approx(c.shift_deg).margin(kTolTdcDeg));
    // With the heat loss free as well the motored trace still pins CR (and the factor is near
    // the published Hohenberg's against the model's Annand wall heat).
    CHECK(f.free_ok);
    CHECK(f.free_compression_ratio == Approx(c.cr).margin(kTolCr));
    CHECK(f.free_heat_loss_factor > 0.6);
    CHECK(f.free_heat_loss_factor < 1.5);
    // The polytropic variant reads the heat loss as clearance: CR about 1 too low.
    CHECK(f.poly_compression_ratio < c.cr - 0.5);
  }
}

TEST_CASE("compression fit: the fired trace's compression before injection gives them too",
          "[analysis]") {
  for (const double noise : {0.0, 0.05}) {
    const Case c{20.0, 0.8, -0.3, 14.0, noise};
    const Run r = Make(c);
    const Result o = Analyse(r);
    const auto& f = o.f;
    INFO("noise " << noise << " bar: " << Describe(f) << "; SOC " << o.c.soc_deg);
    REQUIRE(o.c.combustion);
    REQUIRE(f.ok);
    CHECK(f.window.hi == Approx(r.op.injection_deg - 1.0));  // ends before injection
    CHECK(f.tdc_offset_deg == Approx(0.8).margin(kTolTdcDeg + 3 * f.tdc_offset_se_deg));
    CHECK(f.compression_ratio == Approx(20.0).margin(kTolCr + 3 * f.compression_ratio_se));
    CHECK(f.peg_offset_pa / 1e5 == Approx(0.3).margin(kTolPegBar + 3 * f.peg_offset_se_pa / 1e5));
    CHECK(f.rms_pa / 1e5 == Approx(noise).margin(0.005));
    CHECK(std::isnan(f.tdc_offset_from_peak_deg));  // no compression peak: combustion before it
    if (noise > 0) {
      CHECK(f.tdc_offset_se_deg > 0.02);  // the noise shows in the standard errors
      CHECK(f.tdc_offset_se_deg < 0.3);
    }
  }
}

TEST_CASE("compression fit: the sensitivities are the refit's change with the assumption",
          "[analysis]") {
  const Run r = Make(Case{20.0, 0.8, -0.3});
  const Result base = Analyse(r);
  REQUIRE(base.f.ok);
  struct Change {
    const char* what;
    an::CompressionFit::Shift predicted;
    an::Settings s;
  };
  an::Settings heat = r.s, wall = r.s, tivc = r.s;
  heat.heat_loss_factor *= 1.5;
  wall.wall_temperature_k += 100;
  tivc.compression_fit_t_ivc_k += 50;
  for (const Change& ch : {Change{"heat loss +50 %", base.f.heat_loss_plus_50pct, heat},
                           Change{"wall +100 K", base.f.wall_plus_100k, wall},
                           Change{"T_IVC +50 K", base.f.t_ivc_plus_50k, tivc}}) {
    const Result o = Analyse(r, ch.s);
    REQUIRE(o.f.ok);
    const double dcr = o.f.compression_ratio - base.f.compression_ratio;
    const double dtdc = o.f.tdc_offset_deg - base.f.tdc_offset_deg;
    INFO(ch.what << ": refit dCR " << dcr << " dTDC " << dtdc << "; linearised " << ch.predicted.cr
                 << ", " << ch.predicted.tdc_deg);
    CHECK(ch.predicted.cr == Approx(dcr).epsilon(0.3).margin(0.02));
    CHECK(ch.predicted.tdc_deg == Approx(dtdc).epsilon(0.3).margin(0.02));
  }
  // More heat loss, or a hotter charge, is matched by a larger compression ratio.
  CHECK(base.f.heat_loss_plus_50pct.cr > 0.2);
  CHECK(base.f.t_ivc_plus_50k.cr > 0.2);
}

TEST_CASE("compression fit: no estimate from a short window or without the engine speed",
          "[analysis]") {
  const Run r = Make(Case{});
  an::Settings s = r.s;
  s.compression_fit = {-40, -20};
  const Result short_window = Analyse(r, s);
  CHECK_FALSE(short_window.f.ok);
  CHECK(short_window.f.note.find("at least 30 deg") != std::string::npos);
  CHECK(std::isnan(short_window.f.tdc_offset_deg));
  CHECK_FALSE(Has(short_window.w, "tdc_offset"));
  Run no_speed = r;
  no_speed.op.speed_rad_s = 0;
  const Result o = Analyse(no_speed);
  CHECK_FALSE(o.f.ok);
  CHECK(o.f.note.find("engine speed") != std::string::npos);
  // A stack's cycle started at the mean cycle's solution gives the same estimate.
  const Result mean = Analyse(r);
  REQUIRE(mean.f.ok);
  const an::CompressionFit again =
      an::AnalyseCompression(r.theta_rad, r.p, r.e, r.op, r.s, mean.c, &mean.f.parameters);
  CHECK(again.ok);
  CHECK(again.tdc_offset_deg == Approx(mean.f.tdc_offset_deg).margin(1e-3));
  CHECK(again.compression_ratio == Approx(mean.f.compression_ratio).margin(1e-3));
}

TEST_CASE("analysis warnings: each fires on its case and none on a clean trace", "[analysis]") {
  // Clean: the model at constant γ 1.35 (so that its compression exponent is a diesel's), its own
  // compression ratio, no shift or offset, fired with injection at its static timing.
  const Case clean{21.5, 0.0, 0.0, 14.0, 0.0, 1.35};
  const Run r = Make(clean);
  const Result ok = Analyse(r);
  INFO(Describe(ok.f) << "; n_c " << ok.c.n_compression << ", SOC " << ok.c.soc_deg << ", pegs "
                      << ok.c.peg_poly_offset_pa / 1e5 << " / " << ok.c.peg_intake_offset_pa / 1e5);
  for (const auto& w : ok.w) WARN("unexpected: " << w.check << ": " << w.message);
  CHECK(ok.w.empty());
  REQUIRE(ok.f.ok);

  SECTION("the two pegs disagree: a wrong intake pressure") {
    Run bad = r;
    bad.op.p_intake_pa += 0.3e5;
    const Result o = Analyse(bad);
    CHECK(Has(o.w, "peg_methods_disagree"));
    an::Settings loose = bad.s;
    loose.peg_tolerance_pa = 0.4e5;
    CHECK_FALSE(Has(Analyse(bad, loose).w, "peg_methods_disagree"));
  }
  SECTION("the compression exponent: a trace pegged 0.5 bar too low") {
    Run bad = r;
    for (double& x : bad.p) x -= 0.5e5;
    const Result o = Analyse(bad);
    CHECK(o.c.n_compression > 1.37);
    CHECK(Has(o.w, "compression_exponent"));
    an::Settings loose = bad.s;
    loose.n_compression_max = 1.6;
    CHECK_FALSE(Has(Analyse(bad, loose).w, "compression_exponent"));
  }
  SECTION("the start of combustion: before injection, long after it, outside the range") {
    Run before = r;
    before.op.injection_deg = ok.c.soc_deg + 3.0;  // SOC 3° before the stated injection
    CHECK(Has(Analyse(before).w, "start_of_combustion"));
    Run late = r;
    late.op.injection_deg = ok.c.soc_deg - 45.0;  // 45° of ignition delay
    const Result o = Analyse(late);
    CHECK(Has(o.w, "start_of_combustion"));
    an::Settings longer = late.s;
    longer.max_ignition_delay_deg = 50;
    CHECK_FALSE(Has(Analyse(late, longer).w, "start_of_combustion"));
    an::Settings narrow = r.s;
    narrow.soc_range = {ok.c.soc_deg + 1.0, 40.0};
    CHECK(Has(Analyse(r, narrow).w, "start_of_combustion"));
  }
  SECTION("the TDC offset: the trace read 0.8° late") {
    Case c = clean;
    c.shift_deg = 0.8;
    const Run shifted = Make(c);
    const Result o = Analyse(shifted);
    CHECK(Has(o.w, "tdc_offset"));
    CHECK_FALSE(Has(o.w, "compression_ratio"));
    an::Settings loose = shifted.s;
    loose.tdc_tolerance_deg = 1.0;
    CHECK_FALSE(Has(Analyse(shifted, loose).w, "tdc_offset"));
  }
  SECTION("the compression ratio: the engine at CR 20 analysed with 21.5") {
    Case c = clean;
    c.cr = 20.0;
    const Run low = Make(c);
    const Result o = Analyse(low);
    CHECK(Has(o.w, "compression_ratio"));
    CHECK_FALSE(Has(o.w, "tdc_offset"));
    an::Settings loose = low.s;
    loose.cr_tolerance = 2.0;
    CHECK_FALSE(Has(Analyse(low, loose).w, "compression_ratio"));
  }
}

TEST_CASE("analysis warnings: an estimate within its noise does not warn", "[analysis]") {
  an::CycleResult c;
  c.peg_intake_offset_pa = c.peg_poly_offset_pa = 0;
  c.n_compression = 1.34;
  c.combustion = false;
  an::CompressionFit f;
  f.ok = true;
  f.tdc_offset_deg = 0.8;
  f.tdc_offset_se_deg = 0.3;  // 0.8 > 0.5 but within 3 s.e.
  f.compression_ratio = 19.8;
  f.compression_ratio_se = 0.6;  // 1.7 off but within 3 s.e.
  an::EngineData e;
  e.geometry = {0.104, 0.085, 0.1365, 21.5, 0.0};
  const an::Settings s;
  CHECK(an::Checks(c, f, e, an::OperatingData{}, s).empty());
  f.tdc_offset_se_deg = 0.1;
  f.compression_ratio_se = 0.2;
  const auto w = an::Checks(c, f, e, an::OperatingData{}, s);
  CHECK(Has(w, "tdc_offset"));
  CHECK(Has(w, "compression_ratio"));
  f.ok = false;  // a failed fit never warns
  CHECK(an::Checks(c, f, e, an::OperatingData{}, s).empty());
}

// The figures of docs/analysis.md ("Synthetic traces"); hidden: build/tests/idisim_tests
// "[analysis-figures]".
TEST_CASE("compression fit: figures of the synthetic cases", "[.][analysis-figures]") {
  for (const Case& c :
       {Case{21.5, 0.0, 0.0}, Case{20.0, 0.8, -0.3}, Case{21.5, -0.6, 0.4}, Case{21.5, 0, 0, 14},
        Case{20.0, 0.8, -0.3, 14}, Case{20.0, 0.8, -0.3, 0, 0.05}, Case{20.0, 0.8, -0.3, 14, 0.05},
        Case{21.5, 0, 0, 14, 0, 1.35}}) {
    const Result o = Analyse(Make(c));
    const auto& f = o.f;
    WARN("CR " << c.cr << ", shift " << c.shift_deg << ", offset " << c.offset_bar << ", fuel "
               << c.fuel_mg << ", noise " << c.noise_bar << ", gamma " << c.constant_gamma
               << ": TDC " << f.tdc_offset_deg << " ± " << f.tdc_offset_se_deg << " (from peak "
               << f.tdc_offset_from_peak_deg << ", loss angle " << f.loss_angle_deg
               << ", trace peak " << o.c.compression_peak_deg << "), CR " << f.compression_ratio
               << " ± " << f.compression_ratio_se << ", peg " << f.peg_offset_pa / 1e5 << " ± "
               << f.peg_offset_se_pa / 1e5 << ", rms " << f.rms_pa / 1e5 << "; free: factor "
               << f.free_heat_loss_factor << ", CR " << f.free_compression_ratio << ", TDC "
               << f.free_tdc_offset_deg << "; poly: n " << f.poly_exponent << ", CR "
               << f.poly_compression_ratio << ", TDC " << f.poly_tdc_offset_deg << ", peg "
               << f.poly_peg_offset_pa / 1e5 << "; sens h+50% " << f.heat_loss_plus_50pct.tdc_deg
               << "/" << f.heat_loss_plus_50pct.cr << ", Tw+100 " << f.wall_plus_100k.tdc_deg << "/"
               << f.wall_plus_100k.cr << ", Tivc+50 " << f.t_ivc_plus_50k.tdc_deg << "/"
               << f.t_ivc_plus_50k.cr << "; n_c " << o.c.n_compression << ", SOC " << o.c.soc_deg
               << ", pegs poly/intake " << o.c.peg_poly_offset_pa / 1e5 << "/"
               << o.c.peg_intake_offset_pa / 1e5 << ", warnings " << o.w.size());
  }
}
