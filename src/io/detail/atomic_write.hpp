#pragma once
// Writes a file atomically: `write(tmp)` fills path + ".tmp", which is then renamed over
// `path`; on any failure the temporary is removed and the error names `what` and `path`.
#include <exception>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <system_error>

#include <fmt/format.h>

namespace tremor::io::detail {

template <class Write>
void write_atomically(const std::string& path, const char* what, Write&& write) {
  const std::string tmp = path + ".tmp";
  try {
    write(tmp);
    std::filesystem::rename(tmp, path);
  } catch (const std::exception& e) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(fmt::format("cannot write {} file '{}': {}", what, path, e.what()));
  }
}

}  // namespace tremor::io::detail
