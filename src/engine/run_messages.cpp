#include "src/engine/run_messages.hpp"

#include <cstdio>

#include <fmt/format.h>

#include "src/engine/engine.hpp"
#include "src/engine/health.hpp"

namespace tremor {

void RunMessages::open_log(const std::filesystem::path& path, const std::vector<std::string>& header) {
  log_ = RunLog(path.string());
  for (const std::string& h : header) log(h);
  const std::vector<std::string> pending = std::move(pending_log_);
  pending_log_.clear();
  for (const std::string& l : pending) log(l);
}

void RunMessages::attach(RunFile* file) {
  file_ = file;
  if (file_ == nullptr) return;
  for (const auto& [step, text] : pending_warnings_) file_->append_warning(step, text);
  pending_warnings_.clear();
}

void RunMessages::warning(const std::string& text, std::int64_t step) {
  if (!quiet_) std::fprintf(stderr, "tremor: warning: %s\n", text.c_str());
  log("warning: " + text);
  if (file_ != nullptr)
    file_->append_warning(step, text);
  else
    pending_warnings_.emplace_back(step, text);
}

void RunMessages::say(const std::string& text) {
  if (!quiet_) std::fprintf(stderr, "%s\n", text.c_str());
  log(text);
}

void RunMessages::log(const std::string& text) {
  if (log_.path().empty()) {
    pending_log_.push_back(text);
    return;
  }
  log_.line(text);
  // A log that could not be written (RunLog said so on stderr) is a warning of the run too.
  if (log_.failed() && !log_failure_stored_) {
    log_failure_stored_ = true;
    const std::string warning =
        fmt::format("cannot write {}: {}; the run goes on without it", log_.path(), log_.failure());
    if (file_ != nullptr)
      file_->append_warning(-1, warning);
    else
      pending_warnings_.emplace_back(-1, warning);
  }
}

std::string end_text(const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const BlowUpError& e) {
    return std::string("stopped by the health check: ") + e.what();
  } catch (const InterruptedError& e) {
    return std::string("stopped: ") + e.what();
  } catch (const std::exception& e) {
    return std::string("error: ") + e.what();
  } catch (...) {
    return "error: an unknown exception";
  }
}

}  // namespace tremor
