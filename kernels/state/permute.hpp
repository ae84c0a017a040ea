#pragma once
// Re-orders grains: new index i takes the grain that was at old_index(i). Callers keep
// the per-system type ranges intact (permute within bottom wall, top wall, free blocks).
#include "kernels/state/grains.hpp"

namespace tremor {

namespace detail {
template <class Space = ExecSpace, class V>
void permute_rows(V& view, const DeviceView<int*>& old_index) {
  V copy(Kokkos::view_alloc(Kokkos::WithoutInitializing, view.label()), view.layout());
  Kokkos::deep_copy(Space(), copy, view);
  const int n = static_cast<int>(view.extent(0));
  if constexpr (V::rank == 1) {
    Kokkos::parallel_for(
        "tremor::permute", Kokkos::RangePolicy<Space>(0, n), KOKKOS_LAMBDA(int i) { view(i) = copy(old_index(i)); });
  } else {
    Kokkos::parallel_for(
        "tremor::permute3", Kokkos::RangePolicy<Space>(0, n), KOKKOS_LAMBDA(int i) {
          for (int a = 0; a < 3; ++a) view(i, a) = copy(old_index(i), a);
        });
  }
}
}  // namespace detail

inline void permute_grains(Grains& g, const DeviceView<int*>& old_index) {
  detail::permute_rows(g.position, old_index);
  detail::permute_rows(g.velocity, old_index);
  detail::permute_rows(g.omega, old_index);
  detail::permute_rows(g.force, old_index);
  detail::permute_rows(g.torque, old_index);
  detail::permute_rows(g.radius, old_index);
  detail::permute_rows(g.mass, old_index);
  detail::permute_rows(g.inv_mass, old_index);
  detail::permute_rows(g.inv_inertia, old_index);
  detail::permute_rows(g.id, old_index);
  detail::permute_rows(g.type, old_index);
  detail::permute_rows(g.system, old_index);
}

}  // namespace tremor
