#pragma once
// The touching pairs of one system at an output event (output.contacts_every, docs/output.md
// "Contacts"): for each, the permanent ids, the normal and tangential parts of the force on
// the first grain from the second, the branch vector and the overlap. The list is gathered
// where the state lives (a scan over the system's pairs that packs the touching ones into
// device arrays) and copied to the host once, at the event; the step itself keeps no
// per-pair record (the force is rebuilt from the history: StoredPairForce).
#include <algorithm>
#include <cstddef>
#include <numeric>
#include <utility>
#include <vector>

#include "kernels/launch.hpp"
#include "kernels/sample/contact_frame.hpp"
#include "kernels/sample/layers.hpp"
#include "kernels/state/system_slice.hpp"

namespace tremor {

namespace detail {

// The packed contacts on the device: row c of each view is the c-th touching pair.
struct PackedContacts {
  DeviceView<int* [2]> ids;
  DeviceView<double*[3]> force_normal, force_tangential, branch;
  DeviceView<double*> overlap;
};

}  // namespace detail

// The contacts of `slice` (every pair of a lone system: whole_slice) for kernel set Set.
// PairForce: p -> the force on first from second at the last evaluation (StoredPairForce
// with the run's law, as the layer samples take it), so that the sum over this list of
// branch (x) force is the contact stress of the samples (kernels/sample/layers.hpp).
template <class Set, class PairForce>
ContactFrame gather_contacts(const State& state, const ContactList& list, const PairForce& force,
                             const SystemSlice& slice) {
  const int n = slice.pairs();
  const int begin = slice.pair_begin;
  detail::PackedContacts packed;
  const int rows = n > 0 ? n : 1;
  packed.ids = detail::make_view<DeviceView<int* [2]>>("contact_ids", rows);
  packed.force_normal = detail::make_view<DeviceView<double* [3]>>("contact_force_normal", rows);
  packed.force_tangential = detail::make_view<DeviceView<double* [3]>>("contact_force_tangential", rows);
  packed.branch = detail::make_view<DeviceView<double* [3]>>("contact_branch", rows);
  packed.overlap = detail::make_view<DeviceView<double*>>("contact_overlap", rows);
  const auto x = state.grains.position;
  const auto rad = state.grains.radius;
  const auto id = state.grains.id;
  const auto first = list.first, second = list.second;
  const double L = state.params_host(slice.system).L;
  const int id_offset = slice.id_offset;
  const detail::PackedContacts out = packed;
  // The scan's final pass writes each touching pair at its rank among them.
  const int count = detail::step_scan<Set>(
      "tremor::gather_contacts", n, KOKKOS_LAMBDA(int k, int& rank, bool final) {
        const int p = begin + k;
        const int i = first(p), j = second(p);
        const detail::PairGeometry g = detail::pair_geometry(x, rad, i, j, L);
        if (!g.touching) return;
        if (final) {
          const Vec3 F = force(p);
          const Vec3 unit = g.r * (1.0 / g.dist);
          const Vec3 fn = unit * dot(F, unit);
          out.ids(rank, 0) = id(i) - id_offset;
          out.ids(rank, 1) = id(j) - id_offset;
          store3(out.force_normal, rank, fn);
          store3(out.force_tangential, rank, F - fn);
          store3(out.branch, rank, g.r);
          out.overlap(rank) = rad(i) + rad(j) - g.dist;
        }
        ++rank;
      });

  // The one copy to the host, of the touching rows only.
  const auto touching = std::make_pair(0, count);
  const auto ids =
      Kokkos::create_mirror_view_and_copy(HostSpace(), Kokkos::subview(packed.ids, touching, Kokkos::ALL()));
  const auto fn =
      Kokkos::create_mirror_view_and_copy(HostSpace(), Kokkos::subview(packed.force_normal, touching, Kokkos::ALL()));
  const auto ft = Kokkos::create_mirror_view_and_copy(
      HostSpace(), Kokkos::subview(packed.force_tangential, touching, Kokkos::ALL()));
  const auto br =
      Kokkos::create_mirror_view_and_copy(HostSpace(), Kokkos::subview(packed.branch, touching, Kokkos::ALL()));
  const auto ov = Kokkos::create_mirror_view_and_copy(HostSpace(), Kokkos::subview(packed.overlap, touching));

  // Sorted by ids: the same frame whatever the memory order of the grains and pairs.
  std::vector<int> order(static_cast<std::size_t>(count));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return std::make_pair(ids(a, 0), ids(a, 1)) < std::make_pair(ids(b, 0), ids(b, 1)); });
  ContactFrame frame;
  const auto c = static_cast<std::size_t>(count);
  frame.id_first.resize(c);
  frame.id_second.resize(c);
  frame.force_normal.resize(3 * c);
  frame.force_tangential.resize(3 * c);
  frame.branch.resize(3 * c);
  frame.overlap.resize(c);
  for (std::size_t r = 0; r < c; ++r) {
    const int k = order[r];
    frame.id_first[r] = ids(k, 0);
    frame.id_second[r] = ids(k, 1);
    for (int a = 0; a < 3; ++a) {
      frame.force_normal[3 * r + static_cast<std::size_t>(a)] = fn(k, a);
      frame.force_tangential[3 * r + static_cast<std::size_t>(a)] = ft(k, a);
      frame.branch[3 * r + static_cast<std::size_t>(a)] = br(k, a);
    }
    frame.overlap[r] = ov(k);
  }
  return frame;
}

}  // namespace tremor
