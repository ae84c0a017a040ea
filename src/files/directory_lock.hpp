#pragma once
// Exclusive ownership of a directory that a tremor process writes (a run directory, a
// campaign shard): flock(2) on a lock file inside it, held while the object lives and
// released by the kernel when the process ends, however it ends. A second writer is refused
// at once, naming the owner's pid. The lock file is never removed: removing it would let a
// third process lock a new file of the same name while the first still holds the old one.
//
// A parent that runs a child in a directory it owns (`tremor sweep` and its `tremor run`)
// hands the lock over: the child inherits the locked descriptor (spawn_inherit) and finds it
// through TREMOR_LOCK_FDS, so it owns the directory too and is not refused.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "src/config/config.hpp"

namespace tremor::files {

inline constexpr const char* kLockFile = ".tremor.lock";
inline constexpr const char* kInheritedLocksVariable = "TREMOR_LOCK_FDS";

class DirectoryLock {
 public:
  DirectoryLock() = default;
  // Takes the lock DIR/lock_name (DIR must exist) for `owner` (e.g. "tremor run"). Throws
  // ConfigError "DIR is in use by another tremor process (pid P, tremor run) ..." when another
  // process holds it, std::runtime_error naming the file on a file-system error.
  DirectoryLock(const std::filesystem::path& dir, const std::string& owner, const char* lock_name = kLockFile)
      : path_(dir / lock_name) {
    if (adopt_inherited()) {
      write_owner(owner);
      return;
    }
    for (int attempt = 0; attempt < 8; ++attempt) {
      fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
      if (fd_ < 0)
        throw std::runtime_error(fmt::format("cannot open the lock file {}: {}", path_.string(), std::strerror(errno)));
      if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
        const int error = errno;
        const std::string holder = read_owner();
        close();
        if (error == EWOULDBLOCK)
          throw ConfigError(
              fmt::format("{} is in use by another tremor process ({}); wait for it to end or stop "
                          "it (its lock: {})",
                          dir.string(), holder.empty() ? "pid unknown" : holder, path_.string()));
        throw std::runtime_error(fmt::format("cannot lock {}: {}", path_.string(), std::strerror(error)));
      }
      // The file locked must still be the one of that name (not removed and made again meanwhile).
      struct stat held {
      }, named{};
      if (::fstat(fd_, &held) == 0 && ::stat(path_.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
          held.st_dev == named.st_dev) {
        write_owner(owner);
        return;
      }
      close();
    }
    throw std::runtime_error(fmt::format("cannot lock {}: the file keeps being replaced", path_.string()));
  }
  ~DirectoryLock() { close(); }
  DirectoryLock(DirectoryLock&& o) noexcept : fd_(std::exchange(o.fd_, -1)), path_(std::move(o.path_)) {}
  DirectoryLock& operator=(DirectoryLock&& o) noexcept {
    if (this != &o) {
      close();
      fd_ = std::exchange(o.fd_, -1);
      path_ = std::move(o.path_);
    }
    return *this;
  }
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

  bool held() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  // A descriptor of this lock file inherited from the parent that holds it (TREMOR_LOCK_FDS).
  bool adopt_inherited() {
    const char* list = std::getenv(kInheritedLocksVariable);
    if (list == nullptr) return false;
    struct stat named {};
    if (::stat(path_.c_str(), &named) != 0) return false;
    std::istringstream in(list);
    std::string item;
    while (std::getline(in, item, ',')) {
      char* end = nullptr;
      const long fd = std::strtol(item.c_str(), &end, 10);
      if (end == item.c_str() || fd < 0) continue;
      struct stat held {};
      if (::fstat(static_cast<int>(fd), &held) != 0 || held.st_ino != named.st_ino || held.st_dev != named.st_dev)
        continue;
      // Same open file description as the parent's: this succeeds only if the parent holds it.
      if (::flock(static_cast<int>(fd), LOCK_EX | LOCK_NB) != 0) continue;
      fd_ = static_cast<int>(fd);
      ::fcntl(fd_, F_SETFD, FD_CLOEXEC);
      return true;
    }
    return false;
  }

  void write_owner(const std::string& owner) {
    char host[256] = "";
    ::gethostname(host, sizeof host - 1);
    const std::string text = fmt::format("pid {} on {}, {}\n", ::getpid(), host, owner);
    if (::ftruncate(fd_, 0) == 0) {
      const ssize_t written = ::pwrite(fd_, text.data(), text.size(), 0);
      static_cast<void>(written);  // best effort: the lock itself is what excludes others
    }
  }

  std::string read_owner() const {
    char buffer[512] = "";
    const ssize_t n = ::pread(fd_, buffer, sizeof buffer - 1, 0);
    std::string text(buffer, n > 0 ? static_cast<std::size_t>(n) : 0);
    while (!text.empty() && (text.back() == '\n' || text.back() == '\0')) text.pop_back();
    return text;
  }

  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  int fd_ = -1;
  std::filesystem::path path_;
};

}  // namespace tremor::files
