#pragma once
// Every dataset of a group of an HDF5 file as raw bytes, to compare two runs' files bit for
// bit (test_resume.cpp, test_batch_run.cpp).
#include <gtest/gtest.h>

#include <hdf5.h>

#include <cstring>
#include <map>
#include <string>
#include <vector>

namespace tremor::testing {

// A dataset as raw bytes in its native type, with its shape.
struct RawDataset {
  std::vector<hsize_t> dims;
  std::vector<unsigned char> bytes;
  bool operator==(const RawDataset& o) const { return dims == o.dims && bytes == o.bytes; }
};

// Every dataset below `group` of the HDF5 file `path`, by full path.
std::map<std::string, RawDataset> read_group(const std::string& path, const std::string& group) {
  std::map<std::string, RawDataset> out;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(file, 0) << path;
  if (file < 0) return out;
  struct Visit {
    hid_t file;
    std::string group;
    std::map<std::string, RawDataset>* out;
  } visit{file, group, &out};
  // Every link, so that hard-linked datasets (H5MD step and time) appear under each name.
  auto callback = [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
    auto& v = *static_cast<Visit*>(data);
    const std::string full = (v.group == "/" ? std::string() : v.group) + "/" + name;
    const hid_t ds = H5Oopen(v.file, full.c_str(), H5P_DEFAULT);
    if (H5Iget_type(ds) != H5I_DATASET) {
      H5Oclose(ds);
      return 0;
    }
    const hid_t file_type = H5Dget_type(ds);
    const hid_t type = H5Tget_native_type(file_type, H5T_DIR_ASCEND);
    const hid_t space = H5Dget_space(ds);
    RawDataset r;
    r.dims.resize(static_cast<std::size_t>(H5Sget_simple_extent_ndims(space)));
    H5Sget_simple_extent_dims(space, r.dims.data(), nullptr);
    const auto points = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
    r.bytes.resize(points * H5Tget_size(type));
    if (points > 0 && H5Tget_class(type) != H5T_STRING)
      H5Dread(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, r.bytes.data());
    H5Sclose(space);
    H5Tclose(type);
    H5Tclose(file_type);
    H5Oclose(ds);
    (*v.out)[full] = std::move(r);
    return 0;
  };
  const hid_t g = H5Gopen2(file, group.c_str(), H5P_DEFAULT);
  EXPECT_GE(g, 0) << group << " in " << path;
  if (g >= 0) {
    H5Lvisit(g, H5_INDEX_NAME, H5_ITER_INC, callback, &visit);
    H5Gclose(g);
  }
  H5Fclose(file);
  return out;
}

template <class T>
std::vector<T> as(const RawDataset& r) {
  std::vector<T> v(r.bytes.size() / sizeof(T));
  if (!v.empty()) std::memcpy(v.data(), r.bytes.data(), v.size() * sizeof(T));
  return v;
}

// Every dataset below `group` of file_b equals that of file_a, bit for bit and shape for
// shape, and file_a has some (the comparisons of test_resume.cpp and test_batch_run.cpp).
inline void expect_same_datasets(const std::string& file_a, const std::string& file_b, const std::string& group) {
  const auto a = read_group(file_a, group);
  const auto b = read_group(file_b, group);
  ASSERT_FALSE(a.empty()) << file_a << " " << group;
  ASSERT_EQ(a.size(), b.size()) << file_b << " " << group;
  for (const auto& [name, data] : a) {
    const auto it = b.find(name);
    ASSERT_NE(it, b.end()) << file_b << ": " << name;
    EXPECT_EQ(it->second.dims, data.dims) << file_b << ": " << name;
    EXPECT_TRUE(it->second == data) << file_b << ": " << name << " differs";
  }
}

}  // namespace tremor::testing
