#pragma once
// The order in which the host-tuned pair kernel (kernels/contact/detail/host_pair_forces.hpp)
// visits the rows of the half list, so that it can add
// each pair's force to both grains directly ("newton on"), without atomics and with a sum
// order that does not depend on the number of threads (docs/performance.md, "Pair forces
// without a gather").
//
// Each system's cell is cut along x into `slabs` slabs of width L / slabs >= cutoff, a
// multiple of 3 of them (or a single slab when L < 3 cutoff): a multiple of slab_multiple
// slabs of wide_slab_cutoffs cutoffs or more where the side holds slab_multiple of them,
// else the narrowest, at most slab_multiple (slab_count). A slab's rows reach into its neighbours' grains only near its
// edges, so the wider the slab, the fewer grains a step loads from memory more than once in a cell larger than the
// cache (docs/performance.md, "Throughput against N"). A lone system whose grains span more cutoffs in z than its side
// holds in x is cut along z instead (z is not periodic, so any number of slabs of width >= cutoff will do): a 7 d cell
// has only 3 x slabs, one per phase, but a 10 d tall packing has 7 z slabs. Each system of an ensemble chooses as it
// would alone (from its own grains and cutoff), so it keeps its lone order. A grain belongs to the slab of its position
// at the last neighbour build, so both grains of a listed pair lie in the same or in neighbouring slabs (cyclically in
// x). Slab k is in phase k mod 3: slabs of one phase are at least two slabs apart, so the grains their rows write to
// never overlap, and one phase's slabs run in parallel. The phases run one after the other. A grain thus gets its pair
// forces in a fixed order, phase by phase and, within a slab, row by row in ascending grain index, whether one thread
// runs everything or many run the slabs. An item is one slab of one system; systems never share an item, so a system's
// order is the one it has alone.
#include <algorithm>
#include <array>
#include <vector>

#include "kernels/neighbor/cell_grid.hpp"
#include "kernels/reduce/prefix_sum.hpp"
#include "kernels/types.hpp"

namespace tremor {

struct RowSchedule {
  int items = 0;                      // slabs over all systems
  std::array<int, 4> phase_offset{};  // items of phase q: phase_items[phase_offset[q], phase_offset[q+1])
  DeviceView<int*> phase_items;       // [items]: item ids, phase-major
  DeviceView<int*> item_offset;       // [items + 1]: rows of item m: rows[item_offset(m), item_offset(m+1))
  DeviceView<int*> rows;              // [grains]: grain indices, by item, ascending within one
  std::vector<int> slabs_of_system;   // host: slabs of each system (along x, or z: see build)

  // The width of a wide slab, in cutoffs: at N = 1.3e5 (L = 100 d) 12 slabs, 4 per phase.
  static constexpr double wide_slab_cutoffs = 6;
  // 8 slabs per phase or a multiple: even shares for 1, 2, 4 or 8 threads.
  static constexpr int slab_multiple = 24;

  // Slabs of a periodic side L for a pair cutoff, a multiple of 3 with L / slabs >= cutoff:
  // a multiple of slab_multiple slabs of wide_slab_cutoffs cutoffs or more, if any fits;
  // else the narrow count, up to slab_multiple; 1 when L < 3 cutoffs.
  static int slab_count(double L, double cutoff) {
    const int narrow = narrow_slab_count(L, cutoff);
    const int wide = slab_multiple * static_cast<int>(L / (slab_multiple * wide_slab_cutoffs * cutoff));  // 0 for NaN
    return wide > 0 ? wide : std::min(narrow, slab_multiple);
  }
  // The largest multiple of 3 with L / slabs >= cutoff, or 1 when there is none.
  static int narrow_slab_count(double L, double cutoff) {
    const int fit = static_cast<int>(L / cutoff);
    return fit >= 3 ? 3 * (fit / 3) : 1;
  }

  // How a system's grains map to slabs: slab = floor((x[axis] - origin) scale).
  struct SlabAxis {
    int axis = 0;
    double origin = 0, scale = 1;
  };

  // Slabs that run at once in the narrowest phase, for n slabs (1 for n < 3).
  static int parallel_width(int n) { return n >= 3 ? n / 3 : 1; }

  // The slabs of one system: its side L and cutoff, the z range [z_lo, z_lo + span] of its
  // n grains (build() for each system).
  struct Slabs {
    int count = 1;
    SlabAxis axis;
  };
  static Slabs choose_slabs(double L, double cutoff, double z_lo, double span, int n) {
    Slabs out;
    out.count = slab_count(L, cutoff);
    out.axis = SlabAxis{0, 0.0, out.count / L};
    if (n == 0) return out;
    // z slabs when they let more slabs run at once.
    const double layers = span / cutoff;
    const int nz = layers >= 1 && layers < n ? static_cast<int>(layers) : 1;  // false for NaN
    if (parallel_width(nz) > parallel_width(out.count)) {
      out.count = nz;
      out.axis = SlabAxis{2, z_lo, nz / span};
    }
    return out;
  }

  // x_build: positions of the last build (wrapped into [0, L) in x); system: each grain's
  // system; cutoffs: per system; offsets: K + 1 ascending grain offsets (system s holds
  // grains [offsets[s], offsets[s+1]), State's blocks).
  void build(const DeviceView<double* [3]>& x_build, const DeviceView<int*>& system, int grains, double L,
             const std::vector<double>& cutoffs, const std::vector<int>& offsets) {
    const int k = static_cast<int>(cutoffs.size());
    // Each system's z range from one team (min and max are exact, so an ensemble's system
    // sees the numbers it sees alone).
    if (static_cast<int>(system_zrange_.extent(0)) != k || offsets != offsets_) {
      offsets_ = offsets;
      system_zrange_ = detail::make_view<DeviceView<double* [2]>>("schedule_system_zrange", k);
      system_zrange_host_ = Kokkos::create_mirror_view(system_zrange_);
      system_offsets_ = detail::make_view<DeviceView<int*>>("schedule_system_offsets", k + 1);
      auto h = Kokkos::create_mirror_view(system_offsets_);
      for (int q = 0; q <= k; ++q) h(q) = offsets[static_cast<std::size_t>(q)];
      Kokkos::deep_copy(system_offsets_, h);
    }
    system_z_ranges(HostTuned{}, x_build, system_offsets_, DeviceView<int*>(), k, system_zrange_);
    Kokkos::deep_copy(system_zrange_host_, system_zrange_);
    const auto& zr_host = system_zrange_host_;
    std::vector<int> slabs(static_cast<std::size_t>(k));
    std::vector<SlabAxis> axes(static_cast<std::size_t>(k));
    for (int s = 0; s < k; ++s) {
      const std::size_t us = static_cast<std::size_t>(s);
      const Slabs sl =
          choose_slabs(L, cutoffs[us], zr_host(s, 0), zr_host(s, 1) - zr_host(s, 0), offsets[us + 1] - offsets[us]);
      slabs[us] = sl.count;
      axes[us] = sl.axis;
    }
    if (slabs != slabs_of_system || !item_offset.is_allocated()) layout_items(slabs);
    if (static_cast<int>(system_axis_.extent(0)) != k) {
      system_axis_ = detail::make_view<DeviceView<SlabAxis*>>("schedule_system_axis", k);
      system_axis_host_ = detail::make_view<Kokkos::View<SlabAxis*, HostSpace>>("schedule_system_axis_host", k);
    }
    for (int s = 0; s < k; ++s) system_axis_host_(s) = axes[static_cast<std::size_t>(s)];
    Kokkos::deep_copy(system_axis_, system_axis_host_);
    if (static_cast<int>(rows.extent(0)) != grains) {
      rows = detail::make_view<DeviceView<int*>>("schedule_rows", grains);
      item_of_ = detail::make_view<DeviceView<int*>>("schedule_item_of", grains);
    }
    auto x0 = x_build;
    auto sys = system;
    auto nslabs = system_slabs_, base = system_item_base_;
    auto axis = system_axis_;
    auto item_of = item_of_, offset = item_offset, cursor = item_cursor_, out = rows;
    const int m = items;
    detail::fill_view<HostTuned>(cursor, 0);
    detail::step_for<HostTuned>(
        "tremor::schedule_count", 0, grains, KOKKOS_LAMBDA(int i) {
          const int s = sys(i), ns = nslabs(s);
          const SlabAxis a = axis(s);
          const double q = (x0(i, a.axis) - a.origin) * a.scale;
          // Clamped in double before the conversion: a coordinate of a blown-up grain (inf, or
          // far beyond the slabs) is out of int's range, and converting it is undefined.
          const int slab = q >= 0 ? (q < ns ? static_cast<int>(q) : ns - 1) : 0;  // false for NaN: slab 0
          const int item = base(s) + slab;
          item_of(i) = item;
          Kokkos::atomic_add(&cursor(item), 1);
        });
    detail::exclusive_prefix_sum<HostTuned>("tremor::schedule_scan", cursor, offset, m);
    detail::fill_view<HostTuned>(cursor, 0);
    detail::step_for<HostTuned>(
        "tremor::schedule_fill", 0, grains, KOKKOS_LAMBDA(int i) {
          const int item = item_of(i);
          out(offset(item) + Kokkos::atomic_fetch_add(&cursor(item), 1)) = i;
        });
    detail::step_for<HostTuned>(
        "tremor::schedule_sort", 0, m, KOKKOS_LAMBDA(int item) { shell_sort(out, offset(item), offset(item + 1)); });
  }

  // Ascending order of a(begin..end) (a slab holds up to a few thousand rows).
  template <class View>
  KOKKOS_INLINE_FUNCTION static void shell_sort(const View& a, int begin, int end) {
    const int n = end - begin;
    int gap = 1;
    while (gap < n / 3) gap = 3 * gap + 1;
    for (; gap > 0; gap /= 3) {
      for (int k = begin + gap; k < end; ++k) {
        const int key = a(k);
        int m = k;
        while (m - gap >= begin && a(m - gap) > key) {
          a(m) = a(m - gap);
          m -= gap;
        }
        a(m) = key;
      }
    }
  }

 private:
  DeviceView<int*> system_slabs_, system_item_base_, item_cursor_, item_of_;
  DeviceView<SlabAxis*> system_axis_;
  DeviceView<double* [2]> system_zrange_;
  HostMirrorOf<DeviceView<double* [2]>> system_zrange_host_;  // kept: no allocation per rebuild
  DeviceView<int*> system_offsets_;
  std::vector<int> offsets_;
  Kokkos::View<SlabAxis*, HostSpace> system_axis_host_;

  void layout_items(const std::vector<int>& slabs) {
    slabs_of_system = slabs;
    const int k = static_cast<int>(slabs.size());
    std::vector<int> base(static_cast<std::size_t>(k));
    items = 0;
    for (int s = 0; s < k; ++s) {
      base[static_cast<std::size_t>(s)] = items;
      items += slabs[static_cast<std::size_t>(s)];
    }
    system_slabs_ = detail::make_view<DeviceView<int*>>("schedule_system_slabs", k);
    system_item_base_ = detail::make_view<DeviceView<int*>>("schedule_system_item_base", k);
    item_offset = detail::make_view<DeviceView<int*>>("schedule_item_offset", items + 1);
    item_cursor_ = detail::make_view<DeviceView<int*>>("schedule_item_cursor", items + 1);
    phase_items = detail::make_view<DeviceView<int*>>("schedule_phase_items", items);
    auto slabs_host = Kokkos::create_mirror_view(system_slabs_);
    auto base_host = Kokkos::create_mirror_view(system_item_base_);
    auto phase_host = Kokkos::create_mirror_view(phase_items);
    int next = 0;
    for (int q = 0; q < 3; ++q) {
      phase_offset[static_cast<std::size_t>(q)] = next;
      for (int s = 0; s < k; ++s)
        for (int slab = q; slab < slabs[static_cast<std::size_t>(s)]; slab += 3)
          phase_host(next++) = base[static_cast<std::size_t>(s)] + slab;
    }
    phase_offset[3] = next;
    for (int s = 0; s < k; ++s) {
      slabs_host(s) = slabs[static_cast<std::size_t>(s)];
      base_host(s) = base[static_cast<std::size_t>(s)];
    }
    Kokkos::deep_copy(system_slabs_, slabs_host);
    Kokkos::deep_copy(system_item_base_, base_host);
    Kokkos::deep_copy(phase_items, phase_host);
  }
};

}  // namespace tremor
