// Tests of io/outputs: CSV formatting and the optional gnuplot call.
// SPDX-License-Identifier: MIT
#include "io/outputs.h"

#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>

#include "io/calibration_report.h"
#include "io/files.h"

namespace {
namespace fs = std::filesystem;
using Catch::Contains;
}  // namespace

TEST_CASE("CsvTable formats deterministically with %.9g, NaN as an empty cell", "[io][outputs]") {
  idisim::io::CsvTable t({"theta_deg", "p_main_bar", "T_main_K"});
  t.AddRow({-180.0, 1.013, 298.15});
  t.AddRow({0.25, 1.0 / 3.0, 1e-12});
  t.AddRow({-0.0, 123456789012.0, std::numeric_limits<double>::quiet_NaN()});
  REQUIRE(t.num_rows() == 3);
  REQUIRE(t.at(1, 1) == 1.0 / 3.0);
  REQUIRE(t.ToString() ==
          "theta_deg,p_main_bar,T_main_K\n"
          "-180,1.013,298.15\n"
          "0.25,0.333333333,1e-12\n"
          "-0,1.23456789e+11,\n");
  idisim::io::CsvTable empty({"x_m"});
  REQUIRE(empty.ToString() == "x_m\n");
}

TEST_CASE("CsvTable checks its invariants", "[io][outputs]") {
  idisim::io::CsvTable t({"a_m", "b_s"});
  REQUIRE_THROWS_AS(t.AddRow({1.0}), std::logic_error);
  REQUIRE_THROWS_AS(t.AddRow({1.0, 2.0, 3.0}), std::logic_error);
  REQUIRE_THROWS_AS(t.at(0, 0), std::logic_error);
  REQUIRE_THROWS_AS(idisim::io::CsvTable({}), std::logic_error);
  REQUIRE_THROWS_AS(idisim::io::CsvTable({"a,b"}), std::logic_error);
  REQUIRE_THROWS_AS(idisim::io::CsvTable({"a", "a"}), std::logic_error);
  REQUIRE_THROWS_AS(idisim::io::CsvTable({""}), std::logic_error);
}

TEST_CASE("RunGnuplot returns a warning instead of throwing", "[io][outputs]") {
  const fs::path dir =
      fs::temp_directory_path() / ("idisim_outputs_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  REQUIRE_THAT(idisim::io::RunGnuplot((dir / "missing.gp").string()), Contains("not found"));
  const std::string ok = (dir / "ok.gp").string();
  idisim::io::WriteFileAtomic(ok, "a = 1\n");
  const std::string msg = idisim::io::RunGnuplot(ok);
  if (msg.find("gnuplot not found") == std::string::npos) {
    REQUIRE(msg.empty());
    const std::string bad = (dir / "bad.gp").string();
    idisim::io::WriteFileAtomic(bad, "set print '/dev/null'\nthis_is_not_a_command\n");
    REQUIRE_THAT(idisim::io::RunGnuplot(bad), Contains("gnuplot failed on " + bad));
  }
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST_CASE("GnuplotQuoted doubles quotes and flattens line breaks", "[io][outputs]") {
  using idisim::io::GnuplotQuoted;
  CHECK(GnuplotQuoted("E6 'quoted'") == "'E6 ''quoted'''");
  CHECK(GnuplotQuoted("a\nb\r") == "'a b '");
  CHECK(GnuplotQuoted("") == "''");
}

TEST_CASE("WritePlot renames a finished picture and leaves nothing after a failure",
          "[io][outputs]") {
  const fs::path dir =
      fs::temp_directory_path() / ("idisim_writeplot_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string d = dir.string();
  idisim::io::WriteFileAtomic(d + "/probe.gp", "a = 1\n");
  if (idisim::io::RunGnuplot(d + "/probe.gp").find("gnuplot not found") != std::string::npos) {
    WARN("gnuplot not installed: skipped");
    return;
  }
  const std::string good = "set terminal pngcairo size 200,100\nset output 'p.png'\nset title " +
                           idisim::io::GnuplotQuoted("it's quoted") + "\nplot x\n";
  REQUIRE(idisim::io::WritePlot(d, "p.gp", good, "p.png").empty());
  CHECK(fs::file_size(dir / "p.png") > 0);
  CHECK(fs::exists(dir / "p.gp"));  // the script stays, writing p.png itself
  CHECK_FALSE(fs::exists(dir / "p.png.part"));
  CHECK_FALSE(fs::exists(dir / ".p.gp.run"));
  // A failing script: the earlier picture goes too (it would belong to another run).
  const std::string bad = "set terminal pngcairo\nset output 'p.png'\nplot this_is_undefined\n";
  CHECK_THAT(idisim::io::WritePlot(d, "p.gp", bad, "p.png"), Contains("gnuplot failed"));
  CHECK_FALSE(fs::exists(dir / "p.png"));
  CHECK_FALSE(fs::exists(dir / "p.png.part"));
  std::error_code ec;
  fs::remove_all(dir, ec);
}

TEST_CASE("FillTemplate replaces each placeholder of the template once, never inside a value",
          "[io][outputs]") {
  using idisim::io::FillTemplate;
  CHECK(FillTemplate("set title %TITLE%\nplot %PRE_P%", {{"%TITLE%", "'a'"}, {"%PRE_P%", "x"}}) ==
        "set title 'a'\nplot x");
  // A value that holds a placeholder (a model named "%PRE_P%") is taken as it is.
  CHECK(FillTemplate("set title %TITLE%\nplot %PRE_P%",
                     {{"%TITLE%", "'%PRE_P% %TITLE%'"}, {"%PRE_P%", ", 'f' using 1:4"}}) ==
        "set title '%PRE_P% %TITLE%'\nplot , 'f' using 1:4");
  // Order of the fields does not matter.
  CHECK(FillTemplate("%B%-%A%", {{"%A%", "1"}, {"%B%", "%A%"}}) == "%A%-1");
}

TEST_CASE("UniqueName gives every name once, also when a suffixed one is taken", "[io]") {
  std::map<std::string, int> used;
  CHECK(idisim::io::UniqueName("x", &used) == "x");
  CHECK(idisim::io::UniqueName("x_2", &used) == "x_2");
  CHECK(idisim::io::UniqueName("x", &used) == "x_3");  // x_2 is taken
  CHECK(idisim::io::UniqueName("x", &used) == "x_4");
  CHECK(idisim::io::UniqueName("y", &used) == "y");
  CHECK(idisim::io::UniqueName("y", &used) == "y_2");
}
