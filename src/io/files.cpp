// File helpers: atomic writes, SHA-256 digests, output directories.
// SPDX-License-Identifier: MIT
#include "io/files.h"

#include <dirent.h>
#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>
#include <system_error>
#include <vector>

#include "core/console.h"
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

void RequireFileSizeAtMost(const std::string& path, unsigned long long limit,
                           const std::string& what) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec || size <= limit) return;  // an unreadable size is the reader's error to report
  auto text = [](unsigned long long b) {
    char buf[64];
    if (b >= (1ull << 30))
      std::snprintf(buf, sizeof buf, "%.1f GiB", static_cast<double>(b) / (1ull << 30));
    else
      std::snprintf(buf, sizeof buf, "%.1f MiB", static_cast<double>(b) / (1ull << 20));
    return std::string(buf);
  };
  throw ConfigError(path + ": " + text(size) + ", more than the " + text(limit) + " limit for a " +
                    what + " (docs/input_limits.md); nothing was read");
}

std::string OpenFailureText(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd >= 0) {
    ::close(fd);
    return "";
  }
  switch (errno) {
    case ENOENT:
      return "no such file";
    case ELOOP:
      return "a loop of symbolic links (or more than 40 in a row)";
    case ENAMETOOLONG:
      return "the name is too long (a file name over 255 bytes or a path over 4095)";
    case EACCES:
      return "permission denied";
    case ENOTDIR:
      return "a part of the path is not a directory";
    default:
      return ErrnoText(errno);
  }
}

std::string ReadFileToString(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(path + ": is a directory, expected a file");
  RequireRegularFile(path, "file");
  RequireFileSizeAtMost(path, kMaxOtherFileBytes, "file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open file: " + OpenFailureText(path));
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
  if (!fs::exists(st) && fs::is_symlink(fs::symlink_status(p, ec))) {
    const fs::path target = fs::read_symlink(p, ec);
    throw Error(dir + ": is a symbolic link to " + target.string() +
                ", which does not exist; create it or give another --out");
  }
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
// g_old_path is set while Commit swaps `out` aside (the fallback without RENAME_EXCHANGE): a
// signal there puts the old set back if the new one is not in place yet.
char g_stage_path[4096];
char g_lock_path[4096];
char g_out_path[4096];
char g_old_path[4096];
std::atomic<bool> g_stage_active{false};
std::atomic<bool> g_swapping{false};
std::atomic<int> g_commit_fault{-1};

// Removes the regular files of a directory and, `depth` levels down, of its subdirectories, then
// the directory itself, with async-signal-safe calls only (open, getdents64, unlinkat, close).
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
    if (g_swapping) {
      // Between the two renames of the fallback swap: `out` is missing, put the old set back.
      // The old set goes only when `out` is in place (put back, or the new set renamed in).
      struct stat st;
      if (::lstat(g_out_path, &st) != 0) ::rename(g_old_path, g_out_path);
      if (::lstat(g_out_path, &st) == 0) RemoveTreeSignalSafe(AT_FDCWD, g_old_path, 8);
    }
    // Before the swap the stage holds the new set, after RENAME_EXCHANGE the old one: either way
    // removing it leaves `out` whole.
    RemoveTreeSignalSafe(AT_FDCWD, g_stage_path, 8);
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

bool CopyPath(char* dst, std::size_t n, const std::string& src) {
  if (src.size() >= n) return false;
  std::memcpy(dst, src.c_str(), src.size() + 1);
  return true;
}

void ArmSignalCleanup(const std::string& stage, const std::string& lock, const std::string& out) {
  if (!CopyPath(g_stage_path, sizeof g_stage_path, stage) ||
      !CopyPath(g_lock_path, sizeof g_lock_path, lock) ||
      !CopyPath(g_out_path, sizeof g_out_path, out))
    return;
  g_old_path[0] = '\0';
  g_swapping = false;
  g_stage_active = true;
  for (int k = 0; k < 3; ++k) {
    struct sigaction sa {};
    sa.sa_handler = RemoveStageOnSignal;
    sigemptyset(&sa.sa_mask);  // the other two are blocked while one cleans up
    for (int j = 0; j < 3; ++j) sigaddset(&sa.sa_mask, kCleanupSignals[j]);
    ::sigaction(kCleanupSignals[k], &sa, &g_previous_handlers[k]);
  }
  g_handlers_saved = true;
}

void DisarmSignalCleanup() {
  g_stage_active = false;
  g_swapping = false;
  if (!g_handlers_saved) return;
  for (int k = 0; k < 3; ++k) ::sigaction(kCleanupSignals[k], &g_previous_handlers[k], nullptr);
  g_handlers_saved = false;
}

/// The commit fault of a test (SetCommitFaultForTesting): the process kills itself there.
void MaybeFault(CommitPoint point) {
  if (g_commit_fault.load() == static_cast<int>(point)) ::kill(::getpid(), SIGKILL);
}

const char kStageInfix[] = ".idisim-stage-";
const char kOldInfix[] = ".idisim-old-";

/// Locks `path` (created if needed) without waiting; -1 and errno when another process holds it.
/// The lock file is removed at release, so a lock taken on a file that was unlinked (or replaced)
/// after we opened it is no lock: re-checked by inode and retried.
int LockFile(const std::string& path, int* err) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) {
      *err = errno;
      return -1;
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      *err = errno == EWOULDBLOCK ? EWOULDBLOCK : errno;
      ::close(fd);
      return -1;
    }
    if (LockIsCurrent(fd, path)) return fd;
    ::close(fd);  // the file we locked is no longer the one at `path`: try again
  }
  *err = EAGAIN;
  return -1;
}

/// Whether the process's working directory is `dir` or lies inside it.
bool WorkingDirectoryIn(const std::string& dir) {
  std::error_code ec;
  const fs::path cwd = fs::current_path(ec);
  if (ec) return false;
  const std::string c = cwd.lexically_normal().string();
  return c == dir || c.rfind(dir + "/", 0) == 0;
}

bool WritableDirectory(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec) && ::access(p.c_str(), W_OK | X_OK) == 0;
}

/// Links (or copies, where the file system refuses the link) every entry of the existing `out`
/// into the complete new set in `stage` that this run did not write and did not mark stale.
/// A name that is a file on one side and a directory on the other is refused before anything
/// moves.
void CarryOver(const fs::path& out, const fs::path& stage, const std::set<std::string>& staged,
               const std::set<std::string>& stale) {
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(out, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const fs::path rel = it->path().lexically_relative(out);  // never through a symbolic link
    const std::string r = rel.string();
    const fs::path to = stage / rel;
    const fs::file_status st = it->symlink_status(ec);
    const fs::file_status new_st = fs::symlink_status(to, ec);
    if (fs::is_directory(st)) {
      if (fs::exists(new_st) && !fs::is_directory(new_st))
        throw Error(it->path().string() + ": is a directory in --out and a file of this run's " +
                    "outputs; move it away (nothing was changed)");
      if (fs::is_empty(it->path(), ec)) fs::create_directories(to, ec);  // keep an empty folder
      continue;
    }
    if (staged.count(r)) {
      if (fs::is_directory(new_st))
        throw Error(it->path().string() + ": is a file in --out and a folder of this run's " +
                    "outputs; move it away (nothing was changed)");
      continue;  // replaced by this run's
    }
    if (stale.count(r)) continue;  // an earlier run's output this run does not produce
    fs::create_directories(to.parent_path(), ec);
    if (::linkat(AT_FDCWD, it->path().c_str(), AT_FDCWD, to.c_str(), 0) != 0) {
      fs::copy(it->path(), to, fs::copy_options::copy_symlinks, ec);
      if (ec)
        throw Error(it->path().string() + ": cannot carry it into the new output set: " +
                    ec.message() + " (nothing was changed)");
    }
  }
  if (ec)
    throw Error(out.string() + ": cannot read it: " + ec.message() + " (nothing was changed)");
}

}  // namespace

void SetCommitFaultForTesting(int point) { g_commit_fault = point; }

bool LockIsCurrent(int fd, const std::string& path) {
  struct stat held, named;
  return ::fstat(fd, &held) == 0 && ::stat(path.c_str(), &named) == 0 &&
         held.st_ino == named.st_ino && held.st_dev == named.st_dev;
}

OutputStage::OutputStage(const std::string& out) : out_dir_(out + "/") {
  CheckOutputDirectory(out);
  std::error_code ec;
  fs::path p = fs::absolute(out, ec).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // "dir/" or "dir/."
  // An `out` that is a symbolic link to a directory: the set goes into the directory it names
  // (the link stays).
  if (fs::is_symlink(p, ec) && fs::is_directory(p, ec)) p = fs::canonical(p, ec);
  const fs::path parent = p.parent_path();
  const std::string name = p.filename().string();
  if (name.empty() || name == "." || name == ".." || parent == p)
    throw ConfigError("--out " + out +
                      ": cannot stage outputs beside this directory; give a "
                      "directory with a parent, e.g. " +
                      out + "/run");
  out_ = p.string();
  // Lock and staging directory beside `out` (same file system; a new `out` is created by renaming
  // the stage, an existing one exchanged with it). Only when an existing `out` sits in a folder we
  // may not write do they go inside it, and Commit moves file by file.
  const bool exists = fs::is_directory(p, ec);
  for (fs::path a = parent; !exists && !a.empty() && !fs::exists(a, ec); a = a.parent_path())
    created_parents_.push_back(a.string());
  for (auto it = created_parents_.rbegin(); it != created_parents_.rend(); ++it) {
    if (!fs::create_directory(*it, ec) && ec)
      throw Error(out + ": cannot create directory " + *it + ": " + ec.message());
  }
  // An `out` on another file system than its folder (a mount point, a container volume) cannot
  // be exchanged with a sibling: it is committed file by file like an unwritable folder's.
  struct stat out_st {
  }, parent_st{};
  const bool other_device = exists && ::stat(p.c_str(), &out_st) == 0 &&
                            ::stat(parent.c_str(), &parent_st) == 0 &&
                            out_st.st_dev != parent_st.st_dev;
  inside_ = exists && (!WritableDirectory(parent) || other_device);
  const fs::path base = inside_ ? p : parent;
  const std::string prefix = (inside_ ? std::string() : "." + name) + kStageInfix;
  lock_path_ = (base / ((inside_ ? std::string() : "." + name) + ".idisim-lock")).string();
  int err = 0;
  lock_fd_ = LockFile(lock_path_, &err);
  if (lock_fd_ < 0) {
    Release();
    if (err == EWOULDBLOCK || err == EAGAIN)
      throw ConfigError("--out " + out + ": another idisim run is writing into it (lock " +
                        lock_path_ + "); wait for it to finish or choose another --out");
    throw Error(out + ": cannot create the lock file " + lock_path_ + ": " + ErrnoText(err));
  }
  // What killed runs left: with the lock held no other run writes this `out`, so every stage and
  // old set of its name is an orphan (whatever its pid: containers reuse them). Stages go; an old
  // set swapped aside by a run killed before the new one was in place goes back (`out` missing);
  // one left after the new set was in place goes.
  const std::string old_prefix = "." + name + kOldInfix;
  std::vector<fs::path> stages, olds;
  for (const auto& e : fs::directory_iterator(base, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(prefix, 0) == 0) stages.push_back(e.path());
    if (!inside_ && n.rfind(old_prefix, 0) == 0) olds.push_back(e.path());
  }
  for (const auto& s : stages) {
    std::error_code rm;
    fs::remove_all(s, rm);
  }
  for (const auto& o : olds) {
    std::error_code rm;
    if (!fs::exists(fs::symlink_status(p, rm)))
      fs::rename(o, p, rm);
    else
      fs::remove_all(o, rm);
  }
  const fs::path stage = base / (prefix + std::to_string(::getpid()));
  fs::remove_all(stage, ec);  // a leftover of an earlier process with our pid
  if (!fs::create_directory(stage, ec)) {
    const std::string msg = ec.message();
    Release();
    throw Error(out + ": cannot create the staging directory " + stage.string() + ": " + msg);
  }
  stage_dir_ = stage.string() + "/";
  // A run that shares the process with others (a study's in-process run) leaves the signal
  // handlers to the study: its stage sits inside the study's hidden run folder, which the study
  // removes at its next start.
  armed_ = ConsoleOwnsSignals();
  if (armed_) ArmSignalCleanup(stage.string(), lock_path_, out_);
}

OutputStage::~OutputStage() { Release(); }

void OutputStage::RemoveAtCommit(const std::vector<std::string>& names) {
  stale_.insert(stale_.end(), names.begin(), names.end());
}

void OutputStage::ProtectInputs(const std::vector<std::string>& paths) {
  inputs_.insert(inputs_.end(), paths.begin(), paths.end());
}

void OutputStage::Release() {
  if (armed_) DisarmSignalCleanup();
  armed_ = false;
  std::error_code ec;
  if (!stage_dir_.empty()) fs::remove_all(stage_dir_, ec);
  stage_dir_.clear();
  if (lock_fd_ >= 0) {
    ::unlink(lock_path_.c_str());  // a run that opened it before is refused by LockFile's re-check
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
  std::set<std::string> stale;
  for (const auto& n : stale_) stale.insert(fs::path(n).lexically_normal().string());
  // An output that would replace an input of this run: refused before anything moves.
  for (const auto& rel : staged) {
    const fs::path target = fs::path(out_) / rel;
    if (!fs::exists(fs::symlink_status(target, ec)) || fs::is_directory(target, ec)) continue;
    for (const auto& in : inputs_)
      if (fs::exists(in, ec) && fs::equivalent(target, in, ec))
        throw Error(target.string() + ": is the input " + in +
                    " this run reads; its output of the same name would replace it: choose "
                    "another --out (nothing was changed)");
  }
  if (!fs::exists(out_, ec)) {
    MaybeFault(CommitPoint::kBeforeSwap);
    fs::rename(stage, out_, ec);  // all outputs at once
    if (ec) fail("cannot move the staged outputs from " + stage.string() + " into place", ec);
    MaybeFault(CommitPoint::kAfterSwap);
  } else if (!fs::is_directory(out_, ec)) {
    throw Error(out_dir_ + ": exists and is not a directory");
  } else if (!inside_ && !WorkingDirectoryIn(out_)) {
    // The stage becomes the complete new set (the old set's other files linked in, `out`'s mode
    // kept), then takes the place of `out` in one step: a reader, a signal or a kill sees the old
    // set or the new. (A process working inside `out` would be left in the removed old folder:
    // then file by file, below.)
    CarryOver(out_, stage, staged, stale);
    {
      std::error_code pe;
      fs::permissions(stage, fs::status(out_, pe).permissions(), pe);
    }
    MaybeFault(CommitPoint::kBeforeSwap);
    const bool exchange_ok = !force_two_renames_ && ::renameat2(AT_FDCWD, stage.c_str(), AT_FDCWD,
                                                                out_.c_str(), RENAME_EXCHANGE) == 0;
    if (exchange_ok) {
      MaybeFault(CommitPoint::kAfterSwap);
      fs::remove_all(stage, ec);  // the old set
    } else {
      // No RENAME_EXCHANGE on this file system: the old set aside, the new one in. Between the
      // two renames `out` is missing, never mixed; a signal or the next run puts the old back.
      const fs::path old =
          fs::path(out_).parent_path() /
          ("." + fs::path(out_).filename().string() + kOldInfix + std::to_string(::getpid()));
      fs::remove_all(old, ec);
      if (armed_) CopyPath(g_old_path, sizeof g_old_path, old.string());
      if (armed_) g_swapping = true;
      fs::rename(out_, old, ec);
      if (ec) {
        if (armed_) g_swapping = false;
        fail("cannot move the previous outputs aside to " + old.string(), ec);
      }
      MaybeFault(CommitPoint::kBetweenRenames);
      fs::rename(stage, out_, ec);
      if (ec) {
        std::error_code back;
        fs::rename(old, out_, back);
        if (armed_) g_swapping = false;
        fail("cannot move the staged outputs from " + stage.string() + " into place", ec);
      }
      MaybeFault(CommitPoint::kAfterSwap);
      if (armed_) g_swapping = false;
      fs::remove_all(old, ec);
    }
  } else {
    // `out` in a folder we may not write, on another file system than its folder, or holding the
    // working directory: each file replaces its namesake atomically (not the set as a whole);
    // subdirectories file by file.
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
    for (const auto& n : stale) {
      if (staged.count(n)) continue;  // this run's
      const fs::path f = fs::path(out_) / n;
      if (fs::exists(fs::symlink_status(f, ec)) && !fs::is_directory(fs::symlink_status(f, ec)))
        fs::remove(f, ec);
      if (f.parent_path() != fs::path(out_) && fs::is_directory(f.parent_path(), ec) &&
          fs::is_empty(f.parent_path(), ec))
        fs::remove(f.parent_path(), ec);
    }
  }
  committed_ = true;
  Release();
}

}  // namespace idisim::io
