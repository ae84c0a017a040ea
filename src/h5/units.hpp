#pragma once
// Units and component labels on Tremor's datasets, as the H5MD units module (version 1.0)
// writes them: `unit` a scalar fixed-length ASCII string of space-separated factors, each a
// unit symbol with an optional signed power ("d tau-1", "kn d-1", "d+2 tau-2"), "1" for a
// number without dimension; and Tremor's own `components`, the labels of a vector's or
// tensor's last axis, a fixed-length ASCII string array. Tremor's unit system (the
// attribute `system` of /h5md/modules/units) is "tremor": the symbols d (length, the mean
// grain diameter), tau (time, sqrt(rho d^3 / kn)), kn (the normal stiffness, force per
// length) and rho (the grain density); docs/output.md, "Units".
#include <hdf5.h>

#include <algorithm>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/h5/handle.hpp"
#include "src/h5/scalar.hpp"

namespace tremor::h5 {

inline constexpr const char* unit_system = "tremor";

// Fixed-length NUL-terminated ASCII strings (as long as the longest value, plus the NUL),
// scalar when `scalar`, else [values.size()]. std::invalid_argument for a value that is not
// ASCII, so that the character set the attribute declares is true.
inline void write_ascii_attribute(hid_t owner, const std::string& name, const std::vector<std::string>& values,
                                  bool scalar, const std::string& object) {
  const std::string what = "attribute '" + name + "' of " + object;
  if (values.empty() || (scalar && values.size() != 1)) throw std::logic_error("bad value count for " + what);
  std::size_t longest = 0;
  for (const std::string& v : values) {
    check_no_nul(v, what);
    if (!std::all_of(v.begin(), v.end(), [](char c) { return static_cast<unsigned char>(c) < 0x80; }))
      throw std::invalid_argument(what + ": \"" + v + "\" is not ASCII");
    longest = std::max(longest, v.size());
  }
  const std::size_t size = longest + 1;
  const auto type = h5_take<H5Datatype>(H5Tcopy(H5T_C_S1), "H5Tcopy", what);
  h5_check(H5Tset_size(type.get(), size), "H5Tset_size", what);
  h5_check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), "H5Tset_strpad", what);
  h5_check(H5Tset_cset(type.get(), H5T_CSET_ASCII), "H5Tset_cset", what);
  const hsize_t count = values.size();
  const auto space = scalar ? scalar_space(what)
                            : h5_take<H5Dataspace>(H5Screate_simple(1, &count, nullptr), "H5Screate_simple", what);
  std::vector<char> buffer(values.size() * size, '\0');
  for (std::size_t i = 0; i < values.size(); ++i)
    std::copy(values[i].begin(), values[i].end(), buffer.begin() + static_cast<std::ptrdiff_t>(i * size));
  auto attr = h5_take<H5Attribute>(H5Acreate2(owner, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT),
                                   "H5Acreate2", what);
  h5_check(H5Awrite(attr.get(), type.get(), buffer.data()), "H5Awrite", what);
  h5_check(attr.close(), "H5Aclose", what);
}

// The `unit` attribute of a dataset (`object` names it in messages).
inline void write_unit_attribute(hid_t dataset, const std::string& unit, const std::string& object) {
  write_ascii_attribute(dataset, "unit", {unit}, true, object);
}

// The labels of a last axis of 3 (a vector: x y z), 6 (a symmetric tensor: xx yy zz xy xz
// yz) or 9 (a full tensor, row-major: xx xy xz yx yy yz zx zy zz) components.
inline std::vector<std::string> component_labels(std::size_t components) {
  switch (components) {
    case 3:
      return {"x", "y", "z"};
    case 6:
      return {"xx", "yy", "zz", "xy", "xz", "yz"};
    case 9:
      return {"xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"};
    default:
      throw std::logic_error("no component labels for " + std::to_string(components) + " components");
  }
}

// The `components` attribute of a dataset whose last axis holds `components` of a vector or
// tensor (component_labels).
inline void write_components_attribute(hid_t dataset, std::size_t components, const std::string& object) {
  write_ascii_attribute(dataset, "components", component_labels(components), false, object);
}

}  // namespace tremor::h5
