#pragma once
// Writes a file atomically: `write(tmp)` fills path + ".tmp", which is then renamed over
// `path`; on any failure the temporary is removed and the error names `what` and `path`.
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>

#include <fmt/format.h>

namespace tremor::files {

// As below, through the temporary `tmp`: for a file that several processes may rewrite at
// once, each through its own temporary (a shared one could be renamed half-written).
template <class Write>
void write_atomically(const std::string& path, const std::string& tmp, const char* what, Write&& write) {
  try {
    write(tmp);
    std::filesystem::rename(tmp, path);
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(fmt::format("cannot write {} file '{}': {}", what, path, e.what()));
  }
}

template <class Write>
void write_atomically(const std::string& path, const char* what, Write&& write) {
  write_atomically(path, path + ".tmp", what, std::forward<Write>(write));
}

}  // namespace tremor::files
