// End-to-end check of `idisim fit-governor --model`: the fit runs on the given model and the
// fitted model keeps that model's provenance plus a record of the fit.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

namespace fs = std::filesystem;

TEST_CASE("fit-governor on a given model writes a fitted model with provenance",
          "[cli][governor]") {
  const std::string src = IDISIM_SOURCE_DIR;
  const fs::path dir = fs::temp_directory_path() / "idisim_fitgov_cli";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // A model with a provenance block of its own (as a calibration writes it).
  nlohmann::ordered_json m;
  std::ifstream(src + "/models/ricardo-e6/engine.json") >> m;
  m["provenance"] = {{"tool", "test"}, {"note", "stands for a calibration"}};
  const fs::path model = dir / "calibrated.json";
  std::ofstream(model) << m.dump(2);
  const fs::path out = dir / "out";
  const std::string cmd = std::string(IDISIM_BINARY) + " fit-governor " + src +
                          "/calibration/ricardo-e6/governor.json --set /solver/max_iterations=1"
                          " --model " +
                          model.string() + " --out " + out.string() + " 2> " +
                          (dir / "err.txt").string();
  REQUIRE(std::system(cmd.c_str()) == 0);
  nlohmann::json fitted;
  std::ifstream(out / "engine.json") >> fitted;
  CHECK(fitted["provenance"]["tool"] == "test");
  REQUIRE(fitted["provenance"].contains("governor_fit"));
  CHECK(fitted["provenance"]["governor_fit"]["fitted"].contains("/governor/servo_B"));
  CHECK(fitted["governor"]["servo_B"] ==
        fitted["provenance"]["governor_fit"]["fitted"]["/governor/servo_B"]);
  nlohmann::json report;
  std::ifstream(out / "governor_fit.json") >> report;
  CHECK(report["iterations"].get<int>() <= 2);  // Ceres counts the initial evaluation
  // Each target says whether it is within value ± tolerance, on stderr too.
  std::ifstream err_in(dir / "err.txt");
  const std::string err((std::istreambuf_iterator<char>(err_in)), std::istreambuf_iterator<char>());
  for (const auto& [name, t] : report["targets"].items()) {
    INFO(name);
    const double v = t["achieved"].get<double>(), c = t["target"].get<double>(),
                 tol = t["tolerance"].get<double>();
    CHECK(t["within_tolerance"].get<bool>() == (std::fabs(v - c) <= tol));
    CHECK(err.find(name) != std::string::npos);
  }
  CHECK((err.find("within") != std::string::npos || err.find("OUTSIDE") != std::string::npos));
}
