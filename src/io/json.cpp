// The JSON base of every reader and writer (see json.h).
// SPDX-License-Identifier: MIT
#include "io/json.h"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>

#include "core/errors.h"
#include "io/files.h"
#include "io/key_suggest.h"
#include "io/utf8.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;
using Pointer = Json::json_pointer;

}  // namespace

/// RFC 6901 escaping of one reference token.
std::string EscapeToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out.push_back(c);
    }
  }
  return out;
}

std::string UnescapeToken(const std::string& token) {
  std::string out;
  for (std::size_t i = 0; i < token.size(); ++i) {
    if (token[i] == '~' && i + 1 < token.size() && (token[i + 1] == '0' || token[i + 1] == '1')) {
      out += token[i + 1] == '1' ? '/' : '~';
      ++i;
    } else {
      out += token[i];
    }
  }
  return out;
}

/// Compact JSON text of a value for messages (never throws on bad UTF-8; long values truncated).
std::string JsonExcerpt(const Json& v) {
  std::string s = v.dump(-1, ' ', false, Json::error_handler_t::replace);
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

/// Kind of a JSON value for type checks: all numbers are one kind.
std::string JsonKind(const Json& v) {
  if (v.is_number()) return "number";
  return v.type_name();
}

std::string JsonGot(const Json& v) {
  if (v.is_object() || v.is_array()) return JsonKind(v);
  return JsonKind(v) + " " + JsonExcerpt(v);
}

/// nlohmann's what() without the "[json.exception.x.y] " prefix and the position it repeats.
std::string JsonRule(const std::string& what) {
  std::string s = what;
  const std::size_t bracket = s.find("] ");
  if (s.rfind("[json.exception.", 0) == 0 && bracket != std::string::npos) {
    s = s.substr(bracket + 2);
  }
  const std::size_t col = s.find("column ");
  if (s.rfind("parse error", 0) == 0 && col != std::string::npos) {
    const std::size_t colon = s.find(": ", col);
    if (colon != std::string::npos) s = s.substr(colon + 2);
  } else if (s.rfind("parse error: ", 0) == 0) {
    s = s.substr(13);
  }
  return s;
}

namespace {
/// "line L, column C" of the byte at `offset` (1-based, bytes), and the line (bad bytes as \xHH)
/// with a caret under it when it is short enough to show.
std::string TextPosition(const std::string& text, std::size_t offset) {
  offset = std::min(offset, text.size());
  const std::size_t line =
      1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + offset, '\n'));
  const std::size_t nl = offset == 0 ? std::string::npos : text.rfind('\n', offset - 1);
  const std::size_t line_start = nl == std::string::npos ? 0 : nl + 1;
  std::string out =
      "line " + std::to_string(line) + ", column " + std::to_string(offset - line_start + 1);
  std::string excerpt = text.substr(line_start, text.find('\n', line_start) - line_start);
  if (!excerpt.empty() && excerpt.back() == '\r') excerpt.pop_back();
  if (excerpt.size() <= 200) {
    const std::string before = PrintableUtf8(excerpt.substr(0, offset - line_start));
    out += "\n  " + PrintableUtf8(excerpt) + "\n  " + std::string(before.size(), ' ') + "^";
  }
  return out;
}
}  // namespace

void CheckJsonText(const std::string& text, const std::string& label) {
  const JsonTextProblem p = ScanJsonText(text);
  if (p.kind == JsonTextProblem::Kind::kNone) return;
  std::string pos = TextPosition(text, p.offset);
  const std::size_t nl = pos.find('\n');
  const std::string where = pos.substr(0, nl),
                    excerpt = nl == std::string::npos ? "" : pos.substr(nl);
  if (p.kind == JsonTextProblem::Kind::kInvalidUtf8) {
    char byte[8];
    std::snprintf(byte, sizeof byte, "0x%02X", static_cast<unsigned char>(text[p.offset]));
    throw ConfigError(label + ": " + where + ": invalid UTF-8 (byte " + byte +
                      "): JSON text must be UTF-8 encoded" + excerpt);
  }
  throw ConfigError(label + ": " + where +
                    ": violated constraint nesting depth <= " + std::to_string(kMaxJsonDepth) +
                    " (objects and arrays nested deeper than idisim reads; its own files nest at "
                    "most 6 levels)");
}

namespace {
std::atomic<int> g_json_cache_users{0};
std::mutex g_json_cache_mutex;
std::map<std::string, std::pair<std::string, Json>> g_json_cache;  // path → (text, document)
}  // namespace

JsonFileCache::JsonFileCache() { ++g_json_cache_users; }

JsonFileCache::~JsonFileCache() {
  if (--g_json_cache_users == 0) {
    const std::lock_guard<std::mutex> lock(g_json_cache_mutex);
    g_json_cache.clear();
  }
}

Json LoadJsonFile(const std::string& path) {
  if (const std::size_t bad = InvalidUtf8Offset(path); bad != std::string::npos)
    throw ConfigError(PrintableUtf8(path) + ": the file name is not valid UTF-8 (" +
                      InvalidByteText(path, bad) +
                      "); idisim records input file names in its outputs, which are UTF-8: rename "
                      "the file");
  std::error_code ec;
  if (fs::is_directory(path, ec))
    throw ConfigError(path + ": is a directory, expected a JSON file");
  RequireRegularFile(path, "JSON file");  // a FIFO would block here, /dev/zero never end
  RequireFileSizeAtMost(path, kMaxJsonFileBytes, "JSON file");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw ConfigError(path + ": cannot open file: " + OpenFailureText(path));
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path + ": read error");
  const std::string text = ss.str();
  if (g_json_cache_users.load() > 0) {  // JsonFileCache: the same text parsed before
    const std::lock_guard<std::mutex> lock(g_json_cache_mutex);
    const auto it = g_json_cache.find(path);
    if (it != g_json_cache.end() && it->second.first == text) return it->second.second;
  }
  // Invalid UTF-8 and excessive nesting first, with the line: the parser's message for the one
  // shows the raw bytes, and the other would exhaust the stack of the recursive readers.
  CheckJsonText(text, path);

  // Duplicate keys are legal JSON but nlohmann keeps only the last one: reject them.
  struct Frame {
    bool is_object;
    std::set<std::string> keys;
    std::string key;
    std::size_t count = 0;
  };
  std::vector<Frame> frames;
  auto element = [&] {
    if (!frames.empty() && !frames.back().is_object) ++frames.back().count;
  };
  auto path_of = [&] {
    std::string p;
    for (const Frame& f : frames) {
      p += "/" + (f.is_object ? EscapeToken(f.key) : std::to_string(f.count - 1));
    }
    return p;
  };
  const Json::parser_callback_t cb = [&](int, Json::parse_event_t ev, Json& parsed) {
    switch (ev) {
      case Json::parse_event_t::object_start:
        element();
        frames.push_back(Frame{true, {}, {}, 0});
        break;
      case Json::parse_event_t::array_start:
        element();
        frames.push_back(Frame{false, {}, {}, 0});
        break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!frames.empty()) frames.pop_back();
        break;
      case Json::parse_event_t::key: {
        Frame& f = frames.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) {
          throw ConfigError(path + ": duplicate key " + path_of());
        }
        // The ordered object looks its keys up one by one: bounded, so parsing stays linear.
        if (f.keys.size() > kMaxJsonObjectKeys) {
          frames.back().key.clear();
          std::string at = path_of();
          at.resize(at.size() - 1);  // the object's own pointer, without the empty last token
          throw ConfigError(path + ": the object at " + (at.empty() ? std::string("/") : at) +
                            " has more than " + std::to_string(kMaxJsonObjectKeys) +
                            " keys, the limit (docs/input_limits.md)");
        }
        break;
      }
      case Json::parse_event_t::value:
        element();
        break;
    }
    return true;
  };

  try {
    Json doc = Json::parse(text, cb, /*allow_exceptions=*/true, /*ignore_comments=*/false);
    if (g_json_cache_users.load() > 0) {
      const std::lock_guard<std::mutex> lock(g_json_cache_mutex);
      g_json_cache[path] = {text, doc};
    }
    return doc;
  } catch (const Json::parse_error& e) {
    // Line and column from the byte position (nlohmann's convention: 1-based, the last byte read).
    // At the end of the input or at a line break, point just after the last character instead.
    std::size_t b = std::min<std::size_t>(e.byte, text.size());
    const bool after = e.byte > text.size() || (b > 0 && text[b - 1] == '\n');
    if (after) {
      while (b > 0 && std::isspace(static_cast<unsigned char>(text[b - 1]))) --b;
    }
    const std::size_t line =
        1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + b, '\n'));
    const std::size_t nl = b == 0 ? std::string::npos : text.rfind('\n', b - 1);
    const std::size_t line_start = nl == std::string::npos ? 0 : nl + 1;
    const std::size_t column = b - line_start + (after ? 1 : 0);
    std::string excerpt = text.substr(line_start, text.find('\n', line_start) - line_start);
    if (!excerpt.empty() && excerpt.back() == '\r') excerpt.pop_back();
    std::string msg = path + ": line " + std::to_string(line) + ", column " +
                      std::to_string(column) + ": invalid JSON: " + JsonRule(e.what());
    if (excerpt.size() <= 200) {
      msg += "\n  " + excerpt + "\n  " + std::string(column > 0 ? column - 1 : 0, ' ') + "^";
    }
    throw ConfigError(msg);
  } catch (const Json::exception& e) {
    throw ConfigError(path + ": invalid JSON: " + JsonRule(e.what()));
  }
}

void ApplyOverrides(Json& j, const std::vector<std::string>& sets, const std::string& file_label,
                    const std::string& item_prefix) {
  for (const std::string& item : sets) {
    // The item as it is named in messages: an overlong one shortened.
    const std::string where =
        item_prefix + (item.size() > 120 ? PrintableUtf8(item.substr(0, 100)) + "..." : item);
    if (const std::size_t bad = InvalidUtf8Offset(item); bad != std::string::npos) {
      throw ConfigError(item_prefix + PrintableUtf8(item) + ": not valid UTF-8 (" +
                        InvalidByteText(item, bad) +
                        "); override values are text and must be UTF-8, as the files are");
    }
    if (item.empty() || item[0] != '/') {
      throw ConfigError(where +
                        ": expected /json/pointer=value with the pointer starting with '/', e.g. "
                        "--set /geometry/bore_mm=76.2");
    }
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) {
      throw ConfigError(where +
                        ": expected /json/pointer=value (no '=' found), e.g. "
                        "--set /geometry/bore_mm=76.2");
    }
    const std::string ptr_text = item.substr(0, eq);
    const std::string value_text = item.substr(eq + 1);
    Pointer ptr;
    try {
      ptr = Pointer(ptr_text);
    } catch (const Json::exception& e) {
      throw ConfigError(where + ": invalid JSON pointer " + ptr_text + ": " + JsonRule(e.what()));
    }
    bool exists = false;
    try {
      exists = j.contains(ptr);
    } catch (const Json::exception&) {
      exists = false;
    }
    if (!exists) {
      // Suggest a sibling of the deepest part of the pointer that exists.
      std::string hint;
      Pointer child = ptr;
      try {
        while (!child.parent_pointer().empty() && !j.contains(child.parent_pointer())) {
          child = child.parent_pointer();
        }
        const Json& parent = j.at(child.parent_pointer());
        if (parent.is_object()) {
          std::vector<std::string> keys;
          for (auto it = parent.begin(); it != parent.end(); ++it) keys.push_back(it.key());
          const std::string s = Suggest(child.back(), keys);
          if (!s.empty())
            hint = " (did you mean " + child.parent_pointer().to_string() + "/" + EscapeToken(s) +
                   "?)";
        }
      } catch (const Json::exception&) {
        hint.clear();
      }
      throw ConfigError(where + ": no such key in " + file_label + hint +
                        "; --set can only change keys a file already has");
    }
    if (ScanJsonText(value_text).kind == JsonTextProblem::Kind::kTooDeep) {
      throw ConfigError(where + ": violated constraint nesting depth <= " +
                        std::to_string(kMaxJsonDepth) + " (objects and arrays in the value)");
    }
    Json value;
    try {
      value = Json::parse(value_text);
    } catch (const Json::exception&) {
      value = value_text;
    }
    Json& target = j.at(ptr);
    // A number may replace a string: some keys take either (a window start "ivc" or an angle);
    // the file's own loader then checks the value as if the file held it.
    const bool number_for_string = target.is_string() && value.is_number();
    if (JsonKind(target) != JsonKind(value) && !number_for_string) {
      std::string msg = where + ": " + ptr_text + " expects " +
                        (target.is_object() || target.is_array() ? "an " : "a ") +
                        JsonKind(target) + ", got " + JsonGot(value);
      if (target.is_string()) msg += " (quote it to force a string: " + ptr_text + "='\"...\"')";
      throw ConfigError(msg);
    }
    target = std::move(value);
  }
}

namespace {
void WriteText(const Json& j, int indent, std::string* out) {
  const std::string pad(indent, ' '), inner(indent + 2, ' ');
  if (j.is_object()) {
    if (j.empty()) {
      *out += "{}";
      return;
    }
    *out += "{\n";
    bool first = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (!first) *out += ",\n";
      first = false;
      *out += inner + Json(it.key()).dump() + ": ";
      WriteText(it.value(), indent + 2, out);
    }
    *out += "\n" + pad + "}";
    return;
  }
  if (j.is_array()) {
    const bool flat =
        std::all_of(j.begin(), j.end(), [](const Json& e) { return e.is_primitive(); });
    if (j.empty() || flat) {
      *out += "[";
      for (std::size_t i = 0; i < j.size(); ++i) *out += (i ? ", " : "") + j[i].dump();
      *out += "]";
      return;
    }
    *out += "[\n";
    for (std::size_t i = 0; i < j.size(); ++i) {
      if (i) *out += ",\n";
      *out += inner;
      WriteText(j[i], indent + 2, out);
    }
    *out += "\n" + pad + "]";
    return;
  }
  *out += j.dump(-1, ' ', false, Json::error_handler_t::replace);
}
}  // namespace

std::string JsonDocumentText(const Json& j) {
  std::string out;
  WriteText(j, 0, &out);
  return out + "\n";
}

std::vector<std::string> OverrideItems(const Json& obj, const std::string& where) {
  if (!obj.is_object())
    throw ConfigError(where + ": expects an object {\"/json/pointer\": value}, got " +
                      JsonGot(obj));
  std::vector<std::string> items;
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    if (it.key().empty() || it.key()[0] != '/')
      throw ConfigError(where + ": key \"" + it.key() +
                        "\" is not a JSON pointer (it must start with '/')");
    items.push_back(it.key() + "=" + it.value().dump());
  }
  return items;
}

SetOrigins OriginsOf(const std::vector<std::string>& sets) {
  SetOrigins origins;
  for (const std::string& item : sets) origins[item.substr(0, item.find('='))] = "--set " + item;
  return origins;
}

std::string OriginNote(const std::string& pointer, const SetOrigins* origins) {
  if (origins == nullptr) return "";
  for (const auto& [p, item] : *origins)
    if (pointer == p || pointer.compare(0, p.size() + 1, p + "/") == 0)
      return " (value from " + item + ")";
  return "";
}

std::string GuessFileKind(const Json& j) {
  if (!j.is_object()) return "";
  auto has = [&](const char* k) { return j.contains(k); };
  if (has("cylinders") && has("multi_cylinder")) return "multi-cylinder model";
  if (has("geometry") && (has("combustion") || has("heat_transfer"))) return "model";
  if (has("designs") && has("base")) return "study";
  if (has("targets") && has("free")) return "targets recipe";
  if (has("free") && has("measurements")) return "calibration recipe";
  if (has("load") && has("speed_rpm")) return "scenario";
  if (has("points") && !has("free")) return "measurement set";
  return "";
}

void RefuseOtherFileKind(const Json& j, const std::string& label, const std::string& expected) {
  const std::string kind = GuessFileKind(j);
  if (kind.empty() || kind == expected) return;
  static const std::map<std::string, std::string> kReadBy = {
      {"model", "idisim simulate, calibrate's /model, a scenario's /model"},
      {"multi-cylinder model", "idisim transient through a scenario"},
      {"scenario", "idisim transient"},
      {"calibration recipe", "idisim calibrate"},
      {"targets recipe", "idisim fit-targets"},
      {"study", "idisim study"},
      {"measurement set", "idisim analyze, validate, a recipe's /measurements"}};
  const auto it = kReadBy.find(kind);
  throw ConfigError(label + ": this is a " + kind + " file (read by " + it->second + "), not a " +
                    expected + " file: check which file the command or the key names");
}

}  // namespace idisim::io
