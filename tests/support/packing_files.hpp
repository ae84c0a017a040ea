#pragma once
// A small valid packing and an in-place HDF5 file editor, shared by the tests of the packing
// and checkpoint readers (test_packing_file.cpp, test_hostile_input.cpp).
#include <hdf5.h>

#include <functional>
#include <string>

#include "src/h5/handle.hpp"
#include "src/io/packing_file.hpp"

namespace tremor::testing {

// 2 + 2 wall grains and 3 free grains between walls at z = 0 and 3, ids 10..16, 2 contacts.
inline PackingData small_packing() {
  PackingData p;
  p.L = 4.0;
  p.density = 1.0;
  p.top_mass = 2.0;
  const int types[] = {bottom_wall_grain, bottom_wall_grain, top_wall_grain, top_wall_grain,
                       free_grain,        free_grain,        free_grain};
  for (int k = 0; k < 7; ++k) {
    HostGrain g;
    g.position[0] = 0.5 + 0.5 * k;
    g.position[1] = 1.0;
    g.position[2] = k < 2 ? 0.0 : (k < 4 ? 3.0 : 1.5);
    g.radius = 0.5;
    g.mass = 0.5;
    g.type = types[k];
    g.velocity[0] = 0.01 * k;
    p.grains.push_back(g);
    p.ids.push_back(10 + k);
    p.force.push_back({0.0, 0.0, -0.1 * k});
    p.torque.push_back({0.0, 0.01 * k, 0.0});
  }
  p.walls.z_top = 3.0;
  p.walls.force_top[2] = 0.25;
  ContactHistoryEntry e;
  e.id_a = 10;
  e.id_b = 14;
  e.shear[1] = 1e-3;
  p.contacts.push_back(e);
  e.id_a = 14;
  e.id_b = 15;
  e.shear[0] = -2e-3;
  p.contacts.push_back(e);
  return p;
}

// Opens `path` read-write, lets `edit` change it, closes it (checked).
inline void edit_file(const std::string& path, const std::function<void(hid_t)>& edit) {
  using namespace h5;
  disable_hdf5_error_printing();
  auto file = h5_take<H5File>(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), "H5Fopen", path);
  edit(file.get());
  h5_check(file.close(), "H5Fclose", path);
}

}  // namespace tremor::testing
