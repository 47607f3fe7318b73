// Result writers: CSV tables, optional gnuplot rendering.
// SPDX-License-Identifier: MIT
#include "io/outputs.h"

#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <system_error>
#include <utility>

#include "core/console.h"
#include "core/errors.h"
#include "io/files.h"

namespace idisim::io {
namespace {

/// POSIX shell single-quoting.
std::string ShellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out.push_back(c);
    }
  }
  out.push_back('\'');
  return out;
}

}  // namespace

CsvTable::CsvTable(std::vector<std::string> columns) : columns_(std::move(columns)) {
  IDISIM_DEMAND(!columns_.empty());
  std::set<std::string> seen;
  for (const std::string& c : columns_) {
    IDISIM_DEMAND(!c.empty());
    IDISIM_DEMAND(c.find_first_of(",\"\r\n") == std::string::npos);
    IDISIM_DEMAND(seen.insert(c).second);
  }
}

void CsvTable::AddRow(const std::vector<double>& row) {
  IDISIM_DEMAND(row.size() == columns_.size());
  values_.insert(values_.end(), row.begin(), row.end());
}

double CsvTable::at(std::size_t row, std::size_t column) const {
  IDISIM_DEMAND(row < num_rows() && column < columns_.size());
  return values_[row * columns_.size() + column];
}

std::string CsvTable::ToString() const {
  std::string out;
  out.reserve(16 * (values_.size() + columns_.size()));
  for (std::size_t c = 0; c < columns_.size(); ++c) {
    if (c > 0) out.push_back(',');
    out += columns_[c];
  }
  out.push_back('\n');
  char buf[32];
  for (std::size_t i = 0; i < values_.size(); ++i) {
    // An undefined value (NaN, e.g. bsfc without brake work) is an empty cell: pandas and gnuplot
    // read it as missing, Excel as blank.
    if (std::isfinite(values_[i])) {
      std::snprintf(buf, sizeof buf, "%.9g", values_[i]);
      out += buf;
    }
    out.push_back((i + 1) % columns_.size() == 0 ? '\n' : ',');
  }
  return out;
}

std::string RunGnuplot(const std::string& script_path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(script_path, ec)) {
    return "plot script " + script_path + " not found; plot skipped";
  }
  if (std::system(nullptr) == 0)
    return "no command shell available; plot " + script_path + " skipped";
  if (std::system("command -v gnuplot >/dev/null 2>&1") != 0) {
    return "gnuplot not found on PATH; plot " + script_path + " skipped";
  }
  const fs::path p(script_path);
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
  const std::string cmd =
      "cd " + ShellQuote(dir) + " && gnuplot " + ShellQuote(p.filename().string()) + " </dev/null" +
      // gnuplot's messages go where this thread's do (a study's in-process run: its run.log)
      (ConsoleLogPath().empty() ? std::string() : " >>" + ShellQuote(ConsoleLogPath()) + " 2>&1");
  const int rc = std::system(cmd.c_str());
  if (rc == -1) return "could not start gnuplot for " + script_path;
  if (WIFEXITED(rc)) {
    const int status = WEXITSTATUS(rc);
    if (status == 0) return "";
    return "gnuplot failed on " + script_path + " (exit status " + std::to_string(status) + ")";
  }
  if (WIFSIGNALED(rc)) {
    return "gnuplot was killed by signal " + std::to_string(WTERMSIG(rc)) + " on " + script_path;
  }
  return "gnuplot failed on " + script_path;
}

std::string WritePlot(const std::string& dir, const std::string& script_name,
                      const std::string& script, const std::string& png_name) {
  namespace fs = std::filesystem;
  const std::string out_line = "set output '" + png_name + "'";
  const std::size_t at = script.find(out_line);
  if (at == std::string::npos)
    return "plot script " + script_name + " has no line \"" + out_line + "\"; plot skipped";
  const std::string part = png_name + ".part";
  std::string run = script;
  run.replace(at, out_line.size(), "set output '" + part + "'");
  WriteFileAtomic(dir + "/" + script_name, script);
  const std::string run_name = "." + script_name + ".run";
  WriteFileAtomic(dir + "/" + run_name, run);
  std::string warn = RunGnuplot(dir + "/" + run_name);
  for (auto k = warn.find(run_name); k != std::string::npos; k = warn.find(run_name, k))
    warn.replace(k, run_name.size(), script_name);  // name the script the user has
  std::error_code ec;
  fs::remove(dir + "/" + run_name, ec);
  if (warn.empty() && fs::is_regular_file(dir + "/" + part, ec) &&
      fs::file_size(dir + "/" + part, ec) > 0) {
    fs::rename(dir + "/" + part, dir + "/" + png_name, ec);
    if (!ec) return "";
    return "could not rename " + part + " to " + png_name + ": " + ec.message();
  }
  fs::remove(dir + "/" + part, ec);
  fs::remove(dir + "/" + png_name, ec);
  return warn.empty() ? "gnuplot wrote no picture for " + script_name : warn;
}

std::string FillTemplate(std::string text,
                         const std::vector<std::pair<std::string, std::string>>& fields) {
  // Every placeholder is located in the template itself (exactly once), then replaced from the
  // back: a value that contains a placeholder (a model named "%PRE_P%") is never scanned again.
  std::vector<std::pair<std::size_t, std::size_t>> at;  // (position, index into fields)
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const std::string& key = fields[k].first;
    const std::size_t pos = text.find(key);
    IDISIM_DEMAND(pos != std::string::npos && text.find(key, pos + 1) == std::string::npos);
    at.emplace_back(pos, k);
  }
  std::sort(at.begin(), at.end());
  for (auto it = at.rbegin(); it != at.rend(); ++it)
    text.replace(it->first, fields[it->second].first.size(), fields[it->second].second);
  return text;
}

std::string GnuplotQuoted(const std::string& text) {
  std::string s = "'";
  for (char c : text) {
    if (c == '\'') {
      s += "''";
    } else if (c == '\n' || c == '\r') {
      s += ' ';
    } else {
      s += c;
    }
  }
  return s + "'";
}

void RemoveStale(const std::string& dir, const std::vector<std::string>& names) {
  std::error_code ec;
  for (const auto& n : names) std::filesystem::remove(dir + "/" + n, ec);
}

}  // namespace idisim::io
