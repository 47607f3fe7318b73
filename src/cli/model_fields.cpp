// `idisim model-fields MODEL.json`: prints the Markdown table of every model-file key (the table
// of docs/model_file.md is generated with it).
// SPDX-License-Identifier: MIT
#include <cstdio>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "io/model_json.h"

namespace idisim::cli {

Runner RegisterModelFields(CLI::App& app) {
  auto model = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("model-fields", "print the table of model-file keys (Markdown)");
  cmd->add_option("model", *model, "model file whose values fill the table")->required();
  return [model]() -> int {
    const io::LoadedModel m = io::LoadModel(*model);
    std::fputs(io::ModelFieldsMarkdown(m.params).c_str(), stdout);
    return 0;
  };
}

}  // namespace idisim::cli
