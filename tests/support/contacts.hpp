#pragma once
// Host views of a contact list keyed by the permanent ids of the two grains.
#include <array>
#include <map>
#include <utility>

#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/grains.hpp"

namespace tremor::testing {

using PairKey = std::pair<int, int>;  // (lower id, higher id)

inline std::map<PairKey, std::array<double, 3>> history_by_id(const Grains& grains, const ContactList& list) {
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), grains.id);
  auto first = Kokkos::create_mirror_view_and_copy(HostSpace(), list.first);
  auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
  auto shear = Kokkos::create_mirror_view_and_copy(HostSpace(), list.shear);
  std::map<PairKey, std::array<double, 3>> out;
  for (int p = 0; p < list.pairs; ++p) {
    const int a = id(first(p)), b = id(second(p));
    out[{a, b}] = {shear(p, 0), shear(p, 1), shear(p, 2)};
  }
  return out;
}

}  // namespace tremor::testing
