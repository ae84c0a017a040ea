#pragma once
// Execution/memory spaces and a small 3-vector usable on host and device.
#include <Kokkos_Core.hpp>
#include <cmath>
#include <utility>

#include "kernels/constants.hpp"

namespace tremor {

// Device-callable math: Kokkos 3.x keeps it in Kokkos::Experimental, 4.x in Kokkos.
namespace math {
#if KOKKOS_VERSION >= 40000
using Kokkos::cos;
using Kokkos::fabs;
using Kokkos::floor;
using Kokkos::sin;
using Kokkos::sqrt;
#else
using Kokkos::Experimental::cos;
using Kokkos::Experimental::fabs;
using Kokkos::Experimental::floor;
using Kokkos::Experimental::sin;
using Kokkos::Experimental::sqrt;
#endif
}  // namespace math

// The build's default execution space and its memory, where the State lives. Kernels take
// the space they launch on from their kernel set (kernels/kernel_set.hpp).
using ExecSpace = Kokkos::DefaultExecutionSpace;
using MemSpace = ExecSpace::memory_space;
using HostSpace = Kokkos::HostSpace;

template <class DataType>
using DeviceView = Kokkos::View<DataType, MemSpace>;

// The type of create_mirror_view(v) for a view type V (View::HostMirror in Kokkos 3.4 and 4,
// host_mirror_type in 5).
template <class V>
using HostMirrorOf = decltype(Kokkos::create_mirror_view(std::declval<const V&>()));

struct Vec3 {
  double x = 0, y = 0, z = 0;

  Vec3() = default;  // a defaulted constructor is host and device already (nvcc warns on the macro)
  KOKKOS_INLINE_FUNCTION Vec3(double x_, double y_, double z_) : x(x_), y(y_), z(z_) {}

  KOKKOS_INLINE_FUNCTION Vec3 operator+(const Vec3& o) const { return {x + o.x, y + o.y, z + o.z}; }
  KOKKOS_INLINE_FUNCTION Vec3 operator-(const Vec3& o) const { return {x - o.x, y - o.y, z - o.z}; }
  KOKKOS_INLINE_FUNCTION Vec3 operator-() const { return {-x, -y, -z}; }
  KOKKOS_INLINE_FUNCTION Vec3 operator*(double s) const { return {x * s, y * s, z * s}; }
  KOKKOS_INLINE_FUNCTION Vec3& operator+=(const Vec3& o) {
    x += o.x;
    y += o.y;
    z += o.z;
    return *this;
  }
  KOKKOS_INLINE_FUNCTION Vec3& operator-=(const Vec3& o) {
    x -= o.x;
    y -= o.y;
    z -= o.z;
    return *this;
  }
};

KOKKOS_INLINE_FUNCTION Vec3 operator*(double s, const Vec3& v) { return v * s; }
KOKKOS_INLINE_FUNCTION double dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
KOKKOS_INLINE_FUNCTION Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
KOKKOS_INLINE_FUNCTION double norm2(const Vec3& a) { return dot(a, a); }

// Row access helpers for Views of shape [n][3].
template <class View>
KOKKOS_INLINE_FUNCTION Vec3 load3(const View& v, int i) {
  return {v(i, 0), v(i, 1), v(i, 2)};
}
template <class View>
KOKKOS_INLINE_FUNCTION void store3(const View& v, int i, const Vec3& a) {
  v(i, 0) = a.x;
  v(i, 1) = a.y;
  v(i, 2) = a.z;
}

}  // namespace tremor
