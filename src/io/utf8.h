// Checks of input text before it is parsed: UTF-8 well-formedness (names, paths and --set values
// end up in JSON outputs, which must be UTF-8) and the nesting depth of JSON text (deeply nested
// documents would exhaust the stack of recursive readers and writers).
// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <cstdio>
#include <string>
#include <string_view>

#include "core/errors.h"

namespace idisim::io {

/// The deepest nesting of objects and arrays an idisim JSON input may have (the shipped files nest
/// at most 6 levels, a measurement set's per-point format objects; the limit leaves room for the
/// opaque provenance and uncertainty blocks).
constexpr std::size_t kMaxJsonDepth = 64;

/// Length of the well-formed UTF-8 sequence (RFC 3629: shortest form, no surrogates, at most
/// U+10FFFF) that starts at s[i], or 0 if the bytes there are not one.
inline std::size_t Utf8SequenceLength(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  if (c < 0x80) return 1;
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;  // no overlong forms
    if (c == 0xED) hi = 0x9F;  // no surrogates U+D800..U+DFFF
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;  // no overlong forms
    if (c == 0xF4) hi = 0x8F;  // at most U+10FFFF
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (b(i + 1) < lo || b(i + 1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (b(i + k) < 0x80 || b(i + k) > 0xBF) return 0;
  return n;
}

/// Offset of the first byte of `s` that does not start a well-formed UTF-8 sequence, or npos.
inline std::size_t InvalidUtf8Offset(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = Utf8SequenceLength(s, i);
    if (n == 0) return i;
    i += n;
  }
  return std::string_view::npos;
}

/// `s` for a message: every byte that is not part of a well-formed UTF-8 sequence as \xHH, so
/// that the message itself is UTF-8 and shows where the bad bytes are.
inline std::string PrintableUtf8(std::string_view s) {
  std::string out;
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = Utf8SequenceLength(s, i);
    if (n == 0) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", static_cast<unsigned char>(s[i]));
      out += buf;
      ++i;
    } else {
      out.append(s.substr(i, n));
      i += n;
    }
  }
  return out;
}

/// "byte 0xFF at offset 3" for the first invalid byte of `s` at `offset`, for messages.
inline std::string InvalidByteText(std::string_view s, std::size_t offset) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "byte 0x%02X at offset %zu", static_cast<unsigned char>(s[offset]),
                offset);
  return buf;
}

/// Throws ConfigError "<what> <value>: not valid UTF-8 (byte 0xFF at offset 1); ..." unless
/// `value` (a command-line name or path that goes into an output file) is UTF-8.
inline void RequireUtf8(const std::string& value, const std::string& what) {
  const std::size_t bad = InvalidUtf8Offset(value);
  if (bad == std::string_view::npos) return;
  throw ConfigError(what + " " + PrintableUtf8(value) + ": not valid UTF-8 (" +
                    InvalidByteText(value, bad) +
                    "); it is written into the outputs, which are UTF-8 text");
}

/// A problem found by ScanJsonText: what it is and the byte offset where it is.
struct JsonTextProblem {
  enum class Kind { kNone, kInvalidUtf8, kTooDeep } kind = Kind::kNone;
  std::size_t offset = 0;  ///< the invalid byte, or the bracket that opens one level too many
};

/// One pass over JSON text before it is parsed: the first byte that is not well-formed UTF-8 (in
/// or out of strings), or the first '{' or '[' (outside strings) that opens more than
/// kMaxJsonDepth levels. It follows strings and their escapes, nothing else: syntax errors are the
/// parser's.
inline JsonTextProblem ScanJsonText(std::string_view text) {
  std::size_t depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = Utf8SequenceLength(text, i);
    if (n == 0) return {JsonTextProblem::Kind::kInvalidUtf8, i};
    const char c = text[i];
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      if (++depth > kMaxJsonDepth) return {JsonTextProblem::Kind::kTooDeep, i};
    } else if ((c == '}' || c == ']') && depth > 0) {
      --depth;
    }
    i += n;
  }
  return {};
}

}  // namespace idisim::io
