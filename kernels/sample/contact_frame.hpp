#pragma once
// One frame of contacts on the host (kernels/sample/contacts.hpp gathers it; run.h5 stores
// it: src/io/contact_snapshots.hpp). Plain host data, no Kokkos, so that host code (export,
// readers) shares the type.
#include <cstddef>
#include <vector>

namespace tremor {

// Sorted by (id_first, id_second); id_first < id_second (the pair list keeps a pair in the
// row of its lower id). The vectors are [n][3] row-major.
struct ContactFrame {
  std::vector<int> id_first, id_second;  // permanent ids of the system's grains
  std::vector<double> force_normal;      // (F . n) n, F the force on first from second, n = branch / |branch|
  std::vector<double> force_tangential;  // F - (F . n) n
  std::vector<double> branch;            // x_first - x_second (minimum image): from second to first
  std::vector<double> overlap;           // R_first + R_second - |branch| (> 0)
  std::size_t size() const { return id_first.size(); }
};

}  // namespace tremor
