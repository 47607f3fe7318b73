// Helpers of the end-to-end CLI tests: a fresh output directory and a run of the idisim binary.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include "support/temp_dir.h"

namespace idisim::test {

/// An empty (removed) directory under the system temporary directory.
inline std::filesystem::path FreshDir(const std::string& name) {
  std::filesystem::path d = ScratchPath(name);
  std::filesystem::remove_all(d);
  return d;
}

/// The cells of one CSV line (no quoting in idisim's files); an empty last cell is kept.
inline std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::size_t start = 0;
  for (std::size_t comma; (comma = line.find(',', start)) != std::string::npos; start = comma + 1)
    cells.push_back(line.substr(start, comma - start));
  cells.push_back(line.substr(start));
  return cells;
}

/// Runs `idisim ARGS` from the source root and returns its exit status (-1 if it did not exit).
/// stderr goes to *err through a log named after the arguments, so that tests that ctest runs in
/// parallel do not share it.
inline int RunCli(const std::string& args, std::string* err) {
  const std::filesystem::path log =
      ScratchPath(std::to_string(std::hash<std::string>{}(args)) + ".stderr");
  const std::string cmd = std::string("cd ") + IDISIM_SOURCE_DIR + " && " + IDISIM_BINARY + " " +
                          args + " 2> " + log.string() + " > /dev/null";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(log);
  err->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace idisim::test
