#pragma once
// Kernel sets: which form of the step's kernels runs, and on which execution space. Every
// kernel of the step takes its set as a type (a tag argument or a template parameter), as
// Cabana and ArborX take an execution space, so one source serves every backend:
//  - Portable<Space>: the form a GPU runs, on Kokkos::Serial, Kokkos::OpenMP or Kokkos::Cuda.
//    Kokkos launches on Space; each row of the pair list is one work item whose partner's
//    share is added atomically (plainly on Serial, where one thread runs every item).
//  - HostTuned (host builds only): the forms tuned for a CPU core: the row schedule, SIMD
//    pair batches and near pairs in the pair stage, SIMD loops for the per-grain passes, the
//    walls' per-system work in the calling thread, and launches on Kokkos::Serial for a pool
//    of one thread or inline in a SimulationBatch work item (kernels/launch.hpp).
// Where the two differ, the host-tuned form is an overload on HostTuned next to the portable
// one; both call the same inline functions for the arithmetic (e.g.
// kernels/integrate/verlet_terms.hpp), so they cannot drift apart. with_kernel_set() below is
// the one place where a run-time choice becomes a set. docs/gpu.md: the portable path.
#include <stdexcept>
#include <string>
#include <type_traits>

#include "kernels/types.hpp"

namespace tremor {

template <class Space>
struct Portable {
  using execution_space = Space;
  using memory_space = typename Space::memory_space;
  static constexpr bool host_tuned = false;
#if defined(KOKKOS_ENABLE_SERIAL)
  // One thread runs every work item on Serial: plain adds, in row order.
  static constexpr bool atomic_scatter = !std::is_same<Space, Kokkos::Serial>::value;
#else
  static constexpr bool atomic_scatter = true;
#endif
  static_assert(std::is_same<memory_space, MemSpace>::value,
                "the state lives in MemSpace: a kernel set launches where that memory is");
};

struct HostTuned {
  // Launches go to Kokkos::Serial for a pool of one thread (kernels/launch.hpp).
  using execution_space = Kokkos::DefaultHostExecutionSpace;
  using memory_space = HostSpace;
  static constexpr bool host_tuned = true;
  static constexpr bool atomic_scatter = false;
};

// Whether this build can run the host-tuned kernels (its state is in host memory).
inline constexpr bool host_tuned_kernels_available = std::is_same<MemSpace, HostSpace>::value;

// The run-time names of the sets (`--kernels host|portable`).
enum class KernelSetName { host, portable };

inline const char* kernel_set_label(KernelSetName k) { return k == KernelSetName::host ? "host" : "portable"; }

// "host" or "portable"; throws std::invalid_argument otherwise.
inline KernelSetName parse_kernel_set(const std::string& s) {
  if (s == "host") return KernelSetName::host;
  if (s == "portable") return KernelSetName::portable;
  throw std::invalid_argument("kernels = '" + s + "': must be 'host' or 'portable'");
}

// The set a run gets without a choice: host on host backends, portable on a device.
inline KernelSetName default_kernel_set() {
  return host_tuned_kernels_available ? KernelSetName::host : KernelSetName::portable;
}

// Throws std::invalid_argument (naming the flag) where the build cannot run `k`.
inline void check_kernel_set_available(KernelSetName k) {
  if (k == KernelSetName::host && !host_tuned_kernels_available)
    throw std::invalid_argument(std::string("--kernels host: this build runs on a device backend (") +
                                ExecSpace::name() + "), which has the portable kernels only");
}

template <class T>
struct TypeTag {
  using type = T;
};

// Calls f(TypeTag<Set>{}) for the named set: HostTuned, or Portable on the build's default
// execution space, on Kokkos::Serial where that is a host pool of one thread (an OpenMP
// launch costs more than Serial's, and one thread gains nothing from it; kernels/launch.hpp).
template <class F>
decltype(auto) with_kernel_set(KernelSetName k, F&& f) {
  check_kernel_set_available(k);
  if constexpr (host_tuned_kernels_available) {
    if (k == KernelSetName::host) return f(TypeTag<HostTuned>{});
#if defined(KOKKOS_ENABLE_SERIAL)
    if constexpr (!std::is_same<ExecSpace, Kokkos::Serial>::value) {
      if (ExecSpace().concurrency() == 1) return f(TypeTag<Portable<Kokkos::Serial>>{});
    }
#endif
  }
  return f(TypeTag<Portable<ExecSpace>>{});
}

// The execution space name of the set with_kernel_set(k) picks ("Serial", "OpenMP", "Cuda").
inline std::string kernel_set_space(KernelSetName k) {
  return with_kernel_set(k, [](auto tag) -> std::string {
    using Set = typename decltype(tag)::type;
    if constexpr (Set::host_tuned) {
      return ExecSpace().concurrency() == 1 ? "Serial" : ExecSpace::name();
    } else {
      return Set::execution_space::name();
    }
  });
}

}  // namespace tremor
