// File helpers: atomic writes, SHA-256 digests (provenance), output directories.
// SPDX-License-Identifier: MIT
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace idisim::io {

/// Throws ConfigError if `path` exists but is not a regular file (or a symbolic link to one): a
/// FIFO would block the read until killed, a device such as /dev/zero would never end. `what`
/// names the input in the message ("model file", "trace"). Does not open the file.
void RequireRegularFile(const std::string& path, const std::string& what);

/// Size limits of the inputs (docs/input_limits.md), checked before a file is read.
inline constexpr unsigned long long kMaxJsonFileBytes = 64ull << 20;  ///< JSON documents
inline constexpr unsigned long long kMaxTraceFileBytes = 1ull << 30;  ///< measured traces (CSV)
inline constexpr unsigned long long kMaxOtherFileBytes = 256ull
                                                         << 20;  ///< anything else read whole
inline constexpr std::size_t kMaxJsonObjectKeys = 10000;         ///< keys of one JSON object

/// Throws ConfigError "`path`: N bytes, more than the limit of M for a `what`" when the regular
/// file at `path` is larger than `limit` bytes (nothing is read).
void RequireFileSizeAtMost(const std::string& path, unsigned long long limit,
                           const std::string& what);

/// Why `path` cannot be opened for reading, in words ("no such file", "a symbolic-link loop",
/// "the name is too long ...", "permission denied", else strerror); "" when it opens.
std::string OpenFailureText(const std::string& path);

/// Reads a whole regular file as bytes (at most kMaxOtherFileBytes). Throws idisim::Error naming
/// the path.
std::string ReadFileToString(const std::string& path);

/// Writes `content` to `<path>.tmp.<pid>`, flushes it to disk and renames it over `path`, so that
/// readers see either the old or the new file. On failure the temporary file is removed and
/// idisim::Error naming `path` is thrown. The parent directory must exist.
void WriteFileAtomic(const std::string& path, const std::string& content);

/// SHA-256 of a file's bytes, 64 lowercase hex digits. Throws idisim::Error naming the path.
std::string Sha256File(const std::string& path);

/// SHA-256 of a byte string, 64 lowercase hex digits.
std::string Sha256Hex(const std::string& data);

/// Creates `dir` and its parents if needed. Throws idisim::Error if it exists as a non-directory
/// or cannot be created.
void EnsureDirectory(const std::string& dir);

/// Checks, without creating anything, that `dir` is an existing writable directory or can be
/// created (its nearest existing ancestor is a writable directory). Throws Error otherwise.
/// Commands call it before their work and EnsureDirectory only when they write, so that an input
/// error found during the work leaves nothing behind.
void CheckOutputDirectory(const std::string& dir);

/// Throws Error if `output` (a file a command would write or remove) is the same file as `input`
/// (a file it reads), e.g. --out in the directory of the model being fitted: the input would be
/// overwritten. `what` names the input in the message.
void RefuseOverwritingInput(const std::string& output, const std::string& input,
                            const std::string& what);

/// True when the file open on `fd` is still the one at `path` (a lock file another run removed or
/// replaced after we opened it is not).
bool LockIsCurrent(int fd, const std::string& path);

/// Points of Commit where a test's process kills itself (SetCommitFaultForTesting).
enum class CommitPoint : int { kBeforeSwap = 0, kBetweenRenames = 1, kAfterSwap = 2 };
/// Tests only: the next Commit of this process sends itself SIGKILL at `point` (-1: never).
void SetCommitFaultForTesting(int point);

/// The outputs of one run into an output directory (`--out`), which appear there together or not
/// at all:
///   - the constructor checks `out` (CheckOutputDirectory), takes a lock beside it
///     (`.<name>.idisim-lock`: a second run into the same `out` is refused at once, not mixed;
///     the lock is re-checked by inode, so a lock file removed by a finishing run admits no
///     one), cleans up what killed runs left beside it, and creates this run's private staging
///     directory `.<name>.idisim-stage-<pid>` (same file system as `out`);
///   - the command writes every output into dir() (its plots run there too, so two processes
///     never share a temporary name);
///   - Commit() makes `out` the new set in one step: a new `out` is the stage renamed; for an
///     existing one the stage is completed with the old set's other files (hard links; the stale
///     names given to RemoveAtCommit left out) and exchanged with `out` (renameat2
///     RENAME_EXCHANGE; where the file system lacks it, two renames with the old set aside, put
///     back by a signal handler or the next run). A name that is a file on one side and a folder
///     on the other is refused before anything moves. An existing `out` in a folder we may not
///     write, on another file system than its folder (a mount point) or holding the working
///     directory is committed file by file (each file atomic, not the set). Then it releases the
///     lock;
///   - without Commit() (an error, an exception) the destructor removes the staging directory
///     and any parent directory the constructor created, so a failed run leaves nothing behind.
///     SIGINT, SIGTERM and SIGHUP remove it too; after SIGKILL the next run into `out` does.
/// One stage per process at a time.
class OutputStage {
 public:
  explicit OutputStage(const std::string& out);
  ~OutputStage();
  OutputStage(const OutputStage&) = delete;
  OutputStage& operator=(const OutputStage&) = delete;

  /// The staging directory, with a trailing '/'.
  const std::string& dir() const { return stage_dir_; }
  /// `out` as given (for messages), with a trailing '/'.
  const std::string& final_dir() const { return out_dir_; }
  /// Names (relative to `out`, "plots/a.png" allowed) that Commit removes from `out` unless this
  /// run staged them: outputs of an earlier run that this run does not produce.
  void RemoveAtCommit(const std::vector<std::string>& names);
  /// Files this run reads: Commit refuses, before anything moves, to replace one of them with a
  /// staged output of the same name (e.g. --out in the folder of a trace named like a point's
  /// output), naming both. Nonexistent paths are ignored.
  void ProtectInputs(const std::vector<std::string>& paths);
  /// Moves the staged outputs into `out`. Throws Error naming the file if a move fails.
  void Commit();

 private:
  void Release();
  std::string out_;        // normalised absolute path of out
  std::string out_dir_;    // out as given + '/'
  std::string stage_dir_;  // staging directory + '/'
  std::string lock_path_;
  std::vector<std::string> created_parents_;  // created by the constructor, innermost first
  std::vector<std::string> stale_;
  std::vector<std::string> inputs_;  // ProtectInputs
  int lock_fd_ = -1;
  bool committed_ = false;
  bool inside_ = false;  // lock and stage inside an existing `out` (its parent not writable)
  bool armed_ = false;   // the signal clean-up is this stage's (ConsoleOwnsSignals)

 public:
  /// Tests only: commit an existing `out` by two renames as where RENAME_EXCHANGE is missing.
  bool force_two_renames_ = false;
};

}  // namespace idisim::io
