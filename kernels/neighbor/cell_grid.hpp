#pragma once
// Uniform cell grid over one periodic-in-x,y cell, filled by a deterministic counting sort
// (grains within a cell are kept in index order, so neighbour lists, and therefore force
// sums, do not depend on thread scheduling).
#include <vector>

#include "kernels/kernel_set.hpp"
#include "kernels/launch.hpp"
#include "kernels/reduce/prefix_sum.hpp"
#include "kernels/state/grains.hpp"

namespace tremor {

// z range of the grains of systems: out(r) = (min z, max z) over grains [offsets(s),
// offsets(s+1)) of system s = list(r), or s = r when `list` is not allocated, for r <
// count. The portable form: one team per system; min and max are exact, so the numbers do
// not depend on the form.
template <class Space>
void system_z_ranges(Portable<Space>, const DeviceView<double* [3]>& x, const DeviceView<int*>& offsets,
                     const DeviceView<int*>& list, int count, const DeviceView<double* [2]>& out) {
  const bool listed = list.is_allocated();
  using Team = Kokkos::TeamPolicy<Space>;
  Kokkos::parallel_for(
      "tremor::system_zrange", Team(count, Kokkos::AUTO), KOKKOS_LAMBDA(const typename Team::member_type& team) {
        const int r = team.league_rank();
        const int s = listed ? list(r) : r;
        double lo = 0, hi = 0;
        Kokkos::parallel_reduce(
            Kokkos::TeamThreadRange(team, offsets(s), offsets(s + 1)),
            [&](int i, double& v) {
              if (x(i, 2) < v) v = x(i, 2);
            },
            Kokkos::Min<double>(lo));
        Kokkos::parallel_reduce(
            Kokkos::TeamThreadRange(team, offsets(s), offsets(s + 1)),
            [&](int i, double& v) {
              if (x(i, 2) > v) v = x(i, 2);
            },
            Kokkos::Max<double>(hi));
        Kokkos::single(Kokkos::PerTeam(team), [&]() {
          out(r, 0) = lo;
          out(r, 1) = hi;
        });
      });
}

// The host-tuned form: one work item per system, its grains in a plain loop (a team buys
// nothing on a host, and step_for also runs inside a SimulationBatch work item).
inline void system_z_ranges(HostTuned, const DeviceView<double* [3]>& x, const DeviceView<int*>& offsets,
                            const DeviceView<int*>& list, int count, const DeviceView<double* [2]>& out) {
  const bool listed = list.is_allocated();
  detail::step_for<HostTuned>(
      "tremor::system_zrange", 0, count, KOKKOS_LAMBDA(int r) {
        const int s = listed ? list(r) : r;
        double lo = Kokkos::reduction_identity<double>::min(), hi = Kokkos::reduction_identity<double>::max();
        for (int i = offsets(s); i < offsets(s + 1); ++i) {
          if (x(i, 2) < lo) lo = x(i, 2);
          if (x(i, 2) > hi) hi = x(i, 2);
        }
        out(r, 0) = lo;
        out(r, 1) = hi;
      });
}

struct CellGrid {
  int nx = 1, ny = 1, nz = 1;
  double hx = 1, hy = 1, hz = 1, z_lo = 0;
  DeviceView<int*> cell_of;      // cell of each grain
  DeviceView<int*> cell_count;   // scratch: grains per cell
  DeviceView<int*> cell_offset;  // [ncells + 1]
  DeviceView<int*> cell_grains;  // grain indices sorted by cell, then by index

  int cells() const { return nx * ny * nz; }

  // Periodic directions get at least 3 cells of side >= cutoff, or a single cell (then the
  // minimum image picks the partner's nearest copy, valid while cutoff <= L/2).
  static int periodic_cells(double L, double cutoff) {
    const int n = static_cast<int>(L / cutoff);
    return n >= 3 ? n : 1;
  }

  // Positions must already be wrapped into [0, L) in x and y.
  template <class Set>
  void build(const Grains& grains, double L, double cutoff) {
    const int n = grains.count;
    auto x = grains.position;
    Kokkos::MinMaxScalar<double> zr;
    detail::step_reduce<Set>(
        "tremor::grid_zrange", 0, n,
        KOKKOS_LAMBDA(int i, Kokkos::MinMaxScalar<double>& r) {
          const double z = x(i, 2);
          if (z < r.min_val) r.min_val = z;
          if (z > r.max_val) r.max_val = z;
        },
        Kokkos::MinMax<double>(zr));
    if (n == 0) zr.min_val = zr.max_val = 0;
    nx = periodic_cells(L, cutoff);
    ny = nx;
    hx = L / nx;
    hy = L / ny;
    const double span = zr.max_val - zr.min_val;
    // At most one z layer of cells per grain: a grain far from the others (blown up) makes
    // the cells taller, not the grid larger than the grains.
    const double max_nz = n > 1 ? static_cast<double>(n) : 1.0;
    const double layers = span > cutoff ? span / cutoff : 1.0;  // false for a NaN span
    nz = layers < max_nz ? static_cast<int>(layers) : static_cast<int>(max_nz);
    if (nz < 1) nz = 1;
    hz = span > cutoff ? span / nz : cutoff;
    z_lo = zr.min_val;
    if (hz < cutoff) hz = cutoff;  // rounding guard

    const int ncell = cells();
    if (static_cast<int>(cell_count.extent(0)) < ncell) {
      cell_count = detail::make_view<DeviceView<int*>>("cell_count", ncell);
      cell_offset = detail::make_view<DeviceView<int*>>("cell_offset", ncell + 1);
    }
    if (static_cast<int>(cell_of.extent(0)) < n) {
      cell_of = detail::make_view<DeviceView<int*>>("cell_of", n);
      cell_grains = detail::make_view<DeviceView<int*>>("cell_grains", n);
    }
    auto count = cell_count;
    auto offset = cell_offset;
    auto of = cell_of;
    auto sorted = cell_grains;
    const int gnx = nx, gny = ny, gnz = nz;
    const double ihx = 1.0 / hx, ihy = 1.0 / hy, ihz = 1.0 / hz, zlo = z_lo;
    detail::fill_view<Set>(Kokkos::subview(count, std::make_pair(0, ncell)), 0);
    detail::step_for<Set>(
        "tremor::grid_count", 0, n, KOKKOS_LAMBDA(int i) {
          const int c = cell_index(x(i, 0) * ihx, x(i, 1) * ihy, (x(i, 2) - zlo) * ihz, gnx, gny, gnz);
          of(i) = c;
          Kokkos::atomic_add(&count(c), 1);
        });
    detail::exclusive_prefix_sum<Set>("tremor::grid_scan", count, offset, ncell);
    detail::fill_view<Set>(Kokkos::subview(count, std::make_pair(0, ncell)), 0);
    detail::step_for<Set>(
        "tremor::grid_fill", 0, n, KOKKOS_LAMBDA(int i) {
          const int c = of(i);
          sorted(offset(c) + Kokkos::atomic_fetch_add(&count(c), 1)) = i;
        });
    detail::step_for<Set>(
        "tremor::grid_sort", 0, ncell, KOKKOS_LAMBDA(int c) { insertion_sort(sorted, offset(c), offset(c + 1)); });
  }

  // ---- Per-system grids (ensembles: a state of several independent systems) ----
  // Each system gets the grid it would get alone (same nx, ny, nz, cell sizes and z origin,
  // from its own grains and cutoff), its cells numbered from `base`. Grains of different
  // systems therefore never share a cell or a stencil, and every grain meets its partners
  // in the order it would meet them alone. Only the systems being rebuilt get cells
  // (`cells == 0` for the others; their grains keep a stale cell_of and are never binned).
  struct SystemCells {
    int nx = 1, ny = 1, nz = 1, base = 0, cells = 0;
    double ihx = 1, ihy = 1, ihz = 1, z_lo = 0;
  };
  DeviceView<SystemCells*> system_cells;
  DeviceView<double* [2]> system_zrange_;  // z range of each rebuilt system (scratch, kept)
  HostMirrorOf<DeviceView<double* [2]>> system_zrange_host_;
  Kokkos::View<SystemCells*, HostSpace> system_cells_host;

  // grain_offsets: K + 1 ascending offsets, system s holds grains [offsets[s], offsets[s+1]);
  // grain_offsets_device: the same on the device (NeighborList::set_systems uploads them once).
  // cutoffs: per system (max diameter + skin, as a lone system's list uses). rebuild: host
  // flags of the systems to bin; rebuild_list: device array of their indices. Positions of
  // those systems must already be wrapped into [0, L) in x and y.
  template <class Set>
  void build_systems(const Grains& grains, double L, const std::vector<int>& grain_offsets,
                     const DeviceView<int*>& grain_offsets_device, const std::vector<double>& cutoffs,
                     const std::vector<char>& rebuild, const DeviceView<int*>& rebuild_list, int rebuilt) {
    const int n = grains.count;
    const int k_systems = static_cast<int>(cutoffs.size());
    if (static_cast<int>(system_cells.extent(0)) != k_systems) {
      system_cells = detail::make_view<DeviceView<SystemCells*>>("system_cells", k_systems);
      system_cells_host = detail::make_view<Kokkos::View<SystemCells*, HostSpace>>("system_cells_host", k_systems);
    }
    // z range of each rebuilt system (min and max are exact, so the result is that of the
    // lone system's reduction).
    if (static_cast<int>(system_zrange_.extent(0)) < k_systems) {
      system_zrange_ = detail::make_view<DeviceView<double* [2]>>("system_zrange", k_systems);
      system_zrange_host_ = Kokkos::create_mirror_view(system_zrange_);
    }
    system_z_ranges(Set{}, grains.position, grain_offsets_device, rebuild_list, rebuilt, system_zrange_);
    Kokkos::deep_copy(system_zrange_host_, system_zrange_);
    const auto& zr_host = system_zrange_host_;
    int ncell = 0, r = 0;
    for (int s = 0; s < k_systems; ++s) {
      SystemCells sc;
      const std::size_t us = static_cast<std::size_t>(s);
      if (rebuild[us]) {
        const int ns = grain_offsets[us + 1] - grain_offsets[us];
        const double cutoff = cutoffs[us];
        double zmin = zr_host(r, 0), zmax = zr_host(r, 1);
        ++r;
        if (ns == 0) zmin = zmax = 0;
        // The geometry of build() for a state of this system alone.
        sc.nx = periodic_cells(L, cutoff);
        sc.ny = sc.nx;
        const double shx = L / sc.nx, shy = L / sc.ny;
        const double span = zmax - zmin;
        const double max_nz = ns > 1 ? static_cast<double>(ns) : 1.0;
        const double layers = span > cutoff ? span / cutoff : 1.0;
        sc.nz = layers < max_nz ? static_cast<int>(layers) : static_cast<int>(max_nz);
        if (sc.nz < 1) sc.nz = 1;
        double shz = span > cutoff ? span / sc.nz : cutoff;
        if (shz < cutoff) shz = cutoff;
        sc.ihx = 1.0 / shx;
        sc.ihy = 1.0 / shy;
        sc.ihz = 1.0 / shz;
        sc.z_lo = zmin;
        sc.base = ncell;
        sc.cells = sc.nx * sc.ny * sc.nz;
        ncell += sc.cells;
      }
      system_cells_host(s) = sc;
    }
    Kokkos::deep_copy(system_cells, system_cells_host);
    nx = ny = nz = 0;  // no single grid: see system_cells

    if (static_cast<int>(cell_count.extent(0)) < ncell) {
      cell_count = detail::make_view<DeviceView<int*>>("cell_count", ncell);
      cell_offset = detail::make_view<DeviceView<int*>>("cell_offset", ncell + 1);
    }
    if (static_cast<int>(cell_of.extent(0)) < n) {
      cell_of = detail::make_view<DeviceView<int*>>("cell_of", n);
      cell_grains = detail::make_view<DeviceView<int*>>("cell_grains", n);
    }
    auto x = grains.position;
    auto sys = grains.system;
    auto cells = system_cells;
    auto count = cell_count;
    auto offset = cell_offset;
    auto of = cell_of;
    auto sorted = cell_grains;
    detail::fill_view<Set>(Kokkos::subview(count, std::make_pair(0, ncell)), 0);
    detail::step_for<Set>(
        "tremor::grid_count_systems", 0, n, KOKKOS_LAMBDA(int i) {
          const SystemCells sc = cells(sys(i));
          if (sc.cells == 0) return;
          const int c = sc.base + cell_index(x(i, 0) * sc.ihx, x(i, 1) * sc.ihy, (x(i, 2) - sc.z_lo) * sc.ihz, sc.nx,
                                             sc.ny, sc.nz);
          of(i) = c;
          Kokkos::atomic_add(&count(c), 1);
        });
    detail::exclusive_prefix_sum<Set>("tremor::grid_scan_systems", count, offset, ncell);
    detail::fill_view<Set>(Kokkos::subview(count, std::make_pair(0, ncell)), 0);
    detail::step_for<Set>(
        "tremor::grid_fill_systems", 0, n, KOKKOS_LAMBDA(int i) {
          if (cells(sys(i)).cells == 0) return;
          const int c = of(i);
          sorted(offset(c) + Kokkos::atomic_fetch_add(&count(c), 1)) = i;
        });
    detail::step_for<Set>(
        "tremor::grid_sort_systems", 0, ncell,
        KOKKOS_LAMBDA(int c) { insertion_sort(sorted, offset(c), offset(c + 1)); });
  }

  // Clamped in double first: a non-finite or far-away coordinate (a grain that has blown up,
  // which the health check then reports) lands in an end cell, never in an int overflow.
  KOKKOS_INLINE_FUNCTION static int clamp_cell(double s, int n) {
    if (!(s >= 0)) return 0;
    if (s >= n) return n - 1;
    return static_cast<int>(s);
  }
  KOKKOS_INLINE_FUNCTION static int cell_index(double sx, double sy, double sz, int nx_, int ny_, int nz_) {
    return clamp_cell(sx, nx_) + nx_ * (clamp_cell(sy, ny_) + ny_ * clamp_cell(sz, nz_));
  }
  template <class View>
  KOKKOS_INLINE_FUNCTION static void insertion_sort(const View& a, int begin, int end) {
    for (int k = begin + 1; k < end; ++k) {
      const auto key = a(k);
      int m = k - 1;
      while (m >= begin && a(m) > key) {
        a(m + 1) = a(m);
        --m;
      }
      a(m + 1) = key;
    }
  }
};

}  // namespace tremor
