// The document layer: archives that walk a struct's Serialize(Archive*) (core/document.h) and
//   - DocumentReader: read a JSON document strictly: every problem collected with its JSON
//     pointer, one grammar for all formats ("missing key P (doc)", "P: expected a number, got
//     string \"x\"", "P = 5: violated constraint key <= 3", "unknown key P (did you mean Q?)"),
//     each noting the --set item a value came from;
//   - DocumentWriter: write the struct as its canonical document (keys in row order, numbers in
//     file units as their shortest decimal, optional terms left out at their default);
//   - SchemaWriter: the JSON Schema (draft 2020-12) of the document;
//   - KeyTableWriter: the Markdown key table of docs/;
//   - DefaultFiller: every row with a default set to it.
// Rules across keys are not rows: a format checks its finished struct after reading (the Ceres
// IsValid style) and adds its problems to the same DocumentProblems.
// SPDX-License-Identifier: MIT
#pragma once

#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "core/document.h"
#include "io/json.h"

namespace idisim::io {

/// Where the values of a document that was put together before reading came from (a measurement
/// set's points merged over its /defaults): a pointer of the read document → the pointer of the
/// file that holds its value. Messages name the file's pointer; one below an alias maps with it.
using PointerAliases = std::map<std::string, std::string>;
/// The pointer of the file `pointer` of the read document stands for (itself without an alias).
std::string AliasedPointer(const std::string& pointer, const PointerAliases* aliases);

/// The problems of one document, so that a user sees all of them at once: each line is
/// "<label>: <message>[ (value from --set ...)]", each only once (a merged value read in several
/// places has one problem); ThrowIfAny lists at most 20 of them.
class DocumentProblems {
 public:
  explicit DocumentProblems(std::string label, const SetOrigins* origins = nullptr)
      : label_(std::move(label)), origins_(origins) {}

  /// A problem about `pointer`.
  void Add(const std::string& pointer, const std::string& message);
  /// A whole line (from another collector of the same document).
  void AddLine(const std::string& line) { lines_.push_back(line); }
  const std::vector<std::string>& Lines() const { return lines_; }
  bool Empty() const { return lines_.empty(); }
  const std::string& Label() const { return label_; }
  /// Throws ConfigError with the lines, one per line.
  void ThrowIfAny() const;

 private:
  std::string label_;
  const SetOrigins* origins_;
  std::vector<std::string> lines_;
};

namespace document_detail {

template <typename T>
struct IsVector : std::false_type {};
template <typename T>
struct IsVector<std::vector<T>> : std::true_type {};
template <typename T>
struct IsVector<NamedList<T>> : std::false_type {};  // a named list is an object
template <typename T>
struct IsMap : std::false_type {};
template <typename T>
struct IsMap<NamedList<T>> : std::true_type {};
template <typename T>
struct IsVariant : std::false_type {};
template <typename... Ts>
struct IsVariant<std::variant<Ts...>> : std::true_type {};
/// An integer member (int, long long, unsigned ...), not a flag.
template <typename T>
inline constexpr bool kIsInteger = std::is_integral_v<T> && !std::is_same_v<T, bool>;
template <typename T>
struct IsOptional : std::false_type {};
template <typename T>
struct IsOptional<std::optional<T>> : std::true_type {};

/// An archive that accepts every row and does nothing: detects a Serialize member.
struct NullArchive {
  template <typename T>
  void Visit(const DocRow&, T*) {}
};
template <typename T, typename = void>
struct IsDocument : std::false_type {};
template <typename T>
struct IsDocument<
    T, std::void_t<decltype(std::declval<T&>().Serialize(static_cast<NullArchive*>(nullptr)))>>
    : std::true_type {};

/// The row an alternative of a variant reads with: the choices are the keywords of its text
/// alternative, not of the others (["a", "b"] of KeywordOr<Names> is not "all").
template <typename A>
DocRow AlternativeRow(const DocRow& row) {
  DocRow r = row;
  if constexpr (!std::is_same_v<A, std::string> && !std::is_enum_v<A>) r.choices.clear();
  return r;
}

/// "a/b" under prefix "/x" → "/x/a/b".
inline std::string Join(const std::string& prefix, const std::string& key) {
  return prefix + "/" + key;
}
/// The last token of a pointer or key path ("stop/speed_tolerance" → "speed_tolerance").
std::string LastToken(const std::string& path);
/// Shortest %g text of a number for messages and tables.
std::string Num(double v);

}  // namespace document_detail

/// Sets every row that has a default to it (numbers in SI); leaves the others.
class DefaultFiller {
 public:
  template <typename T>
  void Visit(const DocRow& row, T* value) {
    if constexpr (document_detail::IsDocument<T>::value) {
      value->Serialize(this);
    } else if constexpr (document_detail::IsOptional<T>::value) {
      *value = std::nullopt;
    } else if (row.has_default) {
      Set(row, value);
    }
  }

 private:
  static void Set(const DocRow& row, double* v) {
    *v = row.default_number * row.scale + row.offset;
  }
  template <typename I>
  static std::enable_if_t<document_detail::kIsInteger<I>> Set(const DocRow& row, I* v) {
    *v = static_cast<I>(row.default_number);
  }
  static void Set(const DocRow& row, bool* v) { *v = row.default_number != 0; }
  static void Set(const DocRow& row, std::string* v) { *v = row.default_text; }
  template <typename E>
  static std::enable_if_t<std::is_enum_v<E>> Set(const DocRow& row, E* v) {
    for (std::size_t i = 0; i < row.choices.size(); ++i)
      if (row.choices[i] == row.default_text) *v = static_cast<E>(i);
  }
  template <typename T>
  static std::enable_if_t<document_detail::IsVector<T>::value || document_detail::IsMap<T>::value ||
                          std::is_same_v<T, Json> || document_detail::IsVariant<T>::value>
  Set(const DocRow&, T* v) {
    *v = T{};
  }
};

/// Reads a document strictly into a struct. Visit every row (Serialize), then ReportUnknownKeys.
class DocumentReader {
 public:
  /// `aliases`: the file's pointers of values the document took from elsewhere, for messages.
  DocumentReader(const Json& root, DocumentProblems* problems,
                 const PointerAliases* aliases = nullptr)
      : root_(root), pr_(problems), aliases_(aliases) {}
  /// The reader keeps a reference to the document: a temporary would not outlive it.
  DocumentReader(Json&& root, DocumentProblems* problems,
                 const PointerAliases* aliases = nullptr) = delete;

  template <typename T>
  void Visit(const DocRow& row, T* value) {
    const std::string p = document_detail::Join(prefix_, row.key);
    Declare(p, document_detail::IsDocument<T>::value || IsContainer<T>());
    const Json* v = Find(p);
    if (v == nullptr) {
      if (!BlockedByParent(p)) Absent(row, p, value);
      return;
    }
    Read(row, p, *v, value);
  }

  /// Adds "unknown key P" for every key of the document no row declared, with the nearest
  /// declared sibling as a suggestion.
  void ReportUnknownKeys();

 private:
  template <typename T>
  static constexpr bool IsContainer() {
    if constexpr (document_detail::IsOptional<T>::value) {
      return IsContainer<typename T::value_type>() ||
             document_detail::IsDocument<typename T::value_type>::value;
    } else {
      return document_detail::IsVector<T>::value || document_detail::IsMap<T>::value ||
             document_detail::IsVariant<T>::value;
    }
  }

  /// Records `pointer` (and its parents) as declared; `descend`: its members are checked too.
  void Declare(const std::string& pointer, bool descend);
  /// Marks a value whose content is not the layer's to check (a Json value): no unknown keys.
  void Opaque(const std::string& pointer) { opaque_.insert(pointer); }
  const Json* Find(const std::string& pointer) const;

  template <typename T>
  void Absent(const DocRow& row, const std::string& p, T* value) {
    if constexpr (document_detail::IsOptional<T>::value) {
      *value = std::nullopt;
    } else if (row.has_default) {
      if constexpr (document_detail::IsDocument<T>::value) {
        DefaultFiller filler;
        value->Serialize(&filler);
      } else {
        DefaultFiller filler;
        filler.Visit(row, value);
      }
    } else {
      Missing(row, p);
    }
  }
  void Missing(const DocRow& row, const std::string& p);
  /// True (and the problem named once) when a parent of `p` is in the document but no object.
  bool BlockedByParent(const std::string& p);
  /// The pointer a message names for `p` (the file's, io::AliasedPointer).
  std::string Shown(const std::string& p) const { return AliasedPointer(p, aliases_); }
  void Problem(const std::string& p, const std::string& message) { pr_->Add(Shown(p), message); }
  void Violation(const std::string& p, const Json& v, const std::string& rule);
  bool Expect(const std::string& p, const Json& v, bool ok, const char* what);
  /// A number in the row's range (file units); false after a problem.
  bool InRange(const DocRow& row, const std::string& p, const Json& v);
  /// The index of a choice; -1 after a problem.
  int Choice(const DocRow& row, const std::string& p, const Json& v);

  void Read(const DocRow& row, const std::string& p, const Json& v, double* out);
  /// An integer in the row's range; false after a problem.
  bool Integer(const DocRow& row, const std::string& p, const Json& v);
  /// An integer that the member's type holds; false after a problem.
  template <typename I>
  bool FitsIn(const DocRow& row, const std::string& p, const Json& v) {
    using L = std::numeric_limits<I>;
    const std::string name = document_detail::LastToken(row.key);
    if (v.is_number_unsigned()) {
      if (v.get<unsigned long long>() <= static_cast<unsigned long long>(L::max())) return true;
    } else {
      const long long x = v.get<long long>();
      if (x < 0 && !L::is_signed) {
        Violation(p, v, name + " >= 0");
        return false;
      }
      if (x >= static_cast<long long>(L::min()) &&
          (x < 0 ||
           static_cast<unsigned long long>(x) <= static_cast<unsigned long long>(L::max())))
        return true;
    }
    Violation(p, v, name + " <= " + std::to_string(L::max()));
    return false;
  }
  void Read(const DocRow& row, const std::string& p, const Json& v, bool* out);
  void Read(const DocRow& row, const std::string& p, const Json& v, std::string* out);
  void Read(const DocRow& row, const std::string& p, const Json& v, Json* out);

  template <typename I>
  std::enable_if_t<document_detail::kIsInteger<I>> Read(const DocRow& row, const std::string& p,
                                                        const Json& v, I* out) {
    if (Integer(row, p, v) && FitsIn<I>(row, p, v)) *out = v.get<I>();
  }

  template <typename E>
  std::enable_if_t<std::is_enum_v<E>> Read(const DocRow& row, const std::string& p, const Json& v,
                                           E* out) {
    const int i = Choice(row, p, v);
    if (i >= 0) *out = static_cast<E>(i);
  }
  template <typename S>
  std::enable_if_t<document_detail::IsDocument<S>::value> Read(const DocRow&, const std::string& p,
                                                               const Json& v, S* out) {
    if (!Expect(p, v, v.is_object(), "an object")) return;
    std::string saved = std::move(prefix_);
    prefix_ = p;
    out->Serialize(this);
    prefix_ = std::move(saved);
  }
  template <typename T>
  void Read(const DocRow& row, const std::string& p, const Json& v, std::vector<T>* out) {
    if (!Expect(p, v, v.is_array(), "an array")) return;
    if (row.non_empty && v.empty())
      Violation(p, v, document_detail::LastToken(row.key) + " is not empty");
    out->assign(v.size(), T{});
    DocRow item = row;  // its key names the array in messages; its range is each element's
    item.non_empty = false;
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string q = p + "/" + std::to_string(i);
      Declare(q, true);
      if constexpr (document_detail::IsDocument<T>::value) {
        DefaultFiller filler;
        (*out)[i].Serialize(&filler);
      }
      Read(item, q, v[i], &(*out)[i]);
    }
  }
  /// The first alternative whose JSON kind the value has (an object: a struct or a map; an
  /// array; a number; a string; a flag).
  template <typename... Ts>
  void Read(const DocRow& row, const std::string& p, const Json& v, std::variant<Ts...>* out) {
    bool done = false;
    auto attempt = [&](auto* tag) {
      using A = std::remove_pointer_t<decltype(tag)>;
      if (done || !Matches<A>(v)) return;
      done = true;
      A item{};
      if constexpr (document_detail::IsDocument<A>::value) {
        DefaultFiller filler;
        item.Serialize(&filler);
      }
      Read(document_detail::AlternativeRow<A>(row), p, v, &item);
      *out = std::move(item);
    };
    (attempt(static_cast<Ts*>(nullptr)), ...);
    if (!done) {
      std::string kinds;
      ((kinds += (kinds.empty() ? "" : " or ") + std::string(KindName<Ts>())), ...);
      Expect(p, v, false, kinds.c_str());
    }
  }
  template <typename A>
  static bool Matches(const Json& v) {
    if constexpr (document_detail::IsDocument<A>::value || document_detail::IsMap<A>::value) {
      return v.is_object();
    } else if constexpr (document_detail::IsVector<A>::value) {
      return v.is_array();
    } else if constexpr (std::is_same_v<A, bool>) {
      return v.is_boolean();
    } else if constexpr (std::is_arithmetic_v<A>) {
      return v.is_number();
    } else if constexpr (std::is_same_v<A, std::string> || std::is_enum_v<A>) {
      return v.is_string();
    } else {
      return true;
    }
  }
  template <typename A>
  static const char* KindName() {
    if constexpr (document_detail::IsDocument<A>::value || document_detail::IsMap<A>::value) {
      return "an object";
    } else if constexpr (document_detail::IsVector<A>::value) {
      return "an array";
    } else if constexpr (std::is_same_v<A, bool>) {
      return "a boolean";
    } else if constexpr (std::is_arithmetic_v<A>) {
      return "a number";
    } else {
      return "a string";
    }
  }
  template <typename T>
  void Read(const DocRow& row, const std::string& p, const Json& v, NamedList<T>* out) {
    if (!Expect(p, v, v.is_object(), "an object")) return;
    if (row.non_empty && v.empty())
      Violation(p, v, document_detail::LastToken(row.key) + " is not empty");
    out->clear();
    for (auto it = v.begin(); it != v.end(); ++it) {
      const std::string q = p + "/" + EscapeToken(it.key());
      Declare(q, true);
      T item{};
      if constexpr (document_detail::IsDocument<T>::value) {
        DefaultFiller filler;
        item.Serialize(&filler);
      }
      DocRow entry = row;  // its key names the map in messages
      entry.has_default = false;
      entry.non_empty = false;
      Read(entry, q, *it, &item);
      out->emplace_back(it.key(), std::move(item));
    }
  }
  template <typename T>
  void Read(const DocRow& row, const std::string& p, const Json& v, std::optional<T>* out) {
    T item{};
    if constexpr (document_detail::IsDocument<T>::value) {
      DefaultFiller filler;
      item.Serialize(&filler);
    }
    Read(row, p, v, &item);
    *out = std::move(item);
  }

  const Json& root_;
  DocumentProblems* pr_;
  const PointerAliases* aliases_;
  std::string prefix_;                    ///< pointer of the object being read
  std::map<std::string, bool> declared_;  ///< pointer → its members are checked
  std::set<std::string> opaque_;          ///< pointers whose content is not checked
};

/// Writes a struct as its canonical document.
class DocumentWriter {
 public:
  template <typename T>
  void Visit(const DocRow& row, T* value) {
    if (defaults_only_ && !row.has_default && !document_detail::IsDocument<T>::value) return;
    if constexpr (document_detail::IsOptional<T>::value) {
      if (!value->has_value()) return;
      Put(row.key, Write(row, &**value));
    } else {
      if (row.omit_at_default && AtDefault(row, *value)) return;
      Put(row.key, Write(row, value));
    }
  }
  /// The document written so far.
  const Json& Result() const { return out_; }

  /// The canonical document of `s`.
  template <typename S>
  static Json Of(const S& s) {
    DocumentWriter w;
    const_cast<S&>(s).Serialize(&w);  // Serialize only reads through a writer
    return w.out_;
  }
  /// The keys of S that have a default, with it (nested structs included).
  template <typename S>
  static Json DefaultsOf() {
    S s{};
    DefaultFiller filler;
    s.Serialize(&filler);
    DocumentWriter w;
    w.defaults_only_ = true;
    s.Serialize(&w);
    return w.out_;
  }

 private:
  void Put(const std::string& key, Json value);
  static bool AtDefault(const DocRow& row, double v);
  static bool AtDefault(const DocRow& row, bool v) { return v == (row.default_number != 0); }
  static bool AtDefault(const DocRow& row, const std::string& v) { return v == row.default_text; }
  template <typename T>
  static bool AtDefault(const DocRow& row, const T& v) {
    if constexpr (document_detail::kIsInteger<T>) {
      return static_cast<double>(v) == row.default_number;
    } else if constexpr (std::is_enum_v<T>) {
      const auto i = static_cast<std::size_t>(v);
      return i < row.choices.size() && row.choices[i] == row.default_text;
    } else if constexpr (document_detail::IsVector<T>::value || document_detail::IsMap<T>::value) {
      return v.empty();
    } else {
      return false;
    }
  }

  static Json Write(const DocRow& row, const double* v);
  template <typename I>
  static std::enable_if_t<document_detail::kIsInteger<I>, Json> Write(const DocRow&, const I* v) {
    return Json(*v);
  }
  static Json Write(const DocRow&, const bool* v) { return Json(*v); }
  static Json Write(const DocRow&, const std::string* v) { return Json(*v); }
  static Json Write(const DocRow&, const Json* v) { return *v; }
  template <typename E>
  static std::enable_if_t<std::is_enum_v<E>, Json> Write(const DocRow& row, const E* v) {
    const auto i = static_cast<std::size_t>(*v);
    return i < row.choices.size() ? Json(row.choices[i]) : Json(nullptr);
  }
  template <typename S>
  static std::enable_if_t<document_detail::IsDocument<S>::value, Json> Write(const DocRow&,
                                                                             const S* v) {
    return Of(*v);
  }
  template <typename T>
  static Json Write(const DocRow& row, const std::vector<T>* v) {
    Json a = Json::array();
    for (const T& item : *v) a.push_back(Write(row, &item));
    return a;
  }
  template <typename... Ts>
  static Json Write(const DocRow& row, const std::variant<Ts...>* v) {
    return std::visit([&](const auto& item) { return Write(row, &item); }, *v);
  }
  template <typename T>
  static Json Write(const DocRow& row, const NamedList<T>* v) {
    Json o = Json::object();
    for (const auto& [key, item] : *v) o[key] = Write(row, &item);
    return o;
  }

  Json out_ = Json::object();
  bool defaults_only_ = false;
};

/// Writes the JSON Schema of a document type (draft 2020-12 keywords).
class SchemaWriter {
 public:
  template <typename T>
  void Visit(const DocRow& row, T*) {
    Put(row, SchemaOf<T>(row), !(row.has_default || document_detail::IsOptional<T>::value));
  }
  const Json& Result() const { return out_; }

  /// The schema of document type S: a closed object of its rows.
  template <typename S>
  static Json Of() {
    SchemaWriter w;
    S s{};
    s.Serialize(&w);
    return w.out_;
  }

 private:
  /// Places a row's schema at its (possibly nested) key; `required`: listed in "required".
  void Put(const DocRow& row, Json schema, bool required);
  static Json Leaf(const DocRow& row, const char* type);
  static Json Decorate(const DocRow& row, Json schema);

  template <typename T>
  static Json SchemaOf(const DocRow& row) {
    if constexpr (document_detail::IsOptional<T>::value) {
      return SchemaOf<typename T::value_type>(row);
    } else if constexpr (std::is_same_v<T, double>) {
      return Leaf(row, "number");
    } else if constexpr (document_detail::kIsInteger<T>) {
      return Leaf(row, "integer");
    } else if constexpr (std::is_same_v<T, bool>) {
      return Leaf(row, "boolean");
    } else if constexpr (std::is_same_v<T, std::string> || std::is_enum_v<T>) {
      return Leaf(row, "string");
    } else if constexpr (std::is_same_v<T, Json>) {
      return Decorate(row, Json::object());
    } else if constexpr (document_detail::IsDocument<T>::value) {
      return Decorate(row, Of<T>());
    } else if constexpr (document_detail::IsVariant<T>::value) {
      return Decorate(row, Json{{"anyOf", AnyOf(row, static_cast<T*>(nullptr))}});
    } else if constexpr (document_detail::IsVector<T>::value) {
      Json a = Leaf(row, "array");
      DocRow item = row;
      item.doc.clear();
      item.has_default = false;
      item.non_empty = false;
      a["items"] = SchemaOf<typename T::value_type>(item);
      if (row.non_empty) a["minItems"] = 1;
      return a;
    } else {
      static_assert(document_detail::IsMap<T>::value, "a row of a type the layer does not know");
      Json o = Leaf(row, "object");
      DocRow item = row;
      item.doc.clear();
      item.has_default = false;
      item.non_empty = false;
      o["additionalProperties"] = SchemaOf<typename T::value_type::second_type>(item);
      if (row.non_empty) o["minProperties"] = 1;
      return o;
    }
  }

  template <typename... Ts>
  static Json AnyOf(const DocRow& row, std::variant<Ts...>*) {
    DocRow item = row;
    item.doc.clear();
    return Json::array({SchemaOf<Ts>(document_detail::AlternativeRow<Ts>(item))...});
  }

  Json out_ = Json::object();
};

/// One line of a key table: the key's JSON pointer, its kind, range, default and meaning (the
/// cells as docs/ shows them: choices and text defaults in backticks).
struct KeyRow {
  std::string key, kind, range, default_value, meaning;
};

/// The Markdown table of `rows` (header and one line per key, each ending in a newline).
std::string KeyTableMarkdown(const std::vector<KeyRow>& rows);

/// Collects the key table of a document type for docs/ and Python.
class KeyTableWriter {
 public:
  template <typename T>
  void Visit(const DocRow& row, T*) {
    const std::string p = document_detail::Join(prefix_, row.key);
    if constexpr (document_detail::IsDocument<T>::value) {
      Descend<T>(p);
    } else {
      Line(row, p, KindOf<T>(row), document_detail::IsOptional<T>::value);
      Inside<T>(p);
    }
  }

  /// The key rows of document type S, in row order.
  template <typename S>
  static std::vector<KeyRow> RowsOf() {
    KeyTableWriter w;
    S s{};
    s.Serialize(&w);
    return w.rows_;
  }
  /// The Markdown table of document type S.
  template <typename S>
  static std::string Of() {
    return KeyTableMarkdown(RowsOf<S>());
  }

 private:
  void Line(const DocRow& row, const std::string& pointer, const std::string& kind, bool optional);

  template <typename T>
  static std::string KindOf(const DocRow& row) {
    if constexpr (document_detail::IsOptional<T>::value) {
      return KindOf<typename T::value_type>(row);
    } else if constexpr (std::is_same_v<T, double>) {
      return "number";
    } else if constexpr (document_detail::kIsInteger<T>) {
      return "integer";
    } else if constexpr (std::is_same_v<T, bool>) {
      return "flag";
    } else if constexpr (std::is_same_v<T, std::string> || std::is_enum_v<T>) {
      return row.choices.empty() ? "text" : "choice";
    } else if constexpr (std::is_same_v<T, Json>) {
      return "any";
    } else if constexpr (document_detail::IsVector<T>::value) {
      return "array of " + Plural(KindOf<typename T::value_type>(row));
    } else if constexpr (document_detail::IsMap<T>::value) {
      return "map of " + Plural(KindOf<typename T::value_type::second_type>(row));
    } else if constexpr (document_detail::IsVariant<T>::value) {
      return Alternatives(row, static_cast<T*>(nullptr));
    } else {
      return "object";
    }
  }

  /// The rows of document type S under pointer p.
  template <typename S>
  void Descend(const std::string& p) {
    std::string saved = std::move(prefix_);
    prefix_ = p;
    S sub{};
    sub.Serialize(this);
    prefix_ = std::move(saved);
  }
  /// The rows inside a value of type T: an optional struct's, an array element's (`/<i>`), a
  /// named entry's (`/<name>`), each alternative's.
  template <typename T>
  void Inside(const std::string& p) {
    if constexpr (document_detail::IsDocument<T>::value) {
      Descend<T>(p);
    } else if constexpr (document_detail::IsOptional<T>::value) {
      Inside<typename T::value_type>(p);
    } else if constexpr (document_detail::IsMap<T>::value) {
      Inside<typename T::value_type::second_type>(p + "/<name>");
    } else if constexpr (document_detail::IsVector<T>::value) {
      Inside<typename T::value_type>(p + "/<i>");
    } else if constexpr (document_detail::IsVariant<T>::value) {
      InsideEach(p, static_cast<T*>(nullptr));
    }
  }
  template <typename... Ts>
  void InsideEach(const std::string& p, std::variant<Ts...>*) {
    (Inside<Ts>(p), ...);
  }

  /// "numbers", "values", "(object or array of objects)": the entries of an array or a map.
  static std::string Plural(const std::string& kind) {
    if (kind.find(' ') != std::string::npos) return "(" + kind + ")";
    if (kind == "any") return "values";
    return kind + "s";
  }

  template <typename... Ts>
  static std::string Alternatives(const DocRow& row, std::variant<Ts...>*) {
    std::string out;
    ((out += (out.empty() ? "" : " or ") + KindOf<Ts>(document_detail::AlternativeRow<Ts>(row))),
     ...);
    return out;
  }

  std::string prefix_;
  std::vector<KeyRow> rows_;
};

/// Reads document `j` into `out` strictly: every row, then the unknown keys, into `problems`
/// (naming the file's pointers of `aliases`).
template <typename S>
void ReadDocument(const Json& j, S* out, DocumentProblems* problems,
                  const PointerAliases* aliases = nullptr) {
  DocumentReader reader(j, problems, aliases);
  out->Serialize(&reader);
  reader.ReportUnknownKeys();
}

/// Before `--set` items are applied to a document of type S: each item whose pointer the document
/// omits but whose row has a default gets that default written in, so that --set reaches every
/// key with a default, as if the file gave it. Items of other pointers are left to ApplyOverrides.
void WriteDefaultsOfSets(Json* j, const Json& defaults, const std::vector<std::string>& sets);
template <typename S>
void WriteDefaultsOfSets(Json* j, const std::vector<std::string>& sets) {
  WriteDefaultsOfSets(j, DocumentWriter::DefaultsOf<S>(), sets);
}

}  // namespace idisim::io
