#pragma once
// A Kokkos reducer over a fixed-length array of doubles (element-wise sum): the value type
// of the layer samples and of the health check. The summation order is fixed for a given
// backend and thread count, so results are deterministic.
#include <Kokkos_Core.hpp>

namespace tremor::detail {

struct ArrayReduce {
  using value_type = double[];
  unsigned value_count = 0;
  KOKKOS_INLINE_FUNCTION void init(double* v) const {
    for (unsigned k = 0; k < value_count; ++k) v[k] = 0;
  }
  KOKKOS_INLINE_FUNCTION void join(double* dst, const double* src) const {
    for (unsigned k = 0; k < value_count; ++k) dst[k] += src[k];
  }
#if KOKKOS_VERSION < 40000
  KOKKOS_INLINE_FUNCTION void join(volatile double* dst, const volatile double* src) const {
    // not `+=`: compound assignment to volatile is deprecated in C++20
    for (unsigned k = 0; k < value_count; ++k) dst[k] = dst[k] + src[k];
  }
#endif
};

}  // namespace tremor::detail
