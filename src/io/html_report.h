// report.html: one self-contained page per run (title, key-value tables, tables, warnings and the
// run's PNG plots inlined as base64 data URIs). No scripts, no external stylesheets, fonts or
// images, no network: the file can be mailed or archived on its own. Every text is escaped.
// SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "io/calibration_report.h"
#include "io/json.h"

namespace idisim::io {

/// `text` with &, <, >, " and ' replaced by their character references (for element content
/// and attribute values alike).
std::string HtmlEscape(const std::string& text);

/// Standard base64 (RFC 4648, with padding) of `bytes` (OpenSSL's EVP_EncodeBlock).
std::string Base64(const std::string& bytes);

/// A JSON value as a table cell: a number to 4 significant figures (an integer as it is), null as
/// "n/a", a bool as "yes"/"no", a string as it is, anything else as its JSON text.
std::string CellText(const Json& v);

/// A page under construction. Its parts appear in the order they are added.
class HtmlReport {
 public:
  using KeyValue = std::pair<std::string, std::string>;

  explicit HtmlReport(std::string title);

  void Heading(const std::string& text);    ///< a section heading (h2)
  void Paragraph(const std::string& text);  ///< ordinary text
  void Note(const std::string& text);       ///< a muted remark (e.g. "no plots: --no-plot")
  /// The status of the run as a highlighted line; `good` picks the colour.
  void Status(const std::string& text, bool good);
  void KeyValues(const std::vector<KeyValue>& rows);
  void Table(const std::vector<std::string>& header,
             const std::vector<std::vector<std::string>>& rows, const std::string& caption = "");
  /// Figures of a result document: one row per (key, label) with the label and CellText of
  /// doc[key] (keys `doc` lacks are left out).
  void Figures(const Json& doc, const std::vector<KeyValue>& key_labels,
               const std::string& caption = "");
  /// The warnings as a list, or "none".
  void Warnings(const std::vector<std::string>& warnings);
  /// The input files: role, path, SHA-256.
  void Inputs(const std::vector<InputFile>& files);
  /// The PNG file `png_path` inlined as a data URI, with `caption`. A file that is missing or not
  /// a PNG gives a note instead (the page never refers to a file beside it).
  void Image(const std::string& png_path, const std::string& caption);
  /// Images inlined so far.
  int images() const { return images_; }

  /// The page: an HTML5 document with an inline stylesheet.
  std::string ToString() const;

 private:
  std::string title_;
  std::string body_;
  int images_ = 0;
};

/// The measured and the model values of each operating point side by side (report.json's or
/// validation.json's `operating_points`: IMEP, p_max and its angle, CA50).
void MeasuredAndModelTable(HtmlReport* h, const Json& points);

/// The "idisim" key-value rows every report has: version and git revision of the build.
std::vector<HtmlReport::KeyValue> BuildRows();

}  // namespace idisim::io
