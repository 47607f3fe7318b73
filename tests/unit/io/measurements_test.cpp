// Measurement sets: reading, pre-processing, shipped data, synthesize round trip, bad input.
#include "io/measurements.h"

#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/units.h"
#include "engine/steady.h"
#include "io/files.h"
#include "io/model_json.h"
#include "support/temp_dir.h"

namespace fs = std::filesystem;
using idisim::ConfigError;
using idisim::DataError;
using idisim::io::Json;
using idisim::io::LoadMeasurementSet;

namespace {

constexpr double kPi = 3.14159265358979323846;

using idisim::test::TempDir;

void WriteText(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

std::string Fmt(const char* fmt, double a, double b) {
  char buf[128];
  std::snprintf(buf, sizeof buf, fmt, a, b);
  return buf;
}

/// A smooth test pressure [bar] over θ [deg], 0 = firing TDC: 1 bar + a compression-like bump.
double TestPressureBar(double theta_deg) {
  return 1.0 + 60.0 * std::exp(-std::pow(theta_deg / 35.0, 2));
}

/// Rows "angle,p" for one cycle on −360…360−step; `angle_of` maps θ to the file angle.
std::string OneCycle(double step, const std::function<double(double)>& angle_of = nullptr,
                     double p_offset_bar = 0, double scale = 1.0) {
  std::string s;
  const int n = static_cast<int>(std::lround(720.0 / step));
  for (int j = 0; j < n; ++j) {
    const double th = -360.0 + j * step;
    s += Fmt("%.6f,%.8f\n", angle_of ? angle_of(th) : th,
             (TestPressureBar(th) - 1.0) * scale + 1.0 + p_offset_bar);
  }
  return s;
}

/// A minimal valid set for one averaged, absolute, comma-separated bar trace "trace.csv".
Json BaseSet() {
  return Json::parse(R"({
    "name": "fixture",
    "points": [{
      "name": "p1",
      "file": "trace.csv",
      "format": {
        "delimiter": ",",
        "columns": {"crank_angle": 1, "p_main": 2},
        "pressure_unit": "bar",
        "pressure_reference": "absolute",
        "crank_angle": {"convention": "tdc0_pm360"},
        "cycle_layout": {"type": "averaged"}
      },
      "operating": {"speed_rpm": 1500, "fuel_mg": 10, "p_intake_bar": 1.0, "T_intake_K": 300}
    }]
  })");
}

/// Writes `set` to dir/set.json and `trace` to dir/trace.csv, then loads it.
idisim::engine::MeasurementSet LoadFixture(const fs::path& dir, const Json& set,
                                           const std::string& trace) {
  WriteText(dir / "trace.csv", trace);
  WriteText(dir / "set.json", set.dump(2));
  return LoadMeasurementSet((dir / "set.json").string());
}

double RmsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(s / static_cast<double>(a.size()));
}

double MaxAbsDiff(const std::vector<double>& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

/// Runs the CLI; returns its exit status, stderr into *err.
int RunCli(const std::string& args, std::string* err) {
  static int calls = 0;
  const fs::path log =
      fs::temp_directory_path() /
      ("idisim_meas_stderr_" + std::to_string(::getpid()) + "_" + std::to_string(++calls) + ".txt");
  const std::string cmd =
      std::string(IDISIM_BINARY) + " " + args + " 2> " + log.string() + " > /dev/null";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(log);
  err->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  in.close();
  std::error_code ec;
  fs::remove(log, ec);
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string E6Model() { return std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json"; }
std::string E6Dir() { return std::string(IDISIM_SOURCE_DIR) + "/measurements/ricardo-e6"; }

/// Periodic linear interpolation of a model trace column at θ [rad].
double InterpTrace(const idisim::engine::SteadyResult& r, bool pre, double theta) {
  const auto& t = r.trace;
  const double period = 4 * kPi;
  theta -= period * std::floor((theta - t.front().theta_rad) / period);
  std::size_t i = 0;
  while (i + 1 < t.size() && t[i + 1].theta_rad <= theta) ++i;
  const double t0 = t[i].theta_rad;
  const double t1 = i + 1 < t.size() ? t[i + 1].theta_rad : t[0].theta_rad + period;
  const double p0 = pre ? t[i].d.p_pre : t[i].d.p_main;
  const double p1 = i + 1 < t.size() ? (pre ? t[i + 1].d.p_pre : t[i + 1].d.p_main)
                                     : (pre ? t[0].d.p_pre : t[0].d.p_main);
  return p0 + (theta - t0) / (t1 - t0) * (p1 - p0);
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Savitzky–Golay.

TEST_CASE("Savitzky-Golay weights match the classic table and reproduce polynomials", "[io]") {
  const auto c = idisim::io::SavitzkyGolayWeights(5, 2, 2);
  const double expect[] = {-3, 12, 17, 12, -3};
  for (int i = 0; i < 5; ++i) CHECK(c[i] == Approx(expect[i] / 35.0).margin(1e-14));
  const auto c7 = idisim::io::SavitzkyGolayWeights(7, 3, 3);  // cubic = quadratic at the centre
  const double e7[] = {-2, 3, 6, 7, 6, 3, -2};
  for (int i = 0; i < 7; ++i) CHECK(c7[i] == Approx(e7[i] / 21.0).margin(1e-14));
  // A quadratic is reproduced exactly, including the ends (non-periodic).
  std::vector<double> y;
  for (int i = 0; i < 50; ++i) y.push_back(0.3 * i * i - 2.0 * i + 5.0);
  const auto s = idisim::io::SmoothSavitzkyGolay(y, 9, 2, false);
  CHECK(MaxAbsDiff(s, y) < 1e-9);
  // Periodic: a constant stays constant, and the result has zero phase (symmetric weights):
  // smoothing a symmetric pulse keeps its peak where it was.
  std::vector<double> pulse(200);
  for (int i = 0; i < 200; ++i) pulse[i] = std::exp(-std::pow((i - 77) / 6.0, 2));
  const auto sp = idisim::io::SmoothSavitzkyGolay(pulse, 15, 2, true);
  CHECK(std::max_element(sp.begin(), sp.end()) - sp.begin() == 77);
  CHECK(sp[70] == Approx(sp[84]).margin(1e-12));
}

// ------------------------------------------------------------------------------------------------
// Reading and pre-processing.

TEST_CASE("an averaged absolute trace is read into SI with the sigma floor", "[io]") {
  const TempDir tmp("basic");
  const fs::path& d = tmp.path();
  const auto set = LoadFixture(d, BaseSet(), OneCycle(0.5));
  REQUIRE(set.points.size() == 1);
  const auto& p = set.points[0];
  CHECK(set.name == "fixture");
  CHECK(p.name == "p1");
  REQUIRE(p.theta_rad.size() == 1440);
  CHECK(p.theta_rad.front() == Approx(-2 * kPi));
  CHECK(p.theta_rad.back() < 2 * kPi);
  for (std::size_t i = 1; i < p.theta_rad.size(); ++i) REQUIRE(p.theta_rad[i] > p.theta_rad[i - 1]);
  CHECK(p.p_main_pa[720] == Approx(61.0e5));  // θ = 0
  CHECK(p.sigma_pa.size() == 1440);
  CHECK(p.sigma_pa[0] == Approx(0.05e5));  // default floor 0.05 bar
  CHECK(p.p_pre_pa.empty());
  CHECK(p.sigma_pre_pa.empty());
  CHECK(p.cycles_averaged == 1);
  CHECK(p.speed_rad_s == Approx(1500 * 2 * kPi / 60));
  CHECK(p.fuel_kg == Approx(10e-6));
  CHECK(p.p_intake_pa == Approx(1.0e5));
  CHECK(p.t_intake_k == 300);
  CHECK_FALSE(p.has_injection_timing);
  REQUIRE(p.source_files.size() == 1);
  CHECK(fs::equivalent(p.source_files[0], d / "trace.csv"));
  std::vector<std::string> names;
  for (const auto& s : p.processing) names.push_back(s.name);
  CHECK(names == std::vector<std::string>{"read", "tdc_shift", "average"});
}

TEST_CASE("units, gauge reference, zero_to_720 and whitespace/semicolon/tab files agree", "[io]") {
  const TempDir tmp("variants");
  const fs::path& d = tmp.path();
  const auto ref = LoadFixture(d, BaseSet(), OneCycle(0.5)).points[0];

  SECTION("kPa, Pa, MPa, psi") {
    for (const auto& [unit, factor] : std::vector<std::pair<std::string, double>>{
             {"kPa", 100.0}, {"Pa", 1e5}, {"MPa", 0.1}, {"psi", 1e5 / 6894.757293168}}) {
      std::string t;
      for (int j = 0; j < 1440; ++j) {
        const double th = -360 + 0.5 * j;
        t += Fmt("%.3f,%.12g\n", th, TestPressureBar(th) * factor);
      }
      Json s = BaseSet();
      s["points"][0]["format"]["pressure_unit"] = unit;
      const auto p = LoadFixture(d, s, t).points[0];
      INFO(unit);
      CHECK(MaxAbsDiff(p.p_main_pa, ref.p_main_pa) < 1e-3);
    }
  }
  SECTION("gauge + ambient") {
    Json s = BaseSet();
    s["points"][0]["format"]["pressure_reference"] = "gauge";
    s["points"][0]["format"]["ambient_bar"] = 0.98;
    const auto p = LoadFixture(d, s, OneCycle(0.5, nullptr, -0.98)).points[0];
    CHECK(MaxAbsDiff(p.p_main_pa, ref.p_main_pa) < 1e-2);
  }
  SECTION("zero_to_720 with firing TDC at 360 and at 180") {
    for (double tdc : {360.0, 180.0}) {
      Json s = BaseSet();
      s["points"][0]["format"]["crank_angle"] = {{"convention", "zero_to_720"},
                                                 {"firing_tdc_deg", tdc}};
      // File angle a ∈ [0, 720): θ = a − tdc; write the rows in increasing a.
      std::string t;
      for (int j = 0; j < 1440; ++j) {
        const double a = 0.5 * j;
        double th = a - tdc;
        if (th >= 360) th -= 720;
        t += Fmt("%.3f,%.10f\n", a, TestPressureBar(th));
      }
      const auto p = LoadFixture(d, s, t).points[0];
      INFO(tdc);
      CHECK(p.theta_rad.front() == Approx(-2 * kPi));
      CHECK(MaxAbsDiff(p.theta_rad, ref.theta_rad) < 1e-9);
      CHECK(MaxAbsDiff(p.p_main_pa, ref.p_main_pa) < 1e-3);
    }
  }
  SECTION("whitespace with CRLF and a header, semicolon, tab") {
    struct V {
      std::string delim, sep, head, eol;
    };
    for (const V& v : {V{"whitespace", "   ", "CA p\r\nunit: deg bar\r\n", "\r\n"},
                       V{";", " ; ", "", "\n"}, V{"\t", "\t", "# x\n", "\n"}}) {
      std::string t = v.head;
      for (int j = 0; j < 1440; ++j) {
        const double th = -360 + 0.5 * j;
        t += Fmt("%.1f", th, 0) + v.sep + Fmt("%.10f", TestPressureBar(th), 0) + v.eol;
      }
      t += "\n\n";  // trailing blank lines are fine
      Json s = BaseSet();
      s["points"][0]["format"]["delimiter"] = v.delim;
      s["points"][0]["format"]["header_lines"] = std::count(v.head.begin(), v.head.end(), '\n');
      const auto p = LoadFixture(d, s, t).points[0];
      INFO(v.delim);
      CHECK(MaxAbsDiff(p.p_main_pa, ref.p_main_pa) < 1e-3);
    }
  }
}

TEST_CASE("stacked cycles: repeated and continuous angles average alike, sigma is the spread",
          "[io]") {
  const TempDir tmp("stacked");
  const fs::path& d = tmp.path();
  const double scales[] = {0.98, 1.0, 1.02, 1.01, 0.99};
  std::string rep, cont;
  for (int k = 0; k < 5; ++k) {
    rep += OneCycle(1.0, nullptr, 0, scales[k]);
    cont += OneCycle(
        1.0, [k](double th) { return th + 720.0 * k; }, 0, scales[k]);
  }
  Json s = BaseSet();
  s["points"][0]["format"]["cycle_layout"] = {{"type", "stacked"}, {"cycles", 5}};
  s["points"][0]["format"]["samples_per_cycle"] = 720;
  s["sigma_floor_bar"] = 0.001;
  const auto a = LoadFixture(d, s, rep).points[0];
  const auto b = LoadFixture(d, s, cont).points[0];
  CHECK(a.cycles_averaged == 5);
  CHECK(b.cycles_averaged == 5);
  CHECK(MaxAbsDiff(a.theta_rad, b.theta_rad) < 1e-12);
  CHECK(MaxAbsDiff(a.p_main_pa, b.p_main_pa) < 1e-6);
  // At TDC: mean 61 bar, std of 60·scale = 60 · std(scales) = 60 · 0.0158 bar.
  const double sd = 60.0 * std::sqrt((0.0004 + 0 + 0.0004 + 0.0001 + 0.0001) / 4.0);
  CHECK(a.p_main_pa[360] == Approx(61e5).epsilon(1e-9));
  CHECK(a.sigma_pa[360] == Approx(sd * 1e5).epsilon(1e-6));
  CHECK(a.sigma_pa[0] == Approx(0.001e5));  // no spread at −360°: the floor
}

TEST_CASE("TDC offset, pegging methods, smoothing, fuel conversions", "[io]") {
  const TempDir tmp("steps");
  const fs::path& d = tmp.path();
  const auto ref = LoadFixture(d, BaseSet(), OneCycle(0.5)).points[0];

  SECTION("tdc_offset_deg undoes a late encoder") {
    // The file's TDC is late by 1.5°: the pressure at file angle a is p(a − 1.5).
    std::string t;
    for (int j = 0; j < 1440; ++j) {
      const double a = -360 + 0.5 * j;
      t += Fmt("%.3f,%.10f\n", a, TestPressureBar(a - 1.5));
    }
    Json s = BaseSet();
    s["points"][0]["processing"] = {{"tdc_offset_deg", 1.5}};
    const auto p = LoadFixture(d, s, t).points[0];
    CHECK(p.theta_rad.front() >= -2 * kPi);
    CHECK(p.theta_rad.back() < 2 * kPi);
    for (std::size_t i = 1; i < p.theta_rad.size(); ++i)
      REQUIRE(p.theta_rad[i] > p.theta_rad[i - 1]);
    // θ = a − 1.5 on the grid −360…: the sample at θ = 0 exists and holds the peak.
    const auto it = std::max_element(p.p_main_pa.begin(), p.p_main_pa.end());
    CHECK(p.theta_rad[it - p.p_main_pa.begin()] == Approx(0.0).margin(1e-9));
    CHECK(*it == Approx(61e5));
    CHECK(p.processing[1].name == "tdc_shift");
    CHECK_THAT(p.processing[1].detail, Catch::Contains("1.5"));
  }
  SECTION("intake_pressure and offset_bar pegging") {
    Json s = BaseSet();
    s["points"][0]["format"]["pressure_reference"] = "unpegged";
    s["points"][0]["operating"]["p_intake_bar"] = 1.0;
    s["points"][0]["processing"] = {
        {"pegging", {{"method", "intake_pressure"}, {"window_deg", {-190, -170}}}}};
    const auto p = LoadFixture(d, s, OneCycle(0.5, nullptr, -0.37)).points[0];
    // The test pressure is 1 bar (+ 60 exp(−(180/35)²) ≈ 0) in the window: the offset is 0.37.
    CHECK(MaxAbsDiff(p.p_main_pa, ref.p_main_pa) < 1.0);
    CHECK(p.processing[2].name == "peg");
    CHECK_THAT(p.processing[2].detail, Catch::Contains("+0.3700 bar"));
    s["points"][0]["processing"] = {{"pegging", {{"method", "offset_bar"}, {"value", 0.37}}}};
    const auto q = LoadFixture(d, s, OneCycle(0.5, nullptr, -0.37)).points[0];
    CHECK(MaxAbsDiff(q.p_main_pa, ref.p_main_pa) < 1e-2);
  }
  SECTION("polytropic pegging recovers the offset of a polytropic compression") {
    // p = C V^−1.35 over the whole compression, shifted by −0.6 bar.
    const double cr = 18, stroke = 0.1, rod = 0.16;
    auto vol = [&](double th_deg) {
      const double phi = th_deg * kPi / 180, r = stroke / 2, lam = r / rod;
      const double x = r * (1 - std::cos(phi)) +
                       rod * (1 - std::sqrt(1 - lam * lam * std::sin(phi) * std::sin(phi)));
      return 1.0 / (cr - 1) + x / stroke;  // V / V_s
    };
    std::string t;
    for (int j = 0; j < 1440; ++j) {
      const double th = -360 + 0.5 * j;
      const double p = 1.2 * std::pow(vol(th) / vol(-180), -1.35);
      t += Fmt("%.3f,%.12f\n", th, p - 0.6);
    }
    Json s = BaseSet();
    s["points"][0]["format"]["pressure_reference"] = "unpegged";
    s["points"][0]["processing"] = {{"pegging",
                                     {{"method", "polytropic"},
                                      {"window_deg", {-100, -60}},
                                      {"compression_ratio", cr},
                                      {"stroke_mm", 100},
                                      {"con_rod_mm", 160}}}};
    const auto p = LoadFixture(d, s, t).points[0];
    CHECK(p.p_main_pa[720] == Approx(1.2e5 * std::pow(vol(0) / vol(-180), -1.35)).epsilon(1e-7));
    CHECK_THAT(p.processing[2].detail, Catch::Contains("+0.6000 bar"));
  }
  SECTION("Savitzky-Golay smoothing removes noise without moving the peak") {
    std::string t;
    unsigned s0 = 12345;
    for (int j = 0; j < 1440; ++j) {
      const double th = -360 + 0.5 * j;
      s0 = s0 * 1103515245u + 12345u;
      const double noise = ((s0 >> 8) % 1000) / 1000.0 - 0.5;  // ±0.5 bar
      t += Fmt("%.3f,%.10f\n", th, TestPressureBar(th) + 0.2 * noise);
    }
    Json s = BaseSet();
    s["points"][0]["processing"] = {
        {"smoothing", {{"method", "savitzky_golay"}, {"window", 15}, {"order", 2}}}};
    const auto p = LoadFixture(d, s, t).points[0];
    const auto raw = LoadFixture(d, BaseSet(), t).points[0];
    CHECK(RmsDiff(p.p_main_pa, ref.p_main_pa) < 0.6 * RmsDiff(raw.p_main_pa, ref.p_main_pa));
    CHECK(p.processing[2].name == "smooth_savitzky_golay");
  }
  SECTION("fuel in g/s, from a column, and --set overrides") {
    std::string t;
    for (int j = 0; j < 1440; ++j) {
      const double th = -360 + 0.5 * j;
      t += Fmt("%.3f,%.10f", th, TestPressureBar(th)) + Fmt(",7,%.6f\n", 0.18 + 0.001 * (j % 2), 0);
    }
    Json s = BaseSet();
    s["points"][0]["operating"].erase("fuel_mg");
    s["points"][0]["operating"]["fuel_g_s_from_column"] = 4;
    auto p = LoadFixture(d, s, t).points[0];
    CHECK(p.fuel_kg == Approx(0.1805 / 12.5 * 1e-3));
    s["points"][0]["operating"].erase("fuel_g_s_from_column");
    s["points"][0]["operating"]["fuel_g_s"] = 0.25;
    s["points"][0]["operating"]["speed_rpm"] = 3000;
    p = LoadFixture(d, s, t).points[0];
    CHECK(p.fuel_kg == Approx(0.25 / 25.0 * 1e-3));
    const auto q =
        LoadMeasurementSet((d / "set.json").string(), {"/points/0/operating/speed_rpm=1500"})
            .points[0];
    CHECK(q.fuel_kg == Approx(0.25 / 12.5 * 1e-3));
  }
}

TEST_CASE("defaults apply to every point and a point's keys win", "[io]") {
  const TempDir tmp("defaults");
  const fs::path& d = tmp.path();
  WriteText(d / "a.csv", OneCycle(0.5));
  WriteText(d / "b.csv", OneCycle(0.5, nullptr, -0.5));
  const Json s = Json::parse(R"({
    "name": "d", "sigma_floor_bar": 0.2,
    "defaults": {
      "format": {"delimiter": ",", "columns": {"crank_angle": 1, "p_main": 2},
                 "pressure_unit": "bar", "pressure_reference": "absolute",
                 "crank_angle": {"convention": "tdc0_pm360"}, "cycle_layout": {"type": "averaged"}},
      "operating": {"speed_rpm": 1500, "fuel_mg": 5, "p_intake_bar": 1.0, "T_intake_K": 300,
                    "static_injection_deg_btdc": 20}
    },
    "points": [
      {"name": "a", "file": "a.csv"},
      {"name": "b", "file": "b.csv", "operating": {"fuel_g_s": 0.125},
       "format": {"pressure_reference": "unpegged"},
       "processing": {"pegging": {"method": "offset_bar", "value": 0.5}}}
    ]})");
  WriteText(d / "set.json", s.dump());
  const auto set = LoadMeasurementSet((d / "set.json").string());
  REQUIRE(set.points.size() == 2);
  CHECK(set.points[0].fuel_kg == Approx(5e-6));
  CHECK(set.points[1].fuel_kg == Approx(10e-6));
  CHECK(set.points[0].has_injection_timing);
  CHECK(set.points[0].static_injection_rad == Approx(-20 * kPi / 180));
  CHECK(set.points[0].sigma_pa[5] == Approx(0.2e5));
  CHECK(MaxAbsDiff(set.points[0].p_main_pa, set.points[1].p_main_pa) < 1e-2);
}

// ------------------------------------------------------------------------------------------------
// Bad input: every error names the file and line, or the set file and the JSON pointer.

TEST_CASE("bad trace content gives a DataError naming file and line", "[io]") {
  const TempDir tmp("bad_data");
  const fs::path& d = tmp.path();
  const std::string good = OneCycle(0.5);
  auto lines = [&] {
    std::vector<std::string> v;
    std::istringstream in(good);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  };
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& l : v) s += l + "\n";
    return s;
  };
  const std::string trace = (d / "trace.csv").lexically_normal().string();
  auto expect = [&](const Json& s, const std::string& t, const std::string& must) {
    INFO(must);
    REQUIRE_THROWS_AS(LoadFixture(d, s, t), DataError);
    REQUIRE_THROWS_WITH(LoadFixture(d, s, t), Catch::Contains(must));
  };
  {
    auto v = lines();
    v[122] = "-299.0,nan";
    expect(BaseSet(), join(v), trace + ":123: column 2 is not a finite number");
  }
  {
    auto v = lines();
    v[40] = "-340.0,1.0abc";
    expect(BaseSet(), join(v), trace + ":41: column 2 is not a number");
  }
  {
    auto v = lines();
    v[744] = "12.4,50";
    v[745] = "12.2,50";
    expect(BaseSet(), join(v), trace + ":746: crank angle 12.2 does not increase (previous 12.4)");
  }
  {
    auto v = lines();
    v[300] += ",3";
    expect(BaseSet(), join(v), trace + ":301: 3 columns, expected 2 as in line 1");
  }
  {
    Json s = BaseSet();
    s["points"][0]["format"]["columns"]["p_pre"] = 3;
    expect(s, good,
           trace + ":1: 2 columns with delimiter \",\", but /points/0/format/columns/p_pre = 3");
  }
  {
    auto v = lines();
    v.resize(90);
    expect(BaseSet(), join(v), trace + ": too short: 90 data rows; a trace needs at least 100");
  }
  {
    auto v = lines();
    v.resize(1000);
    expect(BaseSet(), join(v), trace + ": too short: the cycle covers 500.0°");
  }
  {
    Json s = BaseSet();
    s["points"][0]["format"]["pressure_unit"] = "Pa";
    expect(s, good, trace + ": pressure values 1…61 (column 2) look like bar, not Pa");
  }
  {
    std::string t;
    for (int j = 0; j < 1440; ++j)
      t += Fmt("%.1f,%.1f\n", -360 + 0.5 * j, 1e5 * TestPressureBar(-360 + 0.5 * j));
    expect(BaseSet(), t, "look like Pa, not bar");
  }
  {
    std::string t;
    for (int j = 0; j < 1440; ++j)
      t += Fmt("%.1f,%.3f\n", -360 + 0.5 * j, 100 * TestPressureBar(-360 + 0.5 * j));
    expect(BaseSet(), t, "look like kPa, not bar");
  }
  {
    // MPa declared as bar: the peak (6.1) is plausible on its own, but the rise above the
    // gas-exchange level is 6 bar, 6 × p_intake, where compression alone gives ≥ 15×.
    std::string t;
    for (int j = 0; j < 1440; ++j)
      t += Fmt("%.1f,%.5f\n", -360 + 0.5 * j, 0.1 * TestPressureBar(-360 + 0.5 * j));
    expect(BaseSet(), t,
           "as bar rise only 6 bar above their gas-exchange level, 6 times p_intake_bar = 1");
    expect(BaseSet(), t, "check /points/0/format/pressure_unit; as MPa it would rise 60 bar");
    // A genuine trace that rises little (here 6 x p_intake) passes when the check is switched off.
    Json off = BaseSet();
    off["points"][0]["format"]["check_pressure_rise"] = false;
    REQUIRE_NOTHROW(LoadFixture(d, off, t));
    off["points"][0]["format"]["check_pressure_rise"] = 1;
    REQUIRE_THROWS_WITH(LoadFixture(d, off, t),
                        Catch::Contains("/points/0/format/check_pressure_rise: expected a boolean "
                                        "(true or false), got number 1"));
  }
  {
    // bar declared as psi: 61 psi peaks at 4.2 bar and rises 4.1 bar.
    Json s = BaseSet();
    s["points"][0]["format"]["pressure_unit"] = "psi";
    expect(s, good, "as psi rise only");
  }
  {
    Json s = BaseSet();
    s["points"][0]["format"]["samples_per_cycle"] = 3600;
    expect(s, good,
           trace + ": 1440 samples per cycle, but /points/0/format/samples_per_cycle = 3600");
  }
  {
    expect(BaseSet(), good + good,
           trace + ":1441: crank angle -360 after 359.5 starts a new cycle");
  }
  {
    Json s = BaseSet();
    s["points"][0]["format"]["cycle_layout"] = {{"type", "stacked"}, {"cycles", 3}};
    expect(s, good + good,
           trace +
               ": too short: 2 cycles of 1440 samples found, "
               "/points/0/format/cycle_layout declares 3");
    expect(s, good + good + good + good, trace + ":4321: cycle 4 starts here");
    auto v = lines();
    v.resize(700);
    expect(s, good + good + join(v), trace + ":3580: cycle 3 ends after 700 of the 1440 samples");
    std::string shifted;
    for (int j = 0; j < 1440; ++j) shifted += Fmt("%.2f,%.3f\n", -359.9 + 0.5 * j, 2.0);
    expect(s, good + shifted + good, trace + ":1441: cycle 2 sample 1 is at crank angle -359.9");
    // A row missing from cycle 1 is blamed on cycle 1, at the line where the gap is.
    auto gap = lines();
    gap.erase(gap.begin() + 100);  // the sample at -310
    expect(s, join(gap) + good + good,
           trace +
               ":101: cycle 1 has 1439 samples, cycle 2 has 1440: the sample at crank angle "
               "-310 is missing before this line (it has -309.5)");
    // An extra row in cycle 2.
    auto extra = lines();
    extra.insert(extra.begin() + 50, "-335.25,1.0");
    expect(s, good + join(extra) + good,
           trace + ":1491: cycle 2 has 1441 samples, cycle 1 has 1440: an extra row here");
    // Two cycles whose counts tie: the cycle with the uneven step is the faulty one.
    Json s2 = BaseSet();
    s2["points"][0]["format"]["cycle_layout"] = {{"type", "stacked"}, {"cycles", 2}};
    expect(s2, good + join(extra),
           trace + ":1491: cycle 2 has 1441 samples, cycle 1 has 1440: an extra row here");
    expect(s2, join(extra) + good,
           trace + ":51: cycle 1 has 1441 samples, cycle 2 has 1440: an extra row here");
    expect(s2, join(gap) + good, trace + ":101: cycle 1 has 1439 samples, cycle 2 has 1440");
    expect(s2, good + join(gap), trace + ":1541: cycle 2 has 1439 samples, cycle 1 has 1440");
  }
  {
    std::string t;
    for (int j = 0; j < 1440; ++j) t += Fmt("%.1f,%.5f\n", 0.5 * j, TestPressureBar(0.5 * j - 360));
    expect(BaseSet(), t, "crank angle 390.5 is outside −360…360 of convention tdc0_pm360");
  }
  {
    WriteText(d / "gz.csv", std::string("\x1f\x8b\x08\x00", 4) + "xxxxxxxxxxxxxxxx");
    Json s = BaseSet();
    s["points"][0]["file"] = "gz.csv";
    WriteText(d / "set.json", s.dump());
    REQUIRE_THROWS_WITH(LoadMeasurementSet((d / "set.json").string()),
                        Catch::Contains("gzip-compressed; decompress it first"));
  }
  {
    std::string t = good;
    Json s = BaseSet();
    s["points"][0]["format"]["pressure_reference"] = "unpegged";
    s["points"][0]["processing"] = {{"pegging", {{"method", "offset_bar"}, {"value", -5.0}}}};
    expect(s, t, "bar absolute at θ = -360.00° after pre-processing (must be > 0)");
  }
  // Every DataError names the point and the set file too.
  {
    auto v = lines();
    v[5] = "x,1";
    expect(BaseSet(), join(v), "(point 'p1' of " + (d / "set.json").string() + ")");
  }
}

TEST_CASE("bad set files give a ConfigError naming the JSON pointer", "[io]") {
  const TempDir tmp("bad_set");
  const fs::path& d = tmp.path();
  const std::string good = OneCycle(0.5);
  const std::string label = (d / "set.json").string();
  auto expect = [&](const Json& s, const std::string& must) {
    INFO(must);
    REQUIRE_THROWS_AS(LoadFixture(d, s, good), ConfigError);
    REQUIRE_THROWS_WITH(LoadFixture(d, s, good), Catch::Contains(label + ": " + must));
  };
  Json s = BaseSet();
  s["points"][0]["operating"].erase("speed_rpm");
  expect(s, "missing key /points/0/operating/speed_rpm (engine speed [rpm])");
  s = BaseSet();
  s["points"][0]["operating"].erase("T_intake_K");
  expect(s, "missing key /points/0/operating/T_intake_K");
  s = BaseSet();
  s["points"][0]["operating"].erase("fuel_mg");
  expect(s, "missing key /points/0/operating/fuel_mg (fuel per cycle, 0 = motored; or fuel_g_s");
  s = BaseSet();
  s["points"][0]["operating"]["fuel_g_s"] = 0.1;
  expect(s, "/points/0/operating/fuel_g_s: give only one of fuel_mg, fuel_g_s");
  s = BaseSet();
  s["points"].push_back(s["points"][0]);
  expect(s, "/points/1/name: duplicate point name \"p1\" (also /points/0/name)");
  s = BaseSet();
  s["points"][0]["format"]["delimter"] = ",";
  expect(s, "unknown key /points/0/format/delimter (did you mean /points/0/format/delimiter?)");
  s = BaseSet();
  s["points"][0]["format"]["pressure_unit"] = "atm";
  expect(s,
         "/points/0/format/pressure_unit = \"atm\": violated constraint pressure_unit in {\"bar\", "
         "\"kPa\", \"Pa\", \"MPa\", \"psi\"}");
  s = BaseSet();
  s["points"][0]["format"]["pressure_reference"] = "unpegged";
  expect(s,
         "missing key /points/0/processing/pegging (required with pressure_reference "
         "\"unpegged\"");
  s = BaseSet();
  s["points"][0]["format"]["pressure_reference"] = "gauge";
  expect(s, "missing key /points/0/format/ambient_bar (required with pressure_reference \"gauge\"");
  s = BaseSet();
  s["points"][0]["format"]["crank_angle"] = {{"convention", "zero_to_720"}};
  expect(s, "missing key /points/0/format/crank_angle/firing_tdc_deg (required with convention");
  s = BaseSet();
  s["points"][0]["format"]["crank_angle"] = Json::object();
  expect(s, "missing key /points/0/format/crank_angle/convention");
  s = BaseSet();
  s["points"][0]["format"]["cycle_layout"] = {{"type", "stacked"}};
  expect(s, "missing key /points/0/format/cycle_layout/cycles (required with type \"stacked\"");
  s = BaseSet();
  s["points"][0]["operating"]["speed_rpm"] = -5;
  expect(s, "/points/0/operating/speed_rpm = -5: violated constraint speed_rpm > 0");
  s = BaseSet();
  s["points"][0]["format"]["columns"]["crank_angle"] = 0;
  expect(s, "/points/0/format/columns/crank_angle = 0: violated constraint crank_angle >= 1");
  s = BaseSet();
  s["points"][0]["processing"] = {
      {"smoothing", {{"method", "savitzky_golay"}, {"window", 14}, {"order", 2}}}};
  expect(s, "/points/0/processing/smoothing/window = 14: violated constraint window is odd");
  s = BaseSet();
  s["points"][0]["processing"] = {
      {"pegging", {{"method", "intake_pressure"}, {"window_deg", {-150, -190}}}}};
  expect(s, "/points/0/processing/pegging/window_deg = [-150,-190]: violated constraint from < to");
  s = BaseSet();
  s["points"][0]["file"] = "missing.csv";
  expect(s, "/points/0/file: cannot open " + (d / "missing.csv").string() + ": no such file");
  s = BaseSet();
  s["points"][0]["operating"]["exhaust"] = {{"CO_pct", 0.1}, {"HC_ppm", 5}, {"CO2_pct", 4.7}};
  expect(s, "missing key /points/0/operating/exhaust/HC_carbon_atoms");
  s = BaseSet();
  s["points"][0]["operating"]["exhaust"] = {
      {"CO_pct", -0.1}, {"HC_ppm", 5}, {"HC_carbon_atoms", 6}, {"CO2_pct", 4.7}};
  expect(s, "/points/0/operating/exhaust/CO_pct = -0.1: violated constraint CO_pct >= 0");
  s = BaseSet();
  s["points"][0]["operating"]["exhaust"] = {
      {"CO_pct", 0}, {"HC_ppm", 5}, {"HC_carbon_atoms", 6}, {"CO2_pct", 4.7}, {"NOx_ppm", 300}};
  expect(s, "unknown key /points/0/operating/exhaust/NOx_ppm");
  s = BaseSet();
  s["extra"] = 1;
  expect(s, "unknown key /extra");
  s = BaseSet();
  s["points"] = Json::array();
  expect(s, "/points = []: violated constraint points is not empty");
  // --set overrides are checked like the file.
  WriteText(d / "set.json", BaseSet().dump());
  REQUIRE_THROWS_WITH(LoadMeasurementSet(label, {"/points/0/operating/speed_rpn=1"}),
                      Catch::Contains("no such key"));
}

TEST_CASE("a set's problems are listed at once, each at the pointer its value came from", "[io]") {
  const TempDir tmp("set_problems");
  const fs::path& d = tmp.path();
  const std::string good = OneCycle(0.5);
  const std::string label = (d / "set.json").string();
  auto message = [&](const Json& s, const std::vector<std::string>& sets = {}) {
    WriteText(d / "trace.csv", good);
    WriteText(d / "set.json", s.dump(2));
    try {
      LoadMeasurementSet(label, sets);
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    FAIL("no ConfigError");
    return std::string();
  };
  auto count = [](const std::string& text, const std::string& part) {
    int n = 0;
    for (auto at = text.find(part); at != std::string::npos; at = text.find(part, at + 1)) ++n;
    return n;
  };
  // A set of two points whose format comes from /defaults.
  Json s = BaseSet();
  s["defaults"] = {{"format", s["points"][0]["format"]}};
  s["points"][0].erase("format");
  s["points"].push_back(s["points"][0]);
  s["points"][1]["name"] = "p2";
  REQUIRE_NOTHROW(LoadFixture(d, s, good));
  {
    // Three problems in three places: all of them, one per line.
    Json b = s;
    b["defaults"]["format"]["pressure_unit"] = "atm";
    b["points"][0]["operating"]["speed_rpm"] = "fast";
    b["points"][1]["operating"]["T_intake_K"] = 1000;
    const std::string m = message(b);
    INFO(m);
    CHECK(count(m, "\n") == 2);
    // The unit came from /defaults: named there, once for both points that read it.
    CHECK(count(m, label + ": /defaults/format/pressure_unit = \"atm\": violated constraint") == 1);
    CHECK_THAT(m, Catch::Contains(label + ": /points/0/operating/speed_rpm: expected a number, got "
                                          "string \"fast\""));
    CHECK_THAT(
        m, Catch::Contains(label + ": /points/1/operating/T_intake_K = 1000: violated constraint "
                                   "T_intake_K <= 600"));
  }
  {
    // A point's own key wins over the default's, and is named at the point.
    Json b = s;
    b["points"][1]["format"] = {{"pressure_unit", "atm"}};
    const std::string m = message(b);
    CHECK_THAT(m, Catch::Contains(label + ": /points/1/format/pressure_unit = \"atm\""));
    CHECK_THAT(m, !Catch::Contains("/defaults/format/pressure_unit"));
  }
  {
    // Unknown keys of /defaults, with the nearest known key there.
    Json b = s;
    b["defaults"]["format"]["delimter"] = ",";
    b["defaults"]["operatng"] = Json::object();
    const std::string m = message(b);
    CHECK(count(m,
                "unknown key /defaults/format/delimter (did you mean "
                "/defaults/format/delimiter?)") == 1);
    CHECK_THAT(m, Catch::Contains("unknown key /defaults/operatng (did you mean "
                                  "/defaults/operating?)"));
  }
  {
    // A rule on a value from /defaults names /defaults, once; the --set item of a value is noted.
    Json b = s;
    b["defaults"]["format"]["ambient_bar"] = 1.0;
    CHECK(message(b) == label +
                            ": /defaults/format/ambient_bar: only used with pressure_reference "
                            "\"gauge\" (here \"absolute\"); remove it");
    CHECK_THAT(message(s, {"/defaults/format/pressure_unit=\"atm\""}),
               Catch::Contains("/defaults/format/pressure_unit = \"atm\": violated constraint "
                               "pressure_unit in {\"bar\", \"kPa\", \"Pa\", \"MPa\", "
                               "\"psi\"} (value from --set "
                               "/defaults/format/pressure_unit=\"atm\")"));
  }
  {
    // A key of another pegging method, polytropic without its volume, a fuel key twice.
    Json b = s;
    b["points"][0]["processing"] = {
        {"pegging", {{"method", "offset_bar"}, {"value", 0.1}, {"window_deg", {-190, -170}}}}};
    b["points"][1]["processing"] = {
        {"pegging", {{"method", "polytropic"}, {"window_deg", {-100, -65}}, {"stroke_mm", 85}}}};
    b["points"][1]["operating"]["fuel_g_s"] = 0.1;
    const std::string m = message(b);
    INFO(m);
    CHECK_THAT(m, Catch::Contains("/points/0/processing/pegging/window_deg: not a key of method "
                                  "\"offset_bar\" (its keys: method, value); remove it"));
    CHECK_THAT(m, Catch::Contains("missing key /points/1/processing/pegging/compression_ratio "
                                  "(polytropic pegging needs"));
    CHECK_THAT(m, Catch::Contains("missing key /points/1/processing/pegging/con_rod_mm"));
    CHECK_THAT(m, Catch::Contains("/points/1/operating/fuel_g_s: give only one of fuel_mg, "
                                  "fuel_g_s, fuel_g_s_from_column (also "
                                  "/points/1/operating/fuel_mg)"));
  }
  {
    // A point with a fuel key takes none of the defaults'; null switches a default block off.
    Json b = s;
    b["defaults"]["operating"] = {{"fuel_g_s", 0.3}};
    b["defaults"]["processing"] = {
        {"smoothing", {{"method", "savitzky_golay"}, {"window", 5}, {"order", 2}}}};
    b["points"][1]["processing"] = {{"smoothing", nullptr}};
    b["points"][1]["operating"].erase("fuel_mg");
    WriteText(d / "trace.csv", good);
    WriteText(d / "set.json", b.dump(2));
    const auto set = LoadMeasurementSet(label);
    REQUIRE(set.points.size() == 2);
    CHECK(set.points[0].fuel_kg == Approx(10e-6));
    CHECK(set.points[1].fuel_kg == Approx(0.3e-3 / (1500.0 / 120.0)));  // 0.3 g/s at 1500 rpm
    bool smoothed0 = false, smoothed1 = false;
    for (const auto& step : set.points[0].processing)
      smoothed0 = smoothed0 || step.name == "smooth_savitzky_golay";
    for (const auto& step : set.points[1].processing)
      smoothed1 = smoothed1 || step.name == "smooth_savitzky_golay";
    CHECK(smoothed0);
    CHECK_FALSE(smoothed1);
  }
  {
    // A file of another kind keeps its message.
    Json recipe = {{"model", "m.json"}, {"measurements", "set.json"}, {"free", Json::array()}};
    CHECK_THAT(message(recipe), Catch::Contains(label + ": this is a calibration recipe file"));
  }
}

TEST_CASE("an exhaust analysis is read as volume fractions", "[io]") {
  const TempDir tmp("exhaust_set");
  Json s = BaseSet();
  s["points"][0]["operating"]["exhaust"] = {{"CO_pct", 0.05},
                                            {"HC_ppm", 12},
                                            {"HC_carbon_atoms", 3},
                                            {"CO2_pct", 4.7},
                                            {"source", "analyser log"}};
  const auto set = LoadFixture(tmp.path(), s, OneCycle(0.5));
  const auto& p = set.points[0];
  CHECK(p.has_exhaust);
  CHECK(p.exhaust_co == Approx(5e-4));
  CHECK(p.exhaust_hc == Approx(12e-6));
  CHECK(p.exhaust_hc_carbon_atoms == 3);
  CHECK(p.exhaust_co2 == Approx(0.047));
  CHECK_FALSE(LoadFixture(tmp.path(), BaseSet(), OneCycle(0.5)).points[0].has_exhaust);
}

// ------------------------------------------------------------------------------------------------
// Shipped synthetic E-6 data.

TEST_CASE("the shipped E-6 set loads: angles, sigma, pegging", "[io][data]") {
  const auto set = LoadMeasurementSet(E6Dir() + "/set.json");
  REQUIRE(set.points.size() == 5);
  const char* names[] = {"motored", "load15", "load45", "load80", "load100"};
  const double fuel_mg[] = {0, 4.5, 13.5, 24, 30};
  for (std::size_t i = 0; i < 5; ++i) {
    const auto& p = set.points[i];
    INFO(p.name);
    CHECK(p.name == names[i]);
    CHECK(p.fuel_kg == Approx(fuel_mg[i] * 1e-6));
    CHECK(p.cycles_averaged == 10);
    REQUIRE(p.theta_rad.size() == 1440);
    REQUIRE(p.p_pre_pa.size() == 1440);
    CHECK(p.theta_rad.front() >= -2 * kPi);
    CHECK(p.theta_rad.back() < 2 * kPi);
    for (std::size_t j = 1; j < p.theta_rad.size(); ++j)
      REQUIRE(p.theta_rad[j] > p.theta_rad[j - 1]);
    // Sigma in the gas exchange (no combustion): the 0.05 bar noise (std of 10 samples).
    std::vector<double> s_ge;
    for (std::size_t j = 0; j < 1440; ++j)
      if (std::fabs(p.theta_rad[j]) > 200 * kPi / 180) s_ge.push_back(p.sigma_pa[j]);
    std::nth_element(s_ge.begin(), s_ge.begin() + s_ge.size() / 2, s_ge.end());
    CHECK(s_ge[s_ge.size() / 2] == Approx(0.05e5).epsilon(0.15));
    // Near the peak of a fired point the 1.5 % scatter of the combustion rise dominates.
    if (fuel_mg[i] >= 24) {
      const auto it = std::max_element(p.sigma_pa.begin(), p.sigma_pa.end());
      CHECK(*it > 0.4e5);
      CHECK(*it < 4e5);
    }
    // Pegging to the intake pressure recovers the synthetic offset of the file within ~noise:
    // compare with pegging by the known offset (from the per-point set's provenance).
    const Json prov = idisim::io::LoadJsonFile(E6Dir() + "/" + p.name + ".set.json")["provenance"];
    const double peg = prov["peg_offset_bar"].get<double>();
    const auto known =
        LoadMeasurementSet(E6Dir() + "/set.json",
                           {"/defaults/processing/pegging={\"method\":\"offset_bar\",\"value\":" +
                            std::to_string(peg) + "}"})
            .points[i];
    const double diff = (p.p_main_pa[100] - known.p_main_pa[100]) / 1e5;
    CHECK(std::fabs(diff) < 0.03);
  }
}

TEST_CASE("the per-point E-6 sets written by synthesize agree with the combined set",
          "[io][data]") {
  const auto set = LoadMeasurementSet(E6Dir() + "/set.json");
  for (const auto& p : set.points) {
    INFO(p.name);
    const auto one = LoadMeasurementSet(E6Dir() + "/" + p.name + ".set.json");
    REQUIRE(one.points.size() == 1);
    const auto& q = one.points[0];
    CHECK(q.name == p.name);
    CHECK(q.fuel_kg == p.fuel_kg);
    CHECK(q.speed_rad_s == p.speed_rad_s);
    CHECK(q.p_intake_pa == p.p_intake_pa);
    CHECK(q.t_intake_k == p.t_intake_k);
    CHECK(q.has_injection_timing == p.has_injection_timing);
    CHECK(q.static_injection_rad == p.static_injection_rad);
    CHECK(q.theta_rad == p.theta_rad);
    CHECK(q.p_main_pa == p.p_main_pa);
    CHECK(q.p_pre_pa == p.p_pre_pa);
    CHECK(q.sigma_pa == p.sigma_pa);
  }
}

// ------------------------------------------------------------------------------------------------
// idisim synthesize.

TEST_CASE("synthesize -> load recovers the model trace after undoing the offsets", "[io][cli]") {
  const TempDir tmp("roundtrip");
  const fs::path& d = tmp.path();
  const std::string out = (d / "rt.csv").string();
  std::string err;
  REQUIRE(RunCli("synthesize " + E6Model() +
                     " --speed-rpm 1500 --fuel-mg 20 --cycles 3 --peg-offset-bar 0.3"
                     " --tdc-offset-deg 0.7 --resolution-deg 0.5 --out " +
                     out,
                 &err) == 0);
  INFO(err);
  REQUIRE(fs::exists(d / "rt.set.json"));
  const auto set = LoadMeasurementSet(
      (d / "rt.set.json").string(),
      {"/points/0/processing/tdc_offset_deg=0.7",
       "/points/0/processing/pegging={\"method\":\"offset_bar\",\"value\":0.3}"});
  REQUIRE(set.points.size() == 1);
  const auto& p = set.points[0];
  CHECK(p.cycles_averaged == 3);
  CHECK(p.fuel_kg == Approx(20e-6));
  auto lm = idisim::io::LoadModel(E6Model(), {"/operating_point/fuel_mg=20"});
  const auto r = idisim::engine::RunSteady(lm.model);
  double worst = 0, worst_pre = 0;
  for (std::size_t j = 0; j < p.theta_rad.size(); ++j) {
    worst = std::max(worst, std::fabs(p.p_main_pa[j] - InterpTrace(r, false, p.theta_rad[j])));
    worst_pre =
        std::max(worst_pre, std::fabs(p.p_pre_pa[j] - InterpTrace(r, true, p.theta_rad[j])));
  }
  CHECK(worst < 20.0);  // Pa: the file's 1e-4 bar rounding
  CHECK(worst_pre < 20.0);
  // With the set as written (intake peg, no TDC correction) the peak sits 0.7° late.
  const auto raw = LoadMeasurementSet((d / "rt.set.json").string()).points[0];
  const auto it = std::max_element(raw.p_main_pa.begin(), raw.p_main_pa.end());
  const double peak_deg = raw.theta_rad[it - raw.p_main_pa.begin()] * 180 / kPi;
  CHECK(peak_deg == Approx(r.summary.pmax_main_rad * 180 / kPi + 0.7).margin(0.6));
}

TEST_CASE("synthesize is deterministic for a seed and differs between seeds", "[io][cli]") {
  const TempDir tmp("determinism");
  const fs::path& d = tmp.path();
  std::string err;
  const std::string args = "synthesize " + E6Model() +
                           " --speed-rpm 1500 --fuel-mg 13.5 --cycles 4 --noise-bar 0.05"
                           " --cycle-scatter-pct 1.5 --peg-offset-bar 0.2 --tdc-offset-deg -0.4"
                           " --resolution-deg 1 --name pt";
  REQUIRE(RunCli(args + " --seed 42 --out " + (d / "a.csv").string(), &err) == 0);
  REQUIRE(RunCli(args + " --seed 42 --out " + (d / "b.csv").string(), &err) == 0);
  REQUIRE(RunCli(args + " --seed 43 --out " + (d / "c.csv").string(), &err) == 0);
  using idisim::io::ReadFileToString;
  const std::string a = ReadFileToString((d / "a.csv").string());
  CHECK(a == ReadFileToString((d / "b.csv").string()));
  CHECK(a != ReadFileToString((d / "c.csv").string()));
  // The sets differ only in the file name they reference.
  std::string sa = ReadFileToString((d / "a.set.json").string());
  std::string sb = ReadFileToString((d / "b.set.json").string());
  sb.replace(sb.find("\"b.csv\""), 7, "\"a.csv\"");
  CHECK(sa == sb);
  CHECK(std::count(a.begin(), a.end(), '\n') == 1 + 4 * 720);  // the header line, 4 cycles
  CHECK(a.rfind("crank_angle_deg,p_main_bar,p_pre_bar\n", 0) == 0);
}

TEST_CASE("synthesize rejects bad options and writes nothing", "[io][cli]") {
  const TempDir tmp("synth_bad");
  const fs::path& d = tmp.path();
  std::string err;
  const std::string base =
      "synthesize " + E6Model() + " --speed-rpm 1500 --fuel-mg 10 --out " + (d / "x.csv").string();
  CHECK(RunCli(base + " --noise-bar -1", &err) == 2);
  CHECK_THAT(err, Catch::Contains("--noise-bar = -1: violated constraint"));
  CHECK(RunCli(base + " --resolution-deg 0.7", &err) == 2);
  CHECK_THAT(err, Catch::Contains("720 / resolution-deg is an integer"));
  CHECK(RunCli(base + " --set /combustion/main/K9=1", &err) == 2);
  CHECK_THAT(err, Catch::Contains("no such key"));
  CHECK(RunCli(base + " --seed -1", &err) == 2);  // not wrapped to 2^64 - 1
  CHECK_THAT(err, Catch::Contains("--seed: violated constraint decimal integer in [0, "
                                  "18446744073709551615] without leading zeros (got -1)"));
  CHECK_FALSE(fs::exists(d / "x.csv"));
  CHECK_FALSE(fs::exists(d / "x.set.json"));
}

// ------------------------------------------------------------------------------------------------
// Real data (outside the repository; skipped when absent).

TEST_CASE("the TU/e 1D90 set reads the averaged bench files as they are", "[io][data]") {
  const fs::path avg = fs::path(IDISIM_SHARED_DIR) / "validation" / "tue-1d90-2024-avg";
  if (!fs::is_directory(avg)) {
    WARN("skipped: " << avg.string() << " not found");
    return;
  }
  const auto set =
      LoadMeasurementSet(std::string(IDISIM_SOURCE_DIR) + "/measurements/tue-1d90/set.json");
  REQUIRE(set.points.size() == 10);
  // FACTS.md: fuel [mg/cycle] per file; p_max [bar] as filed (pegged to min + 1 bar).
  const double fuel_mg[] = {14.35, 14.49, 12.42, 14.38, 14.40, 14.75, 13.47, 8.93, 14.01, 20.44};
  const double inj[] = {15, 16, 17, 18, 19, 20, 21, 14, 14, 14};
  for (std::size_t i = 0; i < set.points.size(); ++i) {
    const auto& p = set.points[i];
    INFO(p.name);
    REQUIRE(p.theta_rad.size() == 3600);
    CHECK(p.theta_rad.front() == Approx(-2 * kPi));
    CHECK(p.theta_rad[1800] == Approx(0).margin(1e-9));
    CHECK(p.p_pre_pa.empty());
    CHECK(p.fuel_kg * 1e6 == Approx(fuel_mg[i]).margin(0.011));
    CHECK(p.speed_rad_s == Approx(1500 * 2 * kPi / 60));
    CHECK(p.p_intake_pa == Approx(1.013e5));
    CHECK(p.t_intake_k == 295);
    CHECK(p.has_injection_timing);
    CHECK(p.static_injection_rad == Approx(-inj[i] * kPi / 180));
    CHECK(p.sigma_pa[0] == Approx(0.1e5));
    // Pegged: the mean over −190…−170° is the intake pressure.
    double s = 0;
    int n = 0;
    for (std::size_t j = 0; j < 3600; ++j) {
      const double deg = p.theta_rad[j] * 180 / kPi;
      if (deg >= -190 - 1e-9 && deg <= -170 + 1e-9) {
        s += p.p_main_pa[j];
        ++n;
      }
    }
    CHECK(n == 101);
    CHECK(s / n == Approx(1.013e5).epsilon(1e-9));
    const double pmax = *std::max_element(p.p_main_pa.begin(), p.p_main_pa.end());
    CHECK(pmax > 45e5);
    CHECK(pmax < 75e5);
  }
}
