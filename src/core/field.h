// One row of the field registry: a scalar of a parameter struct with its model-file key, the unit
// conversion to SI, the valid range, an optional default and a one-line doc, built by name
// (Field("bore_mm").Si(kMPerMm).Above(0).AtMost(1000).Doc(...)) rather than by position.
// SPDX-License-Identifier: MIT
//
// Every parameter struct lists its scalars in a VisitFields(params, f) next to its definition, with
// keys relative to its own JSON object; the assembling visitor (engine/fields.h, transient/
// hardware.h) sets the object (In("/heat_transfer/main")) and whether the block is calibratable.
// io/ derives strict loading, --set, docs/model_file.md and the calibration's pointers from it.
#pragma once

#include <charconv>
#include <cmath>
#include <limits>
#include <string>

namespace idisim {

struct FieldInfo {
  const char* block = "";  ///< JSON pointer of the enclosing object, e.g. "/geometry"
  const char* key = "";    ///< key in that object, with its unit, e.g. "bore_mm"
  double scale = 1.0;      ///< value_SI = value_file · scale + offset
  double offset = 0.0;
  double min = -std::numeric_limits<double>::infinity();  ///< valid range in file units
  double max = std::numeric_limits<double>::infinity();
  bool min_inclusive = true, max_inclusive = true;
  bool calibratable = false;  ///< a scalar-generic (T) field a calibration may free
  /// A fixed (double) field that a calibration may free when it runs the model's own gas exchange
  /// (recipe "ivc_state": "model"): breathing and injection, whose effect reaches the closed
  /// cycle through the IVC state and the injection event (derivatives by central differences).
  bool calibratable_as_run = false;
  bool has_default = false;  ///< the key may be omitted; then it takes `default_value`
  double default_value = 0;  ///< file units
  /// A key of an optional term (crevices, blow-by): it has a default that turns the term off, and
  /// the writer leaves it out while it has that value, so a model without the term is written
  /// as before the term existed.
  bool omit_at_default = false;
  const char* doc = "";  ///< symbol, meaning, unit, source

  /// The full JSON pointer, block + "/" + key.
  std::string Pointer() const { return std::string(block) + "/" + key; }

  constexpr FieldInfo In(const char* b) const {
    FieldInfo f = *this;
    f.block = b;
    return f;
  }
  constexpr FieldInfo Si(double s, double o = 0.0) const {
    FieldInfo f = *this;
    f.scale = s;
    f.offset = o;
    return f;
  }
  constexpr FieldInfo Above(double v) const { return Lower(v, false); }
  constexpr FieldInfo AtLeast(double v) const { return Lower(v, true); }
  constexpr FieldInfo Below(double v) const { return Upper(v, false); }
  constexpr FieldInfo AtMost(double v) const { return Upper(v, true); }
  constexpr FieldInfo Default(double v) const {
    FieldInfo f = *this;
    f.has_default = true;
    f.default_value = v;
    return f;
  }
  /// An optional term's key: Default(off), and written only when it differs from it.
  constexpr FieldInfo Optional(double off) const {
    FieldInfo f = Default(off);
    f.omit_at_default = true;
    return f;
  }
  constexpr FieldInfo Doc(const char* d) const {
    FieldInfo f = *this;
    f.doc = d;
    return f;
  }
  constexpr FieldInfo Calibratable(bool c = true) const {
    FieldInfo f = *this;
    f.calibratable = c;
    return f;
  }
  constexpr FieldInfo CalibratableAsRun() const {
    FieldInfo f = *this;
    f.calibratable_as_run = true;
    return f;
  }

 private:
  constexpr FieldInfo Lower(double v, bool inclusive) const {
    FieldInfo f = *this;
    f.min = v;
    f.min_inclusive = inclusive;
    return f;
  }
  constexpr FieldInfo Upper(double v, bool inclusive) const {
    FieldInfo f = *this;
    f.max = v;
    f.max_inclusive = inclusive;
    return f;
  }
};

/// A registry row for `key` (file units, scale 1, unbounded, no default, not calibratable).
constexpr FieldInfo Field(const char* key) {
  FieldInfo f;
  f.key = key;
  return f;
}

/// A visitor adaptor that places the rows of a sub-struct in JSON object `block` and marks them
/// calibratable or not: f(value, row.In(block).Calibratable(c)).
template <typename F>
struct InBlock {
  F& f;
  const char* block;
  bool calibratable;
  template <typename V>
  void operator()(V& value, const FieldInfo& row) const {
    f(value, row.In(block).Calibratable(calibratable));
  }
};
template <typename F>
InBlock<F> Block(F& f, const char* block, bool calibratable) {
  return InBlock<F>{f, block, calibratable};
}

/// SI value of a file value of field `f`: v · scale + offset.
inline double ToSi(double file_value, const FieldInfo& f) {
  return file_value * f.scale + f.offset;
}

/// File value of an SI value for the map value_SI = v · scale + offset: the shortest decimal v
/// that maps to `si` exactly if there is one, else the nearest double that does, else
/// (si − offset)/scale.
inline double ToFileUnits(double si, double scale, double offset) {
  const auto to_si = [&](double v) { return v * scale + offset; };
  const double v0 = (si - offset) / scale;
  if (!std::isfinite(v0)) return v0;
  char buf[64];
  for (int digits = 1; digits <= 17; ++digits) {
    const auto res = std::to_chars(buf, buf + sizeof buf, v0, std::chars_format::general, digits);
    double v = 0;
    std::from_chars(buf, res.ptr, v);
    if (to_si(v) == si) return v;
  }
  double up = v0;
  double down = v0;
  for (int k = 0; k < 8; ++k) {
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    if (to_si(up) == si) return up;
    down = std::nextafter(down, -std::numeric_limits<double>::infinity());
    if (to_si(down) == si) return down;
  }
  return v0;
}

/// File value of an SI value of field `f` (ToFileUnits with its scale and offset).
inline double ToFileUnits(double si, const FieldInfo& f) {
  return ToFileUnits(si, f.scale, f.offset);
}

}  // namespace idisim
