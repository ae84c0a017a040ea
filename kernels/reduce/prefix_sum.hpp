#pragma once
// Exclusive prefix sum of n counts into offsets (CSR row starts): offsets(i) = sum of
// counts(0..i-1) for i = 0..n, so offsets(n) is the total, which is returned. counts and
// offsets may be the same view: each index reads its count before it writes its offset,
// and a scan's final pass runs after its counting pass.
#include <Kokkos_Core.hpp>

#include "kernels/launch.hpp"
#include "kernels/types.hpp"

namespace tremor::detail {

template <class Set>
int exclusive_prefix_sum(const char* label, const DeviceView<int*>& counts, const DeviceView<int*>& offsets, int n) {
  return step_scan<Set>(
      label, n + 1, KOKKOS_LAMBDA(int i, int& run, bool final) {
        const int c = i < n ? counts(i) : 0;
        if (final) offsets(i) = run;
        run += c;
      });
}

}  // namespace tremor::detail
