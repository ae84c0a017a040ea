#pragma once
// Uniform cell grid over one periodic-in-x,y cell, filled by a deterministic counting sort
// (grains within a cell are kept in index order, so neighbour lists, and therefore force
// sums, do not depend on thread scheduling).
#include "kernels/state/grains.hpp"

namespace tremor {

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
  void build(const Grains& grains, double L, double cutoff) {
    const int n = grains.count;
    auto x = grains.position;
    Kokkos::MinMaxScalar<double> zr;
    Kokkos::parallel_reduce(
        "tremor::grid_zrange", Kokkos::RangePolicy<ExecSpace>(0, n),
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
      cell_count = DeviceView<int*>("cell_count", ncell);
      cell_offset = DeviceView<int*>("cell_offset", ncell + 1);
    }
    if (static_cast<int>(cell_of.extent(0)) < n) {
      cell_of = DeviceView<int*>("cell_of", n);
      cell_grains = DeviceView<int*>("cell_grains", n);
    }
    auto count = cell_count;
    auto offset = cell_offset;
    auto of = cell_of;
    auto sorted = cell_grains;
    const int gnx = nx, gny = ny, gnz = nz;
    const double ihx = 1.0 / hx, ihy = 1.0 / hy, ihz = 1.0 / hz, zlo = z_lo;
    Kokkos::deep_copy(ExecSpace(), Kokkos::subview(count, std::make_pair(0, ncell)), 0);
    Kokkos::parallel_for(
        "tremor::grid_count", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(int i) {
          const int c = cell_index(x(i, 0) * ihx, x(i, 1) * ihy, (x(i, 2) - zlo) * ihz, gnx, gny, gnz);
          of(i) = c;
          Kokkos::atomic_add(&count(c), 1);
        });
    Kokkos::parallel_scan(
        "tremor::grid_scan", Kokkos::RangePolicy<ExecSpace>(0, ncell + 1),
        KOKKOS_LAMBDA(int c, int& running, bool final) {
          if (final) offset(c) = running;
          if (c < ncell) running += count(c);
        });
    Kokkos::deep_copy(ExecSpace(), Kokkos::subview(count, std::make_pair(0, ncell)), 0);
    Kokkos::parallel_for(
        "tremor::grid_fill", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(int i) {
          const int c = of(i);
          sorted(offset(c) + Kokkos::atomic_fetch_add(&count(c), 1)) = i;
        });
    Kokkos::parallel_for(
        "tremor::grid_sort", Kokkos::RangePolicy<ExecSpace>(0, ncell), KOKKOS_LAMBDA(int c) {
          insertion_sort(sorted, offset(c), offset(c + 1));
        });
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
