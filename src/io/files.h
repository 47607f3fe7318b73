// File helpers: atomic writes, SHA-256 digests (provenance), output directories.
// SPDX-License-Identifier: MIT
#pragma once

#include <string>

namespace idisim::io {

/// Throws ConfigError if `path` exists but is not a regular file (or a symbolic link to one): a
/// FIFO would block the read until killed, a device such as /dev/zero would never end. `what`
/// names the input in the message ("model file", "trace"). Does not open the file.
void RequireRegularFile(const std::string& path, const std::string& what);

/// Reads a whole regular file as bytes. Throws idisim::Error naming the path.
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

}  // namespace idisim::io
