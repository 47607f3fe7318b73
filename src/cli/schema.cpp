// `idisim schema`: the JSON Schemas of the input files, generated from the loaders' own tables
// (io/schema.h, docs/schema/README.md).
// SPDX-License-Identifier: MIT
#include "io/schema.h"

#include <cstdio>
#include <memory>
#include <string>

#include "cli/commands.h"
#include "core/errors.h"
#include "io/files.h"

namespace idisim::cli {

Runner RegisterSchema(CLI::App& app) {
  struct Opts {
    std::string kind, out;
    bool keys = false;
  };
  auto o = std::make_shared<Opts>();
  std::string kinds;
  for (const std::string& k : io::SchemaKinds()) kinds += (kinds.empty() ? "" : ", ") + k;
  auto* cmd = app.add_subcommand(
      "schema", "JSON Schema (draft 2020-12) of an input file kind, from the loaders' own tables");
  cmd->add_option("kind", o->kind, "file kind: " + kinds + " (printed on stdout)");
  cmd->add_option("--out", o->out,
                  "write every kind's schema into this directory as KIND.schema.json");
  cmd->add_flag("--keys", o->keys,
                "print the kind's key table (Markdown, as in docs/) instead of its schema");
  return [o, kinds]() -> int {
    if (o->keys) {
      if (o->kind.empty() || !o->out.empty())
        throw ConfigError("idisim schema --keys: give one KIND and no --out");
      const std::string text = io::KeyTableFor(o->kind);
      std::fwrite(text.data(), 1, text.size(), stdout);
      return 0;
    }
    if (o->kind.empty() == o->out.empty())
      throw ConfigError("idisim schema: give a KIND (" + kinds +
                        ") to print one schema, or --out DIR to write all of them");
    if (!o->kind.empty()) {
      const std::string text = io::JsonSchemaFor(o->kind).dump(2) + "\n";
      std::fwrite(text.data(), 1, text.size(), stdout);
      return 0;
    }
    // All schemas first (a generator error writes nothing), then staged into --out.
    std::vector<std::pair<std::string, std::string>> files;
    for (const std::string& k : io::SchemaKinds())
      files.emplace_back(io::SchemaFileName(k), io::JsonSchemaFor(k).dump(2) + "\n");
    io::OutputStage stage(o->out);
    for (const auto& [name, text] : files) io::WriteFileAtomic(stage.dir() + name, text);
    stage.Commit();
    std::fprintf(stderr, "idisim schema: wrote %zu schemas to %s\n", files.size(),
                 stage.final_dir().c_str());
    return 0;
  };
}

}  // namespace idisim::cli
