// idisim command line: simulate, bench, synthesize, calibrate, transient.
// SPDX-License-Identifier: MIT
#include <cstdio>
#include <exception>
#include <map>
#include <string>

#include "cli/commands.h"
#include "core/errors.h"

int main(int argc, char** argv) {
  CLI::App app{"idisim: IDI diesel cycle model, calibration and transient toolkit"};
  app.set_version_flag("--version", std::string(IDISIM_VERSION) + " (" IDISIM_GIT_REVISION ")");
  app.require_subcommand(1);
  std::map<std::string, idisim::cli::Runner> runners;
  runners["simulate"] = idisim::cli::RegisterSimulate(app);
  runners["bench"] = idisim::cli::RegisterBench(app);
  runners["synthesize"] = idisim::cli::RegisterSynthesize(app);
  runners["calibrate"] = idisim::cli::RegisterCalibrate(app);
  runners["transient"] = idisim::cli::RegisterTransient(app);
  runners["fit-governor"] = idisim::cli::RegisterFitGovernor(app);
  runners["model-fields"] = idisim::cli::RegisterModelFields(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    for (auto* sub : app.get_subcommands()) return runners.at(sub->get_name())();
  } catch (const idisim::Error& e) {
    std::fprintf(stderr, "idisim: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "idisim: internal error: %s\n", e.what());
    return 70;
  }
  return 1;
}
