// report.html builder (io/html_report.h): escaping, base64 against RFC 4648's test vectors,
// inlined PNGs, and a page that refers to nothing outside itself.
#include "io/html_report.h"

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/files.h"
#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::io::Base64;
using idisim::io::HtmlEscape;
using idisim::io::HtmlReport;

TEST_CASE("HtmlEscape replaces the five markup characters and nothing else", "[io][report]") {
  CHECK(HtmlEscape("a<b>&\"c\"'d'") == "a&lt;b&gt;&amp;&quot;c&quot;&#39;d&#39;");
  CHECK(HtmlEscape("plain text, 1.5 bar; CA50 = 13.5 \xc2\xb0") ==
        "plain text, 1.5 bar; CA50 = 13.5 \xc2\xb0");
  CHECK(HtmlEscape("&amp;") == "&amp;amp;");  // text, not a reference
  CHECK(HtmlEscape("") == "");
}

TEST_CASE("Base64 gives the test vectors of RFC 4648 section 10", "[io][report]") {
  CHECK(Base64("") == "");
  CHECK(Base64("f") == "Zg==");
  CHECK(Base64("fo") == "Zm8=");
  CHECK(Base64("foo") == "Zm9v");
  CHECK(Base64("foob") == "Zm9vYg==");
  CHECK(Base64("fooba") == "Zm9vYmE=");
  CHECK(Base64("foobar") == "Zm9vYmFy");
  CHECK(Base64(std::string("\0\xff\x10", 3)) == "AP8Q");
}

TEST_CASE("an HTML report inlines PNG files and escapes every text", "[io][report]") {
  const fs::path dir = idisim::test::FreshDir("html_report");
  fs::create_directories(dir);
  // The smallest PNG signature plus a few bytes: only the signature is checked.
  const std::string png = std::string("\x89PNG\r\n\x1a\n", 8) + "IHDR-and-more";
  idisim::io::WriteFileAtomic((dir / "a.png").string(), png);
  idisim::io::WriteFileAtomic((dir / "not.png").string(), "GIF89a...");
  HtmlReport h("run <1> & \"x\"");
  h.Status("status: <ok>", true);
  h.KeyValues({{"model <m>", "a&b"}});
  h.Table({"col<1>"}, {{"v'1"}}, "cap<tion>");
  h.Warnings({"warn <w>"});
  h.Image((dir / "a.png").string(), "a.png: <plot>");
  h.Image((dir / "not.png").string(), "not.png");
  h.Image((dir / "missing.png").string(), "missing.png");
  const std::string page = h.ToString();
  CHECK(h.images() == 1);
  CHECK(page.find("<title>run &lt;1&gt; &amp; &quot;x&quot;</title>") != std::string::npos);
  CHECK(page.find("<th>model &lt;m&gt;</th><td>a&amp;b</td>") != std::string::npos);
  CHECK(page.find("<caption>cap&lt;tion&gt;</caption>") != std::string::npos);
  CHECK(page.find("<li>warn &lt;w&gt;</li>") != std::string::npos);
  CHECK(page.find("src=\"data:image/png;base64," + Base64(png) + "\"") != std::string::npos);
  CHECK(page.find("plot not available: not.png") != std::string::npos);
  CHECK(page.find("plot not available: missing.png") != std::string::npos);
  CHECK(page.find("<script") == std::string::npos);
  CHECK(page.find("<link") == std::string::npos);
  CHECK(page.find("http") == std::string::npos);
  CHECK(page.rfind("<!DOCTYPE html>\n", 0) == 0);
  CHECK(h.ToString() == page);  // deterministic
  HtmlReport empty("e");
  empty.Warnings({});
  CHECK(empty.ToString().find("<p>none</p>") != std::string::npos);
}

TEST_CASE("report cells round a number to four significant figures", "[io][report]") {
  using idisim::io::CellText;
  using idisim::io::Json;
  CHECK(CellText(Json(8.15212)) == "8.152");
  CHECK(CellText(Json(1376.23)) == "1376");
  CHECK(CellText(Json(-0.000123456)) == "-0.0001235");
  CHECK(CellText(Json(28)) == "28");        // an integer as it is
  CHECK(CellText(Json(1.019e-15)) == "0");  // a round-off residue is the zero it is
  CHECK(CellText(Json(-3e-12)) == "0");
  CHECK(CellText(Json(2e-9)) == "2e-09");
  CHECK(CellText(Json(16000.0)) == "16000");  // no exponent within 1e-4 … 1e7
  CHECK(CellText(Json(0.5)) == "0.5");
  CHECK(CellText(Json(-2.0)) == "-2");
  CHECK(CellText(Json(9.9996)) == "10");
  CHECK(CellText(Json(2.5e7)) == "2.5e+07");
  CHECK(CellText(Json(nullptr)) == "n/a");
  CHECK(CellText(Json(true)) == "yes");
}
