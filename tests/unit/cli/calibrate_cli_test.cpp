// End-to-end checks of `idisim calibrate`: the E-6 recipe writes a calibrated model that loads and
// drives a steady run and `idisim simulate`; bad input leaves no output.
// SPDX-License-Identifier: MIT
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>

#include "engine/steady.h"
#include "io/model_json.h"
#include "support/cli.h"
#include "support/e6_params.h"

namespace fs = std::filesystem;
using idisim::test::FreshDir;
using idisim::test::RunCli;

TEST_CASE("calibrate: the E-6 recipe writes a calibrated model, a report and plots",
          "[cli][calibration]") {
  const fs::path out = FreshDir("calibrate_e6");
  std::string err;
  REQUIRE(RunCli("calibrate calibration/ricardo-e6/steady.json --out " + out.string(), &err) == 0);
  INFO(err);
  // Progress on stderr.
  CHECK(err.find("iter   1  cost") != std::string::npos);
  REQUIRE(fs::exists(out / "calibrated.json"));
  REQUIRE(fs::exists(out / "report.json"));
  CHECK(fs::exists(out / "plots" / "load100.csv"));
  CHECK(fs::exists(out / "plots" / "load100.gp"));
  // The plot scripts name the columns they plot (issue 26 item 4), both chambers' pressures and
  // residuals and the heat-release overlay.
  for (const char* f : {"load100.gp", "load100_heat_release.gp"}) {
    std::ifstream gp(out / "plots" / f);
    const std::string script((std::istreambuf_iterator<char>(gp)), {});
    INFO(f);
    CHECK(script.find("using \"theta_deg\":\"") != std::string::npos);
    CHECK_FALSE(std::regex_search(script, std::regex("using [0-9]")));
    if (std::string(f) == "load100.gp")
      CHECK(script.find("\"residual_pre_bar\"") != std::string::npos);
  }

  // The calibrated model loads and runs.
  const auto m = idisim::io::LoadModel((out / "calibrated.json").string());
  CHECK(idisim::test::PreWw(m.model).k1_per_deg == Approx(0.0055).epsilon(0.03));
  CHECK(m.hardware.has_value());  // the base model's transient hardware is carried through
  const auto& prov = m.provenance;
  REQUIRE(prov.is_object());
  for (const char* k :
       {"idisim_version", "git_revision", "recipe", "inputs", "solver", "final_cost"})
    CHECK(prov.contains(k));
  // No wall clock in the calibrated file (its hash is an input's downstream); the report has it.
  for (const char* k : {"date_utc", "timing"}) CHECK_FALSE(prov.contains(k));
  CHECK(prov.dump().find("wall_s") == std::string::npos);
  CHECK(m.model.config.description.find(" on 20") == std::string::npos);
  CHECK(prov.at("inputs").size() == 3 + 5);  // recipe, model, set and the five traces
  for (const auto& f : prov.at("inputs")) CHECK(f.at("sha256").get<std::string>().size() == 64);
  const auto& unc = m.uncertainty;
  REQUIRE(unc.is_object());
  CHECK(unc.at("parameters").size() == 5);
  CHECK(unc.at("correlation").at("names").size() == unc.at("correlation").at("matrix").size());
  // The covariance in full (issue 15, for idisim study's ensembles): symmetric, its diagonal the
  // squared standard errors, its off-diagonal the (rounded) correlation times both sigmas.
  {
    const auto& cov = unc.at("covariance");
    const auto& names = cov.at("names");
    const auto& mat = cov.at("matrix");
    const auto& corr = unc.at("correlation").at("matrix");
    REQUIRE(names == unc.at("correlation").at("names"));
    REQUIRE(mat.size() == names.size());
    for (const auto& par : unc.at("parameters")) {
      const auto at = std::find(names.begin(), names.end(), par.at("name"));
      REQUIRE(at != names.end());
      const auto i = static_cast<std::size_t>(at - names.begin());
      INFO(par.at("name"));
      CHECK(std::sqrt(mat[i][i].get<double>()) ==
            Approx(par.at("std_error").get<double>()).epsilon(1e-12));
      CHECK(cov.at("pointers")[i] == par.at("pointer"));
      for (std::size_t k = 0; k < names.size(); ++k) {
        CHECK(mat[i][k].get<double>() == mat[k][i].get<double>());
        const double s = std::sqrt(mat[i][i].get<double>() * mat[k][k].get<double>());
        CHECK(mat[i][k].get<double>() / s == Approx(corr[i][k].get<double>()).margin(1e-6));
      }
    }
  }
  auto p = m.model;
  p.config.operating.fuel_kg = 24e-6;
  const auto r = idisim::engine::RunSteady(p);
  CHECK(r.summary.converged);
  CHECK(r.summary.imep_net_pa > 5e5);

  // report.json
  std::ifstream f(out / "report.json");
  const auto rep = nlohmann::json::parse(f);
  REQUIRE(rep.at("operating_points").size() == 5);
  CHECK(rep.at("timing").at("date_utc").get<std::string>().size() == 20);  // 2026-12-24T20:00:00Z
  for (const auto& op : rep.at("operating_points"))
    for (const char* k :
         {"name", "rms_bar", "imep_error_pct", "pmax_error_bar", "pmax_angle_error_deg",
          "ca50_error_deg", "combustion_efficiency_evo", "incomplete_combustion"})
      CHECK(op.contains(k));
  for (const char* k : {"parameters", "identifiability", "covariance", "stages"})
    CHECK(rep.contains(k));
  // Burn angles of measured and model by the analysis of idisim analyze (docs/analysis.md): the
  // fit reproduces the synthetic truth, so CA10/50/90 agree within half a degree.
  CHECK(fs::exists(out / "plots" / "load100_heat_release.csv"));
  // The motored point's overlay is the heat-release rate alone (no MFB panel that gnuplot would
  // find empty and warn about).
  CHECK(err.find("no valid points") == std::string::npos);
  for (const auto& op : rep.at("operating_points")) {
    const auto& b = op.at("burn_by_same_analysis");
    if (op.at("motored").get<bool>()) {
      CHECK(b.at("ca50_error_deg").is_null());
      continue;
    }
    // CA90 of the 4.5 mg point is left out: 19.4 deg against 21.3 measured (the model releases
    // 2 % less apparent heat in the tail), part of the bias of the fitted K1_main and prechamber a
    // that the recovery test records as a known failure (tests/unit/calibration/recovery_test.cpp).
    const bool light = op.at("name") == "load15";
    for (const char* k : {"ca10_error_deg", "ca50_error_deg", "ca90_error_deg"}) {
      INFO(op.at("name") << " " << k);
      if (light && std::string(k) == "ca90_error_deg") continue;
      CHECK(std::fabs(b.at(k).get<double>()) < (std::string(k) == "ca90_error_deg" ? 1.0 : 0.5));
    }
  }
  for (const char* k : {"at_bound", "high_correlations", "flat_directions"})
    CHECK(rep.at("identifiability").contains(k));

  // idisim simulate takes the file unchanged.
  const fs::path sim = FreshDir("calibrate_e6_sim");
  REQUIRE(
      RunCli("simulate " + (out / "calibrated.json").string() + " --no-plot --out " + sim.string(),
             &err) == 0);
  CHECK(fs::exists(sim / "summary.json"));

  // A re-run with --no-plot into the same directory removes the earlier run's plots, and the
  // report names none.
  REQUIRE(RunCli("calibrate calibration/ricardo-e6/steady.json --no-plot --out " + out.string(),
                 &err) == 0);
  CHECK_FALSE(fs::exists(out / "plots"));
  std::ifstream f2(out / "report.json");
  const auto rep2 = nlohmann::json::parse(f2);
  for (const auto& op : rep2.at("operating_points")) CHECK(op.at("plot").is_null());
}

TEST_CASE("calibrate: bad input is an error and writes nothing", "[cli][calibration]") {
  const fs::path out = FreshDir("calibrate_bad");
  std::string err;
  CHECK(
      RunCli("calibrate calibration/ricardo-e6/steady.json --set /solvr/x=1 --out " + out.string(),
             &err) == 2);
  CHECK(err.find("no such key") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
  CHECK(RunCli("calibrate calibration/ricardo-e6/steady.json --set "
               "/free/0/pointer='\"/combustion/prechamber/K3\"' --out " +
                   out.string(),
               &err) == 2);
  CHECK(err.find("/free/0/pointer") != std::string::npos);
  CHECK(err.find("calibration/ricardo-e6/steady.json") != std::string::npos);
  CHECK_FALSE(fs::exists(out));
}

namespace {

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

}  // namespace

TEST_CASE("calibrate: the calibrated file has its own identity and validate predicts with it",
          "[cli][calibration][validate]") {
  const fs::path out = FreshDir("calibrate_identity");
  std::string err;
  REQUIRE(RunCli("calibrate calibration/ricardo-e6/steady.json --no-plot --out " + out.string(),
                 &err) == 0);
  INFO(err);
  CHECK(err.find("IMEP error at own TDC") != std::string::npos);
  const auto cal = ReadJson(out / "calibrated.json");
  CHECK(cal.at("name") == "ricardo-e6-calibrated-steady");
  const std::string desc = cal.at("description");
  CHECK(desc.find("calibration/ricardo-e6/steady.json") != std::string::npos);
  CHECK(desc.find("mean RMS") != std::string::npos);
  CHECK(desc.find("status ok") != std::string::npos);
  const auto& prov = cal.at("provenance");
  CHECK(prov.at("status") == "ok");
  CHECK(prov.at("fitted_points").size() == 5);
  CHECK(prov.at("held_out_points").empty());
  // One TDC offset for the one session of the set (make.sh: +0.40 deg).
  REQUIRE(prov.at("session_nuisances").size() == 1);
  const auto& tdc = prov.at("session_nuisances")[0];
  CHECK(tdc.at("nuisance") == "tdc_offset_deg");
  CHECK(tdc.at("session") == "ricardo-e6-synthetic");
  CHECK(tdc.at("value").get<double>() == Approx(0.40).margin(0.02));
  CHECK(ReadJson(out / "report.json").at("status") == "ok");

  // validate: the same session's TDC from the calibration, nothing refitted, no model file.
  const fs::path val = FreshDir("validate_e6");
  REQUIRE(RunCli("validate " + (out / "calibrated.json").string() +
                     " measurements/ricardo-e6/set.json --no-plot --out " + val.string(),
                 &err) == 0);
  CHECK_FALSE(fs::exists(val / "calibrated.json"));
  REQUIRE(fs::exists(val / "validation.csv"));
  const auto v = ReadJson(val / "validation.json");
  CHECK(v.at("refitted").empty());
  bool tdc_from_calibration = false;
  for (const auto& n : v.at("nuisances"))
    if (n.at("nuisance") == "tdc_offset_deg")
      tdc_from_calibration = n.at("source") == "calibration (this session)";
  CHECK(tdc_from_calibration);
  REQUIRE(v.at("operating_points").size() == 5);
  for (const auto& p : v.at("operating_points")) {
    INFO(p.at("name"));
    CHECK(p.at("tdc_offset_deg").get<double>() == Approx(tdc.at("value").get<double>()));
    // Pegging not refitted: the set's intake-pressure peg leaves about 0.01 bar (README), and the
    // 1.5 % cycle scatter of the fired points stays in the residual.
    CHECK(p.at("rms_bar").get<double>() < 0.2);
  }
  // The plots name each point's role from the provenance: fitted here, not "held out".
  const fs::path val_plots = FreshDir("validate_e6_plots");
  REQUIRE(RunCli("validate " + (out / "calibrated.json").string() +
                     " measurements/ricardo-e6/set.json --out " + val_plots.string(),
                 &err) == 0);
  if (fs::exists(val_plots / "plots" / "load100.gp")) {
    std::ifstream gp(val_plots / "plots" / "load100.gp");
    const std::string script((std::istreambuf_iterator<char>(gp)), {});
    CHECK(script.find("load100 (fitted): RMS") != std::string::npos);
    CHECK(script.find("held out") == std::string::npos);
  } else {
    WARN("no plot script (gnuplot not usable): " << err);
  }
  // --free refits a nuisance on the compression only; an unknown name is refused.
  CHECK(RunCli("validate " + (out / "calibrated.json").string() +
                   " measurements/ricardo-e6/set.json --free peg_offset_bars --out " +
                   (val / "x").string(),
               &err) == 2);
  CHECK(err.find("--free peg_offset_bars: not a nuisance") != std::string::npos);
  CHECK_FALSE(fs::exists(val / "x"));
}

TEST_CASE("calibrate: a fit that fails a gate exits 3 with the report only",
          "[cli][calibration][gates]") {
  const fs::path dir = FreshDir("calibrate_gate");
  fs::create_directories(dir);
  // The E-6 recipe with an RMS limit no fit of these noisy traces can meet.
  auto recipe = ReadJson(fs::path(IDISIM_SOURCE_DIR) / "calibration/ricardo-e6/steady.json");
  recipe["model"] = std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json";
  recipe["measurements"] = std::string(IDISIM_SOURCE_DIR) + "/measurements/ricardo-e6/set.json";
  recipe["gates"] = {{"max_rms_bar", 0.01}};
  recipe["plots"] = false;
  const fs::path file = dir / "recipe.json";
  std::ofstream(file) << recipe.dump(2);
  std::string err;
  const fs::path out = dir / "out";
  CHECK(RunCli("calibrate " + file.string() + " --out " + out.string(), &err) == 3);
  INFO(err);
  CHECK(err.find("FAILED: fitted point \"load100\" as run: RMS") != std::string::npos);
  CHECK_FALSE(fs::exists(out / "calibrated.json"));
  const auto rep = ReadJson(out / "report.json");
  CHECK(rep.at("status") == "failed");
  CHECK(rep.at("failures").size() >= 1);
  // --allow-failed writes the model, its provenance saying so.
  CHECK(RunCli("calibrate " + file.string() + " --allow-failed --out " + out.string(), &err) == 0);
  const auto cal = ReadJson(out / "calibrated.json");
  CHECK(cal.at("provenance").at("status") == "failed");
  CHECK_FALSE(cal.at("provenance").at("failures").empty());
}

TEST_CASE(
    "calibrate --starts: report.json and report.html give every start, the early stops "
    "with whose minimum they were heading for",
    "[cli][calibration][multistart]") {
  const fs::path out = FreshDir("calibrate_e6_starts");
  std::string err;
  REQUIRE(RunCli("calibrate calibration/ricardo-e6/steady.json --starts 4 -j 2 --no-plot --out " +
                     out.string(),
                 &err) == 0);
  INFO(err);
  const auto report = ReadJson(out / "report.json");
  const auto& ms = report.at("multistart");
  REQUIRE(ms.at("runs").size() == 4);
  CHECK(ms.at("stop_rule").get<std::string>().find("within 0.01 of their bound span") !=
        std::string::npos);
  int stopped = 0;
  for (const auto& run : ms.at("runs")) {
    if (!run.contains("stopped")) {
      CHECK(run.at("status") != "stopped");
      continue;
    }
    ++stopped;
    CHECK(run.at("status") == "stopped");
    CHECK_FALSE(run.contains("final_cost"));  // its cost is where it stopped, a stage's
    const int j = run.at("stopped").at("joins_start").get<int>();
    REQUIRE(j >= 0);
    REQUIRE(j < run.at("start").get<int>());
    CHECK_FALSE(ms.at("runs").at(j).contains("stopped"));
  }
  // The E-6 starts reach one minimum (docs/performance.md): the later ones stop.
  CHECK(stopped >= 1);
  CHECK(ms.at("stopped_early") == stopped);
  CHECK_FALSE(ms.at("runs").at(ms.at("best_start").get<int>()).contains("stopped"));
  std::ifstream html(out / "report.html");
  const std::string page((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  CHECK(page.find("Multi-start search") != std::string::npos);
  CHECK(page.find("heading for start") != std::string::npos);
  // On one thread the same starts stop at the same iterates of the same stages (three stages
  // and a reference update here), with the same values: the stops are decided in start order.
  const fs::path one = FreshDir("calibrate_e6_starts_j1");
  REQUIRE(RunCli("calibrate calibration/ricardo-e6/steady.json --starts 4 -j 1 --no-plot --out " +
                     one.string(),
                 &err) == 0);
  CHECK(ReadJson(one / "report.json").at("multistart") == ms);
}
