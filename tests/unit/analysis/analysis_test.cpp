// Pressure-trace analysis (src/analysis, docs/analysis.md) against analytic traces and the model.
#include "analysis/analysis.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/cycle_angle.h"
#include "core/units.h"
#include "engine/steady.h"
#include "io/analysis_overlay.h"
#include "io/model_json.h"

namespace an = idisim::analysis;
using idisim::units::DegToRad;

namespace {

// E-6 bore and stroke as a DI engine (no prechamber), constant γ.
an::EngineData Engine(double gamma) {
  an::EngineData e;
  e.geometry = {0.0762, 0.1112, 0.2405, 21.29, 0.0};
  e.gas.law = idisim::thermo::GasLaw::kConstantGamma;
  e.gas.constant_gamma = gamma;
  e.ivc_deg = -144;
  e.evo_deg = 137;
  return e;
}

std::vector<double> Grid(double step_deg) {
  std::vector<double> th;
  const int n = static_cast<int>(std::lround(720.0 / step_deg));
  for (int j = 0; j < n; ++j) th.push_back(DegToRad(-360.0 + j * step_deg));
  return th;
}

double Volume(const an::EngineData& e, double theta_rad) {
  return idisim::geometry::MainVolume(e.geometry, theta_rad) + e.geometry.prechamber_volume_m3;
}

// Wiebe burn fraction x(θ) = 1 − exp(−a ((θ − θ0)/Δθ)^(m+1)).
double Wiebe(double th_deg, double th0, double dur) {
  if (th_deg <= th0) return 0.0;
  return 1.0 - std::exp(-6.908 * std::pow((th_deg - th0) / dur, 3.0));
}

}  // namespace

TEST_CASE("analysis: an analytic polytropic trace gives its exponent exactly and no heat release",
          "[analysis]") {
  const double n = 1.33;
  const an::EngineData e = Engine(n);  // γ = n: a polytrope is adiabatic
  an::OperatingData op;
  op.p_intake_pa = 1.0e5;
  const auto th = Grid(0.2);
  const double v_ivc = Volume(e, DegToRad(e.ivc_deg));
  std::vector<double> p;
  for (double t : th) p.push_back(1.0e5 * std::pow(v_ivc / Volume(e, t), n));
  const an::Settings s = an::DefaultSettings(e, op);
  an::CycleTrace tr;
  const an::CycleResult r = an::AnalyseCycle(th, p, {}, e, op, s, &tr);
  CHECK(r.n_compression == Approx(n).epsilon(1e-9));
  CHECK(r.n_expansion == Approx(n).epsilon(1e-9));  // exact to the rounding of the logarithms
  CHECK(r.r2_compression == Approx(1.0).epsilon(1e-12));
  // The loop runs along one curve: no work, no heat.
  CHECK(std::fabs(r.imep_gross_pa) < 1e-6 * r.pmax_pa);
  CHECK(std::fabs(r.imep_net_pa) < 1e-6 * r.pmax_pa);
  CHECK_FALSE(r.combustion);
  CHECK(std::isnan(r.ca50_deg));
  double qmax = 0;
  for (std::size_t j = 0; j < th.size(); ++j)
    if (std::isfinite(tr.q_cum_j[j])) qmax = std::max(qmax, std::fabs(tr.q_cum_j[j]));
  CHECK(qmax < 1e-4 * r.compression_work_j);  // central differences only
  // The peak is at TDC, the two-window polytropic peg finds no offset.
  CHECK(std::fabs(r.compression_peak_deg) < 1e-6);
  CHECK(r.tdc_check == "motored peak");
  CHECK(std::fabs(r.peg_poly_offset_pa) < 1.0);
  CHECK(r.peg_poly_exponent == Approx(n).epsilon(1e-9));
  // An offset is found by the polytropic peg.
  std::vector<double> q = p;
  for (double& x : q) x -= 0.5e5;
  const an::CycleResult r2 = an::AnalyseCycle(th, q, {}, e, op, s);
  CHECK(r2.peg_poly_offset_pa == Approx(0.5e5).margin(1.0));
  CHECK(r2.peg_intake_offset_pa - r.peg_intake_offset_pa == Approx(0.5e5).margin(1e-6));
  CHECK(r2.n_compression > n + 0.05);  // a trace pegged too low steepens the exponent
}

TEST_CASE("analysis: the heat release of a constant-gamma Wiebe trace is recovered", "[analysis]") {
  // dp/dθ = ((γ−1) dQ/dθ − γ p dV/dθ)/V integrated by RK4 with 20 substeps per sample.
  const double gamma = 1.35, q_total = 1000.0, th0 = -10.0, dur = 50.0;
  const an::EngineData e = Engine(gamma);
  an::OperatingData op;
  const auto th = Grid(0.2);
  std::vector<double> p(th.size(), 1.0e5);
  auto rhs = [&](double t_deg, double pp) {
    const double t = DegToRad(t_deg);
    const double dv = idisim::geometry::MainVolumeRate(e.geometry, t) * DegToRad(1.0);
    const double h = 1e-4;
    const double dq = q_total * (Wiebe(t_deg + h, th0, dur) - Wiebe(t_deg - h, th0, dur)) / (2 * h);
    return ((gamma - 1.0) * dq - gamma * pp * dv) / Volume(e, t);
  };
  // From IVC (exact sample) to the end; before IVC the polytrope backwards is not needed.
  std::size_t jivc = 0;
  while (idisim::units::RadToDeg(th[jivc]) < e.ivc_deg - 1e-9) ++jivc;
  p[jivc] = 1.0e5;
  for (std::size_t j = jivc; j + 1 < th.size(); ++j) {
    double t = idisim::units::RadToDeg(th[j]), y = p[j];
    const double h = 0.2 / 20;
    for (int k = 0; k < 20; ++k) {
      const double k1 = rhs(t, y), k2 = rhs(t + h / 2, y + h / 2 * k1),
                   k3 = rhs(t + h / 2, y + h / 2 * k2), k4 = rhs(t + h, y + h * k3);
      y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      t += h;
    }
    p[j + 1] = y;
  }
  an::Settings s = an::DefaultSettings(e, op);
  const an::CycleResult r = an::AnalyseCycle(th, p, {}, e, op, s);
  REQUIRE(r.combustion);
  CHECK(r.q_cum_max_j == Approx(q_total).epsilon(2e-3));
  // Wiebe quantiles: x = 1 − exp(−6.908 u³) → u = (−ln(1 − x)/6.908)^(1/3).
  auto ca = [&](double x) { return th0 + dur * std::cbrt(-std::log(1.0 - x) / 6.908); };
  CHECK(r.ca10_deg == Approx(ca(0.1)).margin(0.1));
  CHECK(r.ca50_deg == Approx(ca(0.5)).margin(0.1));
  CHECK(r.ca90_deg == Approx(ca(0.9)).margin(0.1));
  CHECK(r.soc_deg == Approx(th0).margin(2.0));
  CHECK(r.n_compression == Approx(gamma).epsilon(1e-6));
}

TEST_CASE("analysis: cycle statistics count misfires and partial burns", "[analysis]") {
  std::vector<an::CycleResult> c(10);
  for (int i = 0; i < 10; ++i) {
    c[i].imep_net_pa = 5e5 + 1e4 * (i % 2 ? 1 : -1);
    c[i].imep_gross_pa = 5.2e5;
    c[i].q_cum_max_j = 800;
    c[i].combustion = true;
    c[i].ca50_deg = 10;
  }
  c[3].q_cum_max_j = 50;  // misfire: < 0.1 × median
  c[3].imep_net_pa = -0.5e5;
  c[3].combustion = false;
  c[7].q_cum_max_j = 400;  // partial burn: < 0.7 × median
  const an::CycleStatistics st = an::Statistics(c, an::Settings{});
  CHECK(st.cycles == 10);
  CHECK(st.fired);
  CHECK(st.misfires == 1);
  CHECK(st.partial_burns == 1);
  CHECK(st.cycle_class[3] == 2);
  CHECK(st.cycle_class[7] == 1);
  double mean = 0;
  for (const auto& x : c) mean += x.imep_net_pa / 10;
  CHECK(st.imep_net_mean_pa == Approx(mean));
  CHECK(st.imep_net_lnv == Approx(-0.5e5 / mean));
  CHECK(st.imep_net_cov > 0.1);
}

TEST_CASE("analysis: the model's own trace gives its IMEP and its net heat release", "[analysis]") {
  // The E-6 at full load and motored: the apparent (net) heat release is the model's heat release
  // less its wall heat, to within the single-zone approximations (docs/analysis.md).
  for (const double fuel_mg : {30.0, 0.0}) {
    auto lm =
        idisim::io::LoadModel(std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json");
    lm.model.config.operating.fuel_kg = fuel_mg * 1e-6;
    const auto res = idisim::engine::RunSteady(lm.model);
    const an::EngineData e = idisim::io::AnalysisEngine(lm.model);
    std::vector<double> th, pm, pp;
    double rel_evo = 0, wall_evo = 0, wall = 0, prev_t = 0, prev_q = 0;
    bool first = true;
    for (const auto& row : res.trace) {
      const double t = idisim::units::RadToDeg(row.theta_rad);
      th.push_back(row.theta_rad);
      pm.push_back(row.d.p_main);
      pp.push_back(row.d.p_pre);
      const double q = -(row.d.qw_main + row.d.qw_pre) * idisim::units::kRadPerDeg;  // J/deg out
      if (!first && t > e.ivc_deg && t <= e.evo_deg) wall += 0.5 * (q + prev_q) * (t - prev_t);
      if (t <= e.evo_deg) {
        rel_evo = row.heat_release_cum_j;
        wall_evo = wall;
      }
      first = false;
      prev_t = t;
      prev_q = q;
    }
    an::OperatingData op;
    op.p_intake_pa = lm.model.config.boundary.p_intake_pa;
    op.t_intake_k = lm.model.config.boundary.t_intake_k;
    an::Settings s = an::DefaultSettings(e, op);
    s.t_ivc_k = res.ivc_state[idisim::engine::kMain + idisim::engine::kTemp];
    const an::CycleResult two = an::AnalyseCycle(th, pm, pp, e, op, s);
    s.use_prechamber = false;
    const an::CycleResult one = an::AnalyseCycle(th, pm, pp, e, op, s);
    const auto& sum = res.summary;
    INFO("fuel " << fuel_mg << " mg");
    // The trapezoid of p dV on the model's grid against the work integrated in its ODE.
    CHECK(two.imep_net_pa == Approx(sum.imep_net_pa).epsilon(5e-3).margin(2e3));
    CHECK(two.imep_gross_pa == Approx(sum.imep_gross_pa).epsilon(5e-3).margin(2e3));
    CHECK(two.pmax_pa == Approx(sum.pmax_main_pa).epsilon(1e-9));
    const double net_model = rel_evo - wall_evo;
    WARN("fuel " << fuel_mg << " mg: model release " << rel_evo << " J, wall " << wall_evo
                 << " J, net " << net_model << " J; apparent two-chamber " << two.q_cum_end_j
                 << " J, main only " << one.q_cum_end_j << " J; CA50 model "
                 << idisim::units::RadToDeg(sum.ca50_rad) << ", apparent " << two.ca50_deg);
    if (fuel_mg == 0) {
      // Motored: only the wall heat (and the mass estimate) remain.
      CHECK_FALSE(two.combustion);
      CHECK(two.q_cum_end_j == Approx(net_model).epsilon(0.05));
    } else {
      // Fired: the composition term m du/dY dY and the burned fuel's mass, which the single zone
      // leaves out, take 5-10 % (docs/analysis.md); the wall heat is the bulk of the difference.
      CHECK(two.q_cum_end_j < net_model);
      CHECK(two.q_cum_end_j > 0.88 * net_model);
      CHECK(rel_evo - two.q_cum_end_j > 0.8 * wall_evo);
      CHECK(std::fabs(two.ca50_deg - idisim::units::RadToDeg(sum.ca50_rad)) < 4.0);
    }
  }
}

TEST_CASE("analysis: combustion efficiency from an exhaust analysis by the carbon balance",
          "[analysis]") {
  using idisim::analysis::ExhaustCombustionEfficiency;
  // CO 1 %, CO2 10 %, no HC, diesel CH1.8 at 43 MJ/kg (594.5 kJ per mole of carbon): 1/11 of the
  // carbon is CO, which keeps 283/594.5 of its fuel's heating value.
  const double per_c = 43e6 * (12.011e-3 + 1.008e-3 * 1.8);
  CHECK(ExhaustCombustionEfficiency(0.01, 0.10, 0.0, 6, 43e6, 1.8) ==
        Approx(1.0 - (0.01 / 0.11) * 283.0e3 / per_c).epsilon(1e-12));
  // HC 100 ppm as n-hexane with CO2 5 %: 600 ppm of the carbon unburned, its whole heating value.
  CHECK(ExhaustCombustionEfficiency(0.0, 0.05, 100e-6, 6, 43e6, 1.8) ==
        Approx(1.0 - 600e-6 / (0.05 + 600e-6)).epsilon(1e-12));
  // Complete combustion: 1; no carbon in the exhaust: undefined.
  CHECK(ExhaustCombustionEfficiency(0.0, 0.05, 0.0, 6, 43e6, 1.8) == 1.0);
  CHECK(std::isnan(ExhaustCombustionEfficiency(0.0, 0.0, 0.0, 6, 43e6, 1.8)));
}

TEST_CASE("gross heat release: the Woschni and Hohenberg coefficients by hand", "[analysis]") {
  // Woschni (1967), B 0.1 m, 50 bar, 1500 K, w 10 m/s: 3.26 · 0.1^−0.2 · 5000^0.8 · 1500^−0.55 ·
  // 10^0.8 = 531.55 W/(m² K); Hohenberg (1979), V 0.5 l, same p and T, c_m 8 m/s: 130 ·
  // (5e-4)^−0.06 · 50^0.8 · 1500^−0.4 · 9.4^0.8 = 1510.94 W/(m² K).
  CHECK(an::WoschniCoefficient(0.1, 50e5, 1500, 10) == Approx(531.549).epsilon(1e-5));
  CHECK(an::HohenbergCoefficient(5e-4, 50e5, 1500, 8) == Approx(1510.94).epsilon(1e-5));
}

TEST_CASE("gross heat release: net plus the wall heat, and the model's own burn recovered",
          "[analysis]") {
  // The DI engine of the TU/e template at its point: its trace analysed with each correlation.
  auto lm = idisim::io::LoadModel(std::string(IDISIM_SOURCE_DIR) + "/models/tue-1d90/engine.json");
  const auto res = idisim::engine::RunSteady(lm.model);
  const an::EngineData e = idisim::io::AnalysisEngine(lm.model);
  std::vector<double> th, pm, pp;
  double rel_evo = 0;
  for (const auto& row : res.trace) {
    th.push_back(row.theta_rad);
    pm.push_back(row.d.p_main);
    if (idisim::units::RadToDeg(row.theta_rad) <= e.evo_deg) rel_evo = row.heat_release_cum_j;
  }
  an::OperatingData op;
  op.p_intake_pa = lm.model.config.boundary.p_intake_pa;
  op.t_intake_k = lm.model.config.boundary.t_intake_k;
  op.fuel_kg = lm.model.config.operating.fuel_kg;
  op.speed_rad_s = lm.model.config.operating.speed_rad_s;
  an::Settings s = an::DefaultSettings(e, op);
  s.t_ivc_k = res.ivc_state[idisim::engine::kMain + idisim::engine::kTemp];
  s.wall_heat = an::WallHeat::kNone;
  an::CycleTrace none_trace;
  const an::CycleResult none = an::AnalyseCycle(th, pm, {}, e, op, s, &none_trace);
  REQUIRE(none.combustion);
  CHECK(none.q_gross_max_j == none.q_cum_max_j);  // no wall heat: gross is net, exactly
  CHECK(std::isnan(none.gross_release_fraction));
  for (const an::WallHeat wh : {an::WallHeat::kWoschni, an::WallHeat::kHohenberg}) {
    s.wall_heat = wh;
    an::CycleTrace t;
    const an::CycleResult g = an::AnalyseCycle(th, pm, {}, e, op, s, &t);
    INFO((wh == an::WallHeat::kWoschni ? "Woschni" : "Hohenberg")
         << ": net " << g.q_cum_max_j << " J, gross " << g.q_gross_max_j << " J, wall "
         << g.q_wall_j << " J, model release by EVO " << rel_evo << " J, fuel "
         << op.fuel_kg * e.lhv_j_kg << " J");
    // Per sample: gross rate = net rate + wall heat, the wall heat > 0 where the gas is hotter.
    for (std::size_t j = 0; j < t.theta_deg.size(); ++j) {
      if (std::isnan(t.hrr_j_deg[j])) continue;
      CHECK(t.hrr_gross_j_deg[j] == Approx(t.hrr_j_deg[j] + t.wall_heat_j_deg[j]).margin(1e-9));
      if (t.temperature_k[j] > s.wall_temperature_k + 1) CHECK(t.wall_heat_j_deg[j] > 0);
    }
    CHECK(g.q_wall_j > 0);
    CHECK(g.q_gross_max_j > g.q_cum_max_j);
    // The model burns rel_evo with Annand's wall heat; the analysis with another correlation and
    // a single zone gets the same heat back to within 15 %.
    CHECK(g.q_gross_max_j == Approx(rel_evo).epsilon(0.15));
    CHECK(g.gross_release_fraction == Approx(g.q_gross_max_j / (op.fuel_kg * e.lhv_j_kg)));
  }
}

namespace {

// The analytic polytrope of the first test (γ = n = 1.33, 0.2° samples) with white noise σ.
std::vector<double> NoisyPolytrope(const an::EngineData& e, const std::vector<double>& th,
                                   double sigma_pa, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> z(0.0, 1.0);
  const double v_ivc = Volume(e, DegToRad(e.ivc_deg));
  std::vector<double> p;
  for (double t : th) p.push_back(1.0e5 * std::pow(v_ivc / Volume(e, t), 1.33) + sigma_pa * z(rng));
  return p;
}

}  // namespace

TEST_CASE("signal quality: the noise estimate recovers white noise and ignores the signal",
          "[analysis]") {
  const an::EngineData e = Engine(1.33);
  const auto th = Grid(0.2);
  const std::vector<double> clean = NoisyPolytrope(e, th, 0.0, 1);
  const double pmax = *std::max_element(clean.begin(), clean.end());
  CHECK(an::NoiseEstimate(clean) < 1e-5 * pmax);  // the polytrope's own bends are ignored
  for (double sigma : {0.01e5, 0.05e5, 0.5e5}) {
    INFO("sigma " << sigma << " Pa");
    CHECK(an::NoiseEstimate(NoisyPolytrope(e, th, sigma, 7)) == Approx(sigma).epsilon(0.05));
  }
  CHECK(an::NoiseEstimate({1, 2, 3}) == 0.0);
}

TEST_CASE("signal quality: heat release noise as propagated, and no combustion found in noise",
          "[analysis]") {
  const an::EngineData e = Engine(1.33);
  an::OperatingData op;
  op.p_intake_pa = 1.0e5;
  const auto th = Grid(0.2);
  const an::Settings s = an::DefaultSettings(e, op);
  // The spread over seeds of Q(+60°) − Q(−30°) is the propagated σ: (3/8) k² V² σ² at each end.
  const double sigma = 0.1e5;
  std::size_t ja = 0, jb = 0;
  for (std::size_t j = 0; j < th.size(); ++j) {
    if (std::fabs(idisim::units::RadToDeg(th[j]) + 30.0) < 1e-6) ja = j;
    if (std::fabs(idisim::units::RadToDeg(th[j]) - 60.0) < 1e-6) jb = j;
  }
  REQUIRE(ja > 0);
  REQUIRE(jb > ja);
  double sum = 0, sum2 = 0, q_noise = 0;
  const int seeds = 400;
  for (int k = 0; k < seeds; ++k) {
    an::CycleTrace tr;
    const an::CycleResult r =
        an::AnalyseCycle(th, NoisyPolytrope(e, th, sigma, 100 + k), {}, e, op, s, &tr);
    const double dq = tr.q_cum_j[jb] - tr.q_cum_j[ja];
    sum += dq;
    sum2 += dq * dq;
    const double kk = 1.0 / (1.33 - 1.0);
    q_noise = kk * r.noise_pa *
              std::sqrt(0.375 * (tr.volume_m3[ja] * tr.volume_m3[ja] +
                                 tr.volume_m3[jb] * tr.volume_m3[jb]));
    // Pure noise is never combustion, whatever its level.
    CHECK_FALSE(r.combustion);
  }
  const double sd = std::sqrt(sum2 / seeds - (sum / seeds) * (sum / seeds));
  CHECK(sd == Approx(q_noise).epsilon(0.08));
  // A larger noise and a larger amplitude: still no combustion, and q_noise_j scales with σ.
  for (double sig : {0.02e5, 0.3e5, 1.0e5}) {
    for (unsigned seed = 1; seed <= 20; ++seed) {
      const an::CycleResult r =
          an::AnalyseCycle(th, NoisyPolytrope(e, th, sig, seed), {}, e, op, s);
      INFO("sigma " << sig << " Pa, seed " << seed << ": dQ " << r.q_cum_max_j << " J, noise "
                    << r.q_noise_j << " J");
      CHECK_FALSE(r.combustion);
      CHECK(std::isnan(r.ca50_deg));
    }
  }
}

TEST_CASE("signal quality: a smoothed noisy trace shows no combustion with the noise from before",
          "[analysis]") {
  // A 21-sample moving average of 0.3 bar noise on the polytrope: the second differences see
  // little of it, so without the noise known from before the smoothing noise reads as a burn.
  const an::EngineData e = Engine(1.33);
  an::OperatingData op;
  op.p_intake_pa = 1.0e5;
  const auto th = Grid(0.2);
  const an::Settings s = an::DefaultSettings(e, op);
  int burns_without_floor = 0;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    const std::vector<double> raw = NoisyPolytrope(e, th, 0.3e5, seed);
    std::vector<double> smooth(raw.size());
    const int n = static_cast<int>(raw.size()), w = 10;
    for (int j = 0; j < n; ++j) {
      double sum = 0;
      for (int k = -w; k <= w; ++k) sum += raw[static_cast<std::size_t>((j + k + n) % n)];
      smooth[static_cast<std::size_t>(j)] = sum / (2 * w + 1);
    }
    burns_without_floor += an::AnalyseCycle(th, smooth, {}, e, op, s).combustion ? 1 : 0;
    an::OperatingData known = op;
    known.noise_floor_pa = an::NoiseEstimate(raw);
    const an::CycleResult r = an::AnalyseCycle(th, smooth, {}, e, known, s);
    INFO("seed " << seed << ": dQ " << r.q_cum_max_j << " J, noise " << r.q_noise_j << " J");
    CHECK_FALSE(r.combustion);
    CHECK(r.noise_pa == Approx(0.3e5).epsilon(0.05));
  }
  CHECK(burns_without_floor > 0);  // the case this guards against
}

TEST_CASE("signal quality: a 1 kJ burn under 0.1 bar of noise is still found", "[analysis]") {
  // The first burn test's trace, rebuilt here by the polytrope plus the constant-γ burn's rise.
  const double gamma = 1.35;
  const an::EngineData e = Engine(gamma);
  an::OperatingData op;
  const auto th = Grid(0.2);
  std::vector<double> p(th.size(), 1.0e5);
  std::size_t jivc = 0;
  while (idisim::units::RadToDeg(th[jivc]) < e.ivc_deg - 1e-9) ++jivc;
  for (std::size_t j = jivc; j + 1 < th.size(); ++j) {  // explicit Euler on 100 substeps
    double t = idisim::units::RadToDeg(th[j]), y = p[j];
    for (int k = 0; k < 100; ++k, t += 0.002) {
      const double dv = idisim::geometry::MainVolumeRate(e.geometry, DegToRad(t)) * DegToRad(1.0);
      const double dq = 1000.0 * (Wiebe(t + 1e-4, -10, 50) - Wiebe(t - 1e-4, -10, 50)) / 2e-4;
      y += 0.002 * ((gamma - 1.0) * dq - gamma * y * dv) / Volume(e, DegToRad(t));
    }
    p[j + 1] = y;
  }
  std::mt19937_64 rng(5);
  std::normal_distribution<double> z(0.0, 0.1e5);
  for (double& x : p) x += z(rng);
  const an::CycleResult r = an::AnalyseCycle(th, p, {}, e, op, an::DefaultSettings(e, op));
  INFO("dQ " << r.q_cum_max_j << " J, noise " << r.q_noise_j << " J");
  CHECK(r.combustion);
  CHECK(r.q_noise_j > 0);
  CHECK(r.q_cum_max_j > 10 * r.q_noise_j);
  CHECK(r.ca50_deg == Approx(-10 + 50 * std::cbrt(std::log(2.0) / 6.908)).margin(1.0));
}

TEST_CASE("signal quality: the verdict grades noise and a clipped peak", "[analysis]") {
  const an::EngineData e = Engine(1.33);
  const auto th = Grid(0.2);
  const an::Settings s;
  const std::vector<double> clean = NoisyPolytrope(e, th, 0.0, 1);
  const double pmax = *std::max_element(clean.begin(), clean.end());
  auto verdict = [&](double frac, unsigned seed = 3) {
    std::vector<std::vector<double>> cycles;
    for (unsigned k = 0; k < 5; ++k) cycles.push_back(NoisyPolytrope(e, th, frac * pmax, seed + k));
    return an::AssessSignal(cycles, clean, s, 0.2);
  };
  const an::SignalQuality good = verdict(0.001);
  CHECK(good.verdict == "good");
  CHECK(good.reasons.empty());
  CHECK(good.noise_fraction == Approx(0.001).epsilon(0.1));
  CHECK(verdict(0.01).verdict == "marginal");
  const an::SignalQuality bad = verdict(0.05);
  CHECK(bad.verdict == "unusable");
  REQUIRE(bad.reasons.size() == 1);
  CHECK(bad.reasons[0].find("of the peak pressure") != std::string::npos);
  // A sensor clipped at 90 % of the peak: a run of equal samples at the maximum.
  std::vector<double> clipped = clean;
  for (double& x : clipped) x = std::min(x, 0.9 * pmax);
  const an::SignalQuality c = an::AssessSignal({clipped}, clipped, s, 0.2);
  CHECK(c.verdict == "marginal");
  CHECK(c.clipped_run >= s.clipped_run_samples);
  CHECK(c.clipped_run_deg >= s.clipped_run_deg);
  CHECK(an::AssessSignal({clean}, clean, s, 0.2).clipped_run < s.clipped_run_samples);
  // A file rounded to 0.1 bar repeats its maximum over a few samples: quantisation, not a clip.
  std::vector<double> rounded = clean;
  for (double& x : rounded) x = std::round(x / 1e4) * 1e4;
  const an::SignalQuality qz = an::AssessSignal({rounded}, rounded, s, 0.2);
  INFO("run " << qz.clipped_run << " samples, " << qz.clipped_run_deg << " deg");
  CHECK(qz.clipped_run >= 2);
  CHECK(qz.verdict == "good");
  // A smoothed cycle hides its noise; the noise known from before the smoothing is graded.
  CHECK(an::AssessSignal({clean}, clean, s, 0.2, 0.05 * pmax).verdict == "unusable");
}

TEST_CASE("analysis warnings: combustion at a point given 0 mg of fuel, and none at a fired one",
          "[analysis]") {
  an::CycleResult r;
  r.combustion = true;
  r.q_cum_max_j = 300;
  r.q_noise_j = 3;
  an::OperatingData op;
  const an::EngineData e = Engine(1.35);
  const an::Settings s = an::DefaultSettings(e, op);
  an::CompressionFit f;
  // Whether the checks raise the warning `check`.
  auto raised = [](const std::vector<an::Warning>& w, const std::string& check) {
    for (const auto& x : w)
      if (x.check == check) return true;
    return false;
  };
  auto has = [&](const std::vector<an::Warning>& w) { return raised(w, "motored_combustion"); };
  CHECK(has(an::Checks(r, f, e, op, s)));
  op.fuel_kg = 10e-6;
  CHECK_FALSE(has(an::Checks(r, f, e, op, s)));
  op.fuel_kg = 0;
  r.combustion = false;
  CHECK_FALSE(has(an::Checks(r, f, e, op, s)));
  // The other way round: fuel given and no combustion found.
  auto has_none = [&](const std::vector<an::Warning>& w) { return raised(w, "no_combustion"); };
  CHECK_FALSE(has_none(an::Checks(r, f, e, op, s)));
  op.fuel_kg = 10e-6;
  CHECK(has_none(an::Checks(r, f, e, op, s)));
  r.combustion = true;
  CHECK_FALSE(has_none(an::Checks(r, f, e, op, s)));
}
