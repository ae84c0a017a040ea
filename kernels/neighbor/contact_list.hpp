#pragma once
// Half Verlet list of candidate pairs with per-pair contact history.
// A pair is stored once, in the row of the grain with the lower permanent id (first), so
// ownership never changes when grains are re-ordered. The tangential history `shear` is
// that of `first` relative to `second`. The pair kernel walks the rows (row_offset) and
// adds each pair's force to both grains (kernels/contact/pair_forces.hpp).
#include <cstdint>
#include <utility>
#include <vector>

#include "kernels/launch.hpp"
#include "kernels/types.hpp"

namespace tremor {

KOKKOS_INLINE_FUNCTION double minimum_image(double d, double L) {
  if (d > 0.5 * L) return d - L;
  if (d < -0.5 * L) return d + L;
  return d;
}

// x_i - x_j of a pair: the minimum image in the periodic x and y, plain in z.
KOKKOS_INLINE_FUNCTION Vec3 pair_separation(const Vec3& xi, const Vec3& xj, double L) {
  return {minimum_image(xi.x - xj.x, L), minimum_image(xi.y - xj.y, L), xi.z - xj.z};
}

// The default skin of the near pairs (ContactList::NearPairs), in units of the length scale
// d: measured in docs/performance.md, "Near pairs". The scene key neighbor.near_skin.
inline constexpr double default_near_skin = 0.01;

// The size a pair array is given for n pairs: room for 10% more, so that the counts of the
// next rebuilds rarely reallocate it (in a steady flow they vary by about 1%). The slack is
// a part of the memory per grain (docs/performance.md, "Memory per grain at N = 1e6").
inline int pair_capacity_for(int n) { return n + n / 10 + 64; }

// The near pairs' displacement test (ContactList::NearPairs) done by the pass that moved the
// grains, for the pair launch that follows: the largest squared distance of any grain from
// the list's near.x_ref (infinity for a NaN position), or negative where that pass did not
// find it. The step's kick finds it while it has the new positions in registers
// (kick_drift_predict), which saves the pair launch another pass over the positions.
struct NearDisplacement {
  double largest_sq = -1;
};

struct ContactList {
  int rows = 0;  // grains
  int pairs = 0;
  int capacity = 0;
  DeviceView<int*> row_offset;    // [rows + 1]: pairs of grain i as first
  DeviceView<int*> first;         // [capacity]
  DeviceView<int*> second;        // [capacity]
  DeviceView<double* [3]> shear;  // tangential history of first relative to second
  // No per-pair force is kept: StoredPairForce (kernels/contact/pair_forces.hpp) rebuilds
  // it from the positions, predicted velocities and this history.
  // 1 if the pair's shear may be non-zero (it touched at the last evaluation, or its
  // history was written from outside: a rebuild, set_contact_history). A pair that does
  // not touch and is not active already holds zeros, so the pair kernel stores nothing
  // for it; every consumer still sees exact zeros for non-touching pairs.
  DeviceView<std::uint8_t*> active;  // [capacity]

  // The listed pairs near contact, for the host-tuned pair kernel (detail/host_pair_forces.hpp,
  // "near pairs" in docs/performance.md): at its last near build, every listed pair closer
  // than R_i + R_j + skin, by schedule item in walk order. While no grain has moved skin/2
  // from x_ref, no other listed pair can touch, and none of them holds an active flag, so the
  // kernel walks these alone. Any change to the list or to its flags makes it stale.
  struct NearPairs {
    DeviceView<int*> pairs;                 // item m's: [item_begin[m], item_end[m])
    std::vector<int> item_begin, item_end;  // [items]
    DeviceView<float* [3]> x_ref;           // positions at the near build
    double bound_sq = 0;                    // valid while max |x - x_ref|^2 < bound_sq
    double skin = 0;                        // 0: not used (NeighborList sets it per build)
    bool valid = false;
    std::int64_t builds = 0, walks = 0;  // launches that found them, that walked them alone
    // How many there are (after a launch that found or walked them).
    int count() const {
      int c = 0;
      for (std::size_t m = 0; m < item_begin.size(); ++m) c += item_end[m] - item_begin[m];
      return c;
    }
  };
  mutable NearPairs near;

  void resize_rows(int n) {
    near.valid = false;
    if (rows != n || !row_offset.is_allocated()) {
      rows = n;
      row_offset = detail::make_view<DeviceView<int*>>("row_offset", n + 1);
    }
  }
  // Grows the pair arrays (contents are not kept: only called on the scratch list).
  void reserve(int n) {
    if (n <= capacity) return;
    capacity = pair_capacity_for(n);
    first = detail::make_view<DeviceView<int*>>("first", capacity);
    second = detail::make_view<DeviceView<int*>>("second", capacity);
    shear = detail::make_view<DeviceView<double* [3]>>("shear", capacity);
    active = detail::make_view<DeviceView<std::uint8_t*>>("pair_active", capacity);
  }
  // Marks the pairs [begin, end) as possibly non-zero: call after writing their shear or
  // flags from outside the pair kernel, so that the next evaluation clears the pairs that
  // do not touch (it also makes the near pairs stale, so that it walks every listed pair).
  template <class Set>
  void mark_active(int begin, int end) const {
    near.valid = false;
    if (end > begin) detail::fill_view<Set>(Kokkos::subview(active, std::make_pair(begin, end)), std::uint8_t{1});
  }
};

}  // namespace tremor
