#pragma once
// Whole-system diagnostics for the thermo time series (thermo steps only).
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/sample/sample_data.hpp"
#include "kernels/state/state.hpp"

namespace tremor {

// Over the grains [grain_begin, grain_end) and the pairs [pair_begin, pair_end); the
// defaults (end < 0) take every grain and pair. One system of an ensemble is its grain
// block and the rows of those grains. Space: the execution space of the reductions.
template <class Space = ExecSpace>
ThermoSums thermo_sums(const State& state, const ContactList& list, int grain_begin = 0, int grain_end = -1,
                       int pair_begin = 0, int pair_end = -1) {
  const Grains& g = state.grains;
  if (grain_end < 0) grain_end = g.count;
  if (pair_end < 0) pair_end = list.pairs;
  auto v = g.velocity, w = g.omega, x = g.position;
  auto mass = g.mass, inv_i = g.inv_inertia, rad = g.radius;
  auto type = g.type, sys = g.system;
  auto params = state.params;
  ThermoSums out;
  Kokkos::parallel_reduce(
      "tremor::ke_translational", Kokkos::RangePolicy<Space>(grain_begin, grain_end),
      KOKKOS_LAMBDA(int i, double& acc) {
        if (type(i) == free_grain) acc += 0.5 * mass(i) * norm2(load3(v, i));
      },
      out.ke_translational);
  Kokkos::parallel_reduce(
      "tremor::ke_rotational", Kokkos::RangePolicy<Space>(grain_begin, grain_end),
      KOKKOS_LAMBDA(int i, double& acc) {
        if (type(i) == free_grain) acc += 0.5 * norm2(load3(w, i)) / inv_i(i);
      },
      out.ke_rotational);
  auto first = list.first, second = list.second;
  Kokkos::parallel_reduce(
      "tremor::contact_count", Kokkos::RangePolicy<Space>(pair_begin, pair_end),
      KOKKOS_LAMBDA(int p, long& acc) {
        const int i = first(p), j = second(p);
        const double L = params(sys(i)).L;
        const Vec3 d{minimum_image(x(i, 0) - x(j, 0), L), minimum_image(x(i, 1) - x(j, 1), L), x(i, 2) - x(j, 2)};
        const double rs = rad(i) + rad(j);
        if (norm2(d) < rs * rs) ++acc;
      },
      out.contacts);
  Kokkos::parallel_reduce(
      "tremor::max_overlap", Kokkos::RangePolicy<Space>(pair_begin, pair_end),
      KOKKOS_LAMBDA(int p, double& acc) {
        const int i = first(p), j = second(p);
        const double L = params(sys(i)).L;
        const Vec3 d{minimum_image(x(i, 0) - x(j, 0), L), minimum_image(x(i, 1) - x(j, 1), L), x(i, 2) - x(j, 2)};
        const double rs = rad(i) + rad(j);
        const double overlap = (rs - math::sqrt(norm2(d))) / rs;
        if (overlap > acc) acc = overlap;
      },
      Kokkos::Max<double>(out.max_overlap));
  if (out.max_overlap < 0) out.max_overlap = 0;
  return out;
}

}  // namespace tremor
