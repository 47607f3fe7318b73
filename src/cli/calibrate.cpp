// `idisim calibrate`: placeholder until its issue lands (reports clearly that it is not available).
// SPDX-License-Identifier: MIT
#include "cli/commands.h"
#include "core/errors.h"

namespace idisim::cli {

Runner RegisterCalibrate(CLI::App& app) {
  auto* cmd = app.add_subcommand("calibrate", "(not yet available in this build)");
  cmd->allow_extras();
  return []() -> int { throw Error("idisim calibrate is not implemented yet in this version"); };
}

}  // namespace idisim::cli
