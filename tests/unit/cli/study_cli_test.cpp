// End-to-end checks of `idisim study` (docs/studies.md): a sweep gives the same table bytes with
// one and two threads, every summary figure plus stop_reason, diverged and stalled, run
// directories that are ordinary transient runs, its plots; a rerun resumes, --force reruns, an
// interrupted study continues where it stopped; an ensemble records its draws and reports the
// KPIs' statistics and the linearised estimate; bad input exits 2 and writes nothing.
// SPDX-License-Identifier: MIT
#include <signal.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>
#include <thread>

#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::test::FreshDir;
using idisim::test::RunCli;
using Json = nlohmann::ordered_json;

namespace {

const std::string kSrc = IDISIM_SOURCE_DIR;

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

fs::path WriteStudy(const fs::path& dir, const Json& designs, const Json& extra = Json::object()) {
  fs::create_directories(dir);
  Json s = {{"format_version", 1},
            {"name", "test study"},
            {"base", {{"scenario", kSrc + "/models/ricardo-e6/scenarios/nominal.json"}}},
            {"designs", designs}};
  for (auto it = extra.begin(); it != extra.end(); ++it) s[it.key()] = it.value();
  const fs::path p = dir / "study.json";
  std::ofstream(p) << s.dump(2);
  return p;
}

// A short sweep: the final load of the nominal case (quick runs), and the schedule.
const Json kSweep =
    Json::array({{{"name", "final_load"},
                  {"sweep", {{"pointer", "/load/final_fraction"}, {"values", {0.45, 0.6}}}}},
                 {{"name", "load_type"},
                  {"set", {{"/load/final_fraction", 0.45}}},
                  {"sweep", {{"pointer", "/load/type"}, {"values", {"rigid", "quadratic"}}}}}});

// An 8-run sweep of the servo gain (quick runs, one design "b").
fs::path WriteServoSweep(const fs::path& dir) {
  return WriteStudy(dir,
                    Json::array({{{"name", "b"},
                                  {"sweep",
                                   {{"pointer", "/governor/servo_B"},
                                    {"range", {{"from", 0.40}, {"to", 0.47}, {"count", 8}}}}}}}));
}

// Starts `idisim study STUDY ARGS --out OUT` in the background (its own process group if asked).
pid_t StartStudy(const fs::path& study, const std::string& args, const fs::path& out,
                 bool own_group) {
  const std::string cmd = std::string(IDISIM_BINARY) + " study " + study.string() + " " + args +
                          " --no-plot --quiet --out " + out.string() + " 2>/dev/null";
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (own_group) ::setpgid(0, 0);
    ::execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

// Complete runs of design "b" under OUT (not the private directories), waiting up to a minute
// for at least `want` of them.
int CompleteRuns(const fs::path& out, int want = 0) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {
    int n = 0;
    std::error_code ec;
    if (fs::is_directory(out / "runs" / "b", ec))
      for (const auto& e : fs::directory_iterator(out / "runs" / "b", ec))
        n += e.path().filename().string()[0] != '.' && fs::exists(e.path() / "run.json") ? 1 : 0;
    if (n >= want || std::chrono::steady_clock::now() >= deadline) return n;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace

TEST_CASE("study: a sweep gives the same table with one and two threads and resumes",
          "[cli][study]") {
  const fs::path dir = FreshDir("study_sweep");
  const fs::path study = WriteStudy(dir, kSweep);
  std::string err1, err2, err;
  REQUIRE(RunCli("study " + study.string() + " -j 1 --out " + (dir / "a").string(), &err1) == 0);
  REQUIRE(RunCli("study " + study.string() + " -j 2 --no-plot --out " + (dir / "b").string(),
                 &err2) == 0);
  INFO(err1 << err2);
  // Progress on stderr: runs done/total, elapsed.
  CHECK(err1.find("4/4 runs done (0 resumed, 0 failed)") != std::string::npos);
  CHECK(err1.find("elapsed") != std::string::npos);
  // Identical tables whatever -j.
  const std::string csv = Read(dir / "a" / "results.csv");
  CHECK(csv == Read(dir / "b" / "results.csv"));
  CHECK(Read(dir / "a" / "results.json") == Read(dir / "b" / "results.json"));
  const auto rows = Json::parse(Read(dir / "a" / "results.json"));
  REQUIRE(rows.size() == 4);
  const std::string head = csv.substr(0, csv.find('\n'));
  for (const char* c :
       {"design", "run", "run_status", "/load/final_fraction", "/load/type", "stop_reason",
        "diverged", "stalled", "speed_droop_pct", "recovery_period_s", "min_speed_cycle",
        "final_fuel_mg", "equilibrium_cycle"})
    CHECK(head.find(c) != std::string::npos);
  CHECK(head.find("timing") == std::string::npos);  // timing differs from run to run
  // Each row is the run's own summary.json (an ordinary transient run in its directory).
  const auto s0 = Json::parse(Read(dir / "a" / "runs" / "final_load" / "0.45" / "summary.json"));
  CHECK(rows[0].at("speed_droop_pct") == s0.at("speed_droop_pct"));
  CHECK(rows[0].at("/load/final_fraction") == 0.45);
  CHECK(rows[2].at("/load/type") == "rigid");
  CHECK(rows[2].at("/load/final_fraction") == 0.45);  // the design's set, in the table
  CHECK(rows[1].at("/load/type") == "linear");        // the scenario's own value
  CHECK(rows[0].at("stop_reason") == "converged");
  // A larger final load deepens the dip; a rigid load more than a quadratic one.
  CHECK(rows[1].at("speed_droop_pct").get<double>() > rows[0].at("speed_droop_pct").get<double>());
  CHECK(rows[2].at("speed_droop_pct").get<double>() > rows[3].at("speed_droop_pct").get<double>());
  // The sweep's plots: overlay of the traces, KPI against the parameter.
  for (const char* f : {"final_load_overlay.png", "final_load_kpi.png", "final_load_traces.csv",
                        "final_load_kpi.csv", "load_type_overlay.gp"})
    CHECK(fs::exists(dir / "a" / "plots" / f));
  CHECK_FALSE(fs::exists(dir / "b" / "plots" / "final_load_overlay.png"));  // --no-plot
  CHECK(fs::exists(dir / "b" / "plots" / "final_load_overlay.gp"));
  // Every plot script names its columns (a numbered column breaks when a table gains one).
  for (const auto& e : fs::directory_iterator(dir / "a" / "plots"))
    if (e.path().extension() == ".gp") {
      INFO(e.path().string());
      CHECK_FALSE(std::regex_search(Read(e.path()), std::regex("using [0-9$]")));
    }
  CHECK(Read(dir / "a" / "plots" / "load_type_kpi.gp")
            .find("using '/load/type':'speed_droop_pct':xtic(stringcolumn('label'))") !=
        std::string::npos);
  const std::string traces = Read(dir / "a" / "plots" / "final_load_traces.csv");
  CHECK(traces.rfind("0.45_cycle,0.45_speed_rpm,0.45_fuel_mg,0.6_cycle,", 0) == 0);
  const auto sj = Json::parse(Read(dir / "a" / "study.json"));
  CHECK(sj.at("runs") == 4);
  CHECK(sj.at("runs_failed") == 0);

  // A second study into the same directory resumes every run (same input hash) ...
  const auto t_before =
      fs::last_write_time(dir / "a" / "runs" / "final_load" / "0.45" / "summary.json");
  REQUIRE(RunCli("study " + study.string() + " --out " + (dir / "a").string(), &err) == 0);
  CHECK(err.find("4 runs (4 resumed, 0 failed)") != std::string::npos);
  CHECK(fs::last_write_time(dir / "a" / "runs" / "final_load" / "0.45" / "summary.json") ==
        t_before);
  CHECK(Read(dir / "a" / "results.csv") == csv);
  // ... --force reruns them, with the same table ...
  REQUIRE(RunCli("study " + study.string() + " --force --no-plot --out " + (dir / "a").string(),
                 &err) == 0);
  CHECK(err.find("4 runs (0 resumed, 0 failed)") != std::string::npos);
  CHECK(Read(dir / "a" / "results.csv") == csv);
  // ... and a changed input (the model's values) reruns what it changes.
  Json changed = kSweep;
  changed[1]["set"]["/load/final_fraction"] = 0.5;
  const fs::path study2 = WriteStudy(dir / "changed", changed);
  REQUIRE(RunCli("study " + study2.string() + " --no-plot --out " + (dir / "a").string(), &err) ==
          0);
  CHECK(err.find("4 runs (2 resumed, 0 failed)") != std::string::npos);
}

// A run's summary without its wall time and output paths (the only differences between two runs
// of the same inputs).
Json WithoutTiming(const fs::path& summary) {
  Json j = Json::parse(Read(summary));
  j.erase("timing");
  j.erase("outputs");
  return j;
}

TEST_CASE("study: runs on threads and as child processes (--isolate) write the same outputs",
          "[cli][study]") {
  const fs::path dir = FreshDir("study_isolate");
  const fs::path study = WriteStudy(dir, kSweep, {{"run_plots", true}, {"per_degree", true}});
  std::string err_threads, err_isolated;
  REQUIRE(RunCli("study " + study.string() + " -j 2 --out " + (dir / "threads").string(),
                 &err_threads) == 0);
  REQUIRE(RunCli("study " + study.string() + " -j 2 --isolate --out " + (dir / "isolated").string(),
                 &err_isolated) == 0);
  INFO(err_threads << err_isolated);
  CHECK(Read(dir / "threads" / "results.csv") == Read(dir / "isolated" / "results.csv"));
  CHECK(Read(dir / "threads" / "results.json") == Read(dir / "isolated" / "results.json"));
  int runs = 0;
  for (const char* run :
       {"final_load/0.45", "final_load/0.6", "load_type/rigid", "load_type/quadratic"}) {
    const fs::path a = dir / "threads" / "runs" / run, b = dir / "isolated" / "runs" / run;
    INFO(run);
    CHECK(Read(a / "cycles.csv") == Read(b / "cycles.csv"));
    CHECK(Read(a / "per_degree.csv") == Read(b / "per_degree.csv"));
    CHECK(WithoutTiming(a / "summary.json") == WithoutTiming(b / "summary.json"));
    CHECK(fs::exists(a / "transient.png"));  // gnuplot ran for the in-process run
    // The run's messages are in its own log, not on the study's stderr.
    const std::string log = Read(a / "run.log");
    CHECK(log.find("idisim transient: ") != std::string::npos);
    CHECK(log.find("converged after") != std::string::npos);
    CHECK(log.substr(0, log.find('\n')) ==
          Read(b / "run.log").substr(0, Read(b / "run.log").find('\n')));
    ++runs;
  }
  CHECK(runs == 4);
  CHECK(err_threads.find("idisim transient:") == std::string::npos);
  CHECK(err_threads.find("transient: cycle") == std::string::npos);
}

TEST_CASE("study on threads: SIGTERM removes the study's stage and a rerun resumes",
          "[cli][study]") {
  const fs::path dir = FreshDir("study_sigterm");
  const fs::path study = WriteServoSweep(dir);
  const fs::path out = dir / "out";
  const pid_t pid = StartStudy(study, "-j 2", out, false);
  REQUIRE(pid >= 0);
  CompleteRuns(out, 1);
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  // The study's own handler ran (the in-process runs' stages did not take it over): killed by the
  // signal, and no stage of the study's outputs left beside --out.
  CHECK(WIFSIGNALED(status));
  if (WIFSIGNALED(status)) CHECK(WTERMSIG(status) == SIGTERM);
  for (const auto& e : fs::directory_iterator(dir))
    CHECK(e.path().filename().string().find(".idisim-stage-") == std::string::npos);
  CHECK_FALSE(fs::exists(out / "results.csv"));
  const int before = CompleteRuns(out);
  CHECK(before >= 1);
  std::string err;
  REQUIRE(RunCli("study " + study.string() + " -j 2 --no-plot --out " + out.string(), &err) == 0);
  INFO(err);
  CHECK(err.find("8 runs (" + std::to_string(before) + " resumed, 0 failed)") != std::string::npos);
  for (const auto& e : fs::directory_iterator(out / "runs" / "b"))
    CHECK(e.path().filename().string()[0] != '.');
  CHECK(Json::parse(Read(out / "results.json")).size() == 8);
}

TEST_CASE("study: an interrupted study continues where it stopped", "[cli][study]") {
  const fs::path dir = FreshDir("study_resume");
  const fs::path study = WriteServoSweep(dir);
  const fs::path out = dir / "out";
  // Killed (SIGKILL: no clean-up) once two runs are complete.
  const pid_t pid = StartStudy(study, "-j 1", out, true);
  REQUIRE(pid >= 0);
  CompleteRuns(out, 2);
  ::kill(-pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  const int before = CompleteRuns(out);
  REQUIRE(before >= 2);
  REQUIRE(before < 8);  // interrupted, not finished
  CHECK_FALSE(fs::exists(out / "results.csv"));
  std::string err;
  REQUIRE(RunCli("study " + study.string() + " -j 2 --no-plot --out " + out.string(), &err) == 0);
  INFO(err);
  CHECK(err.find("8 runs (" + std::to_string(before) + " resumed, 0 failed)") != std::string::npos);
  // Nothing of the killed run is left behind (its private directories), and the table is the
  // one an uninterrupted study gives.
  for (const auto& e : fs::directory_iterator(out / "runs" / "b"))
    CHECK(e.path().filename().string()[0] != '.');
  REQUIRE(RunCli("study " + study.string() + " --no-plot --out " + (dir / "full").string(), &err) ==
          0);
  CHECK(Read(out / "results.csv") == Read(dir / "full" / "results.csv"));
}

TEST_CASE("study: an ensemble records its draws and reports the spread of the KPIs",
          "[cli][study]") {
  const fs::path dir = FreshDir("study_ensemble");
  fs::create_directories(dir);
  // The shipped model with an /uncertainty block as calibrate writes it (servo constants: a
  // large effect on the transient, so that the spread is well above the cycle discretisation).
  std::ifstream in(kSrc + "/models/ricardo-e6/engine.json");
  Json m = Json::parse(in);
  const double sb = 0.02, sd = 0.005, rho = -0.5;
  const double b = m["governor"]["servo_B"].get<double>();
  const double d = m["governor"]["servo_D_s"].get<double>();
  m["uncertainty"] = {
      {"available", true},
      {"parameters",
       Json::array(
           {{{"name", "B"}, {"pointer", "/governor/servo_B"}, {"value", b}, {"std_error", sb}},
            {{"name", "D"}, {"pointer", "/governor/servo_D_s"}, {"value", d}, {"std_error", sd}}})},
      {"covariance",
       {{"names", {"B", "D"}},
        {"matrix", Json::array({Json::array({sb * sb, rho * sb * sd}),
                                Json::array({rho * sb * sd, sd * sd})})}}}};
  std::ofstream(dir / "calibrated.json") << m.dump(2);
  const fs::path study = WriteStudy(
      dir, Json::array({{{"name", "cal"}, {"ensemble", {{"samples", 6}, {"seed", 2}}}}}));
  std::string err;
  REQUIRE(RunCli("study " + study.string() + " --model " + (dir / "calibrated.json").string() +
                     " --out " + (dir / "out").string(),
                 &err) == 0);
  INFO(err);
  const fs::path out = dir / "out";
  // 1 nominal + 6 draws + 2 x 2 finite differences.
  const auto rows = Json::parse(Read(out / "results.json"));
  REQUIRE(rows.size() == 11);
  const auto e = Json::parse(Read(out / "ensembles" / "cal.json"));
  CHECK(e.at("samples") == 6);
  CHECK(e.at("factorization") == "cholesky");
  // The draws are recorded, and each run ran with its draw.
  const std::string draws = Read(out / "ensembles" / "cal_draws.csv");
  CHECK(draws.rfind("sample,run,B,D\n", 0) == 0);
  const auto s3 = Json::parse(Read(out / "runs" / "cal" / "s3" / "summary.json"));
  CHECK(s3.at("provenance").at("overrides").dump().find("/governor/servo_B=") != std::string::npos);
  CHECK(rows[3].at("/governor/servo_B").get<double>() != b);
  // Statistics of every KPI: Monte Carlo (n = 6) and linearised; the nominal row is the nominal.
  bool found = false;
  for (const auto& k : e.at("kpis")) {
    if (k.at("kpi") != "speed_droop_pct") continue;
    found = true;
    const auto& mc = k.at("monte_carlo");
    CHECK(mc.at("n") == 6);
    CHECK(k.at("nominal") == rows[0].at("speed_droop_pct"));
    CHECK(mc.at("std").get<double>() > 0.01);  // servo B moves the droop by points of a percent
    CHECK(mc.at("q05").get<double>() <= mc.at("q50").get<double>());
    CHECK(mc.at("q50").get<double>() <= mc.at("q95").get<double>());
    const auto& lin = k.at("linearised");
    CHECK(lin.at("std").get<double>() > 0.01);
    // The two estimates of the spread agree within a factor of three for six draws.
    CHECK(lin.at("std").get<double>() < 3 * mc.at("std").get<double>());
    CHECK(mc.at("std").get<double>() < 3 * lin.at("std").get<double>());
    CHECK(lin.at("sensitivities").contains("B"));
  }
  CHECK(found);
  CHECK(fs::exists(out / "ensembles" / "cal_kpis.csv"));
  CHECK(fs::exists(out / "plots" / "cal_band.csv"));
  CHECK(fs::exists(out / "plots" / "cal_band.png"));
  // The band's script plots its columns by name (issue 26 item 4), the deviations too.
  const std::string band = Read(out / "plots" / "cal_band.gp");
  CHECK(band.find("using \"cycle\":\"speed_q05_rpm\":\"speed_q95_rpm\"") != std::string::npos);
  CHECK(band.find("column(\"fuel_q50_mg\")-column(\"fuel_nominal_mg\")") != std::string::npos);
  CHECK(band.find("using 1:") == std::string::npos);
  // report.html shows the spread (Monte Carlo and linearised) of every figure, and the band.
  const std::string html = Read(out / "report.html");
  CHECK(html.find("<caption>ensemble cal: spread of the figures</caption>") != std::string::npos);
  CHECK(html.find("<td>speed_droop_pct</td>") != std::string::npos);
  CHECK(html.find("<th>linearised std</th>") != std::string::npos);
  CHECK(html.find("alt=\"plots/cal_band.png\" src=\"data:image/png;base64,") != std::string::npos);
}

TEST_CASE("study: a steady base runs simulate for every value", "[cli][study]") {
  const fs::path dir = FreshDir("study_steady");
  fs::create_directories(dir);
  Json s = {{"format_version", 1},
            {"name", "steady"},
            {"base", {{"model", kSrc + "/models/ricardo-e6/engine.json"}, {"speed_rpm", 1500}}},
            {"designs",
             Json::array(
                 {{{"name", "fuel"},
                   {"sweep", {{"pointer", "/operating_point/fuel_mg"}, {"values", {10, 25}}}}}})}};
  std::ofstream(dir / "study.json") << s.dump(2);
  std::string err;
  REQUIRE(RunCli("study " + (dir / "study.json").string() + " --no-plot --out " +
                     (dir / "out").string(),
                 &err) == 0);
  INFO(err);
  const auto rows = Json::parse(Read(dir / "out" / "results.json"));
  REQUIRE(rows.size() == 2);
  // Each run is `idisim simulate` at the value: its summary echoes the fuel, and more fuel gives
  // more work.
  CHECK(rows[0].at("fuel_mg") == 10.0);
  CHECK(rows[1].at("speed_rpm") == 1500.0);
  CHECK(rows[1].at("imep_net_bar").get<double>() > rows[0].at("imep_net_bar").get<double>());
  CHECK(fs::exists(dir / "out" / "runs" / "fuel" / "25" / "trace.csv"));
  const std::string traces = Read(dir / "out" / "plots" / "fuel_traces.csv");
  CHECK(traces.rfind("10_theta_deg,10_p_main_bar,25_theta_deg,25_p_main_bar\n", 0) == 0);
  CHECK(fs::exists(dir / "out" / "plots" / "fuel_kpi.csv"));
}

TEST_CASE("study: a window on a figure no run has is a warning with the nearest figure",
          "[cli][study]") {
  const fs::path dir = FreshDir("study_window_typo");
  fs::create_directories(dir);
  Json s = {
      {"format_version", 1},
      {"name", "steady"},
      {"base", {{"model", kSrc + "/models/ricardo-e6/engine.json"}, {"speed_rpm", 1500}}},
      {"windows", {{"imep_net_bra", {5, 15}}, {"imep_net_bar", {5, 15}}}},
      {"designs",
       Json::array({{{"name", "fuel"},
                     {"sweep", {{"pointer", "/operating_point/fuel_mg"}, {"values", {25}}}}}})}};
  std::ofstream(dir / "study.json") << s.dump(2);
  std::string err;
  REQUIRE(RunCli("study " + (dir / "study.json").string() + " --no-plot --out " +
                     (dir / "out").string(),
                 &err) == 0);
  CHECK(err.find("warning: /windows/imep_net_bra: no run has the figure imep_net_bra (did you "
                 "mean imep_net_bar?); within_windows is false for every run") !=
        std::string::npos);
  const auto study = Json::parse(Read(dir / "out" / "study.json"));
  REQUIRE(study.at("warnings").size() == 1);
  const auto rows = Json::parse(Read(dir / "out" / "results.json"));
  CHECK(rows[0].at("within_windows") == false);
}

TEST_CASE("study: bad input exits 2 naming the file and pointer and writes nothing",
          "[cli][study]") {
  const fs::path dir = FreshDir("study_bad");
  auto check = [&](const Json& designs, const std::vector<std::string>& parts,
                   const std::string& flags = "") {
    const fs::path study = WriteStudy(dir, designs);
    std::string err;
    CHECK(RunCli("study " + study.string() + " " + flags + " --out " + (dir / "out").string(),
                 &err) == 2);
    for (const auto& p : parts) {
      INFO(err);
      CHECK(err.find(p) != std::string::npos);
    }
    CHECK_FALSE(fs::exists(dir / "out"));
  };
  // An unknown pointer (in neither the scenario nor the model): found before any run.
  check(Json::array({{{"name", "d"},
                      {"sweep", {{"pointer", "/geometry/compression_rati"}, {"values", {18}}}}}}),
        {"study.json: /designs/0/sweep (value 0), run d/18:", "/geometry/compression_rati",
         "no such key"});
  // A value outside its range, in the second run of the design.
  check(Json::array({{{"name", "d"},
                      {"sweep", {{"pointer", "/load/final_fraction"}, {"values", {0.5, 7}}}}}}),
        {"/designs/0/sweep (value 1), run d/7:", "/load/final_fraction"});
  // An empty design.
  check(
      Json::array({{{"name", "d"},
                    {"sweep", {{"pointer", "/load/final_fraction"}, {"values", Json::array()}}}}}),
      {"/designs/0/sweep: empty design"});
  // More runs than the limit without --yes.
  check(Json::array({{{"name", "d"},
                      {"sweep",
                       {{"pointer", "/governor/servo_B"},
                        {"range", {{"from", 0.4}, {"to", 0.5}, {"count", 11}}}}}}}),
        {"11 runs, more than the limit of 10; give --yes"}, "--max-runs 10");
}

TEST_CASE("study on a full disk: its own outputs all or nothing, the complete runs resumed",
          "[cli][study]") {
  // A 3 MB tmpfs holds about ten of the twelve runs (260 kB of trace each): the last runs fail
  // to write, and so do the study's tables. Needs the right to mount (the tests run as root in
  // CI's container); skipped otherwise.
  const fs::path dir = FreshDir("study_full_disk");
  const fs::path disk = dir / "disk";
  fs::create_directories(disk);
  if (std::system(("mount -t tmpfs -o size=3m tmpfs " + disk.string() + " 2>/dev/null").c_str()) !=
      0) {
    WARN("cannot mount a tmpfs here: the full-disk study test is skipped");
    return;
  }
  struct Unmount {
    fs::path p;
    ~Unmount() { (void)std::system(("umount " + p.string()).c_str()); }
  } unmount{disk};
  Json values = Json::array();
  for (int f = 10; f <= 32; f += 2) values.push_back(f);
  const Json study = {
      {"format_version", 1},
      {"name", "full disk"},
      {"base", {{"model", kSrc + "/models/ricardo-e6/engine.json"}}},
      {"designs",
       {{{"name", "sweep"},
         {"sweep", {{"pointer", "/operating_point/fuel_mg"}, {"values", values}}}}}}};
  const fs::path file = dir / "study.json";
  std::ofstream(file) << study.dump(2);
  const fs::path out = disk / "out";
  std::string err;
  CHECK(RunCli("study " + file.string() + " --no-plot -j 2 --out " + out.string(), &err) == 2);
  CHECK_THAT(err, Catch::Contains("No space left on device"));
  CHECK_THAT(err, Catch::Contains("the study's tables, plots and report were not written"));
  CHECK_THAT(err, Catch::Contains("run the study again to resume them"));
  for (const char* f : {"results.csv", "results.json", "study.json", "report.html", "plots"})
    CHECK_FALSE(fs::exists(out / f));
  // No stage, temporary or half-moved run folder; every run folder has its record.
  int complete = 0, runs = 0;
  for (const auto& e : fs::recursive_directory_iterator(disk)) {
    const std::string name = e.path().filename().string();
    INFO(e.path());
    CHECK(name.find(".part-") == std::string::npos);
    CHECK(name.find(".old-") == std::string::npos);
    CHECK(name.find("idisim-stage") == std::string::npos);
    CHECK(name.find(".tmp.") == std::string::npos);
  }
  for (const auto& e : fs::directory_iterator(out / "runs" / "sweep")) {
    ++runs;
    REQUIRE(fs::is_regular_file(e.path() / "run.json"));
    const Json rj = Json::parse(Read(e.path() / "run.json"));
    if (rj.at("status") == "complete") {
      ++complete;
      CHECK(fs::is_regular_file(e.path() / "summary.json"));
    }
  }
  CHECK(runs == 12);
  CHECK(complete >= 1);
  CHECK(complete < 12);
  // With room again, the study resumes the complete runs and ends as on a roomy disk.
  REQUIRE(std::system(("mount -o remount,size=64m " + disk.string()).c_str()) == 0);
  CHECK(RunCli("study " + file.string() + " --no-plot -j 2 --out " + out.string(), &err) == 0);
  CHECK_THAT(err, Catch::Contains("(" + std::to_string(complete) + " resumed, 0 failed)"));
  const fs::path ref = dir / "reference";
  REQUIRE(RunCli("study " + file.string() + " --no-plot -j 2 --out " + ref.string(), &err) == 0);
  CHECK(Read(out / "results.csv") == Read(ref / "results.csv"));
}
