// "Did you mean" suggestions for unknown keys in idisim's JSON files.
// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace idisim::io {

/// Levenshtein distance between two strings.
std::size_t EditDistance(const std::string& a, const std::string& b);

/// The candidate closest to `key` (a typo, or a key written without its unit suffix), or "".
std::string Suggest(const std::string& key, const std::vector<std::string>& candidates);

}  // namespace idisim::io
