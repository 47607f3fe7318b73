// idisim command line: simulate, bench, synthesize, calibrate, transient, study, ...
// SPDX-License-Identifier: MIT
#include <cstdio>
#include <exception>
#include <map>
#include <string>

#include "cli/commands.h"
#include "core/errors.h"
#include "io/version.h"

int main(int argc, char** argv) {
  CLI::App app{"idisim: IDI diesel cycle model, calibration and transient toolkit"};
  app.set_version_flag("--version",
                       std::string(IDISIM_VERSION) + " (" + idisim::io::GitRevision() + ")");
  app.require_subcommand(1);
  std::map<std::string, idisim::cli::Runner> runners;
  runners["simulate"] = idisim::cli::RegisterSimulate(app);
  runners["bench"] = idisim::cli::RegisterBench(app);
  runners["synthesize"] = idisim::cli::RegisterSynthesize(app);
  runners["calibrate"] = idisim::cli::RegisterCalibrate(app);
  runners["transient"] = idisim::cli::RegisterTransient(app);
  runners["fit-targets"] = idisim::cli::RegisterFitGovernor(app);
  runners["model-fields"] = idisim::cli::RegisterModelFields(app);
  runners["convert-model"] = idisim::cli::RegisterConvertModel(app);
  runners["analyze"] = idisim::cli::RegisterAnalyze(app);
  runners["study"] = idisim::cli::RegisterStudy(app);
  runners["validate"] = idisim::cli::RegisterValidate(app);
  runners["init"] = idisim::cli::RegisterInit(app);
  runners["schema"] = idisim::cli::RegisterSchema(app);
  runners["diagnose"] = idisim::cli::RegisterDiagnose(app);
  runners["synthesize-speed"] = idisim::cli::RegisterSynthesizeSpeed(app);
  if (argc >= 2 && argv[1][0] != '-' && !runners.count(argv[1]) &&
      std::string(argv[1]) != "fit-governor") {  // the alias of fit-targets
    std::string names;
    for (const auto& r : runners) names += (names.empty() ? "" : ", ") + r.first;
    std::fprintf(stderr, "idisim: error: unknown command \"%s\" (commands: %s; see --help)\n",
                 argv[1], names.c_str());
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints the message (or the help); a command-line error is an input error (exit 2).
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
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
