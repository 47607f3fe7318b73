// Subcommand registration for the idisim command line (CLI11).
// SPDX-License-Identifier: MIT
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

#include "core/errors.h"

namespace idisim::cli {

/// Each Register* adds a subcommand to `app` and returns the function that runs it (returns the
/// process exit code) once parsing succeeded.
using Runner = std::function<int()>;
Runner RegisterSimulate(CLI::App& app);
Runner RegisterBench(CLI::App& app);
Runner RegisterSynthesize(CLI::App& app);    // cli/synthesize.cpp (calibration issue)
Runner RegisterCalibrate(CLI::App& app);     // cli/calibrate.cpp (calibration issue)
Runner RegisterTransient(CLI::App& app);     // cli/transient.cpp
Runner RegisterFitGovernor(CLI::App& app);   // cli/fit_governor.cpp
Runner RegisterModelFields(CLI::App& app);   // cli/model_fields.cpp
Runner RegisterConvertModel(CLI::App& app);  // cli/convert_model.cpp
Runner RegisterAnalyze(CLI::App& app);       // cli/analyze.cpp (issue 14)
Runner RegisterStudy(CLI::App& app);         // cli/study.cpp (issue 15)
Runner RegisterValidate(CLI::App& app);      // cli/validate.cpp (issue 13)
Runner RegisterInit(CLI::App& app);          // cli/init.cpp (issue 13)
Runner RegisterSchema(CLI::App& app);        // cli/schema.cpp (issue 13)

/// Throws ConfigError if a --set item sets `pointer`, which the flag `flag` (given) also sets: one
/// would silently win over the other.
inline void RefuseFlagAndSet(const std::vector<std::string>& sets, const std::string& pointer,
                             const std::string& flag) {
  for (const std::string& item : sets) {
    const std::string ptr = item.substr(0, item.find('='));
    if (ptr == pointer)
      throw ConfigError(flag + " and --set " + item + " both set " + pointer +
                        "; give one of them");
  }
}

}  // namespace idisim::cli
