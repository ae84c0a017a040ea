#pragma once
// The one pair driver: evaluates a contact law on every listed pair, row by row, and adds
// the pair's force and torque to both grains at once (half list, "newton on"). On host
// backends the rows run in the order of a RowSchedule (kernels/neighbor/row_schedule.hpp):
// slabs of one phase in parallel, the phases one after the other, so no two threads write
// the same grain, no atomics are needed, and every grain's sum has an order that does not
// depend on the number of threads. There the touching pairs of a slab are evaluated in
// vectorised batches (kernels/contact/detail/pair_batch.hpp), with the same sums. On a device backend every row is one work item and the
// partner's share is added atomically (the sum order then varies from run to run). No
// per-pair force is stored: StoredPairForce rebuilds it from the history the step left,
// for the layer sampler, the health check and tests. Equations: docs/physics.md. Design
// and measurements: docs/performance.md, "Pair forces without a gather".
//
// Variants chosen once per launch, not per pair: with one system in the state, its
// parameters and the contact law are captured by value instead of being read through
// params(sys(i)) for every row. The kernel variants of kernels/contact/variant.hpp
// (frictionless without angular work, monodisperse with launch-constant R_i + R_j and
// m_eff) are template parameters too.
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <type_traits>

#include "kernels/contact/detail/pair_batch.hpp"
#include "kernels/contact/variant.hpp"
#include "kernels/integrate/verlet.hpp"
#include "kernels/launch.hpp"
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/neighbor/row_schedule.hpp"
#include "kernels/state/state.hpp"

namespace tremor {

namespace detail {

template <class View>
KOKKOS_FORCEINLINE_FUNCTION void put3(const View& v, int i, const Vec3& a) {
  v(i, 0) = a.x;
  v(i, 1) = a.y;
  v(i, 2) = a.z;
}
template <class View>
KOKKOS_FORCEINLINE_FUNCTION Vec3 get3(const View& v, int i) {
  return {v(i, 0), v(i, 1), v(i, 2)};
}

// Device backends add the partner's share atomically; host backends follow a RowSchedule.
inline constexpr bool atomic_pair_scatter = !std::is_same<MemSpace, HostSpace>::value;

template <bool Atomic>
KOKKOS_FORCEINLINE_FUNCTION void add3(const DeviceView<double* [3]>& v, int i, const Vec3& a) {
  if constexpr (Atomic) {
    Kokkos::atomic_add(&v(i, 0), a.x);
    Kokkos::atomic_add(&v(i, 1), a.y);
    Kokkos::atomic_add(&v(i, 2), a.z);
  } else {
    v(i, 0) += a.x;
    v(i, 1) += a.y;
    v(i, 2) += a.z;
  }
}

// Work item of the scheduled (host) launch: one slab of the RowSchedule.
struct ScheduledRows {};

// One row of the half list per call: grain i and its partners. OneSystem: every grain
// belongs to system 0, whose parameters are `one` (a copy of state.params_host(0)).
// Variant: a KernelVariant (kernels/contact/variant.hpp); the monodisperse one needs
// OneSystem. Atomic: the partner's share (and the row's own) is added atomically.
template <class Variant, bool OneSystem, bool Atomic>
struct PairForceKernel {
  using Law = typename Variant::law;
  static constexpr bool angular = Variant::angular;
  static constexpr bool monodisperse = Variant::monodisperse;
  static_assert(OneSystem || !monodisperse, "the monodisperse variant is for one system");

  DeviceView<double* [3]> x, pv, prw;  // positions, predicted v and R w (PredictedVelocities)
  DeviceView<double* [3]> f, t;        // grain forces and torques, zero before the launch
  DeviceView<double*> rad, inv_m;
  DeviceView<int*> sys;
  DeviceView<SystemParams*> params;
  DeviceView<int*> row_offset, first, second;
  DeviceView<double* [3]> shear;
  DeviceView<std::uint8_t*> active;
  DeviceView<int*> phase_items, item_offset, rows;  // RowSchedule (host launches)
  double one_L = 0, one_dt = 0;
  Law one_law{};
  UniformPairs uniform;  // monodisperse only

  // Host backends evaluate the scheduled rows in vectorised batches
  // (kernels/contact/detail/pair_batch.hpp); a device runs the scheduled rows one by one.
  static constexpr bool host_batches = std::is_same<MemSpace, HostSpace>::value;
  bool batched = true;  // false: the scalar rows on a host too (tests compare the two)
  // Near pairs (ContactList::NearPairs): none, build them in this walk, or walk them alone.
  enum class NearMode { none, build, use };
  NearMode near_mode = NearMode::none;
  double near_skin = 0;
  int* near_pairs = nullptr;
  const int* near_begin = nullptr;
  int* near_end = nullptr;

  KOKKOS_FORCEINLINE_FUNCTION void operator()(ScheduledRows, int k) const {
    const int item = phase_items(k);
    const int end = item_offset(item + 1);
    if constexpr (host_batches) {
      if (batched) {
        if (near_mode == NearMode::use) {
          near_rows(item);
        } else if (near_mode == NearMode::build) {
          batched_rows<true>(item_offset(item), end, item);
        } else {
          batched_rows<false>(item_offset(item), end, item);
        }
        return;
      }
    }
    for (int r = item_offset(item); r < end; ++r) (*this)(rows(r));
  }

  KOKKOS_FORCEINLINE_FUNCTION void operator()(int i) const {
    const int begin = row_offset(i), end = row_offset(i + 1);
    if (begin == end) return;
    if constexpr (OneSystem) {
      row(i, begin, end, one_L, one_dt, one_law);
    } else {
      const SystemParams& sp = params(sys(i));
      row(i, begin, end, sp.L, sp.dt, Law{sp.contact});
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

  // R_i + R_j of listed pair (i, j); ri: R_i (the general variant; the monodisperse one
  // looks up the pair's class).
  KOKKOS_FORCEINLINE_FUNCTION double radius_sum(int i, double ri, int j, const double* __restrict radp) const {
    if constexpr (monodisperse) {
      return uniform.radsum(i, j);
    } else {
      return ri + radp[j];
    }
  }

  // Writes listed pair p = (i, j), x_i - x_j = delta, into batch slot n (after flush()
  // evaluated and scattered a full batch), which only a touching pair keeps: no branch on
  // contact (a third of the listed pairs touch, in no pattern a predictor could learn). A pair that came apart (active 1, touch 0: the one
  // case was > touch) forgets its history. Rare, so a well-predicted branch; written as one
  // comparison because GCC compiled `!touch & active` as a branch on the active flag first,
  // which is as unpredictable as the contact test.
  template <class Flush>
  KOKKOS_FORCEINLINE_FUNCTION static void queue_pair(PairBatch& b, int& n, const Flush& flush, int i, int j, int p,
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
  template <bool BuildNear>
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
      double ri = 0;  // the general variant's R_i
      if constexpr (!monodisperse) ri = radp[i];
      for (int p = begin; p < end; ++p) {
        const int j = second_p[p];
        const Vec3 delta = pair_separation(xi, row3(xp, j), L);
        const double rsq = norm2(delta);
        const double radsum = radius_sum(i, ri, j, radp);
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
      const Vec3 delta = pair_separation(row3(xp, i), row3(xp, j), L);
      const double rsq = norm2(delta);
      const double radsum = radius_sum(i, monodisperse ? 0.0 : radp[i], j, radp);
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
  KOKKOS_FORCEINLINE_FUNCTION void add_row_sums(PairBatch::Index row, const Vec3& sf, const Vec3& stt) const {
    if (row < 0) return;
    add_row3(f.data(), row, sf);
    if constexpr (angular) {
      const double ri = monodisperse ? uniform.radius(row) : rad.data()[row];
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
  TREMOR_NOINLINE void flush_batch(const PairArrays& a, const Law& law, double dt, PairBatch& b,
                                   RowSums& sums) const {
    evaluate_pair_batch<Variant>(a, law, dt, uniform, b);
    scatter_batch(b, sums);
  }

  KOKKOS_FORCEINLINE_FUNCTION void row(int i, int begin, int end, double L, double dt, const Law& law) const {
    // Grain i is loaded once for its whole row.
    const Vec3 xi = get3(x, i), vi = get3(pv, i);
    Vec3 rwi;
    if constexpr (angular) rwi = get3(prw, i);
    double ri = 0, imi = 0;
    if constexpr (monodisperse) {
      ri = uniform.radius(i);
    } else {
      ri = rad(i);
      imi = inv_m(i);
    }
    Vec3 fi, tti;  // sums over the row: force on i, and of n x F_t
    for (int p = begin; p < end; ++p) {
      const int j = second(p);
      const Vec3 delta = pair_separation(xi, get3(x, j), L);
      const double rsq = norm2(delta);
      double radsum, rj;
      if constexpr (monodisperse) {
        radsum = uniform.radsum(i, j);
        rj = uniform.radius(j);
      } else {
        rj = rad(j);
        radsum = ri + rj;
      }
      if (rsq >= radsum * radsum) {
        // Apart: the history is forgotten and the pair contributes nothing. Its history is
        // already zero unless it touched (or was written) since the last evaluation.
        // (Without angular work the history is still cleared, rarely, so that it and a
        // checkpoint read as in the general path.)
        if (active(p)) {
          put3(shear, p, Vec3{});
          active(p) = 0;
        }
        continue;
      }
      // Damping and sliding use the velocities predicted at the force's time level,
      // v(t+dt) ~ v(t+dt/2) + dt/2 F(t)/m (F still holds the previous step's forces):
      // the half-step velocity alone errs in e_n by O(dt/t_c), ~1.5% at dt = t_c/50.
      // They are computed once per grain (kernels/integrate/verlet.hpp, PredictedVelocities).
      const Vec3 vrel = vi - get3(pv, j);
      // Without angular work the law is frictionless and reads neither R w nor the history.
      Vec3 wsum, h;
      if constexpr (angular) {
        wsum = rwi + get3(prw, j);
        h = get3(shear, p);
      }
      ContactForce c;
      if constexpr (monodisperse) {
        c = law.evaluate_damped(delta, rsq, radsum, vrel, wsum, uniform.eta(i, j), dt, h);
      } else {
        c = law.evaluate(delta, rsq, radsum, vrel, wsum, 1.0 / (imi + inv_m(j)), dt, h);
      }
      fi += c.force;
      add3<Atomic>(f, j, -c.force);
      if constexpr (angular) {
        put3(shear, p, h);
        tti += c.torque_term;
        add3<Atomic>(t, j, c.torque_term * (-rj));  // -R_j (n x F_t)
      }
      active(p) = 1;
    }
    add3<Atomic>(f, i, fi);
    if constexpr (angular) add3<Atomic>(t, i, tti * (-ri));  // -R_i (n x F_t)
  }
};

// Chooses the kernel's near mode (ContactList::NearPairs): walk the near pairs if no grain
// has moved near_skin/2 since they were found, else find them in this launch's walk.
// Returns whether they are built in this launch.
template <class Kernel>
bool prepare_near_pairs(const State& state, const ContactList& list, const RowSchedule& schedule, bool host_walk,
                        Kernel& k) {
  ContactList::NearPairs& nr = list.near;
  const double skin = nr.skin;
  if constexpr (!host_backend) {  // a device walks every listed pair
    return false;
  } else {
    if (!host_walk || skin <= 0) return false;
    const int n = state.grains.count;
    k.near_skin = skin;
    if (nr.valid && static_cast<int>(nr.x_ref.extent(0)) == n) {
      // (a NaN position rebuilds them, and the full walk passes its NaN on)
      const double* x = state.grains.position.data();
      const float* x0 = nr.x_ref.data();
      double largest = 0;
      step_reduce(
          "tremor::near_displacement", 0, (n + near_chunk - 1) / near_chunk,
          [=](int c, double& m) {
            const double d2 = largest_near_displacement_sq(x, x0, c * near_chunk, std::min(n, (c + 1) * near_chunk));
            if (!(d2 <= m)) m = d2;
          },
          Kokkos::Max<double>(largest));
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
}

// After a near build: the reference positions (as float, with their rounding taken off the
// bound) and the bound.
template <class Kernel>
void finish_near_pairs(const State& state, const ContactList& list, const Kernel& k) {
  if constexpr (host_backend) {
    const double skin = k.near_skin;
    ContactList::NearPairs& nr = list.near;
    const int n = state.grains.count;
    const double* x = state.grains.position.data();
    float* x0 = nr.x_ref.data();
    double largest = 0;
    step_reduce(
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
}

template <class Variant, bool OneSystem, bool Atomic>
void launch_pair_forces(const State& state, ContactList& list, const RowSchedule& schedule,
                        const PredictedVelocities& pred, const UniformGrains& uniform, bool batched) {
  using Law = typename Variant::law;
  const Grains& g = state.grains;
  PairForceKernel<Variant, OneSystem, Atomic> k;
  k.batched = batched;
  k.x = g.position;
  k.pv = pred.v;
  k.prw = pred.rw;
  k.f = g.force;
  k.t = g.torque;
  k.rad = g.radius;
  k.inv_m = g.inv_mass;
  k.sys = g.system;
  k.params = state.params;
  k.row_offset = list.row_offset;
  k.first = list.first;
  k.second = list.second;
  k.shear = list.shear;
  k.active = list.active;
  k.phase_items = schedule.phase_items;
  k.item_offset = schedule.item_offset;
  k.rows = schedule.rows;
  if constexpr (OneSystem) {
    const SystemParams& sp = state.params_host(0);
    k.one_L = sp.L;
    k.one_dt = sp.dt;
    k.one_law = Law{sp.contact};
  }
  if constexpr (Variant::monodisperse) {
    // The same expressions as the general path's, so the constants are bit for bit the
    // values it computes per pair (the wall grains' inverse mass is 0).
    const double r = uniform.free_radius, im = uniform.free_inv_mass;
    UniformPairs& u = k.uniform;
    u.wall_end = uniform.wall_end;
    u.free_radius = r;
    u.wall_radius = uniform.wall_radius;
    u.radsum_free = r + r;
    u.radsum_wall = uniform.wall_radius + r;
    u.eta_free = k.one_law.normal_damping(1.0 / (im + im));
    u.eta_wall = k.one_law.normal_damping(1.0 / (0.0 + im));
  }
  if constexpr (Atomic) {
    Kokkos::parallel_for("tremor::pair_forces", Kokkos::RangePolicy<ExecSpace>(0, list.rows), k);
  } else {
    if (static_cast<int>(schedule.rows.extent(0)) != list.rows)
      throw std::runtime_error("compute_pair_forces: the row schedule does not match the contact list");
    const bool near_built = prepare_near_pairs(state, list, schedule, batched, k);
    using Policy = Kokkos::RangePolicy<ExecSpace, ScheduledRows>;
    if (ExecSpace().concurrency() == 1 || launch_inline()) {
      // One thread: the phases in order in one launch (the same order as below), on
      // Kokkos::Serial or inline (kernels/launch.hpp).
      step_for<ScheduledRows>("tremor::pair_forces", 0, schedule.items, k);
    } else {
      for (int q = 0; q < 3; ++q) {
        const int b = schedule.phase_offset[static_cast<std::size_t>(q)];
        const int e = schedule.phase_offset[static_cast<std::size_t>(q) + 1];
        if (e > b) Kokkos::parallel_for("tremor::pair_forces", Policy(b, e), k);
      }
    }
    if (near_built) finish_near_pairs(state, list, k);
  }
}

}  // namespace detail

// Adds every listed pair's contact force and torque to the grains' force and torque, which
// must be zero before (kick_drift_predict and compute_forces zero them).
// V is a KernelVariant (kernels/contact/variant.hpp) or a bare contact-law evaluator type
// constructible from HookeHistoryParams (e.g. HookeHistory<Damping::restitution>: the
// general kernels); the law is built from the system's parameters.
// Atomic: scatter with atomics (the device path; on a host backend only for tests).
// pred: the predicted velocities of the current state (kick_drift_predict or
// predict_velocities). uniform: the monodisperse variant's constants (ignored otherwise).
// batched = false (tests): a host backend runs the scheduled rows with the scalar row loop
// instead of the vectorised batches (the same sums, bit for bit).
template <class V, bool Atomic = detail::atomic_pair_scatter>
void compute_pair_forces(const State& state, ContactList& list, const RowSchedule& schedule,
                         const PredictedVelocities& pred, const UniformGrains& uniform = {}, bool batched = true) {
  using Variant = variant_of_t<V>;
  if constexpr (Variant::monodisperse) {
    if (state.systems != 1 || !uniform.uniform)
      throw std::runtime_error("compute_pair_forces: the monodisperse variant needs one system of uniform grains");
    detail::launch_pair_forces<Variant, true, Atomic>(state, list, schedule, pred, uniform, batched);
  } else if (state.systems == 1) {
    detail::launch_pair_forces<Variant, true, Atomic>(state, list, schedule, pred, uniform, batched);
  } else {
    detail::launch_pair_forces<Variant, false, Atomic>(state, list, schedule, pred, uniform, batched);
  }
}

// The force on `first` from `second` of pair p at the last evaluation (zero for a pair
// apart), rebuilt from the positions, the predicted velocities of that evaluation and the
// history it left (HookeHistory::force_from_history: bit for bit the step's force for a
// sticking contact, to rounding for a sliding one). Valid after a step or compute_forces
// until the state changes (Simulation::reorder permutes the predicted velocities along).
// Law: a contact law (HookeHistory<Mode, Friction>); parameters per system.
template <class Law>
struct StoredPairForce {
  DeviceView<double* [3]> x, pv, prw, shear;
  DeviceView<double*> rad, inv_m;
  DeviceView<int*> first, second, sys;
  DeviceView<SystemParams*> params;

  StoredPairForce(const State& state, const ContactList& list, const PredictedVelocities& pred)
      : x(state.grains.position), pv(pred.v), prw(pred.rw), shear(list.shear), rad(state.grains.radius),
        inv_m(state.grains.inv_mass), first(list.first), second(list.second), sys(state.grains.system),
        params(state.params) {}

  KOKKOS_INLINE_FUNCTION Vec3 operator()(int p) const {
    const int i = first(p), j = second(p);
    const SystemParams& sp = params(sys(i));
    const double L = sp.L;
    const Vec3 delta = pair_separation(load3(x, i), load3(x, j), L);
    const double rsq = norm2(delta);
    const double radsum = rad(i) + rad(j);
    if (rsq >= radsum * radsum) return Vec3{};
    const Law law{sp.contact};
    Vec3 wsum;  // the frictionless variant predicts no R w
    if constexpr (Law::friction) wsum = load3(prw, i) + load3(prw, j);
    return law.force_from_history(delta, rsq, radsum, load3(pv, i) - load3(pv, j), wsum,
                                  law.normal_damping(1.0 / (inv_m(i) + inv_m(j))), load3(shear, p));
  }
};

// Every pair's StoredPairForce, in a new view of list.pairs rows.
template <class Law>
DeviceView<double* [3]> stored_pair_forces(const State& state, const ContactList& list,
                                           const PredictedVelocities& pred) {
  DeviceView<double* [3]> out("stored_pair_forces", list.pairs);
  const StoredPairForce<Law> force(state, list, pred);
  Kokkos::parallel_for(
      "tremor::stored_pair_forces", Kokkos::RangePolicy<ExecSpace>(0, list.pairs),
      KOKKOS_LAMBDA(int p) { store3(out, p, force(p)); });
  return out;
}

// Zero force (and with Angular, torque) of every grain, before the pair kernel adds to them.
template <bool Angular = true>
void zero_forces(const State& state) {
  detail::fill_view(state.grains.force, 0.0);
  if constexpr (Angular) detail::fill_view(state.grains.torque, 0.0);
}

namespace detail {
// Body forces (gravity, preparation drag) added to the free grains' contact forces; with
// Kick, the free grains then get the second half-kick with the new force and torque (what
// integrate_second_half does, fused into the same pass). Wall grains keep their contact
// force (reduce_wall_forces sums it). Angular = false (frictionless variant): no torque is
// read and omega gets no kick.
template <bool Kick, bool Angular>
void finish(const State& state) {
  if constexpr (std::is_same<MemSpace, HostSpace>::value) {
    // Host backends: the free grains as SIMD loops over their blocks
    // (kernels/integrate/detail/free_grains.hpp, the same expressions).
    const FreeGrainArrays a = free_grain_arrays(state, nullptr, DeviceView<double* [3]>());
    max_over_free_chunks(state, "tremor::finish_free_grains", [=](const SystemParams& sp, int b, int e) {
      finish_free_grains<Kick, Angular>(a, b, e, sp);
      return 0.0;
    });
    return;
  }
  const Grains& g = state.grains;
  auto f = g.force, t = g.torque, v = g.velocity, w = g.omega;
  auto mass = g.mass, inv_m = g.inv_mass, inv_i = g.inv_inertia;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  // Plain `if` on the template flags inside the lambda (the constant branch folds away):
  // CUDA's extended lambdas cannot first-capture a variable inside `if constexpr`.
  Kokkos::parallel_for(
      "tremor::finish_forces", Kokkos::RangePolicy<ExecSpace>(0, g.count), KOKKOS_LAMBDA(int i) {
        if (type(i) != free_grain) return;
        const SystemParams& sp = params(sys(i));
        const double m = mass(i);
        const Vec3 vi = get3(v, i);
        const Vec3 fi = get3(f, i) + (Vec3{sp.gravity[0], sp.gravity[1], sp.gravity[2]} * m - vi * (sp.drag * m));
        put3(f, i, fi);
        if (Kick) {
          const double hm = 0.5 * sp.dt * inv_m(i);
          put3(v, i, vi + fi * hm);
          if (Angular) {
            const double hi = 0.5 * sp.dt * inv_i(i);
            put3(w, i, get3(w, i) + get3(t, i) * hi);
          }
        }
      });
}
}  // namespace detail

// Body forces (gravity, preparation drag) on the free grains, added to their contact forces.
template <bool Angular = true>
void finish_forces(const State& state) {
  detail::finish<false, Angular>(state);
}

// finish_forces, then the second half-kick of the free grains (integrate_second_half).
template <bool Angular = true>
void finish_forces_and_kick(const State& state) {
  detail::finish<true, Angular>(state);
}

}  // namespace tremor
