// File helpers: atomic writes, SHA-256 digests, output directories.
// SPDX-License-Identifier: MIT
#include "io/files.h"

#include <dirent.h>
#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/file.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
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

// ---------------------------------------------------------------------------------------------
// OutputStage

namespace {

// The active stage, for the signal handler: fixed buffers, written before the handler is armed.
char g_stage_path[4096];
char g_lock_path[4096];
std::atomic<bool> g_stage_active{false};

// Removes the regular files of a directory and, one level down, of its subdirectories, then the
// directory itself, with async-signal-safe calls only (open, getdents64, unlinkat, close, rmdir).
void RemoveTreeSignalSafe(int parent_fd, const char* path, int depth) {
  const int fd = ::openat(parent_fd, path, O_RDONLY | O_DIRECTORY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) return;
  alignas(8) char buf[4096];
  for (;;) {
    const long n = ::syscall(SYS_getdents64, fd, buf, sizeof buf);
    if (n <= 0) break;
    for (long off = 0; off < n;) {
      struct Dirent64 {
        unsigned long long ino;
        long long off;
        unsigned short reclen;
        unsigned char type;
        char name[1];
      };
      const auto* d = reinterpret_cast<const Dirent64*>(buf + off);
      off += d->reclen;
      const char* nm = d->name;
      if (nm[0] == '.' && (nm[1] == '\0' || (nm[1] == '.' && nm[2] == '\0'))) continue;
      if (d->type == DT_DIR) {
        if (depth > 0) RemoveTreeSignalSafe(fd, nm, depth - 1);
      } else {
        ::unlinkat(fd, nm, 0);
      }
    }
  }
  ::close(fd);
  ::unlinkat(parent_fd, path, AT_REMOVEDIR);
}

extern "C" void RemoveStageOnSignal(int sig) {
  if (g_stage_active.exchange(false)) {
    RemoveTreeSignalSafe(AT_FDCWD, g_stage_path, 2);
    ::unlink(g_lock_path);
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

// The handlers the stage replaced, put back when it is released (a process that goes on after
// the run, such as a Python session, keeps its own Ctrl-C handling).
const int kCleanupSignals[3] = {SIGINT, SIGTERM, SIGHUP};
struct sigaction g_previous_handlers[3];
bool g_handlers_saved = false;

void ArmSignalCleanup(const std::string& stage, const std::string& lock) {
  if (stage.size() >= sizeof g_stage_path || lock.size() >= sizeof g_lock_path) return;
  std::memcpy(g_stage_path, stage.c_str(), stage.size() + 1);
  std::memcpy(g_lock_path, lock.c_str(), lock.size() + 1);
  g_stage_active = true;
  for (int k = 0; k < 3; ++k) {
    struct sigaction sa {};
    sa.sa_handler = RemoveStageOnSignal;
    sigemptyset(&sa.sa_mask);
    ::sigaction(kCleanupSignals[k], &sa, &g_previous_handlers[k]);
  }
  g_handlers_saved = true;
}

void DisarmSignalCleanup() {
  g_stage_active = false;
  if (!g_handlers_saved) return;
  for (int k = 0; k < 3; ++k) ::sigaction(kCleanupSignals[k], &g_previous_handlers[k], nullptr);
  g_handlers_saved = false;
}

const char kStageInfix[] = ".idisim-stage-";

}  // namespace

OutputStage::OutputStage(const std::string& out) : out_dir_(out + "/") {
  CheckOutputDirectory(out);
  std::error_code ec;
  fs::path p = fs::absolute(out, ec).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // "dir/" or "dir/."
  const fs::path parent = p.parent_path();
  const std::string name = p.filename().string();
  if (name.empty() || name == "." || name == ".." || parent == p)
    throw ConfigError("--out " + out +
                      ": cannot stage outputs beside this directory; give a "
                      "directory with a parent, e.g. " +
                      out + "/run");
  out_ = p.string();
  // Lock and staging directory: inside an existing out (it is writable), else beside it, where
  // out will be created (CheckOutputDirectory checked that the nearest existing ancestor is
  // writable). The parents of a new out are created now and removed again if the run fails.
  const bool exists = fs::is_directory(p, ec);
  const fs::path base = exists ? p : parent;
  const std::string prefix = (exists ? std::string() : "." + name) + kStageInfix;
  for (fs::path a = parent; !exists && !a.empty() && !fs::exists(a, ec); a = a.parent_path())
    created_parents_.push_back(a.string());
  for (auto it = created_parents_.rbegin(); it != created_parents_.rend(); ++it) {
    if (!fs::create_directory(*it, ec) && ec)
      throw Error(out + ": cannot create directory " + *it + ": " + ec.message());
  }
  lock_path_ = (base / ((exists ? std::string() : "." + name) + ".idisim-lock")).string();
  lock_fd_ = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (lock_fd_ < 0) {
    const int err = errno;
    Release();
    throw Error(out + ": cannot create the lock file " + lock_path_ + ": " + ErrnoText(err));
  }
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock_fd_);
    lock_fd_ = -1;  // the lock file is the other run's
    Release();
    throw ConfigError("--out " + out + ": another idisim run is writing into it (lock " +
                      lock_path_ + "); wait for it to finish or choose another --out");
  }
  // Staging directories of runs that were killed (their process is gone).
  for (const auto& e : fs::directory_iterator(base, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) != 0) continue;
    const std::string pid_text = n.substr(prefix.size());
    if (pid_text.empty() || pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::strtol(pid_text.c_str(), nullptr, 10);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code rm;
      fs::remove_all(e.path(), rm);
    }
  }
  const fs::path stage = base / (prefix + std::to_string(::getpid()));
  fs::remove_all(stage, ec);  // a leftover of an earlier process with our pid
  if (!fs::create_directory(stage, ec)) {
    const std::string msg = ec.message();
    Release();
    throw Error(out + ": cannot create the staging directory " + stage.string() + ": " + msg);
  }
  stage_dir_ = stage.string() + "/";
  ArmSignalCleanup(stage.string(), lock_path_);
}

OutputStage::~OutputStage() { Release(); }

void OutputStage::RemoveAtCommit(const std::vector<std::string>& names) {
  stale_.insert(stale_.end(), names.begin(), names.end());
}

void OutputStage::Release() {
  DisarmSignalCleanup();
  std::error_code ec;
  if (!stage_dir_.empty()) fs::remove_all(stage_dir_, ec);
  stage_dir_.clear();
  if (lock_fd_ >= 0) {
    ::unlink(lock_path_.c_str());
    ::close(lock_fd_);
    lock_fd_ = -1;
  }
  if (!committed_)
    for (const auto& d : created_parents_) fs::remove(d, ec);  // only if still empty
  created_parents_.clear();
}

void OutputStage::Commit() {
  IDISIM_DEMAND(!stage_dir_.empty() && !committed_);
  const fs::path stage(stage_dir_.substr(0, stage_dir_.size() - 1));
  std::error_code ec;
  std::set<std::string> staged;  // relative names, for the stale list
  for (auto it = fs::recursive_directory_iterator(stage, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    staged.insert(fs::relative(it->path(), stage, ec).string());
  const auto fail = [&](const std::string& what, const std::error_code& e) {
    throw Error(out_dir_ + ": " + what + ": " + e.message());
  };
  if (!fs::exists(out_, ec)) {
    fs::rename(stage, out_, ec);  // all outputs at once
    if (ec) fail("cannot move the staged outputs from " + stage.string() + " into place", ec);
  } else {
    if (!fs::is_directory(out_, ec)) throw Error(out_dir_ + ": exists and is not a directory");
    // Each file replaces its namesake atomically; subdirectories (calibrate's plots) file by file.
    for (const auto& e : fs::directory_iterator(stage)) {
      const fs::path to = fs::path(out_) / e.path().filename();
      if (e.is_directory()) {
        if (!fs::is_directory(to, ec)) {
          if (fs::exists(fs::symlink_status(to, ec)))
            throw Error(to.string() + ": exists and is not a directory");
          fs::rename(e.path(), to, ec);
          if (ec) fail("cannot move " + e.path().string() + " to " + to.string(), ec);
          continue;
        }
        for (const auto& f : fs::directory_iterator(e.path())) {
          fs::rename(f.path(), to / f.path().filename(), ec);
          if (ec) fail("cannot move " + f.path().string() + " into " + to.string(), ec);
        }
      } else {
        fs::rename(e.path(), to, ec);
        if (ec) fail("cannot move " + e.path().string() + " to " + to.string(), ec);
      }
    }
  }
  // Outputs of an earlier run that this run did not produce; a directory left empty goes too.
  for (const auto& n : stale_) {
    if (staged.count(fs::path(n).lexically_normal().string())) continue;  // this run's
    const fs::path f = fs::path(out_) / n;
    if (fs::exists(fs::symlink_status(f, ec)) && !fs::is_directory(fs::symlink_status(f, ec)))
      fs::remove(f, ec);
    if (f.parent_path() != fs::path(out_) && fs::is_directory(f.parent_path(), ec) &&
        fs::is_empty(f.parent_path(), ec))
      fs::remove(f.parent_path(), ec);
  }
  committed_ = true;
  Release();
}

}  // namespace idisim::io
