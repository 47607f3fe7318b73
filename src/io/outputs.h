// Result writers: CSV tables with unit-suffixed column names, optional gnuplot rendering.
// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace idisim::io {

/// A numeric table written as CSV. Column names carry their unit (theta_deg, p_main_bar, ...).
/// Output is deterministic: a header line, then one line per row, values as printf("%.9g"),
/// separated by ',' and terminated by '\n'.
class CsvTable {
 public:
  /// Names must be non-empty, unique, and free of ',', '"', '\r' and '\n' (IDISIM_DEMAND).
  explicit CsvTable(std::vector<std::string> columns);

  /// Appends a row; its length must equal the number of columns (IDISIM_DEMAND).
  void AddRow(const std::vector<double>& row);

  const std::vector<std::string>& columns() const { return columns_; }
  std::size_t num_rows() const { return columns_.empty() ? 0 : values_.size() / columns_.size(); }
  /// Value at (row, column) (IDISIM_DEMAND on the indices).
  double at(std::size_t row, std::size_t column) const;

  std::string ToString() const;

 private:
  std::vector<std::string> columns_;
  std::vector<double> values_;  ///< row-major
};

/// Runs `gnuplot <script>` with the script's directory as working directory (so the script can
/// name its data files relatively) and stdin from /dev/null. Returns "" on success, otherwise a
/// message for a warning (gnuplot not found, script missing, non-zero exit). Plots are optional
/// output: callers print the message and carry on.
std::string RunGnuplot(const std::string& script_path);

/// Writes the gnuplot script `dir/script_name` (it sets `set output 'png_name'`, relative to dir)
/// and runs it so that the picture appears atomically: gnuplot draws into a temporary file that
/// is renamed to `dir/png_name` on success. On failure neither a partial nor an older picture is
/// left. Returns "" or the warning of RunGnuplot.
std::string WritePlot(const std::string& dir, const std::string& script_name,
                      const std::string& script, const std::string& png_name);

/// `text` with each placeholder (e.g. "%TITLE%") replaced by its value; every placeholder must
/// occur once (the templates are the program's own).
std::string FillTemplate(std::string text,
                         const std::vector<std::pair<std::string, std::string>>& fields);

/// A gnuplot single-quoted string literal of `text` (quotes doubled, line breaks as spaces).
std::string GnuplotQuoted(const std::string& text);

/// Removes `dir/name` for each name that exists (files an earlier run wrote into the same
/// directory and this run does not produce, so that the directory never mixes two runs).
void RemoveStale(const std::string& dir, const std::vector<std::string>& names);

}  // namespace idisim::io
