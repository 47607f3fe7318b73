// A fresh directory under the system temporary directory, unique per process and instance (other
// test runs may share /tmp), removed at the end of the scope.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <system_error>

namespace idisim::test {

/// A fixed path under the system temporary directory for `name`, distinct for every build of the
/// tests (the binary's path is hashed into it), so that the suites of two build trees or worktrees
/// can run at the same time without sharing their scratch files; stable from run to run of one
/// build, so that reruns overwrite instead of piling up.
inline std::filesystem::path ScratchPath(const std::string& name) {
#ifdef IDISIM_BINARY
  const std::string build = std::to_string(std::hash<std::string>{}(IDISIM_BINARY) % 1000000007u);
#else
  const std::string build = "0";
#endif
  return std::filesystem::temp_directory_path() / ("idisim_test_" + build + "_" + name);
}

class TempDir {
 public:
  explicit TempDir(const std::string& name = "dir") {
    static int counter = 0;
    path_ = std::filesystem::temp_directory_path() /
            ("idisim_" + name + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  /// Path of `name` inside the directory.
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  /// Writes `text` (binary) to `name` inside the directory and returns its path.
  std::string Write(const std::string& name, const std::string& text) const {
    const std::string p = *this / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace idisim::test
