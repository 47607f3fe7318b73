// Where a thread's progress and warning lines go: stderr, unless a ConsoleScope sends them into a
// log file (a study's in-process run writes into its run.log, as its child process would).
// SPDX-License-Identifier: MIT
#pragma once

#include <cstdio>
#include <string>

namespace idisim {

namespace console_detail {
struct Target {
  std::FILE* stream = nullptr;  // nullptr: stderr
  std::string log_path;         // the file `stream` writes to; empty: stderr
  bool owns_signals = true;     // the thread may install process-wide signal handlers
};
inline thread_local Target current;
}  // namespace console_detail

/// The stream this thread's messages go to.
inline std::FILE* Console() {
  return console_detail::current.stream ? console_detail::current.stream : stderr;
}

/// The log file behind Console(), for a child process (gnuplot) to append to; empty for stderr.
inline const std::string& ConsoleLogPath() { return console_detail::current.log_path; }

/// Whether this thread's work may arm process-wide signal handlers (an output stage's clean-up on
/// Ctrl-C). A run inside a study shares the process with other runs: the study's handlers stay.
inline bool ConsoleOwnsSignals() { return console_detail::current.owns_signals; }

/// Sends this thread's messages to `stream` (opened for writing on `log_path`) until destroyed;
/// the process's signal handlers are left to the thread that made the scope's owner.
class ConsoleScope {
 public:
  ConsoleScope(std::FILE* stream, std::string log_path) : saved_(console_detail::current) {
    console_detail::current = {stream, std::move(log_path), false};
  }
  ~ConsoleScope() { console_detail::current = std::move(saved_); }
  ConsoleScope(const ConsoleScope&) = delete;
  ConsoleScope& operator=(const ConsoleScope&) = delete;

 private:
  console_detail::Target saved_;
};

}  // namespace idisim
