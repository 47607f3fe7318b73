// The document layer's row: one key of an input file with everything the readers, writers and
// docs need to know about it, built by name like a field-registry row (core/field.h) and widened
// to every value kind. A plain struct lists its keys once, in a Serialize(Archive*) member next to
// its definition (Drake's style):
//
//   template <typename Archive>
//   void Serialize(Archive* a) {
//     a->Visit(Key("speed_rpm").Si(units::kRadSPerRpm).AtLeast(100).AtMost(10000)
//                  .Doc("initial engine speed [rpm]"), &speed_rad_s);
//     a->Visit(Key("load/type").Choices({"rigid", "linear", "quadratic"}), &load);
//   }
//
// The member's C++ type says the value kind: double (a number in file units, stored as
// value·scale + offset), int (an integer), bool (a flag), std::string (text, or a choice when the
// row has choices), an enum (a choice; the enum's values are 0, 1, … in the order of the
// choices), a struct with its own Serialize (an object), std::vector of numbers or of structs
// (an array), NamedList<T> (an object of named entries, kept in file order), std::optional<T> (a
// key that may be absent), std::variant<A, B> (the alternative whose JSON kind the value has). A
// key with '/' in it places the value in nested objects of the file. The archives (io/document.h)
// read strictly, write canonically, and write the JSON Schema and the key table of docs/ from the
// same rows; rules across keys are a separate check of the finished struct. No JSON here: core does
// not depend on a file format. SPDX-License-Identifier: MIT
#pragma once

#include <initializer_list>
#include <limits>
#include <string>
#include <utility>
#include <vector>

namespace idisim {

/// An object of named entries in file order: {"name": T, ...}.
template <typename T>
using NamedList = std::vector<std::pair<std::string, T>>;

struct DocRow {
  std::string key;     ///< path relative to the enclosing object, with its unit ("speed_rpm")
  double scale = 1.0;  ///< numbers: value_SI = value_file · scale + offset
  double offset = 0.0;
  double min = -std::numeric_limits<double>::infinity();  ///< numbers, integers: file units
  double max = std::numeric_limits<double>::infinity();
  bool min_inclusive = true, max_inclusive = true;
  bool has_default = false;          ///< the key may be omitted; it then takes the default
  double default_number = 0;         ///< numbers, integers (file units), flags (0 or 1)
  std::string default_text;          ///< text and choices
  bool omit_at_default = false;      ///< the writer leaves the key out while it has its default
  std::vector<std::string> choices;  ///< text that must be one of these (an enum: in order)
  bool non_empty = false;            ///< text, arrays, maps: at least one character / entry
  std::string doc;                   ///< meaning, unit, source: one line

  DocRow Si(double s, double o = 0.0) const {
    DocRow r = *this;
    r.scale = s;
    r.offset = o;
    return r;
  }
  DocRow Above(double v) const { return Lower(v, false); }
  DocRow AtLeast(double v) const { return Lower(v, true); }
  DocRow Below(double v) const { return Upper(v, false); }
  DocRow AtMost(double v) const { return Upper(v, true); }
  /// Inclusive range [lo, hi].
  DocRow Range(double lo, double hi) const { return AtLeast(lo).AtMost(hi); }
  DocRow Default(double v) const {
    DocRow r = *this;
    r.has_default = true;
    r.default_number = v;
    return r;
  }
  DocRow DefaultText(std::string text) const {
    DocRow r = *this;
    r.has_default = true;
    r.default_text = std::move(text);
    return r;
  }
  /// May be omitted and is written only when it differs from its default (an optional term).
  DocRow Optional() const {
    DocRow r = *this;
    r.has_default = true;
    r.omit_at_default = true;
    return r;
  }
  DocRow Choices(std::initializer_list<const char*> names) const {
    DocRow r = *this;
    r.choices.assign(names.begin(), names.end());
    return r;
  }
  DocRow NonEmpty() const {
    DocRow r = *this;
    r.non_empty = true;
    return r;
  }
  DocRow Doc(std::string d) const {
    DocRow r = *this;
    r.doc = std::move(d);
    return r;
  }

 private:
  DocRow Lower(double v, bool inclusive) const {
    DocRow r = *this;
    r.min = v;
    r.min_inclusive = inclusive;
    return r;
  }
  DocRow Upper(double v, bool inclusive) const {
    DocRow r = *this;
    r.max = v;
    r.max_inclusive = inclusive;
    return r;
  }
};

/// A document row for `key` (file units, scale 1, unbounded, required).
inline DocRow Key(std::string key) {
  DocRow r;
  r.key = std::move(key);
  return r;
}

}  // namespace idisim
