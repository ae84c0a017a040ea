// DIR/run.log; what it holds is documented in docs/output.md ("run.log").
#include "src/io/run_log.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <utility>

namespace tremor {

namespace {

std::string& command_line_storage() {
  static std::string text;
  return text;
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  if (gmtime_r(&now, &utc) == nullptr) return "?";
  char text[32];
  return std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc) > 0 ? std::string(text) : std::string("?");
}

}  // namespace

std::string shell_quoted(int argc, const char* const* argv) {
  std::string out;
  for (int k = 0; k < argc; ++k) {
    const std::string word = argv[k] != nullptr ? argv[k] : "";
    if (k > 0) out += ' ';
    const bool safe = !word.empty() && word.find_first_not_of(
                                           "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                           "0123456789_-+=./,:@%") == std::string::npos;
    if (safe) {
      out += word;
      continue;
    }
    out += '\'';
    for (char c : word) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    out += '\'';
  }
  return out;
}

void set_command_line(int argc, const char* const* argv) { command_line_storage() = shell_quoted(argc, argv); }

const std::string& command_line() { return command_line_storage(); }

RunLog::RunLog(std::string path) : path_(std::move(path)) {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) fail(errno);
}

RunLog::~RunLog() {
  if (fd_ >= 0) ::close(fd_);
}

RunLog::RunLog(RunLog&& other) noexcept
    : path_(std::move(other.path_)),
      fd_(std::exchange(other.fd_, -1)),
      failed_(other.failed_),
      failure_(std::move(other.failure_)) {}

RunLog& RunLog::operator=(RunLog&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    fd_ = std::exchange(other.fd_, -1);
    failed_ = other.failed_;
    failure_ = std::move(other.failure_);
  }
  return *this;
}

void RunLog::fail(int error) {
  failed_ = true;
  failure_ = std::strerror(error);
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  std::fprintf(stderr, "tremor: warning: cannot write %s: %s; the run goes on without it\n", path_.c_str(),
               failure_.c_str());
}

void RunLog::line(const std::string& text) {
  if (fd_ < 0 || failed_) return;
  const std::string stamp = utc_now() + ' ';
  std::string out;
  std::size_t start = 0;
  do {
    const std::size_t end = text.find('\n', start);
    out += stamp + text.substr(start, end == std::string::npos ? std::string::npos : end - start) + '\n';
    start = end == std::string::npos ? text.size() + 1 : end + 1;
  } while (start <= text.size());
  // One write per call (O_APPEND): a line is never split by another writer's.
  std::size_t written = 0;
  while (written < out.size()) {
    const ssize_t n = ::write(fd_, out.data() + written, out.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      fail(n < 0 ? errno : ENOSPC);
      return;
    }
    written += static_cast<std::size_t>(n);
  }
}

}  // namespace tremor
