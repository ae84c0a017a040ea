#pragma once
// How the step's kernels are launched, per kernel set (kernels/kernel_set.hpp).
//
// Portable<Space>: every launch is a Kokkos launch on Space.
//
// HostTuned: an OpenMP launch costs about 1.3 us with a pool of one thread and 3.6 us with
// two on the 2-core machine (the fork and join of the parallel region, even for one thread),
// while a step of the 1300-grain paper cell takes about 40 us with some ten launches. So:
//  - with a pool of one thread, the launches run on Kokkos::Serial, in the calling thread
//    (the same memory and the same order, so the same bits; 0.02 us a launch);
//  - inside an InlineLaunches scope they are plain loops in the calling thread, with no
//    Kokkos dispatch at all. SimulationBatch (src/engine/simulation_batch.hpp) uses it to
//    step whole systems in the work items of one launch over the systems: Kokkos 3.4 refuses
//    a reduction or scan dispatched from inside a parallel region, and Kokkos::Serial's
//    reductions share one scratch buffer.
// Measurements: docs/performance.md, "Launch overhead" and "Batched ensembles".
#include <cstddef>
#include <string>
#include <type_traits>

#include "kernels/kernel_set.hpp"
#include "kernels/types.hpp"

namespace tremor {
namespace detail {

// The calling thread's InlineLaunches depth (host-tuned launches only).
inline thread_local int inline_launch_depth = 0;

// While one lives, this thread's host-tuned launches through step_for, step_reduce,
// step_scan, fill_view and copy_view run as plain loops in the thread. Same iteration order
// as Kokkos::Serial, so the same bits. Portable launches are not affected.
class InlineLaunches {
 public:
  InlineLaunches() { ++inline_launch_depth; }
  ~InlineLaunches() { --inline_launch_depth; }
  InlineLaunches(const InlineLaunches&) = delete;
  InlineLaunches& operator=(const InlineLaunches&) = delete;
};

inline bool launch_inline() { return host_tuned_kernels_available && inline_launch_depth > 0; }

// Where a host-tuned launch that is not inline goes: Kokkos::Serial for a pool of one thread.
inline bool launch_serially() {
#if defined(KOKKOS_ENABLE_SERIAL)
  if constexpr (!std::is_same<Kokkos::DefaultHostExecutionSpace, Kokkos::Serial>::value)
    return Kokkos::DefaultHostExecutionSpace().concurrency() == 1;
#endif
  return false;
}

template <class Space, class Tag>
using RangeOn =
    std::conditional_t<std::is_void<Tag>::value, Kokkos::RangePolicy<Space>, Kokkos::RangePolicy<Space, Tag>>;

template <class Tag, class Functor>
void inline_for(int begin, int end, const Functor& f) {
  for (int i = begin; i < end; ++i) {
    if constexpr (std::is_void<Tag>::value) {
      f(i);
    } else {
      f(Tag{}, i);
    }
  }
}

// Kokkos::parallel_for over [begin, end) (work tag Tag, or none) for kernel set Set.
template <class Set, class Tag = void, class Functor>
void step_for(const char* label, int begin, int end, const Functor& f) {
  if constexpr (Set::host_tuned) {
    if (launch_inline()) return inline_for<Tag>(begin, end, f);
#if defined(KOKKOS_ENABLE_SERIAL)
    if (launch_serially()) return Kokkos::parallel_for(label, RangeOn<Kokkos::Serial, Tag>(begin, end), f);
#endif
  }
  Kokkos::parallel_for(label, RangeOn<typename Set::execution_space, Tag>(begin, end), f);
}

// Kokkos::parallel_reduce over [begin, end) into a host reducer, likewise.
template <class Set, class Functor, class Reducer>
void step_reduce(const char* label, int begin, int end, const Functor& f, const Reducer& reducer) {
  if constexpr (Set::host_tuned) {
    if (launch_inline()) {
      typename Reducer::value_type value;
      reducer.init(value);
      for (int i = begin; i < end; ++i) f(i, value);
      reducer.reference() = value;
      return;
    }
#if defined(KOKKOS_ENABLE_SERIAL)
    if (launch_serially())
      return Kokkos::parallel_reduce(label, Kokkos::RangePolicy<Kokkos::Serial>(begin, end), f, reducer);
#endif
  }
  Kokkos::parallel_reduce(label, Kokkos::RangePolicy<typename Set::execution_space>(begin, end), f, reducer);
}

// Kokkos::parallel_scan over [0, n) with an int partial sum, f(i, partial, final); returns
// the total. Inline: one pass with final = true, as Kokkos::Serial runs it.
template <class Set, class Functor>
int step_scan(const char* label, int n, const Functor& f) {
  int total = 0;
  if constexpr (Set::host_tuned) {
    if (launch_inline()) {
      for (int i = 0; i < n; ++i) f(i, total, true);
      return total;
    }
  }
  Kokkos::parallel_scan(label, Kokkos::RangePolicy<typename Set::execution_space>(0, n), f, total);
  return total;
}

// Kokkos::deep_copy(space, view, value) and (space, dst, src) of contiguous views, as loops
// inside an InlineLaunches scope.
template <class Set, class View>
void fill_view(const View& view, const typename View::non_const_value_type& value) {
  if constexpr (Set::host_tuned) {
    if (launch_inline() && view.span_is_contiguous()) {
      auto* p = view.data();
      for (std::size_t k = 0, e = view.size(); k < e; ++k) p[k] = value;
      return;
    }
  }
  Kokkos::deep_copy(typename Set::execution_space(), view, value);
}
template <class Set, class Dst, class Src>
void copy_view(const Dst& dst, const Src& src) {
  if constexpr (Set::host_tuned) {
    if (launch_inline() && dst.span_is_contiguous() && src.span_is_contiguous() && dst.size() == src.size()) {
      auto* d = dst.data();
      const auto* s = src.data();
      for (std::size_t k = 0, e = dst.size(); k < e; ++k) d[k] = s[k];
      return;
    }
  }
  Kokkos::deep_copy(typename Set::execution_space(), dst, src);
}

// A new view of these extents, every element value-initialised (zero), as View(label,
// extents...) makes it. Inside an InlineLaunches scope it is allocated without Kokkos's
// initialising launch, which Kokkos 3.4 refuses in a thread of a parallel region ("with
// uninitialized execution space"), and zeroed by the calling thread instead.
template <class View, class... Extents>
View make_view(const std::string& label, Extents... extents) {
  if constexpr (std::is_same<typename View::memory_space, HostSpace>::value) {
    if (launch_inline()) {
      View v(Kokkos::view_alloc(Kokkos::WithoutInitializing, label), extents...);
      auto* p = v.data();
      for (std::size_t k = 0, e = v.size(); k < e; ++k) p[k] = typename View::non_const_value_type{};
      return v;
    }
  }
  return View(label, extents...);
}

}  // namespace detail
}  // namespace tremor
