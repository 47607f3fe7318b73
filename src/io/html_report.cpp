// report.html writer (see html_report.h).
// SPDX-License-Identifier: MIT
#include "io/html_report.h"

#include <openssl/evp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "io/text.h"
#include "io/version.h"

namespace idisim::io {

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Base64(const std::string& bytes) {
  std::string out(4 * ((bytes.size() + 2) / 3) + 1, '\0');
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(out.data()),
                                reinterpret_cast<const unsigned char*>(bytes.data()),
                                static_cast<int>(bytes.size()));
  out.resize(static_cast<std::size_t>(n));
  return out;
}

std::string CellText(const Json& v) {
  if (v.is_null()) return "n/a";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  // Four significant figures: what a figure in a report means (8.152 %, 1376 rpm, 0.5812°);
  // the JSON files keep every digit.
  // A round-off residue (|x| < 1e-9: a peg of 1e-15 bar) reads as the zero it is.
  if (v.is_number()) {
    const double x = v.get<double>();
    if (std::fabs(x) < 1e-9) return "0";
    // Plain decimals from 1e-4 to 1e7 (16000, not 1.6e+04), trailing zeros dropped; beyond, %g.
    if (!(std::fabs(x) >= 1e-4 && std::fabs(x) < 1e7)) return FormatG(x, 4);
    const int digits = static_cast<int>(std::floor(std::log10(std::fabs(x))));
    const int decimals = std::max(0, 3 - digits);
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, x);
    std::string t = buf;
    if (t.find('.') != std::string::npos) {
      while (t.back() == '0') t.pop_back();
      if (t.back() == '.') t.pop_back();
    }
    return t == "-0" ? "0" : t;
  }
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

HtmlReport::HtmlReport(std::string title) : title_(std::move(title)) {}

void HtmlReport::Heading(const std::string& text) {
  body_ += "<h2>" + HtmlEscape(text) + "</h2>\n";
}

void HtmlReport::Paragraph(const std::string& text) {
  body_ += "<p>" + HtmlEscape(text) + "</p>\n";
}

void HtmlReport::Note(const std::string& text) {
  body_ += "<p class=\"note\">" + HtmlEscape(text) + "</p>\n";
}

void HtmlReport::Status(const std::string& text, bool good) {
  body_ += std::string("<p class=\"status ") + (good ? "good" : "bad") + "\">" + HtmlEscape(text) +
           "</p>\n";
}

void HtmlReport::KeyValues(const std::vector<KeyValue>& rows) {
  body_ += "<table class=\"kv\" style=\"max-width:100%\">\n";
  for (const auto& [k, v] : rows)
    body_ += "<tr><th>" + HtmlEscape(k) + "</th><td>" + HtmlEscape(v) + "</td></tr>\n";
  body_ += "</table>\n";
}

void HtmlReport::Table(const std::vector<std::string>& header,
                       const std::vector<std::vector<std::string>>& rows,
                       const std::string& caption) {
  // In a box of the page's width: a table wider than the page (many columns) scrolls inside it
  // and the page itself never does (1280 px, tests/report/check_reports.py).
  body_ += "<div class=\"wide\"><table>\n";
  if (!caption.empty()) body_ += "<caption>" + HtmlEscape(caption) + "</caption>\n";
  body_ += "<tr>";
  for (const auto& h : header) body_ += "<th>" + HtmlEscape(h) + "</th>";
  body_ += "</tr>\n";
  for (const auto& r : rows) {
    body_ += "<tr>";
    for (const auto& c : r) body_ += "<td>" + HtmlEscape(c) + "</td>";
    body_ += "</tr>\n";
  }
  body_ += "</table></div>\n";
}

void HtmlReport::Figures(const Json& doc, const std::vector<KeyValue>& key_labels,
                         const std::string& caption) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& [key, label] : key_labels)
    if (doc.is_object() && doc.contains(key)) rows.push_back({label, CellText(doc[key])});
  Table({"figure", "value"}, rows, caption);
}

void HtmlReport::Warnings(const std::vector<std::string>& warnings) {
  if (warnings.empty()) {
    body_ += "<p>none</p>\n";
    return;
  }
  body_ += "<ul class=\"warnings\">\n";
  for (const auto& w : warnings) body_ += "<li>" + HtmlEscape(w) + "</li>\n";
  body_ += "</ul>\n";
}

void HtmlReport::Inputs(const std::vector<InputFile>& files) {
  std::vector<std::vector<std::string>> rows;
  for (const auto& f : files) rows.push_back({f.role, f.path, f.sha256});
  Table({"input", "file", "SHA-256"}, rows);
}

void HtmlReport::Image(const std::string& png_path, const std::string& caption) {
  std::ifstream in(png_path, std::ios::binary);
  std::ostringstream bytes;
  if (in) bytes << in.rdbuf();
  const std::string data = bytes.str();
  static const char kPngSignature[] = "\x89PNG\r\n\x1a\n";
  if (data.size() < 8 || data.compare(0, 8, kPngSignature, 8) != 0) {
    Note("plot not available: " + caption);
    return;
  }
  ++images_;
  body_ += "<figure><img alt=\"" + HtmlEscape(caption) + "\" src=\"data:image/png;base64," +
           Base64(data) + "\"><figcaption>" + HtmlEscape(caption) + "</figcaption></figure>\n";
}

void MeasuredAndModelTable(HtmlReport* h, const Json& points) {
  std::vector<std::vector<std::string>> rows;
  auto cell = [](const Json& p, const char* key) {
    return CellText(p.contains(key) ? p[key] : Json());
  };
  for (const auto& p : points)
    rows.push_back({cell(p, "name"), cell(p, "imep_measured_bar"), cell(p, "imep_model_bar"),
                    cell(p, "pmax_measured_bar"), cell(p, "pmax_model_bar"),
                    cell(p, "pmax_angle_measured_deg"), cell(p, "pmax_angle_model_deg"),
                    cell(p, "ca50_measured_deg"), cell(p, "ca50_model_deg")});
  h->Table({"point", "IMEP measured [bar]", "IMEP model [bar]", "p_max measured [bar]",
            "p_max model [bar]", "p_max angle measured [deg]", "p_max angle model [deg]",
            "CA50 measured [deg]", "CA50 model [deg]"},
           rows, "measured and model, side by side (the IMEP at the applied TDC)");
}

std::string HtmlReport::ToString() const {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
         "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
         "<title>" +
         HtmlEscape(title_) +
         "</title>\n<style>\n"
         "body{font-family:sans-serif;margin:1.5em auto;max-width:1250px;padding:0 1em;"
         "color:#222}\n"
         "h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.6em;border-bottom:1px solid #ccc}\n"
         "table{border-collapse:collapse;margin:0.6em 0;font-size:0.9em}\n"
         "th,td{border:1px solid #ccc;padding:0.2em 0.5em;text-align:left;vertical-align:top}\n"
         "th{background:#f2f2f2}table.kv th{width:18em}caption{text-align:left;"
         "font-weight:bold;padding:0.3em 0}\n"
         "td{font-variant-numeric:tabular-nums;overflow-wrap:break-word}\n"
         "div.wide{max-width:100%;overflow-x:auto}\n"
         "figure{margin:1em 0}img{max-width:100%;height:auto;border:1px solid #ddd}\n"
         "figcaption{font-size:0.9em;color:#555}\n"
         ".note{color:#666;font-style:italic}.status{font-weight:bold;padding:0.3em 0.6em}\n"
         ".good{background:#e6f4e6}.bad{background:#fbe3e3}ul.warnings li{color:#8a4b00}\n"
         "</style>\n</head>\n<body>\n<h1>" +
         HtmlEscape(title_) + "</h1>\n" + body_ + "</body>\n</html>\n";
}

std::vector<HtmlReport::KeyValue> BuildRows() {
  return {{"idisim version", IDISIM_VERSION}, {"idisim revision", GitRevision()}};
}

}  // namespace idisim::io
