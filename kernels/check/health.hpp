#pragma once
// The run-time health check (docs/robustness.md): counts of grains and contacts in a state
// that no correct run produces. Two Kokkos reductions, one over the grains and one over the
// candidate pairs; the engine runs them at every output event (before any row is written)
// and identifies the offending grains on the host only when a count is not zero.
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/reduce/array_reduce.hpp"
#include "kernels/state/state.hpp"
#include "kernels/state/system_slice.hpp"

namespace tremor {

struct HealthLimits {
  double max_overlap = 0.1;  // largest overlap allowed, as a fraction of the pair's mean diameter
};

struct HealthCounts {
  double non_finite = 0;   // grains with a non-finite position, velocity, angular velocity, force or torque
  double outside = 0;      // free grains whose centre is not between the wall-grain centres of their system
  double overlapping = 0;  // pairs overlapping by more than HealthLimits::max_overlap
  double max_overlap = 0;  // largest overlap / mean diameter of any pair (0 if none touch)

  bool ok() const { return non_finite == 0 && outside == 0 && overlapping == 0; }
};

namespace detail {

// |x| <= DBL_MAX is false for NaN and for +-inf: no isfinite needed on the device.
KOKKOS_INLINE_FUNCTION bool finite3(const DeviceView<double* [3]>& v, int i) {
  constexpr double big = 1.7976931348623157e308;
  return math::fabs(v(i, 0)) <= big && math::fabs(v(i, 1)) <= big && math::fabs(v(i, 2)) <= big;
}

namespace health_fields {
inline constexpr int non_finite = 0, outside = 1, grain_fields = 2;
inline constexpr int overlapping = 0, pair_fields = 1;
}  // namespace health_fields

struct GrainHealth : ArrayReduce {
  Grains g;
  DeviceView<WallState*> walls;

  KOKKOS_INLINE_FUNCTION void operator()(int i, double* sums) const {
    const bool finite = finite3(g.position, i) && finite3(g.velocity, i) && finite3(g.omega, i) &&
                        finite3(g.force, i) && finite3(g.torque, i);
    if (!finite) sums[health_fields::non_finite] += 1;
    if (g.type(i) != free_grain) return;
    const WallState& w = walls(g.system(i));
    const double z = g.position(i, 2);
    if (!(z > w.z_bottom && z < w.z_top)) sums[health_fields::outside] += 1;
  }
};

struct PairHealth : ArrayReduce {
  DeviceView<double* [3]> x;
  DeviceView<double*> radius;
  DeviceView<int*> first, second;
  DeviceView<SystemParams*> params;
  DeviceView<int*> system;
  double max_overlap = 0.1;

  // Overlap / mean diameter of pair p (<= 0 when apart).
  KOKKOS_INLINE_FUNCTION double overlap_fraction(int p) const {
    const int i = first(p), j = second(p);
    const double L = params(system(i)).L;
    const double dx = minimum_image(x(i, 0) - x(j, 0), L), dy = minimum_image(x(i, 1) - x(j, 1), L),
                 dz = x(i, 2) - x(j, 2);
    const double rs = radius(i) + radius(j);
    return (rs - math::sqrt(dx * dx + dy * dy + dz * dz)) / rs;  // (R_i + R_j - r) / (2 mean R)
  }

  KOKKOS_INLINE_FUNCTION void operator()(int p, double* sums) const {
    // A NaN overlap is not counted here: its grains are counted as non-finite.
    if (overlap_fraction(p) > max_overlap) sums[health_fields::overlapping] += 1;
  }
};

}  // namespace detail

// Counts of the grains and candidate pairs of one system (positions as they are now, walls
// of each grain's system from state.walls).
// Space: the execution space of the reductions (a kernel set's).
template <class Space = ExecSpace>
HealthCounts check_health(const State& state, const ContactList& contacts, const HealthLimits& limits,
                          const SystemSlice& slice) {
  namespace hf = detail::health_fields;
  HealthCounts out;
  {
    detail::GrainHealth f;
    f.value_count = hf::grain_fields;
    f.g = state.grains;
    f.walls = state.walls;
    double sums[hf::grain_fields] = {0, 0};
    Kokkos::parallel_reduce("tremor::grain_health", Kokkos::RangePolicy<Space>(slice.grain_begin, slice.grain_end), f,
                            sums);
    out.non_finite = sums[hf::non_finite];
    out.outside = sums[hf::outside];
  }
  if (slice.pairs() > 0) {
    detail::PairHealth f;
    f.value_count = hf::pair_fields;
    f.x = state.grains.position;
    f.radius = state.grains.radius;
    f.first = contacts.first;
    f.second = contacts.second;
    f.params = state.params;
    f.system = state.grains.system;
    f.max_overlap = limits.max_overlap;
    double sums[hf::pair_fields] = {0};
    Kokkos::parallel_reduce("tremor::pair_health", Kokkos::RangePolicy<Space>(slice.pair_begin, slice.pair_end), f,
                            sums);
    out.overlapping = sums[hf::overlapping];
    double largest = 0;
    Kokkos::parallel_reduce(
        "tremor::max_overlap", Kokkos::RangePolicy<Space>(slice.pair_begin, slice.pair_end),
        KOKKOS_LAMBDA(int p, double& m) {
          const double o = f.overlap_fraction(p);
          if (o > m) m = o;
        },
        Kokkos::Max<double>(largest));
    out.max_overlap = largest > 0 ? largest : 0;
  }
  return out;
}

// The same for a one-system state: every grain and pair.
template <class Space = ExecSpace>
HealthCounts check_health(const State& state, const ContactList& contacts, const HealthLimits& limits) {
  return check_health<Space>(state, contacts, limits, whole_slice(state, contacts));
}

}  // namespace tremor
