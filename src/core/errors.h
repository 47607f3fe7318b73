// Error types: user-input errors (ConfigError, DataError) and broken invariants (IDISIM_DEMAND).
// SPDX-License-Identifier: MIT
#pragma once

#include <stdexcept>
#include <string>

namespace idisim {

/// Base of every error caused by user input. main() catches it once.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad model, scenario or recipe file, or bad command-line value.
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// Bad measured data (trace files, measurement sets).
class DataError : public Error {
 public:
  using Error::Error;
};

namespace internal {
[[noreturn]] inline void DemandFailed(const char* cond, const char* file, int line) {
  throw std::logic_error(std::string(file) + ":" + std::to_string(line) +
                         ": internal invariant violated: " + cond);
}
}  // namespace internal
}  // namespace idisim

/// Always-on invariant check; throws std::logic_error with file and line.
#define IDISIM_DEMAND(cond) \
  ((cond) ? (void)0 : ::idisim::internal::DemandFailed(#cond, __FILE__, __LINE__))
