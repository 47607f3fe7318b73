// The document layer's archives: the non-template parts (io/document.h).
// SPDX-License-Identifier: MIT
#include "io/document.h"

#include <algorithm>
#include <limits>

#include "core/errors.h"
#include "core/field.h"
#include "io/key_suggest.h"
#include "io/schema.h"
#include "io/text.h"

namespace idisim::io {
namespace {

/// At most this many problems are listed in one ConfigError.
constexpr std::size_t kMaxListedProblems = 20;

/// The parent pointer of a pointer ("/a/b" → "/a", "/a" → "").
std::string Parent(const std::string& pointer) {
  const auto slash = pointer.rfind('/');
  return slash == std::string::npos ? std::string() : pointer.substr(0, slash);
}

/// The tokens of a key path "a/b" (unescaped: document keys hold no '/' or '~').
std::vector<std::string> Tokens(const std::string& path) {
  std::vector<std::string> out;
  std::size_t pos = path.empty() || path[0] != '/' ? 0 : 1;
  while (pos <= path.size()) {
    const auto next = path.find('/', pos);
    out.push_back(path.substr(pos, next == std::string::npos ? std::string::npos : next - pos));
    if (next == std::string::npos) break;
    pos = next + 1;
  }
  return out;
}

/// "x >= 1", "x < 2": a bound of a row in the model reader's grammar.
std::string Bound(const std::string& name, const char* op, double v) {
  return name + " " + op + " " + document_detail::Num(v);
}

}  // namespace

std::string AliasedPointer(const std::string& pointer, const PointerAliases* aliases) {
  if (aliases == nullptr || aliases->empty()) return pointer;
  for (std::string p = pointer; !p.empty(); p = Parent(p)) {
    const auto it = aliases->find(p);
    if (it != aliases->end()) return it->second + pointer.substr(p.size());
  }
  return pointer;
}

void DocumentProblems::Add(const std::string& pointer, const std::string& message) {
  std::string line = label_ + ": " + message + OriginNote(pointer, origins_);
  if (std::find(lines_.begin(), lines_.end(), line) == lines_.end())
    lines_.push_back(std::move(line));
}

void DocumentProblems::ThrowIfAny() const {
  if (lines_.empty()) return;
  std::string msg;
  for (std::size_t i = 0; i < lines_.size() && i < kMaxListedProblems; ++i) {
    if (i > 0) msg += '\n';
    msg += lines_[i];
  }
  if (lines_.size() > kMaxListedProblems)
    msg += "\n(" + std::to_string(lines_.size() - kMaxListedProblems) + " more problems)";
  throw ConfigError(msg);
}

namespace document_detail {

std::string LastToken(const std::string& path) {
  const auto slash = path.rfind('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

std::string Num(double v) { return FormatG(v, 10); }

}  // namespace document_detail

// ---------------------------------------------------------------------------------------------
// DocumentReader

void DocumentReader::Declare(const std::string& pointer, bool descend) {
  bool& d = declared_[pointer];
  d = d || descend;
  for (std::string p = Parent(pointer); !p.empty(); p = Parent(p)) declared_[p] = true;
}

const Json* DocumentReader::Find(const std::string& pointer) const {
  const Json* node = &root_;
  for (const std::string& escaped : Tokens(pointer)) {
    const std::string token = UnescapeToken(escaped);
    if (node->is_array()) {  // an element of an array of objects
      std::size_t i = 0;
      for (char c : token)
        i = c >= '0' && c <= '9' ? i * 10 + static_cast<std::size_t>(c - '0') : node->size();
      if (token.empty() || i >= node->size()) return nullptr;
      node = &(*node)[i];
      continue;
    }
    if (!node->is_object()) return nullptr;  // Missing() names the value that is no object
    const auto it = node->find(token);
    if (it == node->end()) return nullptr;
    node = &*it;
  }
  return node;
}

bool DocumentReader::BlockedByParent(const std::string& p) {
  // A key below a value that is there but not an object: that value is the problem, once.
  for (std::string q = Parent(p); !q.empty(); q = Parent(q)) {
    const Json* up = Find(q);
    if (up == nullptr) continue;
    if (up->is_object()) return false;
    if (opaque_.insert(q).second)
      Problem(q, Shown(q) + ": expected an object, got " + JsonGot(*up));
    return true;
  }
  return false;
}

void DocumentReader::Missing(const DocRow& row, const std::string& p) {
  Problem(p, "missing key " + Shown(p) + (row.doc.empty() ? "" : " (" + row.doc + ")"));
}

void DocumentReader::Violation(const std::string& p, const Json& v, const std::string& rule) {
  Problem(p, Shown(p) + " = " + JsonExcerpt(v) + ": violated constraint " + rule);
}

bool DocumentReader::Expect(const std::string& p, const Json& v, bool ok, const char* what) {
  if (!ok) {
    Problem(p, Shown(p) + ": expected " + what + ", got " + JsonGot(v));
    opaque_.insert(p);  // no unknown keys below a value of the wrong kind
  }
  return ok;
}

bool DocumentReader::InRange(const DocRow& row, const std::string& p, const Json& v) {
  const double x = v.get<double>();
  const std::string name = document_detail::LastToken(row.key);
  if (!std::isfinite(x)) {
    Violation(p, v, name + " is finite");
    return false;
  }
  if (row.min_inclusive ? x < row.min : x <= row.min) {
    Violation(p, v, Bound(name, row.min_inclusive ? ">=" : ">", row.min));
    return false;
  }
  if (std::isfinite(row.max) && (row.max_inclusive ? x > row.max : x >= row.max)) {
    Violation(p, v, Bound(name, row.max_inclusive ? "<=" : "<", row.max));
    return false;
  }
  return true;
}

int DocumentReader::Choice(const DocRow& row, const std::string& p, const Json& v) {
  if (!Expect(p, v, v.is_string(), "a string")) return -1;
  const std::string s = v.get<std::string>();
  for (std::size_t i = 0; i < row.choices.size(); ++i)
    if (s == row.choices[i]) return static_cast<int>(i);
  std::string set;
  for (const std::string& c : row.choices) set += (set.empty() ? "\"" : ", \"") + c + "\"";
  Violation(p, v, document_detail::LastToken(row.key) + " in {" + set + "}");
  return -1;
}

void DocumentReader::Read(const DocRow& row, const std::string& p, const Json& v, double* out) {
  if (!Expect(p, v, v.is_number(), "a number")) return;
  if (InRange(row, p, v)) *out = v.get<double>() * row.scale + row.offset;
}

bool DocumentReader::Integer(const DocRow& row, const std::string& p, const Json& v) {
  return Expect(p, v, v.is_number_integer(), "an integer") && InRange(row, p, v);
}

void DocumentReader::Read(const DocRow&, const std::string& p, const Json& v, bool* out) {
  if (Expect(p, v, v.is_boolean(), "a boolean (true or false)")) *out = v.get<bool>();
}

void DocumentReader::Read(const DocRow& row, const std::string& p, const Json& v,
                          std::string* out) {
  if (!row.choices.empty()) {
    const int i = Choice(row, p, v);
    if (i >= 0) *out = row.choices[static_cast<std::size_t>(i)];
    return;
  }
  if (!Expect(p, v, v.is_string(), "a string")) return;
  if (row.non_empty && v.get_ref<const std::string&>().empty()) {
    Violation(p, v, document_detail::LastToken(row.key) + " is not empty");
    return;
  }
  *out = v.get<std::string>();
}

void DocumentReader::Read(const DocRow&, const std::string& p, const Json& v, Json* out) {
  Opaque(p);
  *out = v;
}

void DocumentReader::ReportUnknownKeys() {
  // Walk the document; a member no row declared is unknown, suggested among declared siblings.
  std::map<std::string, std::vector<std::string>> known_children;
  for (const auto& [pointer, descend] : declared_)
    known_children[Parent(pointer)].push_back(document_detail::LastToken(pointer));
  struct Walker {
    DocumentReader& r;
    std::map<std::string, std::vector<std::string>>& known;
    void Walk(const Json& node, const std::string& at) {
      if (r.opaque_.count(at)) return;
      if (node.is_object()) {
        for (auto it = node.begin(); it != node.end(); ++it) {
          const std::string q = at + "/" + EscapeToken(it.key());
          const auto d = r.declared_.find(q);
          if (d == r.declared_.end()) {
            const auto siblings = known.find(at);
            const std::string hint =
                siblings == known.end() ? std::string() : Suggest(it.key(), siblings->second);
            const std::string shown = r.Shown(q);  // a merged key: where the file has it
            r.Problem(q, "unknown key " + shown +
                             (hint.empty() ? ""
                                           : " (did you mean " + Parent(shown) + "/" +
                                                 EscapeToken(hint) + "?)"));
          } else if (d->second) {
            Walk(*it, q);
          }
        }
      } else if (node.is_array()) {
        for (std::size_t i = 0; i < node.size(); ++i) {
          const std::string q = at + "/" + std::to_string(i);
          const auto d = r.declared_.find(q);
          if (d != r.declared_.end() && d->second) Walk(node[i], q);
        }
      }
    }
  };
  Walker{*this, known_children}.Walk(root_, "");
}

// ---------------------------------------------------------------------------------------------
// DocumentWriter

void DocumentWriter::Put(const std::string& key, Json value) {
  Json* node = &out_;
  const std::vector<std::string> tokens = Tokens(key);
  for (std::size_t i = 0; i + 1 < tokens.size(); ++i) {
    Json& child = (*node)[tokens[i]];
    if (child.is_null()) child = Json::object();
    node = &child;
  }
  (*node)[tokens.back()] = std::move(value);
}

bool DocumentWriter::AtDefault(const DocRow& row, double v) {
  return v == row.default_number * row.scale + row.offset;
}

Json DocumentWriter::Write(const DocRow& row, const double* v) {
  return NumberOrNull(ToFileUnits(*v, row.scale, row.offset));
}

void WriteDefaultsOfSets(Json* j, const Json& defaults, const std::vector<std::string>& sets) {
  if (!j->is_object()) return;
  for (const std::string& item : sets) {
    const std::string ptr = item.substr(0, item.find('='));
    if (ptr.empty() || ptr[0] != '/') continue;
    try {
      const Json::json_pointer p(ptr);
      if (j->contains(p) || !defaults.contains(p)) continue;
      const Json& d = defaults.at(p);
      if (d.is_object() || d.is_array()) continue;
      // Only below objects the document has or omits, never into a value of another kind.
      Json::json_pointer up = p.parent_pointer();
      while (!up.empty() && !j->contains(up)) up = up.parent_pointer();
      if (!j->at(up).is_object()) continue;
      (*j)[p] = d;
    } catch (const Json::exception&) {
      // A malformed pointer: ApplyOverrides names it.
    }
  }
}

// ---------------------------------------------------------------------------------------------
// SchemaWriter

Json SchemaWriter::Decorate(const DocRow& row, Json s) {
  if (!row.doc.empty()) s["description"] = row.doc;
  return s;
}

Json SchemaWriter::Leaf(const DocRow& row, const char* type) {
  const std::string t = type;
  Json s = Json::object();
  if (t == "number") {
    s = schema::Number(row.min, row.max, row.doc, !row.min_inclusive, !row.max_inclusive);
  } else if (t == "integer") {
    s = schema::Integer(std::isfinite(row.min) ? static_cast<long long>(row.min)
                                               : std::numeric_limits<long long>::min(),
                        std::isfinite(row.max) ? static_cast<long long>(row.max)
                                               : std::numeric_limits<long long>::max(),
                        row.doc);
  } else if (t == "string") {
    s = schema::String(row.choices, row.doc);
    if (row.non_empty && row.choices.empty()) s["minLength"] = 1;
  } else {
    s["type"] = t;
    s = Decorate(row, std::move(s));
  }
  if (row.has_default && !row.omit_at_default) {
    if (t == "number") s["default"] = row.default_number;
    if (t == "integer") s["default"] = static_cast<long long>(row.default_number);
    if (t == "boolean") s["default"] = row.default_number != 0;
    if (t == "string") s["default"] = row.default_text;
  }
  return s;
}

void SchemaWriter::Put(const DocRow& row, Json s, bool required) {
  Json* node = &out_;
  const std::vector<std::string> tokens = Tokens(row.key);
  auto close = [](Json& o) {
    if (!o.contains("type")) {
      o["type"] = "object";
      o["properties"] = Json::object();
      o["required"] = Json::array();
      o["additionalProperties"] = false;
    }
  };
  close(*node);
  for (std::size_t i = 0; i + 1 < tokens.size(); ++i) {
    Json& props = (*node)["properties"];
    Json& child = props[tokens[i]];
    close(child);
    bool listed = false;
    for (const Json& r : (*node)["required"]) listed = listed || r == tokens[i];
    if (required && !listed) (*node)["required"].push_back(tokens[i]);
    node = &child;
  }
  (*node)["properties"][tokens.back()] = std::move(s);
  if (required) (*node)["required"].push_back(tokens.back());
}

// ---------------------------------------------------------------------------------------------
// KeyTableWriter

void KeyTableWriter::Line(const DocRow& row, const std::string& pointer, const std::string& kind,
                          bool optional) {
  std::string range;
  if (!row.choices.empty()) {
    for (const std::string& c : row.choices) {
      // A choice with a control character (a tab delimiter) as its JSON text: "\t".
      const bool control = std::any_of(
          c.begin(), c.end(), [](char ch) { return static_cast<unsigned char>(ch) < 0x20; });
      range += (range.empty() ? "" : ", ") + ("`" + (control ? Json(c).dump() : c) + "`");
    }
  } else if (std::isfinite(row.min) || std::isfinite(row.max)) {
    if (std::isfinite(row.min) && std::isfinite(row.max) && row.min_inclusive &&
        row.max_inclusive) {
      range = document_detail::Num(row.min) + " … " + document_detail::Num(row.max);
    } else {
      if (std::isfinite(row.min))
        range = std::string(row.min_inclusive ? "≥ " : "> ") + document_detail::Num(row.min);
      if (std::isfinite(row.max))
        range += std::string(range.empty() ? "" : ", ") + (row.max_inclusive ? "≤ " : "< ") +
                 document_detail::Num(row.max);
    }
  }
  std::string def = "required";
  if (optional) {
    def = "optional";
  } else if (row.has_default) {
    if (kind == "number" || kind == "integer") {
      def = document_detail::Num(row.default_number);
    } else if (kind == "flag") {
      def = row.default_number != 0 ? "true" : "false";
    } else if (kind == "text" || kind == "choice") {
      def = "`\"" + row.default_text + "\"`";
    } else {
      def = "empty";
    }
  }
  rows_.push_back({pointer, kind, range, def, row.doc});
}

std::string KeyTableMarkdown(const std::vector<KeyRow>& rows) {
  std::string text = "| key | kind | range | default | meaning |\n|---|---|---|---|---|\n";
  for (const KeyRow& r : rows)
    text += "| `" + r.key + "` | " + r.kind + " | " + r.range + " | " + r.default_value + " | " +
            r.meaning + " |\n";
  return text;
}

}  // namespace idisim::io
