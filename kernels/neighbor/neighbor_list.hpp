#pragma once
// Verlet neighbour list with a skin: pairs closer than R_i + R_j + skin, rebuilt only when
// some grain has moved more than skin/2 since the last build. Each rebuild carries the
// contact history over from the previous list, matched by pair of grains.
#include "kernels/neighbor/cell_grid.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/state/grains.hpp"

namespace tremor {

class NeighborList {
 public:
  NeighborList() = default;
  NeighborList(double skin, double max_diameter) : skin_(skin), cutoff_(max_diameter + skin) {}

  ContactList& contacts() { return lists_[current_]; }
  const ContactList& contacts() const { return lists_[current_]; }
  double skin() const { return skin_; }
  double cutoff() const { return cutoff_; }
  std::int64_t rebuilds() const { return rebuilds_; }
  const CellGrid& grid() const { return grid_; }
  // Positions at the last build (not allocated before the first build).
  const DeviceView<double* [3]>& build_positions() const { return x_build_; }

  // Largest displacement since the last build, squared.
  double max_displacement_sq(const Grains& grains) const {
    if (!built_) return 1e300;
    auto x = grains.position;
    auto x0 = x_build_;
    double m = 0;
    Kokkos::parallel_reduce(
        "tremor::max_displacement", Kokkos::RangePolicy<ExecSpace>(0, grains.count),
        KOKKOS_LAMBDA(int i, double& r) {
          const double dx = x(i, 0) - x0(i, 0), dy = x(i, 1) - x0(i, 1), dz = x(i, 2) - x0(i, 2);
          const double d2 = dx * dx + dy * dy + dz * dz;
          if (d2 > r) r = d2;
        },
        Kokkos::Max<double>(m));
    return m;
  }

  // Rebuilds if needed; returns true if it did.
  // A grain found more than the whole skin from its position at the last build has moved
  // more than skin/2 since the previous check: pairs may have come into contact unseen
  // (the health check reports it, kernels/check/health.hpp).
  bool update(Grains& grains, double L) { return update_after_check(grains, L, max_displacement_sq(grains)); }

  // As update(), with d2 = the largest squared displacement since the last build, already
  // computed by the caller (the step fuses it into the drift kernel, kick_drift_predict).
  bool update_after_check(Grains& grains, double L, double d2) {
    if (d2 > 0.25 * skin_ * skin_) {
      if (built_ && d2 > skin_ * skin_) {
        ++skin_overruns_;
        if (d2 > largest_overrun_sq_) largest_overrun_sq_ = d2;
      }
      build(grains, L);
      return true;
    }
    return false;
  }

  // Checks since the last reset_overruns() at which a grain was more than the skin away
  // from its position at the previous build, and the largest such distance.
  std::int64_t skin_overruns() const { return skin_overruns_; }
  double largest_overrun() const { return std::sqrt(largest_overrun_sq_); }
  void reset_overruns() {
    skin_overruns_ = 0;
    largest_overrun_sq_ = 0;
  }

  // Wraps positions into the periodic cell, bins, builds the new pair list and carries the
  // history of pairs that were already in the old list.
  void build(Grains& grains, double L) {
    const int n = grains.count;
    wrap_positions(grains, L);
    grid_.build(grains, L, cutoff_);
    ContactList& old_list = lists_[current_];
    ContactList& fresh = lists_[1 - current_];
    fresh.resize_rows(n);
    const int pairs = count_and_fill(grains, L, fresh);
    fresh.pairs = pairs;
    transfer_history(old_list, fresh);
    fresh.mark_all_active();  // force and torque_term hold a previous list's values
    build_reverse(fresh);
    current_ = 1 - current_;
    if (static_cast<int>(x_build_.extent(0)) != n) x_build_ = DeviceView<double* [3]>("x_build", n);
    Kokkos::deep_copy(ExecSpace(), x_build_, grains.position);
    built_ = true;
    ++rebuilds_;
  }

  // After grains were re-ordered (new index i holds the grain that was at old_index(i)),
  // re-index the current list so that its history stays with the right pairs; then rebuild.
  void reorder(Grains& grains, const DeviceView<int*>& old_index, double L) {
    ContactList& cur = lists_[current_];
    ContactList& tmp = lists_[1 - current_];
    const int n = grains.count;
    DeviceView<int*> new_index("new_index", n);
    Kokkos::parallel_for(
        "tremor::invert_perm", Kokkos::RangePolicy<ExecSpace>(0, n),
        KOKKOS_LAMBDA(int i) { new_index(old_index(i)) = i; });
    // Rows in the new order; within a row the pairs keep their relative order.
    tmp.resize_rows(n);
    tmp.reserve(cur.pairs);
    auto off = cur.row_offset;
    auto noff = tmp.row_offset;
    Kokkos::parallel_scan(
        "tremor::reorder_scan", Kokkos::RangePolicy<ExecSpace>(0, n + 1),
        KOKKOS_LAMBDA(int i, int& run, bool final) {
          if (final) noff(i) = run;
          if (i < n) run += off(old_index(i) + 1) - off(old_index(i));
        });
    auto f = cur.first, s = cur.second, nf = tmp.first, ns = tmp.second;
    auto sh = cur.shear, nsh = tmp.shear;
    Kokkos::parallel_for(
        "tremor::reorder_pairs", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(int i) {
          const int o = old_index(i);
          for (int q = off(o), p = noff(i); q < off(o + 1); ++q, ++p) {
            nf(p) = new_index(f(q));
            ns(p) = new_index(s(q));
            for (int a = 0; a < 3; ++a) nsh(p, a) = sh(q, a);
          }
        });
    tmp.pairs = cur.pairs;
    current_ = 1 - current_;
    build(grains, L);
  }

 private:
  static void wrap_positions(Grains& grains, double L) {
    auto x = grains.position;
    Kokkos::parallel_for(
        "tremor::wrap", Kokkos::RangePolicy<ExecSpace>(0, grains.count), KOKKOS_LAMBDA(int i) {
          for (int a = 0; a < 2; ++a) {
            double c = x(i, a);
            if (c < 0 || c >= L) {
              c -= L * math::floor(c / L);
              if (c >= L) c -= L;  // rounding
              x(i, a) = c;
            }
          }
        });
  }

  // Visits every candidate partner j of i (partner id above i's, not both wall grains,
  // closer than R_i + R_j + skin) in a fixed stencil order.
  struct PairVisitor {
    DeviceView<double* [3]> x;
    DeviceView<double*> radius;
    DeviceView<int*> id, type;
    DeviceView<int*> cell_of, cell_offset, cell_grains;
    int nx, ny, nz;
    double L, skin;

    template <class F>
    KOKKOS_INLINE_FUNCTION void operator()(int i, const F& visit) const {
      const int c = cell_of(i);
      const int ix = c % nx, iy = (c / nx) % ny, iz = c / (nx * ny);
      const int sx = nx >= 3 ? 1 : 0, sy = ny >= 3 ? 1 : 0;
      const double xi = x(i, 0), yi = x(i, 1), zi = x(i, 2), ri = radius(i);
      const int idi = id(i);
      const bool wall_i = type(i) != free_grain;
      for (int dz = -1; dz <= 1; ++dz) {
        const int jz = iz + dz;
        if (jz < 0 || jz >= nz) continue;
        for (int dy = -sy; dy <= sy; ++dy) {
          const int jy = (iy + dy + ny) % ny;
          for (int dx = -sx; dx <= sx; ++dx) {
            const int jx = (ix + dx + nx) % nx;
            const int cj = jx + nx * (jy + ny * jz);
            for (int k = cell_offset(cj); k < cell_offset(cj + 1); ++k) {
              const int j = cell_grains(k);
              if (id(j) <= idi) continue;
              if (wall_i && type(j) != free_grain) continue;
              const double ddx = minimum_image(xi - x(j, 0), L);
              const double ddy = minimum_image(yi - x(j, 1), L);
              const double ddz = zi - x(j, 2);
              const double cut = ri + radius(j) + skin;
              if (ddx * ddx + ddy * ddy + ddz * ddz < cut * cut) visit(j);
            }
          }
        }
      }
    }
  };

  int count_and_fill(const Grains& grains, double L, ContactList& out) {
    const int n = grains.count;
    PairVisitor visitor{grains.position, grains.radius, grains.id, grains.type,
                        grid_.cell_of, grid_.cell_offset, grid_.cell_grains,
                        grid_.nx, grid_.ny, grid_.nz, L, skin_};
    auto off = out.row_offset;
    Kokkos::parallel_for(
        "tremor::neigh_count", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(int i) {
          int cnt = 0;
          visitor(i, [&](int) { ++cnt; });
          off(i) = cnt;
        });
    int total = 0;
    Kokkos::parallel_scan(
        "tremor::neigh_scan", Kokkos::RangePolicy<ExecSpace>(0, n + 1),
        KOKKOS_LAMBDA(int i, int& run, bool final) {
          const int c = i < n ? off(i) : 0;
          if (final) off(i) = run;
          run += c;
        },
        total);
    out.reserve(total);
    auto first = out.first, second = out.second;
    Kokkos::parallel_for(
        "tremor::neigh_fill", Kokkos::RangePolicy<ExecSpace>(0, n), KOKKOS_LAMBDA(int i) {
          int p = off(i);
          visitor(i, [&](int j) {
            first(p) = i;
            second(p) = j;
            ++p;
          });
        });
    return total;
  }

  static void transfer_history(const ContactList& old_list, ContactList& fresh) {
    auto sh = fresh.shear;
    auto f = fresh.first, s = fresh.second;
    const bool have_old = old_list.rows == fresh.rows && old_list.pairs > 0;
    auto ooff = old_list.row_offset;
    auto os = old_list.second;
    auto osh = old_list.shear;
    Kokkos::parallel_for(
        "tremor::history_transfer", Kokkos::RangePolicy<ExecSpace>(0, fresh.pairs),
        KOKKOS_LAMBDA(int p) {
          double h0 = 0, h1 = 0, h2 = 0;
          if (have_old) {
            const int i = f(p), j = s(p);
            for (int q = ooff(i); q < ooff(i + 1); ++q) {
              if (os(q) == j) {
                h0 = osh(q, 0);
                h1 = osh(q, 1);
                h2 = osh(q, 2);
                break;
              }
            }
          }
          sh(p, 0) = h0;
          sh(p, 1) = h1;
          sh(p, 2) = h2;
        });
  }

  static void build_reverse(ContactList& list) {
    const int n = list.rows;
    auto roff = list.rev_offset;
    auto rev = list.rev_pair;
    auto s = list.second;
    Kokkos::deep_copy(ExecSpace(), roff, 0);
    Kokkos::parallel_for(
        "tremor::rev_count", Kokkos::RangePolicy<ExecSpace>(0, list.pairs),
        KOKKOS_LAMBDA(int p) { Kokkos::atomic_add(&roff(s(p)), 1); });
    Kokkos::parallel_scan(
        "tremor::rev_scan", Kokkos::RangePolicy<ExecSpace>(0, n + 1),
        KOKKOS_LAMBDA(int i, int& run, bool final) {
          const int c = i < n ? roff(i) : 0;
          if (final) roff(i) = run;
          run += c;
        });
    if (static_cast<int>(list.rev_cursor.extent(0)) != n) list.rev_cursor = DeviceView<int*>("rev_cursor", n);
    auto cursor = list.rev_cursor;
    Kokkos::deep_copy(ExecSpace(), cursor, 0);
    Kokkos::parallel_for(
        "tremor::rev_fill", Kokkos::RangePolicy<ExecSpace>(0, list.pairs), KOKKOS_LAMBDA(int p) {
          const int j = s(p);
          rev(roff(j) + Kokkos::atomic_fetch_add(&cursor(j), 1)) = p;
        });
    Kokkos::parallel_for(
        "tremor::rev_sort", Kokkos::RangePolicy<ExecSpace>(0, n),
        KOKKOS_LAMBDA(int i) { CellGrid::insertion_sort(rev, roff(i), roff(i + 1)); });
  }

  double skin_ = 0.3;
  std::int64_t skin_overruns_ = 0;
  double largest_overrun_sq_ = 0;
  double cutoff_ = 1.5;
  CellGrid grid_;
  ContactList lists_[2];
  int current_ = 0;
  DeviceView<double* [3]> x_build_;
  bool built_ = false;
  std::int64_t rebuilds_ = 0;
};

}  // namespace tremor
