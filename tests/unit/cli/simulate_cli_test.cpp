// End-to-end checks of `idisim simulate`: outputs, and bad input that must leave no output.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "io/files.h"
#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::test::FreshDir;
using idisim::test::RunCli;

namespace {

std::string Model() { return std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json"; }

}  // namespace

TEST_CASE("simulate writes summary, trace and plot script", "[cli]") {
  const fs::path out = FreshDir("simulate_ok");
  std::string err;
  REQUIRE(RunCli("simulate " + Model() + " --no-plot --out " + out.string(), &err) == 0);
  REQUIRE(fs::exists(out / "summary.json"));
  REQUIRE(fs::exists(out / "trace.csv"));
  std::ifstream f(out / "summary.json");
  const auto j = nlohmann::json::parse(f);
  for (const char* key :
       {"imep_gross_bar", "imep_net_bar", "bmep_bar", "fmep_bar", "pmax_main_bar", "pmax_main_deg",
        "pmax_pre_bar", "pmax_pre_deg", "ca50_deg", "indicated_efficiency", "bsfc_g_kwh",
        "volumetric_efficiency", "trapped_mass_mg", "cycles_to_converge", "cycles_simulated",
        "timing", "inputs"})
    CHECK(j.contains(key));
  CHECK(j["status"] == "converged");
  CHECK(j["imep_net_bar"].get<double>() > 5.0);
  // Trace covers −360…360 with units in the header.
  std::ifstream t(out / "trace.csv");
  std::string header;
  std::getline(t, header);
  CHECK(header.rfind("theta_deg,v_main_cm3,p_main_bar,p_pre_bar", 0) == 0);
  std::string line, first, last;
  std::getline(t, first);
  while (std::getline(t, line)) last = line;
  CHECK(std::stod(first.substr(0, first.find(','))) == Approx(-360.0).margin(1.01));
  CHECK(std::stod(last.substr(0, last.find(','))) == Approx(360.0).margin(1.01));
}

TEST_CASE("simulate motored with --fuel-mg 0 has no CA50", "[cli]") {
  const fs::path out = FreshDir("simulate_motored");
  std::string err;
  REQUIRE(RunCli("simulate " + Model() + " --fuel-mg 0 --no-plot --out " + out.string(), &err) ==
          0);
  std::ifstream f(out / "summary.json");
  const auto j = nlohmann::json::parse(f);
  CHECK(j["ca50_deg"].is_null());
  CHECK(j["pmax_main_bar"].get<double>() > 40.0);
  CHECK(j["pmax_main_bar"].get<double>() < 80.0);
}

TEST_CASE(
    "simulate takes error-controlled steps when the model asks, and --fixed-steps keeps the "
    "grid",
    "[cli][adaptive]") {
  auto run = [](const std::string& name, const std::string& flags) {
    const fs::path out = FreshDir(name);
    std::string err;
    REQUIRE(RunCli("simulate " + Model() + " --set /numerics/step_tolerance=1e-4 --no-plot " +
                       flags + " --out " + out.string(),
                   &err) == 0);
    std::ifstream f(out / "summary.json");
    return nlohmann::json::parse(f);
  };
  const auto a = run("simulate_adaptive", "");
  CHECK(a["integrator"].get<std::string>().find("error-controlled") != std::string::npos);
  CHECK(a["step_tolerance"] == 1e-4);
  CHECK(a["steps_per_cycle"].get<int>() > 100);
  CHECK(a["steps_per_cycle"].get<int>() < 930);
  CHECK(a["steps_rejected_per_cycle"].get<int>() >= 0);
  const auto f = run("simulate_fixed_steps", "--fixed-steps");
  CHECK(f["integrator"].get<std::string>().find("fixed step") != std::string::npos);
  CHECK_FALSE(f.contains("steps_per_cycle"));
  // The same engine within the tolerance's accuracy, not the same numbers.
  CHECK(a["imep_net_bar"].get<double>() == Approx(f["imep_net_bar"].get<double>()).epsilon(3e-3));
  CHECK(a["imep_net_bar"].get<double>() != f["imep_net_bar"].get<double>());
}

TEST_CASE("bad input gives a clear error and writes no output", "[cli]") {
  struct Case {
    std::string args, must_contain;
  };
  const fs::path broken = idisim::test::ScratchPath("cli_broken.json");
  std::ofstream(broken) << "{\n  \"name\": \"x\",\n  \"geometry\": {\n}\n,}";
  const Case cases[] = {
      {"simulate " + broken.string(), "line"},
      {"simulate /nonexistent/model.json", "/nonexistent/model.json"},
      {"simulate " + Model() + " --set /geometry/bore_mm=-86", "/geometry/bore_mm"},
      {"simulate " + Model() + " --set /geometry/bore_cm=7", "/geometry/bore_cm"},
      {"simulate " + Model() + " --set /geometry/bore_mm=nan", "/geometry/bore_mm"},
      {"simulate " + Model() + " --set /geometry/bore_mm=\"abc\"", "/geometry/bore_mm"},
      {"simulate " + Model() + " --speed-rpm -5", "speed_rpm > 0 (value from --speed-rpm -5)"},
      {"simulate " + Model() + " --set geometry/bore_mm=70", "geometry/bore_mm"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const fs::path out = FreshDir("simulate_bad" + std::to_string(i++));
    std::string err;
    INFO(c.args);
    const int rc = RunCli(c.args + " --out " + out.string(), &err);
    CHECK(rc == 2);
    CHECK_THAT(err, Catch::Contains(c.must_contain));
    CHECK_FALSE(fs::exists(out));
  }
}

TEST_CASE("command-line errors exit 2 and an unknown command is named", "[cli]") {
  std::string err;
  CHECK(RunCli("nosuchcmd", &err) == 2);
  CHECK_THAT(err, Catch::Contains("unknown command \"nosuchcmd\""));
  CHECK_THAT(err, Catch::Contains("simulate"));
  CHECK(RunCli("simulate " + Model(), &err) == 2);  // --out missing
  CHECK_THAT(err, Catch::Contains("--out is required"));
  CHECK(RunCli("simulate " + Model() + " --speed-rpm abc --out /tmp/x", &err) == 2);
  CHECK(RunCli("bench " + Model() + " --cycles 0", &err) == 2);
  CHECK(RunCli("simulate --help", &err) == 0);
}

TEST_CASE("a diverged cycle exits 3: summary of nulls, no trace or plot (nor old ones)", "[cli]") {
  const fs::path out = FreshDir("simulate_diverged");
  fs::create_directories(out);
  for (const char* f : {"trace.csv", "cycle.png", "cycle.gp", "pv.png", "pv.gp"})
    std::ofstream(out / f) << "old";
  std::string err;
  REQUIRE(RunCli("simulate " + Model() +
                     " --set /numerics/step_deg=5 --set /numerics/coarse_step_deg=5 --out " +
                     out.string(),
                 &err) == 3);
  CHECK_THAT(err, Catch::Contains("diverged"));
  nlohmann::json j;
  std::ifstream(out / "summary.json") >> j;
  CHECK(j["status"] == "diverged");
  for (const char* k :
       {"imep_net_bar", "imep_gross_bar", "bmep_bar", "pmax_main_bar", "pmax_pre_bar",
        "indicated_efficiency", "trapped_mass_mg", "volumetric_efficiency", "cycles_to_converge"}) {
    INFO(k);
    CHECK(j[k].is_null());
  }
  for (const char* f : {"trace.csv", "cycle.png", "cycle.gp", "pv.png", "pv.gp"}) {
    INFO(f);
    CHECK_FALSE(fs::exists(out / f));
  }
  CHECK(RunCli("bench " + Model() +
                   " --set /numerics/step_deg=5 --set /numerics/coarse_step_deg=5 --cycles 5",
               &err) == 3);
  CHECK_THAT(err, Catch::Contains("nothing to time"));
}

TEST_CASE("the version flag names the git revision of the build", "[cli]") {
  const std::string src = IDISIM_SOURCE_DIR;
  const std::string override_rev = IDISIM_GIT_REVISION_OVERRIDE;  // -DIDISIM_GIT_REVISION=...
  if (!override_rev.empty()) {
    std::string out;
    const fs::path log = idisim::test::ScratchPath("git_rev_override.txt");
    REQUIRE(std::system((std::string(IDISIM_BINARY) + " --version > " + log.string()).c_str()) ==
            0);
    std::getline(std::ifstream(log) >> std::ws, out);
    CHECK_THAT(out, Catch::Contains("(" + override_rev + ")"));
    return;
  }
  const fs::path log = idisim::test::ScratchPath("git_rev.txt");
  // Only in a checkout whose top level is the source tree (as cmake/git_revision.cmake requires).
  const std::string git = "cd " + src + " && p=$(git rev-parse --show-prefix 2>/dev/null) && " +
                          "[ -z \"$p\" ] && git rev-parse --short=12 HEAD > " + log.string() +
                          " 2>/dev/null";
  if (std::system(git.c_str()) != 0) {
    WARN("not a git checkout: skipped");
    return;
  }
  std::string rev;
  std::ifstream(log) >> rev;
  const std::string ver = "cd " + src + " && " + IDISIM_BINARY + " --version > " + log.string();
  REQUIRE(std::system(ver.c_str()) == 0);
  std::string line;
  std::getline(std::ifstream(log) >> std::ws, line);
  // "idisim 0.1.0 (<12 hex>[-dirty])": a real commit of this checkout, not "unknown".
  const auto open = line.find('('), close = line.find_first_of("-)", open);
  REQUIRE(open != std::string::npos);
  const std::string built = line.substr(open + 1, close - open - 1);
  REQUIRE(built.size() == 12);
  const std::string is_commit = "cd " + src + " && git cat-file -e " + built + "^{commit}";
  CHECK(std::system(is_commit.c_str()) == 0);
  if (built != rev) {
    // Committed after the last build: the binary is older than HEAD (a fresh build, as in CI,
    // carries HEAD itself).
    const std::string ancestor =
        "cd " + src + " && git merge-base --is-ancestor " + built + " HEAD";
    CHECK(std::system(ancestor.c_str()) == 0);
    WARN("the binary was built at " << built << ", HEAD is " << rev << ": rebuild");
  }
}

TEST_CASE("a DI engine reports no prechamber pressure", "[cli]") {
  const std::string di = std::string(IDISIM_SOURCE_DIR) + "/models/di-example/engine.json";
  const fs::path out = FreshDir("simulate_di");
  std::string err;
  REQUIRE(RunCli("simulate " + di + " --no-plot --out " + out.string(), &err) == 0);
  nlohmann::json j;
  std::ifstream(out / "summary.json") >> j;
  CHECK(j["pmax_main_bar"].get<double>() > 50);
  CHECK(j["pmax_pre_bar"].is_null());
  CHECK(j["pmax_pre_deg"].is_null());
}

TEST_CASE("simulate warns when the cycle does not ignite or burns incompletely by EVO", "[cli]") {
  // Injection far too late (static 40 deg ATDC, dynamic start 58 deg ATDC, in the expansion):
  // the charge does not ignite.
  const fs::path out = FreshDir("simulate_late");
  std::string err;
  REQUIRE(RunCli("simulate " + Model() +
                     " --fuel-mg 30 --set /injection/static_timing_deg_btdc=-40 --no-plot --out " +
                     out.string(),
                 &err) == 0);
  nlohmann::json j;
  std::ifstream(out / "summary.json") >> j;
  CHECK(j["combustion_efficiency_evo"].get<double>() < 0.05);
  REQUIRE(j["warnings"].size() == 1);
  CHECK_THAT(j["warnings"][0].get<std::string>(), Catch::Contains("the cycle did not ignite"));
  CHECK_THAT(err, Catch::Contains("warning: the cycle did not ignite"));
  // Motored: no fuel, nothing to burn, no warning.
  const fs::path motored = FreshDir("simulate_motored_quiet");
  REQUIRE(RunCli("simulate " + Model() + " --fuel-mg 0 --no-plot --out " + motored.string(),
                 &err) == 0);
  nlohmann::json m;
  std::ifstream(motored / "summary.json") >> m;
  CHECK(m["combustion_efficiency_evo"].is_null());
  CHECK(m["warnings"].empty());
}

TEST_CASE("simulate warns when the fuel exceeds what the air can burn", "[cli]") {
  const fs::path out = FreshDir("simulate_rich");
  std::string err;
  // At 33 times full-load fuel the cycle does not close its energy to 1 % on the default grid
  // (4 %): a failed run (exit 3, issue 30 item 6) whose summary still carries the warnings.
  REQUIRE(RunCli("simulate " + Model() + " --fuel-mg 1000 --no-plot --out " + out.string(), &err) ==
          3);
  CHECK_THAT(err, Catch::Contains("physically impossible result: energy not closed"));
  nlohmann::json j;
  std::ifstream(out / "summary.json") >> j;
  CHECK(j["status"] == "implausible");
  CHECK_THAT(j["invariant_violated"].get<std::string>(), Catch::Contains("energy closure"));
  CHECK(j["equivalence_ratio"].get<double>() > 10);
  // The air burns a fraction of the fuel: the rich mixture and the incomplete combustion.
  REQUIRE(j["warnings"].size() == 2);
  CHECK_THAT(j["warnings"][0].get<std::string>(), Catch::Contains("richer than stoichiometric"));
  CHECK_THAT(j["warnings"][1].get<std::string>(), Catch::Contains("combustion efficiency at EVO") ||
                                                      Catch::Contains("the cycle did not ignite"));
  CHECK_THAT(err, Catch::Contains("warning: fuel-air equivalence ratio"));
  // Full load is lean (IDI smoke limit) and warns about nothing.
  const fs::path full = FreshDir("simulate_full");
  REQUIRE(RunCli("simulate " + Model() + " --fuel-mg 30 --no-plot --out " + full.string(), &err) ==
          0);
  nlohmann::json f;
  std::ifstream(full / "summary.json") >> f;
  CHECK(f["equivalence_ratio"].get<double>() == Approx(0.78).margin(0.05));
  for (const auto& w : f["warnings"])
    CHECK_THAT(w.get<std::string>(), !Catch::Contains("richer than stoichiometric"));
}

TEST_CASE("simulate takes a model name that looks like a plot placeholder", "[cli]") {
  // Was exit 70 (an internal invariant of the template filler) with partial output.
  const fs::path out = FreshDir("simulate_placeholder_name");
  std::string err;
  REQUIRE(RunCli("simulate " + Model() + " --set '/name=\"%PRE_P% %PRE_PMAX% %TITLE%\"' --out " +
                     out.string(),
                 &err) == 0);
  std::ifstream gp(out / "cycle.gp");
  const std::string script((std::istreambuf_iterator<char>(gp)), std::istreambuf_iterator<char>());
  CHECK_THAT(script, Catch::Contains("%PRE_P% %PRE_PMAX% %TITLE%"));
  CHECK(fs::exists(out / "summary.json"));
}

TEST_CASE("simulate's plot scripts name the columns they plot", "[cli]") {
  // By name, not position (issue 26 item 4): a column added to trace.csv cannot move a curve.
  const fs::path out = FreshDir("simulate_named_columns");
  std::string err;
  REQUIRE(RunCli("simulate " + Model() + " --out " + out.string(), &err) == 0);
  for (const char* f : {"cycle.gp", "pv.gp"}) {
    std::ifstream gp(out / f);
    const std::string script((std::istreambuf_iterator<char>(gp)), {});
    INFO(f);
    CHECK_THAT(script,
               Catch::Contains("using \"theta_deg\"") || Catch::Contains("using \"v_main_cm3\""));
    CHECK_FALSE(std::regex_search(script, std::regex("using [0-9]")));
  }
}

TEST_CASE("simulate transient and synthesize refuse to write over the file they read", "[cli]") {
  // A model named summary.json in --out, a model given as synthesize's --out or as its set file:
  // exit 2, the file untouched.
  const fs::path dir = FreshDir("overwrite_input");
  fs::create_directories(dir);
  const fs::path model = dir / "summary.json";
  fs::copy_file(Model(), model);
  const auto size = fs::file_size(model);
  std::string err;
  CHECK(RunCli("simulate " + model.string() + " --no-plot --out " + dir.string(), &err) == 2);
  CHECK_THAT(err, Catch::Contains("summary.json: is the model") &&
                      Catch::Contains("choose another --out"));
  CHECK(RunCli("transient models/ricardo-e6/scenarios/nominal.json --model " + model.string() +
                   " --no-plot --out " + dir.string(),
               &err) == 2);
  CHECK_THAT(err, Catch::Contains("summary.json: is the model"));
  CHECK(RunCli("synthesize " + model.string() + " --speed-rpm 1500 --fuel-mg 10 --out " +
                   model.string(),
               &err) == 2);
  CHECK_THAT(err, Catch::Contains("is the model"));
  const fs::path as_set = dir / "o.set.json";
  fs::copy_file(Model(), as_set);
  CHECK(RunCli("synthesize " + as_set.string() + " --speed-rpm 1500 --fuel-mg 10 --out " +
                   (dir / "o.csv").string(),
               &err) == 2);
  CHECK_THAT(err, Catch::Contains("o.set.json: is the model"));
  CHECK_FALSE(fs::exists(dir / "o.csv"));
  CHECK(fs::file_size(model) == size);
  CHECK(fs::file_size(as_set) == fs::file_size(Model()));
}

TEST_CASE("synthesize on a full disk writes neither file", "[cli]") {
  // A file-size limit stands for a disk that fills between the two files (the write fails with
  // EFBIG; SIGXFSZ ignored): a one-cycle trace of 3.4 kB fits in 6 kB, its set file (10 kB, a
  // long description carried in its overrides) does not. Exit 2 naming the file; neither the
  // trace, nor its set file, nor a temporary is left (before, the trace stayed without its set).
  const fs::path dir = FreshDir("synthesize_full_disk");
  fs::create_directories(dir);
  const std::string log = (dir / "stderr").string();
  const std::string cmd = std::string("cd ") + IDISIM_SOURCE_DIR +
                          " && trap '' XFSZ && ulimit -f 12 && " + IDISIM_BINARY +
                          " synthesize models/ricardo-e6/engine.json --speed-rpm 1500 --fuel-mg 20"
                          " --cycles 1 --resolution-deg 4 --set '/description=\"" +
                          std::string(8000, 'a') + "\"' --out " + (dir / "t.csv").string() +
                          " 2> " + log;
  const int rc = std::system(cmd.c_str());
  std::ifstream in(log);
  const std::string err((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  INFO(err.substr(0, 400));
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 2);
  CHECK_THAT(err, Catch::Contains("t.set.json"));
  std::size_t entries = 0;
  for (const auto& e : fs::directory_iterator(dir)) entries += e.path().filename() != "stderr";
  CHECK(entries == 0);
}

TEST_CASE("simulate refuses an --out that another run is writing into", "[cli]") {
  // The lock of io::OutputStage: held here as a running simulate would hold it.
  const std::filesystem::path out = FreshDir("simulate_busy_out");
  idisim::io::OutputStage running(out.string());
  std::string err;
  CHECK(RunCli("simulate models/ricardo-e6/engine.json --no-plot --out " + out.string(), &err) ==
        2);
  CHECK(err.find("another idisim run is writing into it") != std::string::npos);
  CHECK_FALSE(std::filesystem::exists(out));  // the refused run wrote nothing
}

TEST_CASE("a run refused after its stage was made leaves no stage or lock behind", "[cli]") {
  // The model is named summary.json inside --out: refused after the output stage was set up
  // (inside the existing --out), which must then be gone again.
  const std::filesystem::path out = FreshDir("simulate_refused_stage");
  std::filesystem::create_directories(out);
  std::filesystem::copy_file(std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json",
                             out / "summary.json");
  std::string err;
  CHECK(RunCli("simulate " + (out / "summary.json").string() + " --no-plot --out " + out.string(),
               &err) == 2);
  CHECK(err.find("this run reads") != std::string::npos);
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(out)) {
    INFO(e.path());
    CHECK(e.path().filename() == "summary.json");
    ++entries;
  }
  CHECK(entries == 1);
}
