// File helpers: atomic writes, SHA-256 digests, output directories.
// SPDX-License-Identifier: MIT
#include "io/files.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <system_error>
#include <vector>

#include "core/errors.h"

namespace idisim::io {
namespace {

namespace fs = std::filesystem;

std::string ErrnoText(int err) { return std::strerror(err); }

std::string ToHex(const unsigned char* data, unsigned int n) {
  static const char kDigits[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * n);
  for (unsigned int i = 0; i < n; ++i) {
    out.push_back(kDigits[data[i] >> 4]);
    out.push_back(kDigits[data[i] & 0xF]);
  }
  return out;
}

struct MdCtxDeleter {
  void operator()(EVP_MD_CTX* c) const { EVP_MD_CTX_free(c); }
};
using MdCtx = std::unique_ptr<EVP_MD_CTX, MdCtxDeleter>;

MdCtx NewSha256(const std::string& what) {
  MdCtx ctx(EVP_MD_CTX_new());
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) {
    throw Error(what + ": cannot initialise SHA-256 (OpenSSL)");
  }
  return ctx;
}

std::string FinishSha256(EVP_MD_CTX* ctx, const std::string& what) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  if (EVP_DigestFinal_ex(ctx, md, &n) != 1) throw Error(what + ": SHA-256 failed (OpenSSL)");
  return ToHex(md, n);
}

}  // namespace

void RequireRegularFile(const std::string& path, const std::string& what) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);  // follows symbolic links; never blocks
  if (ec || !fs::exists(st) || fs::is_regular_file(st)) return;  // the open names these
  const char* kind = fs::is_directory(st)        ? "a directory"
                     : fs::is_fifo(st)           ? "a FIFO (named pipe)"
                     : fs::is_character_file(st) ? "a character device"
                     : fs::is_block_file(st)     ? "a block device"
                     : fs::is_socket(st)         ? "a socket"
                                                 : "not a regular file";
  throw ConfigError(path + ": is " + kind + ", expected a regular " + what +
                    " (idisim reads its inputs whole; a pipe or device would block or never end)");
}

std::string ReadFileToString(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(path + ": is a directory, expected a file");
  RequireRegularFile(path, "file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open file: " + ErrnoText(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw Error(path + ": read error");
  return ss.str();
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) {
    throw Error(path + ": cannot write file: " + ErrnoText(errno) + " (temporary file " + tmp +
                ")");
  }
  auto fail = [&](const std::string& what, int err) {
    ::unlink(tmp.c_str());
    throw Error(path + ": " + what + ": " + ErrnoText(err));
  };
  const char* p = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      fail("write error", err);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const int err = errno;
    ::close(fd);
    fail("cannot flush file to disk", err);
  }
  if (::close(fd) != 0) fail("cannot close file", errno);
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    ::unlink(tmp.c_str());
    throw Error(path + ": cannot replace file: " + ec.message());
  }
}

std::string Sha256File(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(path + ": is a directory, cannot compute SHA-256");
  RequireRegularFile(path, "file");
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw Error(path + ": cannot open file for SHA-256: " + ErrnoText(errno));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(f, &std::fclose);
  MdCtx ctx = NewSha256(path);
  std::vector<unsigned char> buf(1 << 16);
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0) {
    if (EVP_DigestUpdate(ctx.get(), buf.data(), n) != 1) throw Error(path + ": SHA-256 failed");
  }
  if (std::ferror(f)) throw Error(path + ": read error while computing SHA-256");
  return FinishSha256(ctx.get(), path);
}

std::string Sha256Hex(const std::string& data) {
  MdCtx ctx = NewSha256("Sha256Hex");
  if (EVP_DigestUpdate(ctx.get(), data.data(), data.size()) != 1) {
    throw Error("Sha256Hex: SHA-256 failed");
  }
  return FinishSha256(ctx.get(), "Sha256Hex");
}

void CheckOutputDirectory(const std::string& dir) {
  if (dir.empty()) throw Error("--out \"\": expected an output directory, got an empty path");
  std::error_code ec;
  fs::path p = fs::absolute(dir, ec);
  if (ec) throw Error(dir + ": not a usable path: " + ec.message());
  const fs::file_status st = fs::status(p, ec);
  if (fs::exists(st)) {
    if (!fs::is_directory(st)) throw Error(dir + ": exists and is not a directory");
  } else {
    // The nearest existing ancestor must be a directory we may create entries in.
    while (p.has_parent_path() && p != p.parent_path() && !fs::exists(p, ec)) p = p.parent_path();
    if (!fs::is_directory(p, ec))
      throw Error(dir + ": cannot create directory: " + p.string() + " is not a directory");
  }
  if (::access((fs::exists(st) ? fs::path(dir) : p).c_str(), W_OK | X_OK) != 0)
    throw Error(dir + ": cannot write there (permission denied)");
}

void RefuseOverwritingInput(const std::string& output, const std::string& input,
                            const std::string& what) {
  std::error_code ec;
  if (fs::exists(output, ec) && fs::exists(input, ec) && fs::equivalent(output, input, ec))
    throw Error(output + ": is the " + what + " " + input +
                " this run reads; choose another --out (it would be overwritten)");
}

void EnsureDirectory(const std::string& dir) {
  std::error_code ec;
  const fs::file_status st = fs::status(dir, ec);
  if (fs::exists(st)) {
    if (fs::is_directory(st)) return;
    throw Error(dir + ": exists and is not a directory");
  }
  fs::create_directories(dir, ec);
  if (ec) throw Error(dir + ": cannot create directory: " + ec.message());
}

}  // namespace idisim::io
