// The JSON base every idisim reader and writer shares: loading with its checks (UTF-8, nesting,
// size, duplicate and too many keys, syntax errors with line and column), `--set` overrides with
// their origins, message helpers and the document writer.
// SPDX-License-Identifier: MIT
#pragma once

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace idisim::io {

/// The JSON type of all idisim files: keeps the key order of the file (stable output, diffs).
using Json = nlohmann::ordered_json;

/// A finite number as itself, anything else (NaN for "not computed", ±inf) as JSON null.
inline Json NumberOrNull(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

/// Reads and parses a JSON file. Throws ConfigError naming the file (missing/unreadable file; a
/// file name that is not UTF-8; a file over kMaxJsonFileBytes; CheckJsonText; syntax error with
/// line, column and the offending line; duplicate keys; an object over kMaxJsonObjectKeys keys).
Json LoadJsonFile(const std::string& path);

/// While an instance lives, LoadJsonFile keeps every document it parses and, when the same path
/// holds the same bytes again, returns a copy instead of parsing again (every check is the same:
/// the text is identical). For commands that load the same files many times (idisim study loads
/// every run before the first one starts). Thread-safe; the cache is emptied when the last
/// instance goes.
class JsonFileCache {
 public:
  JsonFileCache();
  ~JsonFileCache();
  JsonFileCache(const JsonFileCache&) = delete;
  JsonFileCache& operator=(const JsonFileCache&) = delete;
};

/// Throws ConfigError "<label>: line L, column C: ..." if JSON text is not UTF-8 or nests objects
/// and arrays deeper than kMaxJsonDepth (io/utf8.h). LoadJsonFile calls it on every file.
void CheckJsonText(const std::string& text, const std::string& label);

/// Applies command-line overrides "/json/pointer=value" in order. The value is parsed as a JSON
/// literal when it parses (numbers, true/false, null, "quoted strings", arrays), else it is taken
/// as a plain string. The pointer must already exist in `j`, and the new value must be of the same
/// kind (number, string, boolean, array, object). Errors are ConfigError naming the item (as
/// `item_prefix` + item: "--set /x=1"); `file_label` names the document in "no such key" messages.
void ApplyOverrides(Json& j, const std::vector<std::string>& sets,
                    const std::string& file_label = "the model file",
                    const std::string& item_prefix = "--set ");

/// The items "/pointer=value" of an object of overrides {"/pointer": value, ...} (a scenario's
/// /model_overrides, a multi-cylinder file's /overrides), for ApplyOverrides. `where` names the
/// object in messages, e.g. "models/x.json: /overrides".
std::vector<std::string> OverrideItems(const Json& obj, const std::string& where);

/// Where override values came from: pointer → the item (the last one per pointer, which is the
/// value that applies), e.g. "--set /geometry/bore_mm=80".
using SetOrigins = std::map<std::string, std::string>;
SetOrigins OriginsOf(const std::vector<std::string>& sets);

/// " (value from ITEM)" when `pointer` is, or lies under, a pointer of `origins`; "" else.
std::string OriginNote(const std::string& pointer, const SetOrigins* origins);

/// The text of a document as idisim writes its files: two-space indentation, arrays of scalars
/// (a pump map's rows, a firing order) on one line; ends with a newline.
std::string JsonDocumentText(const Json& j);

/// What kind of idisim file a document looks like, from its top-level keys: "model",
/// "multi-cylinder model", "scenario", "calibration recipe", "targets recipe", "study",
/// "measurement set", or "" when it looks like none of them.
std::string GuessFileKind(const Json& j);

/// Throws ConfigError "LABEL: this is a KIND file (read by COMMAND), not a EXPECTED file" when
/// `j` looks like another kind of idisim file than `expected` (a GuessFileKind name); does
/// nothing when it looks like `expected` or like none (the loader's own checks then speak).
void RefuseOtherFileKind(const Json& j, const std::string& label, const std::string& expected);

// Message helpers, one wording for every reader.
/// RFC 6901 escaping of one reference token ("a/b" → "a~1b").
std::string EscapeToken(const std::string& key);
/// The inverse: "~1" → "/", "~0" → "~".
std::string UnescapeToken(const std::string& token);
/// The kind of a value for type checks: "number" for every number, else nlohmann's type name.
std::string JsonKind(const Json& v);
/// Compact JSON text of a value for messages (never throws on bad UTF-8; over 60 characters
/// shortened with "...").
std::string JsonExcerpt(const Json& v);
/// "number 3", "string \"x\"", "object": what a message says it got.
std::string JsonGot(const Json& v);
/// nlohmann's what() without its "[json.exception.x.y] " prefix and the position it repeats.
std::string JsonRule(const std::string& what);

}  // namespace idisim::io
