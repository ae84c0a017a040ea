#pragma once
// The host-tuned pair kernel (kernels/kernel_set.hpp). The rows run in the order of a
// RowSchedule (kernels/neighbor/row_schedule.hpp): slabs of one phase in parallel, the phases
// one after the other, so no two threads write the same grain, no atomics are needed, and
// every grain's sum has an order that does not depend on the number of threads. The
// touching pairs of a slab are evaluated in vectorised batches (pair_batch.hpp), with the
// same sums as the scalar rows of PairForceRows; while no grain has moved far, only the
// near pairs are walked (ContactList::NearPairs). Design and measurements:
// docs/performance.md, "Pair forces without a gather", "Vectorised pair batches", "Near pairs".
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <type_traits>

#include "kernels/contact/detail/pair_batch.hpp"
#include "kernels/contact/detail/pair_force_rows.hpp"
#include "kernels/kernel_set.hpp"
#include "kernels/launch.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/neighbor/row_schedule.hpp"

namespace tremor {
namespace detail {

// Work item of the scheduled launch: one slab of the RowSchedule.
struct ScheduledRows {};

// PairForceRows (plain adds) walked by schedule item, in SIMD batches (or, batched = false,
// with the scalar rows: the same sums, bit for bit; tests compare the two).
template <class Variant, bool OneSystem>
struct HostPairForceKernel : PairForceRows<Variant, OneSystem, false> {
  using Rows = PairForceRows<Variant, OneSystem, false>;
  using Law = typename Rows::Law;
  using Rows::active;
  using Rows::angular;
  using Rows::f;
  using Rows::first;
  using Rows::inv_m;
  using Rows::one_dt;
  using Rows::one_L;
  using Rows::one_law;
  using Rows::params;
  using Rows::prw;
  using Rows::pv;
  using Rows::rad;
  using Rows::row_offset;
  using Rows::second;
  using Rows::shear;
  using Rows::sys;
  using Rows::t;
  using Rows::x;

  explicit HostPairForceKernel(const Rows& rows_kernel) : Rows(rows_kernel) {}

  DeviceView<int*> phase_items, item_offset, rows;  // RowSchedule
  bool batched = true;
  // Near pairs (ContactList::NearPairs): none, build them in this walk, or walk them alone.
  enum class NearMode { none, build, use };
  NearMode near_mode = NearMode::none;
  // Hint each partner's rows ahead of their use (prefetch_partner): pays where the grains
  // outgrow the cache, costs about 10% of the pair stage where they fit (docs/performance.md,
  // "Pair forces without a gather"). Chosen per launch from the grain count.
  bool prefetch = false;
  static constexpr int prefetch_min_grains = 20000;
  double near_skin = 0;
  int* near_pairs = nullptr;
  const int* near_begin = nullptr;
  int* near_end = nullptr;

  void operator()(ScheduledRows, int k) const {
    const int item = phase_items(k);
    const int end = item_offset(item + 1);
    if (batched) {
      if (prefetch)
        walk<true>(item, end);
      else
        walk<false>(item, end);
      return;
    }
    for (int r = item_offset(item); r < end; ++r) Rows::operator()(rows(r));
  }

  template <bool Prefetch>
  void walk(int item, int end) const {
    if (near_mode == NearMode::use) {
      near_rows<Prefetch>(item);
    } else if (near_mode == NearMode::build) {
      batched_rows<true, Prefetch>(item_offset(item), end, item);
    } else {
      batched_rows<false, Prefetch>(item_offset(item), end, item);
    }
  }

  // The law, periodic side and time step of the system of `grain` (one per schedule item).
  void item_constants(int grain, Law& law, double& L, double& dt) const {
    if constexpr (OneSystem) {
      (void)grain;
      L = one_L;
      dt = one_dt;
      law = one_law;
    } else {
      const SystemParams& sp = params(sys(grain));
      L = sp.L;
      dt = sp.dt;
      law = Law{sp.contact};
    }
  }

  PairArrays pair_arrays() const {
    static_assert(!std::is_same<MemSpace, HostSpace>::value ||  // a device build has LayoutLeft
                      std::is_same<typename DeviceView<double* [3]>::array_layout, Kokkos::LayoutRight>::value,
                  "PairArrays indexes [n][3] views as 3 i + c");
    PairArrays a;
    a.pv = pv.data();
    a.prw = prw.data();
    a.inv_m = inv_m.data();
    a.rad = rad.data();
    a.shear = shear.data();
    return a;
  }

  // Listed pairs that the walk looks ahead to fetch a partner's position and radius.
  static constexpr int partner_lookahead = 16;

  // Fetches what the batch's law and scatter read of partner j (predicted v and R w, inverse
  // mass, force and torque): a touching pair is evaluated up to a batch later, so in a cell
  // larger than the cache these scattered loads overlap instead of each waiting in turn.
  TREMOR_HOST_FORCEINLINE void prefetch_partner(const PairArrays& a, int j) const {
    TREMOR_PREFETCH_READ(a.pv + 3 * j);
    TREMOR_PREFETCH_READ(a.inv_m + j);
    TREMOR_PREFETCH_WRITE(f.data() + 3 * j);
    if constexpr (angular) {
      TREMOR_PREFETCH_READ(a.prw + 3 * j);
      TREMOR_PREFETCH_WRITE(t.data() + 3 * j);
    }
  }
  TREMOR_HOST_FORCEINLINE static void prefetch_position(const double* xp, const double* radp, int j) {
    TREMOR_PREFETCH_READ(xp + 3 * j);
    TREMOR_PREFETCH_READ(radp + j);
  }

  // Writes listed pair p = (i, j), x_i - x_j = delta, into batch slot n (after flush()
  // evaluated and scattered a full batch), which only a touching pair keeps: no branch on
  // contact (a third of the listed pairs touch, in no pattern a predictor could learn). A pair that came apart (active
  // 1, touch 0: the one case was > touch) forgets its history. Rare, so a well-predicted branch; written as one
  // comparison because GCC compiled `!touch & active` as a branch on the active flag first,
  // which is as unpredictable as the contact test.
  template <class Flush>
  TREMOR_HOST_FORCEINLINE static void queue_pair(PairBatch& b, int& n, const Flush& flush, int i, int j, int p,
                                                 const Vec3& delta, bool touch, std::uint8_t* __restrict active_p,
                                                 double* __restrict shear_p) {
    if (n == pair_batch_size) {
      b.n = n;
      flush();
      n = 0;
    }
    b.i[n] = i;
    b.j[n] = j;
    b.p[n] = p;
    b.d[0][n] = delta.x;
    b.d[1][n] = delta.y;
    b.d[2][n] = delta.z;
    n += touch;
    const std::uint8_t was = active_p[p];
    active_p[p] = touch;
    if (was > static_cast<std::uint8_t>(touch)) shear_p[3 * p] = shear_p[3 * p + 1] = shear_p[3 * p + 2] = 0.0;
  }

  // Rows schedule.rows[rb, re) (one item, so one system). Each listed pair is tested for
  // contact here; a pair apart is done at once (its history cleared as row() clears it),
  // a touching one is queued, and each full batch is evaluated at once and then scattered
  // in row order. Rows without a touching pair add nothing, as in row() (whose zero sum
  // leaves a grain's force and torque bit for bit as they were).
  template <bool BuildNear, bool Prefetch>
  void batched_rows(int rb, int re, int item) const {
    if constexpr (BuildNear) near_end[item] = near_begin[item];
    if (rb == re) return;
    Law law;
    double L, dt;
    item_constants(rows(rb), law, L, dt);
    const PairArrays a = pair_arrays();
    // Raw pointers in locals: the batch's stores could otherwise alias the views' data
    // pointers, which the compiler would then reload for every pair.
    const double* __restrict xp = x.data();
    const double* __restrict radp = rad.data();
    const int* __restrict row_offset_p = row_offset.data();
    const int* __restrict second_p = second.data();
    const int* __restrict rows_p = rows.data();
    std::uint8_t* __restrict active_p = active.data();
    double* __restrict shear_p = shear.data();
    [[maybe_unused]] const int pair_end = row_offset_p[row_offset.extent(0) - 1];
    PairBatch b;
    RowSums sums;
    // The slot count is a local, so that it can stay in a register; b.n is set for the
    // batch calls only. (No gain could be measured on this noisy host.)
    int n = 0;
    const auto flush = [&] { flush_batch(a, law, dt, b, sums); };
    int* __restrict near_p = nullptr;
    int near_n = 0;
    if constexpr (BuildNear) {
      near_p = near_pairs;
      near_n = near_begin[item];
    }
    for (int r = rb; r < re; ++r) {
      const int i = rows_p[r];
      const int begin = row_offset_p[i], end = row_offset_p[i + 1];
      if (begin == end) continue;
      const Vec3 xi = row3(xp, i);
      const double ri = radp[i];
      for (int p = begin; p < end; ++p) {
        const int j = second_p[p];
        if constexpr (Prefetch) {
          if (p + partner_lookahead < pair_end) prefetch_position(xp, radp, second_p[p + partner_lookahead]);
          prefetch_partner(a, j);
        }
        const Vec3 delta = pair_separation(xi, row3(xp, j), L);
        const double rsq = norm2(delta);
        const double radsum = ri + radp[j];
        // Without a branch on contact (a third of the listed pairs touch, in no pattern
        // a predictor could learn): every pair is written to the next slot, which only a
        // touching one keeps. Written as row()'s test, so that a NaN distance counts as
        // touching there too and its NaN force reaches the health check the same way.
        const bool touch = !(rsq >= radsum * radsum);
        if constexpr (BuildNear) {
          const double near_cut = radsum + near_skin;
          near_p[near_n] = p;
          near_n += !(rsq >= near_cut * near_cut);
        }
        queue_pair(b, n, flush, i, j, p, delta, touch, active_p, shear_p);
      }
    }
    finish_walk(a, law, dt, b, n, sums);
    if constexpr (BuildNear) near_end[item] = near_n;
  }

  // batched_rows over item's near pairs alone (ContactList::NearPairs): the same pairs
  // in the same order, less those that cannot touch, so the same sums.
  template <bool Prefetch>
  void near_rows(int item) const {
    const int kb = near_begin[item], ke = near_end[item];
    if (kb == ke) return;
    Law law;
    double L, dt;
    item_constants(first(near_pairs[kb]), law, L, dt);
    const PairArrays a = pair_arrays();
    const double* __restrict xp = x.data();
    const double* __restrict radp = rad.data();
    const int* __restrict first_p = first.data();
    const int* __restrict second_p = second.data();
    const int* __restrict near_p = near_pairs;
    std::uint8_t* __restrict active_p = active.data();
    double* __restrict shear_p = shear.data();
    PairBatch b;
    RowSums sums;
    int n = 0;
    const auto flush = [&] { flush_batch(a, law, dt, b, sums); };
    for (int k = kb; k < ke; ++k) {
      const int p = near_p[k];
      const int i = first_p[p], j = second_p[p];
      if constexpr (Prefetch) {
        if (k + partner_lookahead < ke) prefetch_position(xp, radp, second_p[near_p[k + partner_lookahead]]);
        prefetch_partner(a, j);
      }
      const Vec3 delta = pair_separation(row3(xp, i), row3(xp, j), L);
      const double rsq = norm2(delta);
      const double radsum = radp[i] + radp[j];
      const bool touch = !(rsq >= radsum * radsum);
      queue_pair(b, n, flush, i, j, p, delta, touch, active_p, shear_p);
    }
    finish_walk(a, law, dt, b, n, sums);
  }

  // The force and the n x F_t sum of the row in progress (row < 0: none), carried from
  // one batch to the next.
  struct RowSums {
    PairBatch::Index row = -1;
    Vec3 f, tt;
  };

  // The end of a walk: the last batch, then the last row's sums.
  void finish_walk(const PairArrays& a, const Law& law, double dt, PairBatch& b, int n, RowSums& sums) const {
    if (n > 0) {
      b.n = n;
      flush_batch(a, law, dt, b, sums);
    }
    flush_row(sums);
  }

  // Adds a row's sums to its grain (row() does it at the end of the row; doing it before
  // the next row's first write is the same order, since the pairs between add nothing).
  void flush_row(RowSums& s) const {
    add_row_sums(s.row, s.f, s.tt);
    s = RowSums{};
  }
  TREMOR_HOST_FORCEINLINE void add_row_sums(PairBatch::Index row, const Vec3& sf, const Vec3& stt) const {
    if (row < 0) return;
    add_row3(f.data(), row, sf);
    if constexpr (angular) {
      const double ri = rad.data()[row];
      add_row3(t.data(), row, stt * (-ri));
    }
  }

  // Adds the batch's forces and torques to the grains, and stores the histories, in the
  // order row() adds them. The row's sums are locals for the batch: in `sums` (memory, as
  // flush_row takes it by reference) each pair's add waited for the last one's store.
  void scatter_batch(const PairBatch& b, RowSums& sums) const {
    double* __restrict fp = f.data();
    double* __restrict tp = t.data();
    double* __restrict shear_p = shear.data();
    PairBatch::Index row = sums.row;
    Vec3 sf = sums.f, stt = sums.tt;
    for (int k = 0; k < b.n; ++k) {
      if (b.i[k] != row) {
        add_row_sums(row, sf, stt);
        row = b.i[k];
        sf = Vec3{};
        stt = Vec3{};
      }
      const PairBatch::Index j = b.j[k];
      const Vec3 fk{b.f[0][k], b.f[1][k], b.f[2][k]};
      sf += fk;
      add_row3(fp, j, -fk);
      if constexpr (angular) {
        double* h = shear_p + 3 * b.p[k];
        h[0] = b.h[0][k];
        h[1] = b.h[1][k];
        h[2] = b.h[2][k];
        stt += Vec3{b.tt[0][k], b.tt[1][k], b.tt[2][k]};
        add_row3(tp, j, Vec3{b.tj[0][k], b.tj[1][k], b.tj[2][k]});
      }
    }
    sums.row = row;
    sums.f = sf;
    sums.tt = stt;
  }

  // Evaluates and scatters a batch. Not inlined into the walk: inlined, its code made GCC
  // spill the walk's row constants (x_i, R_i, L/2, the array pointers) to the stack and
  // reload them for every listed pair.
  TREMOR_NOINLINE void flush_batch(const PairArrays& a, const Law& law, double dt, PairBatch& b, RowSums& sums) const {
    evaluate_pair_batch<Variant>(a, law, dt, b);
    scatter_batch(b, sums);
  }
};

// Chooses the kernel's near mode (ContactList::NearPairs): walk the near pairs if no grain
// has moved near_skin/2 since they were found, else find them in this launch's walk.
// Returns whether they are built in this launch.
// known: the test done by the pass that moved the grains, if it did (NearDisplacement).
template <class Kernel>
bool prepare_near_pairs(const State& state, const ContactList& list, const RowSchedule& schedule, bool host_walk,
                        NearDisplacement known, Kernel& k) {
  ContactList::NearPairs& nr = list.near;
  const double skin = nr.skin;
  if (!host_walk || skin <= 0) return false;
  const int n = state.grains.count;
  k.near_skin = skin;
  if (nr.valid && static_cast<int>(nr.x_ref.extent(0)) == n) {
    // (a NaN position rebuilds them, and the full walk passes its NaN on)
    double largest = known.largest_sq;
    if (!(largest >= 0)) {
      const double* x = state.grains.position.data();
      const float* x0 = nr.x_ref.data();
      largest = 0;
      step_reduce<HostTuned>(
          "tremor::near_displacement", 0, (n + near_chunk - 1) / near_chunk,
          [=](int c, double& m) {
            const double d2 = largest_near_displacement_sq(x, x0, c * near_chunk, std::min(n, (c + 1) * near_chunk));
            if (!(d2 <= m)) m = d2;
          },
          Kokkos::Max<double>(largest));
    }
    if (largest < nr.bound_sq) {
      k.near_mode = Kernel::NearMode::use;
      ++nr.walks;
      k.near_pairs = nr.pairs.data();
      k.near_begin = nr.item_begin.data();
      k.near_end = nr.item_end.data();
      return false;
    }
  }
  // Build: item m's segment starts after the listed pairs of the items before it.
  const int items = schedule.items;
  nr.item_begin.assign(static_cast<std::size_t>(items), 0);
  nr.item_end.assign(static_cast<std::size_t>(items), 0);
  const int* off = list.row_offset.data();
  const int* item_offset = schedule.item_offset.data();
  const int* rows = schedule.rows.data();
  int total = 0;
  for (int m = 0; m < items; ++m) {
    nr.item_begin[static_cast<std::size_t>(m)] = total;
    for (int r = item_offset[m]; r < item_offset[m + 1]; ++r) total += off[rows[r] + 1] - off[rows[r]];
    ++total;  // the walk writes one slot past its last near pair
  }
  if (static_cast<int>(nr.pairs.extent(0)) < total)
    nr.pairs = make_view<DeviceView<int*>>("near_pairs", pair_capacity_for(total));
  if (static_cast<int>(nr.x_ref.extent(0)) != n) nr.x_ref = make_view<DeviceView<float* [3]>>("near_x_ref", n);
  k.near_mode = Kernel::NearMode::build;
  ++nr.builds;
  k.near_pairs = nr.pairs.data();
  k.near_begin = nr.item_begin.data();
  k.near_end = nr.item_end.data();
  return true;
}

// After a near build: the reference positions (as float, with their rounding taken off the
// bound) and the bound.
template <class Kernel>
void finish_near_pairs(const State& state, const ContactList& list, const Kernel& k) {
  const double skin = k.near_skin;
  ContactList::NearPairs& nr = list.near;
  const int n = state.grains.count;
  const double* x = state.grains.position.data();
  float* x0 = nr.x_ref.data();
  double largest = 0;
  step_reduce<HostTuned>(
      "tremor::near_reference", 0, (n + near_chunk - 1) / near_chunk,
      [=](int c, double& m) {
        const double a = store_near_reference(x, x0, c * near_chunk, std::min(n, (c + 1) * near_chunk));
        if (a > m) m = a;
      },
      Kokkos::Max<double>(largest));
  // |x - float(x)| <= |x| 2^-24 per component; 2^-22 sqrt(3) |x|max covers all three with room.
  const double margin = 1.7320508075688772 * std::ldexp(largest, -22);
  const double r = 0.5 * skin - margin;
  nr.bound_sq = r > 0 ? r * r : 0.0;
  nr.valid = true;
}

template <class Variant, bool OneSystem>
void launch_host_pair_forces(const State& state, ContactList& list, const RowSchedule& schedule,
                             const PredictedVelocities& pred, bool batched, NearDisplacement near) {
  if (static_cast<int>(schedule.rows.extent(0)) != list.rows)
    throw std::runtime_error("compute_pair_forces: the row schedule does not match the contact list");
  HostPairForceKernel<Variant, OneSystem> k(pair_force_rows<Variant, OneSystem, false>(state, list, pred));
  k.batched = batched;
  k.prefetch = state.grains.count >= HostPairForceKernel<Variant, OneSystem>::prefetch_min_grains;
  k.phase_items = schedule.phase_items;
  k.item_offset = schedule.item_offset;
  k.rows = schedule.rows;
  const bool near_built = prepare_near_pairs(state, list, schedule, batched, near, k);
  using Space = HostTuned::execution_space;
  using Policy = Kokkos::RangePolicy<Space, ScheduledRows>;
  if (Space().concurrency() == 1 || launch_inline()) {
    // One thread: the phases in order in one launch (the same order as below), on
    // Kokkos::Serial or inline (kernels/launch.hpp).
    step_for<HostTuned, ScheduledRows>("tremor::pair_forces", 0, schedule.items, k);
  } else {
    for (int q = 0; q < 3; ++q) {
      const int b = schedule.phase_offset[static_cast<std::size_t>(q)];
      const int e = schedule.phase_offset[static_cast<std::size_t>(q) + 1];
      if (e > b) Kokkos::parallel_for("tremor::pair_forces", Policy(b, e), k);
    }
  }
  if (near_built) finish_near_pairs(state, list, k);
}

}  // namespace detail

// compute_pair_forces (kernels/contact/pair_forces.hpp) on the host: the scheduled rows.
// batched = false (tests): the scalar row loop instead of the vectorised batches (the same
// sums, bit for bit).
template <class V>
void compute_pair_forces(HostTuned, const State& state, ContactList& list, const RowSchedule& schedule,
                         const PredictedVelocities& pred, bool batched = true, NearDisplacement near = {}) {
  using Variant = variant_of_t<V>;
  detail::with_system_count(state, [&](auto one_system) {
    detail::launch_host_pair_forces<Variant, decltype(one_system)::value>(state, list, schedule, pred, batched, near);
  });
}

// The same with the near pairs' displacement test already done (the step's kick,
// kick_drift_predict with the list: NearDisplacement), in the vectorised batches.
template <class V>
void compute_pair_forces(HostTuned set, const State& state, ContactList& list, const RowSchedule& schedule,
                         const PredictedVelocities& pred, NearDisplacement near) {
  compute_pair_forces<V>(set, state, list, schedule, pred, true, near);
}

}  // namespace tremor
