#pragma once
// DIR/run.log: the text log of a run (docs/output.md, "run.log"). A header per start of the
// run (a new run, each resume: the command line, the version, backend and threads, the
// kernels, the resolved scene's hash and the run's id), then every warning, note, progress
// line and error, each line with the UTC time it was written. A resumed run appends to it.
//
// The log never stops a run: a write that fails (a full disk, a file-size limit, an I/O
// error) is reported once on stderr, and the log writes nothing more; the run goes on.
#include <string>

namespace tremor {

// The command line of this process, as the log writes it (set once in main; "" when the
// engine runs as a library).
void set_command_line(int argc, const char* const* argv);
const std::string& command_line();

// The command line quoted for a POSIX shell: each word as it is if it holds only safe
// characters, else in single quotes.
std::string shell_quoted(int argc, const char* const* argv);

class RunLog {
 public:
  RunLog() = default;  // writes nothing
  // Opens `path` to append (created if missing). A file that cannot be opened is reported on
  // stderr ("tremor: warning: cannot write PATH: REASON; the run goes on without it").
  explicit RunLog(std::string path);
  ~RunLog();
  RunLog(RunLog&& other) noexcept;
  RunLog& operator=(RunLog&& other) noexcept;
  RunLog(const RunLog&) = delete;
  RunLog& operator=(const RunLog&) = delete;

  // Appends one line per line of `text`, each after the UTC time ("2026-01-31T12:00:00Z ").
  void line(const std::string& text);
  // Whether a write failed (or the file could not be opened): nothing more is written.
  bool failed() const { return failed_; }
  // The text of the failure, "" if none.
  const std::string& failure() const { return failure_; }
  const std::string& path() const { return path_; }

 private:
  void fail(int error);
  std::string path_;
  int fd_ = -1;
  bool failed_ = false;
  std::string failure_;
};

}  // namespace tremor
