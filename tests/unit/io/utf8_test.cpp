// UTF-8 and nesting-depth checks of input text (io/utf8.h) and their use by the JSON reader and
// --set (issue 17 items 4 and 7).
// SPDX-License-Identifier: MIT
#include "io/utf8.h"

#include <catch2/catch.hpp>
#include <string>

#include "core/errors.h"
#include "io/model_json.h"
#include "support/temp_dir.h"

namespace {
using Catch::Matchers::Contains;
using idisim::io::InvalidUtf8Offset;
using idisim::io::JsonTextProblem;
using idisim::io::kMaxJsonDepth;
using idisim::io::ScanJsonText;
constexpr std::size_t npos = std::string::npos;

std::string Nested(std::size_t levels) {
  return std::string(levels, '[') + std::string(levels, ']');
}
}  // namespace

TEST_CASE("UTF-8 check: well-formed sequences pass and every ill-formed kind is found", "[io]") {
  CHECK(InvalidUtf8Offset("") == npos);
  CHECK(InvalidUtf8Offset("plain ASCII") == npos);
  CHECK(InvalidUtf8Offset("θ = 0°, ± 5 %, € 𝄞") == npos);  // 2-, 3- and 4-byte forms
  CHECK(InvalidUtf8Offset("\xED\x9F\xBF") == npos);        // U+D7FF, just below the surrogates
  CHECK(InvalidUtf8Offset("\xF4\x8F\xBF\xBF") == npos);    // U+10FFFF, the largest
  CHECK(InvalidUtf8Offset("ab\xFF") == 2);                 // never in UTF-8
  CHECK(InvalidUtf8Offset("a\x80") == 1);                  // lone continuation byte
  CHECK(InvalidUtf8Offset("\xC0\xAF") == 0);               // overlong '/'
  CHECK(InvalidUtf8Offset("\xE0\x80\xAF") == 0);           // overlong, 3 bytes
  CHECK(InvalidUtf8Offset("\xF0\x80\x80\xAF") == 0);       // overlong, 4 bytes
  CHECK(InvalidUtf8Offset("\xED\xA0\x80") == 0);           // surrogate U+D800
  CHECK(InvalidUtf8Offset("\xF4\x90\x80\x80") == 0);       // above U+10FFFF
  CHECK(InvalidUtf8Offset("x\xE2\x82") == 1);              // truncated at the end
  CHECK(InvalidUtf8Offset("\xC3(") == 0);                  // bad continuation
  CHECK(idisim::io::PrintableUtf8("a\xFF°\xC3") == "a\\xFF°\\xC3");
}

TEST_CASE("JSON text scan: depth counts brackets outside strings and stops at the limit", "[io]") {
  CHECK(ScanJsonText(Nested(kMaxJsonDepth)).kind == JsonTextProblem::Kind::kNone);
  const JsonTextProblem deep = ScanJsonText(Nested(kMaxJsonDepth + 1));
  CHECK(deep.kind == JsonTextProblem::Kind::kTooDeep);
  CHECK(deep.offset == kMaxJsonDepth);  // the bracket that opens one level too many
  // Brackets in strings, after escaped quotes and backslashes, do not count.
  const std::string in_string = "{\"k\": \"" + Nested(100) + "\\\"" + Nested(100) + "\\\\\"}";
  CHECK(ScanJsonText(in_string).kind == JsonTextProblem::Kind::kNone);
  CHECK(ScanJsonText("[\"\\\\\"" + Nested(kMaxJsonDepth) + "]").kind ==
        JsonTextProblem::Kind::kTooDeep);
  // Siblings do not add up: depth, not count.
  std::string wide = "[";
  for (int i = 0; i < 1000; ++i) wide += (i ? "," : "") + Nested(10);
  CHECK(ScanJsonText(wide + "]").kind == JsonTextProblem::Kind::kNone);
  const JsonTextProblem bad = ScanJsonText("{\"name\": \"a\xFF\"}");
  CHECK(bad.kind == JsonTextProblem::Kind::kInvalidUtf8);
  CHECK(bad.offset == 11);
}

TEST_CASE("JSON files: invalid UTF-8 and deep nesting are named errors with the line", "[io]") {
  const idisim::test::TempDir dir("utf8");
  const std::string bad = dir.Write("bad.json", "{\n  \"name\": \"x\xFF\"\n}\n");
  REQUIRE_THROWS_AS(idisim::io::LoadJsonFile(bad), idisim::ConfigError);
  REQUIRE_THROWS_WITH(
      idisim::io::LoadJsonFile(bad),
      Contains(bad + ": line 2, column 13: invalid UTF-8 (byte 0xFF)") && Contains("\"x\\xFF\""));
  // The 20 000 levels of the issue: refused before anything recurses over them.
  std::string deep;
  for (int i = 0; i < 20000; ++i) deep += "{\"a\": ";
  deep += "1" + std::string(20000, '}');
  const std::string deep_path = dir.Write("deep.json", deep);
  REQUIRE_THROWS_WITH(idisim::io::LoadJsonFile(deep_path),
                      Contains(deep_path + ": line 1, column 385: violated constraint nesting "
                                           "depth <= 64"));
  const std::string ok = dir.Write("ok.json", "{\"a\": " + Nested(kMaxJsonDepth - 1) + "}");
  CHECK_NOTHROW(idisim::io::LoadJsonFile(ok));
  const std::string bad_name = dir / "m\xFE.json";
  REQUIRE_THROWS_WITH(idisim::io::LoadJsonFile(bad_name),
                      Contains("m\\xFE.json: the file name is not valid UTF-8 (byte 0xFE"));
}

TEST_CASE("overrides: a value that is not UTF-8 or nests too deep is refused naming the item",
          "[io]") {
  idisim::io::Json j = {{"name", "x"}, {"list", idisim::io::Json::array()}};
  REQUIRE_THROWS_WITH(idisim::io::ApplyOverrides(j, {"/name=a\xFF"}),
                      Contains("--set /name=a\\xFF: not valid UTF-8 (byte 0xFF at offset 7)"));
  REQUIRE_THROWS_WITH(
      idisim::io::ApplyOverrides(j, {"/list=" + Nested(kMaxJsonDepth + 1)}),
      Contains("violated constraint nesting depth <= 64 (objects and arrays in the value)"));
  CHECK_NOTHROW(idisim::io::ApplyOverrides(j, {"/list=" + Nested(3), "/name=θ°"}));
  CHECK(j["name"] == "θ°");
}
