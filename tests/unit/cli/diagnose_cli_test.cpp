// End to end: `idisim synthesize-speed` writes a 60-2 wheel's tooth times of the four-cylinder E-6
// with a faulty cylinder, `idisim diagnose` finds it and writes its report; the encoder format; a
// speed signal that is not one exits 2 naming the file and line.
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::test::FreshDir;
using idisim::test::RunCli;

namespace {
const std::string kModel = std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6-4cyl/engine.json";
std::string Read(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
}  // namespace

TEST_CASE("diagnose: synthesize-speed and diagnose find cylinder 3 at 10 deg BTDC",
          "[cli][diagnose]") {
  const fs::path dir = FreshDir("diagnose_cli");
  fs::create_directories(dir);
  const fs::path sig = dir / "signal.csv";
  std::string err;
  REQUIRE(RunCli("synthesize-speed " + kModel +
                     " --inertia-kg-m2 0.8 --speed-rpm 1500 --fuel-mg 25.4 --set "
                     "/cylinders/2/static_injection_deg_btdc=10 --speed-noise-pct 0.05 --seed 4 "
                     "--out " +
                     sig.string(),
                 &err) == 0);
  INFO(err);
  const std::string csv = Read(sig);
  CHECK(csv.rfind("tooth_angle_deg,time_s\n0.000000,", 0) == 0);
  // 58 edges a revolution, two revolutions, and the edge that closes the cycle.
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 1 + 2 * 58 + 1);
  const auto truth = nlohmann::json::parse(Read(dir / "signal.csv.json"));
  CHECK(truth.at("teeth") == 60);
  CHECK(truth.at("overrides").at(0) == "/cylinders/2/static_injection_deg_btdc=10");

  REQUIRE(RunCli("diagnose " + kModel + " " + sig.string() +
                     " --inertia-kg-m2 0.8 --fuel-mg 24 --out " + (dir / "out").string(),
                 &err) == 0);
  INFO(err);
  CHECK(err.find("idisim diagnose: cylinder 3: timing retarded by") != std::string::npos);
  const auto d = nlohmann::json::parse(Read(dir / "out" / "diagnosis.json"));
  CHECK(d.at("status") == "ok");
  CHECK(d.at("faulty_cylinder") == 3);
  CHECK(d.at("ranking").at(0) == 3);
  const auto& c3 = d.at("cylinders").at(2);
  CHECK(c3.at("flagged") == true);
  CHECK(c3.at("timing_offset_deg").get<double>() == Approx(28).margin(2));
  CHECK(d.at("mean_speed_rpm").get<double>() == Approx(1500).epsilon(1e-4));
  CHECK(d.at("inputs").at("signal_sha256").get<std::string>().size() == 64);
  for (const char* f : {"speed.csv", "torque.csv", "speed.gp", "speed.png", "report.html"})
    CHECK(fs::exists(dir / "out" / f));
  CHECK(
      Read(dir / "out" / "speed.csv").rfind("angle_deg,measured_rpm,model_rpm,residual_rpm\n", 0) ==
      0);
  CHECK(Read(dir / "out" / "torque.csv")
            .rfind("angle_deg,speed_rpm,torque_cyl1_Nm,torque_cyl2_Nm,torque_cyl3_Nm,"
                   "torque_cyl4_Nm\n",
                   0) == 0);
  const std::string gp = Read(dir / "out" / "speed.gp");
  CHECK(gp.find("using 1:") == std::string::npos);  // columns by name
  CHECK(Read(dir / "out" / "report.html").find("timing retarded by") != std::string::npos);

  // The encoder format (one angular speed a degree) of a healthy engine: healthy.
  const fs::path enc = dir / "encoder.csv";
  REQUIRE(RunCli("synthesize-speed " + kModel +
                     " --inertia-kg-m2 0.8 --speed-rpm 1500 --fuel-mg 25.4 --teeth 0 "
                     "--speed-noise-pct 0.05 --seed 5 --out " +
                     enc.string(),
                 &err) == 0);
  CHECK(Read(enc).rfind("crank_angle_deg,speed_rpm\n0.000000,", 0) == 0);
  REQUIRE(RunCli("diagnose " + kModel + " " + enc.string() +
                     " --inertia-kg-m2 0.8 --no-plot --out " + (dir / "healthy").string(),
                 &err) == 0);
  const auto h = nlohmann::json::parse(Read(dir / "healthy" / "diagnosis.json"));
  CHECK(h.at("faulty_cylinder").is_null());
  CHECK(h.at("verdict").get<std::string>().rfind("healthy", 0) == 0);
  CHECK_FALSE(fs::exists(dir / "healthy" / "speed.png"));
}

TEST_CASE("diagnose: the shipped signals are what synthesize-speed makes, and diagnose reads them",
          "[cli][diagnose]") {
  const fs::path dir = FreshDir("diagnose_shipped");
  fs::create_directories(dir);
  const std::string shipped = std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6-4cyl/signals/";
  std::string err;
  REQUIRE(RunCli("synthesize-speed " + kModel +
                     " --inertia-kg-m2 0.8 --speed-rpm 1500 --fuel-mg 25.4 --set "
                     "/cylinders/2/static_injection_deg_btdc=10 --speed-noise-pct 0.05 --seed 1 "
                     "--out " +
                     (dir / "cyl3.csv").string(),
                 &err) == 0);
  CHECK(Read(dir / "cyl3.csv") == Read(shipped + "cyl3_10btdc_60-2.csv"));
  REQUIRE(RunCli("synthesize-speed " + kModel +
                     " --inertia-kg-m2 0.8 --speed-rpm 1500 --fuel-mg 25.4 --speed-noise-pct 0.05 "
                     "--seed 1 --out " +
                     (dir / "healthy.csv").string(),
                 &err) == 0);
  CHECK(Read(dir / "healthy.csv") == Read(shipped + "healthy_60-2.csv"));
  REQUIRE(RunCli("diagnose " + kModel + " " + shipped + "healthy_60-2.csv --inertia-kg-m2 0.8 " +
                     "--no-plot --out " + (dir / "out").string(),
                 &err) == 0);
  INFO(err);
  CHECK(
      nlohmann::json::parse(Read(dir / "out" / "diagnosis.json")).at("faulty_cylinder").is_null());
}

TEST_CASE("diagnose: a file that is not a speed signal exits 2 naming the file and line",
          "[cli][diagnose]") {
  const fs::path dir = FreshDir("diagnose_bad");
  fs::create_directories(dir);
  struct Case {
    const char* text;
    const char* message;
  };
  const Case cases[] = {
      {"angle,speed\n0,1500\n",
       "line 1: header \"angle,speed\": expected \"tooth_angle_deg,time_s\""},
      {"crank_angle_deg,speed_rpm\n0,1500\n1,abc\n",
       "line 3: \"abc\" is not a finite number (speed_rpm)"},
      {"crank_angle_deg,speed_rpm\n0,1500\n2,1500\n1,1500\n",
       "line 4: crank_angle_deg = 1: violated constraint angles ascending"},
      {"tooth_angle_deg,time_s\n0,0\n6,0.001\n12,0.0005\n",
       "line 4: time_s = 0.0005: violated constraint times ascending"},
      {"crank_angle_deg,speed_rpm\n0,1500\n1,-3\n",
       "line 3: speed_rpm = -3: violated constraint 0 < speed_rpm"},
      // Another of idisim's files where the signal goes.
      {"{\"geometry\": {}, \"combustion\": {}}\n",
       "this is a model file (read by idisim simulate, calibrate's /model, a scenario's /model), "
       "not a speed signal file"},
  };
  int k = 0;
  for (const auto& c : cases) {
    const fs::path f = dir / ("bad" + std::to_string(k++) + ".csv");
    std::ofstream(f) << c.text;
    std::string err;
    CHECK(RunCli("diagnose " + kModel + " " + f.string() + " --inertia-kg-m2 0.8 --out " +
                     (dir / "out").string(),
                 &err) == 2);
    INFO(err);
    CHECK(err.find(f.string() + ": " + c.message) != std::string::npos);
    CHECK_FALSE(fs::exists(dir / "out"));
  }
  // Less than one engine cycle.
  {
    const fs::path f = dir / "short.csv";
    std::ofstream out(f);
    out << "crank_angle_deg,speed_rpm\n";
    for (int a = 0; a < 360; ++a) out << a << ",1500\n";
    out.close();
    std::string err;
    CHECK(RunCli("diagnose " + kModel + " " + f.string() + " --inertia-kg-m2 0.8 --out " +
                     (dir / "out").string(),
                 &err) == 2);
    CHECK(err.find("covers 360° of crank angle") != std::string::npos);
    CHECK(err.find("at least one engine cycle, 720°") != std::string::npos);
  }
  // A single-cylinder model is not what diagnose needs.
  std::string err;
  CHECK(RunCli("diagnose " + std::string(IDISIM_SOURCE_DIR) +
                   "/models/ricardo-e6/engine.json x.csv --inertia-kg-m2 0.8 --out " +
                   (dir / "out").string(),
               &err) == 2);
  CHECK(err.find("not a multi-cylinder model file") != std::string::npos);
}

// Two independent computations of the crank speed agree: the transient's crankshaft (Heun steps
// of the equation of motion, with the governor and the load) writes the tooth times of its last
// cycle, and diagnose's steady ripple (the energy form at the mean speed) finds the fault in them.
TEST_CASE("diagnose: the speed signal a four-cylinder transient writes shows its faulty cylinder",
          "[cli][diagnose][multicyl]") {
  const fs::path dir = FreshDir("diagnose_transient");
  const std::string scen = std::string(IDISIM_SOURCE_DIR) +
                           "/models/ricardo-e6-4cyl/scenarios/faulty_10btdc_80_linear.json";
  std::string err;
  REQUIRE(RunCli("transient " + scen +
                     " --speed-signal 60-2 --speed-signal-cycles 1 --per-degree --no-plot --out " +
                     (dir / "run").string(),
                 &err) == 0);
  INFO(err);
  const auto sum = nlohmann::json::parse(Read(dir / "run" / "summary.json"));
  const auto& sig = sum.at("speed_signal");
  CHECK(sig.at("cycles") == 1);
  CHECK(sig.at("file") == "speed_signal.csv");
  // Its mean speed is the run's final speed (the last cycle, IVC to IVC, against TDC to TDC).
  CHECK(sig.at("mean_speed_rpm").get<double>() ==
        Approx(sum.at("final_speed_rpm").get<double>()).epsilon(2e-4));
  const std::string csv = Read(dir / "run" / "speed_signal.csv");
  CHECK(csv.rfind("tooth_angle_deg,time_s\n0.000000,", 0) == 0);
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 1 + 2 * 58 + 1);
  // per_degree.csv of a multi-cylinder run: every cylinder's pressure.
  CHECK(Read(dir / "run" / "per_degree.csv")
            .rfind("time_s,theta_deg,speed_rpm,p_cyl1_bar,p_cyl2_bar,p_cyl3_bar,p_cyl4_bar,"
                   "gas_torque_Nm,inertia_torque_Nm,load_torque_Nm\n",
                   0) == 0);

  REQUIRE(RunCli("diagnose " + kModel + " " + (dir / "run" / "speed_signal.csv").string() +
                     " --inertia-kg-m2 4.0 --no-plot --out " + (dir / "diag").string(),
                 &err) == 0);
  const auto d = nlohmann::json::parse(Read(dir / "diag" / "diagnosis.json"));
  CHECK(d.at("faulty_cylinder") == 3);
  // 10° instead of 38° BTDC: a retard of 28°.
  CHECK(d.at("cylinders").at(2).at("timing_relative_deg").get<double>() == Approx(28).margin(1.5));
  for (int i : {0, 1, 3}) CHECK_FALSE(d.at("cylinders").at(i).at("flagged").get<bool>());

  // A wheel that is not one: exit 2 before the run, nothing written.
  CHECK(RunCli("transient " + scen + " --speed-signal 60-40 --out " + (dir / "bad").string(),
               &err) == 2);
  CHECK(err.find("--speed-signal \"60-40\": violated constraint") != std::string::npos);
  CHECK_FALSE(fs::exists(dir / "bad" / "summary.json"));
}
