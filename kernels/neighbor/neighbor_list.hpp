#pragma once
// Verlet neighbour list with a skin: pairs closer than R_i + R_j + skin, rebuilt only when
// some grain has moved more than skin/2 since the last build. Each rebuild carries the
// contact history over from the previous list, matched by pair of grains.
//
// A state of several systems (set_systems, used by src/engine/ensemble.hpp) gets per-system
// cell grids, so grains of different systems never pair, and per-system rebuilds: a system
// is rebuilt (wrapped, binned, listed, its build positions reset) exactly when it would be
// alone, and the rows of the other systems are copied unchanged. Every system's list is
// then the one it would have alone, in the same row order, so its forces are bit-identical.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "kernels/kernel_set.hpp"
#include "kernels/neighbor/cell_grid.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/neighbor/row_schedule.hpp"
#include "kernels/reduce/prefix_sum.hpp"
#include "kernels/state/grains.hpp"

namespace tremor {

// The history that is not zero (any bit set, -0.0 included, so a carried list is bit for
// bit the old one), compacted by row while a one-system list is rebuilt in place.
struct HistoryCarry {
  DeviceView<int*> offset;        // [rows + 1]
  DeviceView<int*> second;        // [capacity]
  DeviceView<double* [3]> shear;  // [capacity]
  int capacity = 0;

  KOKKOS_INLINE_FUNCTION static bool nonzero(double h) {
#if KOKKOS_VERSION >= 40000
    return h != 0.0 || Kokkos::signbit(h);
#else
    return h != 0.0 || 1.0 / h < 0.0;  // -0.0: 1 / h = -inf
#endif
  }

  // Copies the non-zero history of `list` (rows = its grains) into the carry.
  template <class Set>
  void take(const ContactList& list) {
    const int n = list.rows;
    if (static_cast<int>(offset.extent(0)) != n + 1)
      offset = detail::make_view<DeviceView<int*>>("history_carry_offset", n + 1);
    auto off = offset;
    auto row = list.row_offset;
    auto sh = list.shear;
    detail::step_for<Set>(
        "tremor::carry_count", 0, n, KOKKOS_LAMBDA(int i) {
          int c = 0;
          for (int p = row(i); p < row(i + 1); ++p) c += nonzero(sh(p, 0)) || nonzero(sh(p, 1)) || nonzero(sh(p, 2));
          off(i) = c;
        });
    const int total = detail::exclusive_prefix_sum<Set>("tremor::carry_scan", off, off, n);
    if (total > capacity) {
      capacity = pair_capacity_for(total);
      second = detail::make_view<DeviceView<int*>>("history_carry_second", capacity);
      shear = detail::make_view<DeviceView<double* [3]>>("history_carry_shear", capacity);
    }
    auto out_second = second;
    auto out_shear = shear;
    auto list_second = list.second;
    detail::step_for<Set>(
        "tremor::carry_fill", 0, n, KOKKOS_LAMBDA(int i) {
          int k = off(i);
          for (int p = row(i); p < row(i + 1); ++p) {
            if (!(nonzero(sh(p, 0)) || nonzero(sh(p, 1)) || nonzero(sh(p, 2)))) continue;
            out_second(k) = list_second(p);
            for (int a = 0; a < 3; ++a) out_shear(k, a) = sh(p, a);
            ++k;
          }
        });
  }

  // Gives each pair of the rebuilt `list` its carried history (zero if none; the same
  // grain indices as at take()), and marks exactly the pairs with history active.
  template <class Set>
  void give(ContactList& list, bool have) const {
    auto row = list.row_offset;
    auto list_second = list.second;
    auto sh = list.shear;
    auto act = list.active;
    auto off = offset;
    auto in_second = second;
    auto in_shear = shear;
    detail::step_for<Set>(
        "tremor::carry_give", 0, list.rows, KOKKOS_LAMBDA(int i) {
          for (int p = row(i); p < row(i + 1); ++p) {
            double h0 = 0, h1 = 0, h2 = 0;
            bool found = false;
            if (have) {
              const int j = list_second(p);
              for (int k = off(i); k < off(i + 1); ++k) {
                if (in_second(k) == j) {
                  h0 = in_shear(k, 0);
                  h1 = in_shear(k, 1);
                  h2 = in_shear(k, 2);
                  found = true;
                  break;
                }
              }
            }
            sh(p, 0) = h0;
            sh(p, 1) = h1;
            sh(p, 2) = h2;
            act(p) = found ? 1 : 0;
          }
        });
  }
};

class NeighborList {
 public:
  NeighborList() = default;
  // near_skin: the near pairs' skin (ContactList::NearPairs); used when 0 < near_skin < skin.
  NeighborList(double skin, double max_diameter, double near_skin = 0)
      : skin_(skin), cutoff_(max_diameter + skin), near_skin_(near_skin > 0 && near_skin < skin ? near_skin : 0) {}

  ContactList& contacts() { return lists_[current_]; }
  const ContactList& contacts() const { return lists_[current_]; }
  // The order of the pair kernel's rows (kernels/neighbor/row_schedule.hpp), from the
  // positions of the last build.
  const RowSchedule& schedule() const { return schedule_; }
  double skin() const { return skin_; }
  double cutoff() const { return cutoff_; }
  // The near pairs' skin in use (0: the pair kernel walks every listed pair).
  double near_skin() const { return near_skin_; }
  // Builds (of any system, for a state of several systems).
  std::int64_t rebuilds() const { return rebuilds_; }
  const CellGrid& grid() const { return grid_; }
  // Positions at the last build (not allocated before the first build).
  const DeviceView<double* [3]>& build_positions() const { return x_build_; }

  // Declares a state of several independent systems (call before the first build).
  // grain_offsets: K + 1 ascending offsets, system s holds grains [offsets[s], offsets[s+1])
  // (the blocks of State, with grains.system = s there); max_diameters: each system's
  // largest grain diameter, which sets its cutoff as it would alone. K = 1 keeps the
  // single-system list. The systems share the skin and the periodic side L passed to the
  // updates. Re-ordering (reorder) is not supported for several systems.
  void set_systems(const std::vector<int>& grain_offsets, const std::vector<double>& max_diameters) {
    if (grain_offsets.size() != max_diameters.size() + 1 || max_diameters.empty())
      throw std::invalid_argument("NeighborList::set_systems: need K + 1 grain offsets for K max diameters");
    for (std::size_t s = 0; s + 1 < grain_offsets.size(); ++s)
      if (grain_offsets[s] > grain_offsets[s + 1] || grain_offsets[0] != 0)
        throw std::invalid_argument("NeighborList::set_systems: grain offsets must ascend from 0");
    offsets_ = grain_offsets;
    cutoffs_.clear();
    for (double d : max_diameters) cutoffs_.push_back(d + skin_);
    const int k = static_cast<int>(max_diameters.size());
    system_rebuilds_.assign(static_cast<std::size_t>(k), 0);
    system_overruns_.assign(static_cast<std::size_t>(k), 0);
    system_largest_overrun_sq_.assign(static_cast<std::size_t>(k), 0.0);
    rebuild_host_ = detail::make_view<Kokkos::View<int*, HostSpace>>("system_rebuild_host", k);
    rebuild_mask_ = detail::make_view<DeviceView<int*>>("system_rebuild", k);
    rebuild_list_ = detail::make_view<DeviceView<int*>>("system_rebuild_list", k);
    offsets_device_ = detail::make_view<DeviceView<int*>>("system_grain_offsets", k + 1);
    auto off = Kokkos::create_mirror_view(offsets_device_);
    for (int s = 0; s <= k; ++s) off(s) = grain_offsets[static_cast<std::size_t>(s)];
    Kokkos::deep_copy(offsets_device_, off);
    displacement_ = detail::make_view<DeviceView<double*>>("system_max_displacement_sq", k);
  }
  int systems() const { return offsets_.empty() ? 1 : static_cast<int>(offsets_.size()) - 1; }
  // Builds of system s (rebuilds() for a state of one system, declared or not).
  std::int64_t rebuilds_of(int s) const {
    return systems() == 1 ? rebuilds_ : system_rebuilds_.at(static_cast<std::size_t>(s));
  }

  // Largest displacement since the last build, squared.
  template <class Set>
  double max_displacement_sq(const Grains& grains) const {
    if (!built_) return 1e300;
    auto x = grains.position;
    auto x0 = x_build_;
    double m = 0;
    detail::step_reduce<Set>(
        "tremor::max_displacement", 0, grains.count,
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
  template <class Set>
  bool update(Grains& grains, double L) {
    return update_after_check<Set>(grains, L, max_displacement_sq<Set>(grains));
  }

  // As update(), with d2 = the largest squared displacement since the last build, already
  // computed by the caller (the step fuses it into the drift kernel, kick_drift_predict).
  template <class Set>
  bool update_after_check(Grains& grains, double L, double d2) {
    if (systems() > 1) return update_systems<Set>(grains, L, d2);
    if (d2 > 0.25 * skin_ * skin_) {
      if (built_ && d2 > skin_ * skin_) {
        ++skin_overruns_;
        if (d2 > largest_overrun_sq_) largest_overrun_sq_ = d2;
      }
      build<Set>(grains, L);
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
    std::fill(system_overruns_.begin(), system_overruns_.end(), 0);
    std::fill(system_largest_overrun_sq_.begin(), system_largest_overrun_sq_.end(), 0.0);
  }
  // The same for system s of several (the counts above are over all systems).
  // (A state declared with one system keeps the single-system list and its counts.)
  std::int64_t skin_overruns_of(int s) const {
    return systems() == 1 ? skin_overruns_ : system_overruns_.at(static_cast<std::size_t>(s));
  }
  double largest_overrun_of(int s) const {
    return systems() == 1 ? largest_overrun() : std::sqrt(system_largest_overrun_sq_.at(static_cast<std::size_t>(s)));
  }
  void reset_overruns_of(int s) {
    if (systems() == 1) return reset_overruns();
    system_overruns_.at(static_cast<std::size_t>(s)) = 0;
    system_largest_overrun_sq_.at(static_cast<std::size_t>(s)) = 0;
  }

  // Rebuilds system s of several now, as build() would rebuild it alone (the rows of the
  // others are kept unchanged): before its state is saved, as a lone run rebuilds then.
  template <class Set>
  void build_system(Grains& grains, double L, int s) {
    if (systems() == 1) return build<Set>(grains, L);
    std::vector<char> one(static_cast<std::size_t>(systems()), 0);
    one.at(static_cast<std::size_t>(s)) = 1;
    build_systems<Set>(grains, L, one);
  }

  // Wraps positions into the periodic cell, bins, builds the new pair list and carries the
  // history of pairs that were already in the old list.
  template <class Set>
  void build(Grains& grains, double L) {
    if (systems() > 1) {
      std::vector<char> all(static_cast<std::size_t>(systems()), 1);
      build_systems<Set>(grains, L, all);
      return;
    }
    const int n = grains.count;
    wrap_positions<Set>(grains, L);
    grid_.build<Set>(grains, L, cutoff_);
    // One list, rebuilt in place: the history that is not zero waits in carry_ meanwhile
    // (about a third of the pairs touch), instead of in a second full list.
    ContactList& list = lists_[current_];
    list.near.skin = near_skin_;
    const bool have_old = list.rows == n && list.pairs > 0;
    if (have_old) carry_.take<Set>(list);
    list.resize_rows(n);
    list.pairs = count_and_fill<Set>(grains, L, list);
    carry_.give<Set>(list, have_old);
    if (static_cast<int>(x_build_.extent(0)) != n) x_build_ = detail::make_view<DeviceView<double* [3]>>("x_build", n);
    detail::copy_view<Set>(x_build_, grains.position);
    build_schedule(Set{}, grains, L, {cutoff_}, {0, n});
    built_ = true;
    ++rebuilds_;
  }

  // After grains were re-ordered (new index i holds the grain that was at old_index(i)),
  // re-index the current list so that its history stays with the right pairs; then rebuild.
  template <class Set>
  void reorder(Grains& grains, const DeviceView<int*>& old_index, double L) {
    if (systems() > 1) throw std::runtime_error("NeighborList::reorder: not supported for several systems");
    ContactList& cur = lists_[current_];
    ContactList& tmp = lists_[1 - current_];
    const int n = grains.count;
    DeviceView<int*> new_index("new_index", n);
    detail::step_for<Set>(
        "tremor::invert_perm", 0, n, KOKKOS_LAMBDA(int i) { new_index(old_index(i)) = i; });
    // Rows in the new order; within a row the pairs keep their relative order.
    tmp.resize_rows(n);
    tmp.reserve(cur.pairs);
    auto off = cur.row_offset;
    auto noff = tmp.row_offset;
    detail::step_scan<Set>(
        "tremor::reorder_scan", n + 1, KOKKOS_LAMBDA(int i, int& run, bool final) {
          if (final) noff(i) = run;
          if (i < n) run += off(old_index(i) + 1) - off(old_index(i));
        });
    auto f = cur.first, s = cur.second, nf = tmp.first, ns = tmp.second;
    auto sh = cur.shear, nsh = tmp.shear;
    detail::step_for<Set>(
        "tremor::reorder_pairs", 0, n, KOKKOS_LAMBDA(int i) {
          const int o = old_index(i);
          for (int q = off(o), p = noff(i); q < off(o + 1); ++q, ++p) {
            nf(p) = new_index(f(q));
            ns(p) = new_index(s(q));
            for (int a = 0; a < 3; ++a) nsh(p, a) = sh(q, a);
          }
        });
    tmp.pairs = cur.pairs;
    current_ = 1 - current_;
    build<Set>(grains, L);
    if (systems() == 1) lists_[1 - current_] = ContactList{};  // one list is all a lone system keeps
  }

  // Implementation steps: public only because CUDA's extended lambdas cannot be defined in
  // private member functions nor capture a private type (PairVisitor).
  template <class Set>
  static void wrap_positions(Grains& grains, double L) {
    auto x = grains.position;
    detail::step_for<Set>(
        "tremor::wrap", 0, grains.count, KOKKOS_LAMBDA(int i) {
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

  // Visits every partner j of i (partner id above i's, not both wall grains, closer than
  // R_i + R_j + skin) in a fixed stencil order.
  // PerSystem: the grid of grain i's system (CellGrid::system_cells), else the one grid.
  // The test of a candidate has no branch on its three parts (each fails about half the time
  // in no pattern, so branches on them are mispredicted; the minimum image's branches are
  // predictable): `scan` hands every
  // candidate to its callback with the verdict, and count() and fill() use the verdict
  // without branching on it.
  template <bool PerSystem>
  struct PairVisitor {
    DeviceView<double* [3]> x;
    DeviceView<double*> radius;
    DeviceView<int*> id, type;
    DeviceView<int*> cell_of, cell_offset, cell_grains;
    int grid_nx, grid_ny, grid_nz;
    double L, skin;
    DeviceView<int*> sys;
    DeviceView<CellGrid::SystemCells*> system_cells;

    // Every candidate j of the 27 cells around i's, as g(j, listed).
    template <class G>
    KOKKOS_INLINE_FUNCTION void scan(int i, const G& g) const {
      int nx = grid_nx, ny = grid_ny, nz = grid_nz, base = 0;
      if constexpr (PerSystem) {
        const CellGrid::SystemCells& sc = system_cells(sys(i));
        nx = sc.nx;
        ny = sc.ny;
        nz = sc.nz;
        base = sc.base;
      }
      const int c = cell_of(i) - base;
      const int ix = c % nx, iy = (c / nx) % ny, iz = c / (nx * ny);
      const int sx = nx >= 3 ? 1 : 0, sy = ny >= 3 ? 1 : 0;
      const double xi = x(i, 0), yi = x(i, 1), zi = x(i, 2), ri = radius(i);
      const int idi = id(i);
      const bool free_i = type(i) == free_grain;
      // The grains of cells [first_cell, last_cell] of one x row, which are consecutive in
      // cell_grains: the three cells of a stencil row are one range (two where it wraps
      // around x), in the order dx = -1, 0, 1.
      const auto cells = [&](int first_cell, int last_cell) {
        for (int k = cell_offset(first_cell), e = cell_offset(last_cell + 1); k < e; ++k) {
          const int j = cell_grains(k);
          const double ddx = minimum_image(xi - x(j, 0), L), ddy = minimum_image(yi - x(j, 1), L);
          const double ddz = zi - x(j, 2);
          const double cut = ri + radius(j) + skin;
          const bool listed =
              (id(j) > idi) & (free_i | (type(j) == free_grain)) & (ddx * ddx + ddy * ddy + ddz * ddz < cut * cut);
          g(j, listed);
        }
      };
      for (int dz = -1; dz <= 1; ++dz) {
        const int jz = iz + dz;
        if (jz < 0 || jz >= nz) continue;
        for (int dy = -sy; dy <= sy; ++dy) {
          int jy = iy + dy;  // periodic, without a division
          jy = jy < 0 ? jy + ny : jy;
          jy = jy >= ny ? jy - ny : jy;
          const int row = base + nx * (jy + ny * jz);
          if (sx == 0) {
            cells(row + ix, row + ix);
          } else if (ix == 0) {
            cells(row + nx - 1, row + nx - 1);
            cells(row, row + 1);
          } else if (ix == nx - 1) {
            cells(row + ix - 1, row + ix);
            cells(row, row);
          } else {
            cells(row + ix - 1, row + ix + 1);
          }
        }
      }
    }

    // visit(j) for every partner of i, in order.
    template <class F>
    KOKKOS_INLINE_FUNCTION void operator()(int i, const F& visit) const {
      scan(i, [&](int j, bool listed) {
        if (listed) visit(j);
      });
    }

    // The number of partners of i.
    KOKKOS_INLINE_FUNCTION int count(int i) const {
      int n = 0;
      scan(i, [&](int, bool listed) { n += listed; });
      return n;
    }

    // Writes i's partners to out(begin .. end), end - begin = count(i). Every candidate is
    // written at the next free place, which the next partner then overwrites; the test
    // p < end (false only after the last partner) keeps the writes inside the row.
    template <class View>
    KOKKOS_INLINE_FUNCTION void fill(int i, const View& out, int begin, int end) const {
      int p = begin;
      scan(i, [&](int j, bool listed) {
        if (p < end) out(p) = j;
        p += listed;
      });
    }
  };

  template <class Set>
  int count_and_fill(const Grains& grains, double L, ContactList& out) {
    const int n = grains.count;
    const PairVisitor<false> visitor{
        grains.position, grains.radius, grains.id, grains.type, grid_.cell_of, grid_.cell_offset, grid_.cell_grains,
        grid_.nx,        grid_.ny,      grid_.nz,  L,           skin_,         grains.system,     {}};
    auto off = out.row_offset;
    detail::step_for<Set>(
        "tremor::neigh_count", 0, n, KOKKOS_LAMBDA(int i) { off(i) = visitor.count(i); });
    const int total = detail::exclusive_prefix_sum<Set>("tremor::neigh_scan", off, off, n);
    out.reserve(total);
    auto first = out.first, second = out.second;
    detail::step_for<Set>(
        "tremor::neigh_fill", 0, n, KOKKOS_LAMBDA(int i) {
          const int begin = off(i), end = off(i + 1);
          visitor.fill(i, second, begin, end);
          for (int p = begin; p < end; ++p) first(p) = i;
        });
    return total;
  }

  // ---- Several systems ----

  // The rebuild test of each system on its own: system s is rebuilt when its largest
  // squared displacement since its last build exceeds (skin/2)^2. d2 (the largest over all
  // systems) is below that for most steps, which then cost no more than for one system.
  template <class Set>
  bool update_systems(Grains& grains, double L, double d2) {
    const double threshold = 0.25 * skin_ * skin_;
    if (d2 <= threshold) return false;
    const int k = systems();
    std::vector<char> rebuild(static_cast<std::size_t>(k), 1);
    if (built_) {
      using Team = Kokkos::TeamPolicy<typename Set::execution_space>;
      auto x = grains.position;
      auto x0 = x_build_;
      auto off = offsets_device_;
      auto out = displacement_;
      Kokkos::parallel_for(
          "tremor::system_max_displacement", Team(k, Kokkos::AUTO),
          KOKKOS_LAMBDA(const typename Team::member_type& team) {
            const int sy = team.league_rank();
            double m = 0;
            Kokkos::parallel_reduce(
                Kokkos::TeamThreadRange(team, off(sy), off(sy + 1)),
                [&](int i, double& r) {
                  const double dx = x(i, 0) - x0(i, 0), dy = x(i, 1) - x0(i, 1), dz = x(i, 2) - x0(i, 2);
                  const double q = dx * dx + dy * dy + dz * dz;
                  if (q > r) r = q;
                },
                Kokkos::Max<double>(m));
            Kokkos::single(Kokkos::PerTeam(team), [&]() { out(sy) = m; });
          });
      auto host = Kokkos::create_mirror_view_and_copy(HostSpace(), displacement_);
      for (int sy = 0; sy < k; ++sy) {
        const double q = host(sy);
        rebuild[static_cast<std::size_t>(sy)] = q > threshold;
        if (q > skin_ * skin_) {
          ++skin_overruns_;
          if (q > largest_overrun_sq_) largest_overrun_sq_ = q;
          ++system_overruns_[static_cast<std::size_t>(sy)];
          double& largest = system_largest_overrun_sq_[static_cast<std::size_t>(sy)];
          if (q > largest) largest = q;
        }
      }
    }
    build_systems<Set>(grains, L, rebuild);
    return true;
  }

  // Rebuilds the systems flagged in `rebuild` (all on the first build) as build() would
  // rebuild each alone; the rows of the other systems, with their history and active
  // flags, move to the new list unchanged (only their pair indices shift).
  template <class Set>
  void build_systems(Grains& grains, double L, const std::vector<char>& rebuild) {
    const int n = grains.count;
    const int k = systems();
    if (n != offsets_.back()) throw std::runtime_error("NeighborList: grain count differs from set_systems");
    int rebuilt = 0;
    for (int s = 0; s < k; ++s) {
      const bool r = !built_ || rebuild[static_cast<std::size_t>(s)];
      rebuild_host_(s) = r ? 1 : 0;
      if (r) ++rebuilt;
    }
    std::vector<char> flags(static_cast<std::size_t>(k));
    {
      auto list_host = Kokkos::create_mirror_view(rebuild_list_);
      int r = 0;
      for (int s = 0; s < k; ++s) {
        flags[static_cast<std::size_t>(s)] = static_cast<char>(rebuild_host_(s));
        if (rebuild_host_(s)) list_host(r++) = s;
      }
      Kokkos::deep_copy(rebuild_list_, list_host);
      Kokkos::deep_copy(rebuild_mask_, rebuild_host_);
    }
    auto mask = rebuild_mask_;
    auto sys = grains.system;
    {
      auto x = grains.position;
      detail::step_for<Set>(
          "tremor::wrap_systems", 0, n, KOKKOS_LAMBDA(int i) {
            if (!mask(sys(i))) return;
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
    grid_.build_systems<Set>(grains, L, offsets_, offsets_device_, cutoffs_, flags, rebuild_list_, rebuilt);

    ContactList& old_list = lists_[current_];
    ContactList& fresh = lists_[1 - current_];
    fresh.resize_rows(n);
    fresh.near.skin = near_skin_;
    const bool have_old = built_ && old_list.rows == n;
    const PairVisitor<true> visitor{grains.position,
                                    grains.radius,
                                    grains.id,
                                    grains.type,
                                    grid_.cell_of,
                                    grid_.cell_offset,
                                    grid_.cell_grains,
                                    0,
                                    0,
                                    0,
                                    L,
                                    skin_,
                                    sys,
                                    grid_.system_cells};
    auto ooff = old_list.row_offset;
    auto off = fresh.row_offset;
    detail::step_for<Set>(
        "tremor::neigh_count_systems", 0, n, KOKKOS_LAMBDA(int i) {
          if (mask(sys(i))) {
            off(i) = visitor.count(i);
          } else {
            off(i) = ooff(i + 1) - ooff(i);
          }
        });
    const int total = detail::exclusive_prefix_sum<Set>("tremor::neigh_scan_systems", off, off, n);
    fresh.reserve(total);
    fresh.pairs = total;
    {
      auto first = fresh.first, second = fresh.second;
      auto sh = fresh.shear;
      auto act = fresh.active;
      auto os = old_list.second;
      auto osh = old_list.shear;
      auto oact = old_list.active;
      detail::step_for<Set>(
          "tremor::neigh_fill_systems", 0, n, KOKKOS_LAMBDA(int i) {
            int p = off(i);
            if (mask(sys(i))) {
              visitor(i, [&](int j) {
                // The history of the pair in the old list (zero if it was not there), as
                // a one-system rebuild carries it.
                double h[3] = {0, 0, 0};
                if (have_old) {
                  for (int q = ooff(i); q < ooff(i + 1); ++q) {
                    if (os(q) == j) {
                      for (int a = 0; a < 3; ++a) h[a] = osh(q, a);
                      break;
                    }
                  }
                }
                first(p) = i;
                second(p) = j;
                for (int a = 0; a < 3; ++a) {
                  sh(p, a) = h[a];
                }
                act(p) = 1;
                ++p;
              });
            } else {
              for (int q = ooff(i); q < ooff(i + 1); ++q, ++p) {
                first(p) = i;
                second(p) = os(q);
                for (int a = 0; a < 3; ++a) {
                  sh(p, a) = osh(q, a);
                }
                act(p) = oact(q);
              }
            }
          });
    }
    current_ = 1 - current_;
    if (static_cast<int>(x_build_.extent(0)) != n) x_build_ = detail::make_view<DeviceView<double* [3]>>("x_build", n);
    {
      auto x = grains.position;
      auto x0 = x_build_;
      detail::step_for<Set>(
          "tremor::build_positions_systems", 0, n, KOKKOS_LAMBDA(int i) {
            if (!mask(sys(i))) return;
            for (int a = 0; a < 3; ++a) x0(i, a) = x(i, a);
          });
    }
    // Kept systems keep their build positions, so their slabs too.
    build_schedule(Set{}, grains, L, cutoffs_, offsets_);
    built_ = true;
    ++rebuilds_;
    for (int s = 0; s < k; ++s)
      if (flags[static_cast<std::size_t>(s)]) ++system_rebuilds_[static_cast<std::size_t>(s)];
  }

  // The host-tuned pair kernel's row order, from the build positions; the portable kernels
  // read none.
  void build_schedule(HostTuned, const Grains& grains, double L, const std::vector<double>& cutoffs,
                      const std::vector<int>& offsets) {
    schedule_.build(x_build_, grains.system, grains.count, L, cutoffs, offsets);
  }
  template <class Space>
  void build_schedule(Portable<Space>, const Grains&, double, const std::vector<double>&, const std::vector<int>&) {}

 private:
  double skin_ = 0.3;
  std::int64_t skin_overruns_ = 0;
  double largest_overrun_sq_ = 0;
  double cutoff_ = 1.5;
  double near_skin_ = 0;
  CellGrid grid_;
  ContactList lists_[2];  // one system: lists_[current_] only; several: the old and the new
  HistoryCarry carry_;
  RowSchedule schedule_;
  int current_ = 0;
  DeviceView<double* [3]> x_build_;
  bool built_ = false;
  std::int64_t rebuilds_ = 0;
  // Several systems (set_systems); empty offsets_: one system.
  std::vector<int> offsets_;
  std::vector<double> cutoffs_;
  std::vector<std::int64_t> system_rebuilds_;
  std::vector<std::int64_t> system_overruns_;  // as skin_overruns_, per system
  std::vector<double> system_largest_overrun_sq_;
  Kokkos::View<int*, HostSpace> rebuild_host_;
  DeviceView<int*> rebuild_mask_, rebuild_list_, offsets_device_;
  DeviceView<double*> displacement_;
};

}  // namespace tremor
