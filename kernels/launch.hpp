#pragma once
// How the step's kernels are launched on host backends. An OpenMP launch costs about
// 1.3 us with a pool of one thread and 3.6 us with two on the 2-core machine (the fork and
// join of the parallel region, even for one thread), while a step of the 1300-grain paper
// cell takes about 65 us: its seven launches were some 15% of it. So, on host backends:
//  - with a pool of one thread, the step's kernels run on Kokkos::Serial, in the calling
//    thread (the same memory and the same order, so the same bits; 0.02 us a launch);
//  - the walls' per-system work (a few operations per system, kernels/walls/walls.hpp)
//    runs in the calling thread whatever the pool.
// Device backends launch on ExecSpace as always. Measurements: docs/performance.md,
// "Launch overhead".
#include <type_traits>

#include "kernels/types.hpp"

namespace tremor {
namespace detail {

inline constexpr bool host_backend = std::is_same<MemSpace, HostSpace>::value;

#if defined(KOKKOS_ENABLE_SERIAL)
inline constexpr bool serial_launches_possible = host_backend && !std::is_same<ExecSpace, Kokkos::Serial>::value;
#else
inline constexpr bool serial_launches_possible = false;
#endif

// Whether the step's kernels go to Kokkos::Serial: a host backend whose pool has one thread.
inline bool launch_serially() {
  if constexpr (serial_launches_possible) {
    return ExecSpace().concurrency() == 1;
  } else {
    return false;
  }
}

template <class Space, class Tag>
using RangeOn = std::conditional_t<std::is_void<Tag>::value, Kokkos::RangePolicy<Space>, Kokkos::RangePolicy<Space, Tag>>;

// Kokkos::parallel_for over [begin, end) (work tag Tag, or none), on Kokkos::Serial where
// launch_serially() says so.
template <class Tag = void, class Functor>
void step_for(const char* label, int begin, int end, const Functor& f) {
#if defined(KOKKOS_ENABLE_SERIAL)
  if constexpr (serial_launches_possible) {
    if (launch_serially()) {
      Kokkos::parallel_for(label, RangeOn<Kokkos::Serial, Tag>(begin, end), f);
      return;
    }
  }
#endif
  Kokkos::parallel_for(label, RangeOn<ExecSpace, Tag>(begin, end), f);
}

// Kokkos::parallel_reduce over [begin, end) into a host reducer, likewise.
template <class Functor, class Reducer>
void step_reduce(const char* label, int begin, int end, const Functor& f, const Reducer& reducer) {
#if defined(KOKKOS_ENABLE_SERIAL)
  if constexpr (serial_launches_possible) {
    if (launch_serially()) {
      Kokkos::parallel_reduce(label, Kokkos::RangePolicy<Kokkos::Serial>(begin, end), f, reducer);
      return;
    }
  }
#endif
  Kokkos::parallel_reduce(label, Kokkos::RangePolicy<ExecSpace>(begin, end), f, reducer);
}

}  // namespace detail
}  // namespace tremor
