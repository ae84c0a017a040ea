#pragma once
// What a run says (RunMessages): on stderr (unless quiet) and in its DIR/run.log
// (src/io/run_log.hpp), and its warnings also in run.h5 /warnings. What is said before the
// log and run.h5 are open (the checks of the scene, the packing, the checkpoint) is kept and
// written when they open.
#include <cstdint>
#include <exception>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "src/io/run_file.hpp"
#include "src/io/run_log.hpp"

namespace tremor {

class RunMessages {
 public:
  explicit RunMessages(bool quiet) : quiet_(quiet) {}

  // Opens DIR/run.log (appending), writes the header lines, then what was said before.
  void open_log(const std::filesystem::path& path, const std::vector<std::string>& header);
  // The run file from now on: the warnings so far are written to it.
  void attach(RunFile* file);
  // A warning, at the run's step `step` (-1 before the first).
  void warning(const std::string& text, std::int64_t step = -1);
  // A line for the user (stderr unless quiet) and the log.
  void say(const std::string& text);
  // A line for the log alone (progress lines of a quiet run, the error that ended the run).
  void log(const std::string& text);
  bool quiet() const { return quiet_; }

 private:
  bool quiet_;
  RunLog log_;
  bool log_failure_stored_ = false;
  RunFile* file_ = nullptr;
  std::vector<std::string> pending_log_;
  std::vector<std::pair<std::int64_t, std::string>> pending_warnings_;
};

// How a run ended, for its run.log: the message of the exception that ended it.
std::string end_text(const std::exception_ptr& error);

}  // namespace tremor
