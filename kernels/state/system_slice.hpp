#pragma once
// One system of a State and its contact list: what the per-system diagnostics, samples,
// health checks and packing files read. A lone system's slice is the whole state and list;
// system s of an ensemble (src/engine/ensemble.hpp) is its grain block and the rows of those
// grains, which hold its pairs and no other system's.
#include <utility>

#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/state.hpp"

namespace tremor {

struct SystemSlice {
  int system = 0;                      // index into State::params and State::walls
  int grain_begin = 0, grain_end = 0;  // State indices of its grains
  int pair_begin = 0, pair_end = 0;    // its pairs in the contact list
  int id_offset = 0;                   // its grains' ids are id_offset + their ids alone

  int grains() const { return grain_end - grain_begin; }
  int pairs() const { return pair_end - pair_begin; }
};

// A host copy of rows [begin, end) of a device view (rank 1, or [n][3]): what host code
// reads of one system, without copying the other systems' rows. Row r of the copy is row
// begin + r of the view.
template <class View>
auto host_rows(const View& view, int begin, int end) {
  const auto rows = std::make_pair(begin, end);
  if constexpr (View::rank == 1)
    return Kokkos::create_mirror_view_and_copy(HostSpace(), Kokkos::subview(view, rows));
  else
    return Kokkos::create_mirror_view_and_copy(HostSpace(), Kokkos::subview(view, rows, Kokkos::ALL()));
}

// The grains of a one-system state, and no pairs (for what reads no pairs).
inline SystemSlice whole_grains(const State& state) {
  SystemSlice s;
  s.grain_end = state.grains.count;
  return s;
}

// The slice of a one-system state: every grain and every pair.
inline SystemSlice whole_slice(const State& state, const ContactList& list) {
  SystemSlice s = whole_grains(state);
  s.pair_end = list.pairs;
  return s;
}

}  // namespace tremor
