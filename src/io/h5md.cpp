// The H5MD metadata of run.h5; the layout is documented in docs/output.md ("H5MD").
#include "src/io/h5md.hpp"

#include <hdf5.h>

#include <pwd.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"
#include "src/h5/units.hpp"
#include "tremor/version.hpp"

namespace tremor {

namespace {

using namespace h5;

void write_version(hid_t owner, int major, int minor, const std::string& object) {
  const std::string what = "attribute 'version' of " + object;
  const hsize_t count = 2;
  const auto space = h5_take<H5Dataspace>(H5Screate_simple(1, &count, nullptr), "H5Screate_simple", what);
  auto attr = h5_take<H5Attribute>(H5Acreate2(owner, "version", H5T_STD_I32LE, space.get(), H5P_DEFAULT, H5P_DEFAULT),
                                   "H5Acreate2", what);
  const std::int32_t values[2] = {major, minor};
  h5_check(H5Awrite(attr.get(), H5T_NATIVE_INT32, values), "H5Awrite", what);
  h5_check(attr.close(), "H5Aclose", what);
}

H5Group create_group(hid_t parent, const char* name, const std::string& object) {
  return h5_take<H5Group>(H5Gcreate2(parent, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "H5Gcreate2", object);
}

bool is_ascii(const std::string& text) {
  return std::all_of(text.begin(), text.end(), [](char c) { return static_cast<unsigned char>(c) < 0x80; });
}

}  // namespace

std::string login_name() {
  for (const char* variable : {"LOGNAME", "USER"})
    if (const char* name = std::getenv(variable); name != nullptr && *name != '\0') return name;
  if (const passwd* entry = ::getpwuid(::geteuid());
      entry != nullptr && entry->pw_name != nullptr && *entry->pw_name != '\0')
    return entry->pw_name;
  return "unknown";
}

void write_h5md_metadata(std::int64_t file_id, const std::string& author) {
  const auto file = static_cast<hid_t>(file_id);
  const htri_t exists = H5Lexists(file, "/h5md", H5P_DEFAULT);
  h5_check(exists, "H5Lexists", "/h5md");
  if (exists > 0) throw std::runtime_error("cannot write the H5MD metadata: /h5md already exists");
  const H5Group h5md = create_group(file, "/h5md", "/h5md");
  write_version(h5md.get(), 1, 1, "/h5md");
  {
    const H5Group g = create_group(h5md.get(), "author", "/h5md/author");
    const std::string name = author.empty() ? login_name() : author;
    if (is_ascii(name))
      write_ascii_attribute(g.get(), "name", {name}, true, "/h5md/author");
    else
      write_fixed_string_attribute(g.get(), "name", name, "/h5md/author");  // UTF-8
  }
  {
    const H5Group g = create_group(h5md.get(), "creator", "/h5md/creator");
    write_ascii_attribute(g.get(), "name", {"tremor"}, true, "/h5md/creator");
    write_ascii_attribute(g.get(), "version", {version_string}, true, "/h5md/creator");
  }
  {
    const H5Group modules = create_group(h5md.get(), "modules", "/h5md/modules");
    const H5Group units = create_group(modules.get(), "units", "/h5md/modules/units");
    write_version(units.get(), 1, 0, "/h5md/modules/units");
    write_ascii_attribute(units.get(), "system", {unit_system}, true, "/h5md/modules/units");
  }
}

}  // namespace tremor
