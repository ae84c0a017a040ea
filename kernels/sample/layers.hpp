#pragma once
// Per-layer raw sums for the in-situ measurements (physics.md section 4; docs/physics.md).
// Layers of thickness h are fixed in the lab frame: layer k covers
// [z0 + offset + (k_min + k) h, z0 + offset + (k_min + k + 1) h), with z0 the mean
// bottom-wall surface and offset = sample.layer_offset (0.5 h centres layers on whole
// multiples of h); k_min is negative so that the wall grains' branch segments lie inside the
// layered range.
// One extra slot (index layers) holds the bulk sums over the whole system.
//
// Each pass is one Kokkos parallel_reduce over an array of (layers + 1) x fields doubles:
// the summation order is fixed for a given backend and thread count (no atomics).
#include "kernels/neighbor/contact_list.hpp"
#include "kernels/reduce/array_reduce.hpp"
#include "kernels/sample/sample_data.hpp"
#include "kernels/state/state.hpp"

namespace tremor {

// The lower edge of layer k, and the layer of height z: -1 for a non-finite z or one far
// outside the layers (no out-of-range int conversion).
KOKKOS_INLINE_FUNCTION double layer_lower(const LayerGeometry& geo, int k) {
  return geo.z0 + geo.offset + (geo.k_min + k) * geo.h;
}
KOKKOS_INLINE_FUNCTION int layer_index(const LayerGeometry& geo, double z) {
  const double k = math::floor((z - geo.z0 - geo.offset) / geo.h) - geo.k_min;
  return k >= 0 && k < 1e9 ? static_cast<int>(k) : -1;
}

namespace lf = layer_fields;

namespace detail {

KOKKOS_INLINE_FUNCTION void add_sym(double* out, double w, const Vec3& a, const Vec3& b) {
  out[0] += w * a.x * b.x;
  out[1] += w * a.y * b.y;
  out[2] += w * a.z * b.z;
  out[3] += w * 0.5 * (a.x * b.y + a.y * b.x);
  out[4] += w * 0.5 * (a.x * b.z + a.z * b.x);
  out[5] += w * 0.5 * (a.y * b.z + a.z * b.y);
}

// Volume of a sphere (centre zc, radius R) between z = a and z = b.
KOKKOS_INLINE_FUNCTION double sphere_slab_volume(double zc, double R, double a, double b) {
  const double lo = a > zc - R ? a : zc - R;
  const double hi = b < zc + R ? b : zc + R;
  if (hi <= lo) return 0;
  const double u = hi - zc, l = lo - zc;
  return pi * (R * R * (hi - lo) - (u * u * u - l * l * l) / 3.0);
}

// The layer slot of k (or -1 outside the layered range), then the bulk slot.
KOKKOS_INLINE_FUNCTION int slot_of(int pass, int k, int layers) {
  if (pass == 1) return layers;
  return k >= 0 && k < layers ? k : -1;
}

struct PairGeometry {
  Vec3 r;       // x_first - x_second (minimum image): branch from second to first
  double dist;  // |r|
  bool touching;
};

KOKKOS_INLINE_FUNCTION PairGeometry pair_geometry(const DeviceView<double* [3]>& x, const DeviceView<double*>& rad,
                                                  int i, int j, double L) {
  PairGeometry g;
  g.r = Vec3{minimum_image(x(i, 0) - x(j, 0), L), minimum_image(x(i, 1) - x(j, 1), L), x(i, 2) - x(j, 2)};
  const double rsq = norm2(g.r);
  const double rs = rad(i) + rad(j);
  g.touching = rsq < rs * rs;
  g.dist = math::sqrt(rsq);
  return g;
}

}  // namespace detail

struct GrainPass1 : detail::ArrayReduce {
  DeviceView<double*[3]> x, v;
  DeviceView<double*> rad, mass;
  DeviceView<int*> type;
  LayerGeometry geo;

  KOKKOS_INLINE_FUNCTION void operator()(int i, double* sums) const {
    if (type(i) != free_grain) return;
    const double m = mass(i), z = x(i, 2), R = rad(i);
    double* bulk = sums + geo.layers * lf::grain_pass1;
    const int k = layer_index(geo, z);
    for (int pass = 0; pass < 2; ++pass) {
      const int sl = detail::slot_of(pass, k, geo.layers);
      if (sl < 0) continue;
      double* slot = sums + sl * lf::grain_pass1;
      slot[lf::count] += 1;
      slot[lf::mass] += m;
      for (int a = 0; a < 3; ++a) slot[lf::momentum + a] += m * v(i, a);
    }
    bulk[lf::solid_volume] += 4.0 / 3.0 * pi * R * R * R;
    const int k_lo = layer_index(geo, z - R) < 0 ? 0 : layer_index(geo, z - R);
    const int k_hi = layer_index(geo, z + R) >= geo.layers ? geo.layers - 1 : layer_index(geo, z + R);
    for (int kk = k_lo; kk <= k_hi; ++kk)
      sums[kk * lf::grain_pass1 + lf::solid_volume] +=
          detail::sphere_slab_volume(z, R, layer_lower(geo, kk), layer_lower(geo, kk) + geo.h);
  }
};

struct GrainPass2 : detail::ArrayReduce {
  DeviceView<double*[3]> x, v;
  DeviceView<double*> mass;
  DeviceView<int*> type;
  DeviceView<double* [3]> mean_velocity;  // per slot (layers + 1)
  LayerGeometry geo;

  KOKKOS_INLINE_FUNCTION void operator()(int i, double* sums) const {
    if (type(i) != free_grain) return;
    const int k = layer_index(geo, x(i, 2));
    const double m = mass(i);
    for (int pass = 0; pass < 2; ++pass) {
      const int slot = detail::slot_of(pass, k, geo.layers);
      if (slot < 0) continue;
      const Vec3 dv = load3(v, i) - load3(mean_velocity, slot);
      double* s = sums + slot * lf::grain_pass2;
      detail::add_sym(s + lf::dvdv, 1.0, dv, dv);
      detail::add_sym(s + lf::m_dvdv, m, dv, dv);
    }
  }
};

// PairForce: p -> force on first from second (StoredPairForce, kernels/contact/pair_forces.hpp).
template <class PairForce>
struct PairPass1 : detail::ArrayReduce {
  DeviceView<double* [3]> x;
  DeviceView<double*> rad;
  DeviceView<int*> type;
  DeviceView<int*> first, second;
  PairForce force;
  LayerGeometry geo;
  double L = 1;

  explicit PairPass1(const PairForce& f) : force(f) {}

  KOKKOS_INLINE_FUNCTION void operator()(int p, double* sums) const {
    const int i = first(p), j = second(p);
    const detail::PairGeometry g = detail::pair_geometry(x, rad, i, j, L);
    if (!g.touching) return;
    const Vec3 F = force(p);
    const Vec3 n = g.r * (1.0 / g.dist);
    double rF_[9] = {g.r.x * F.x, g.r.x * F.y, g.r.x * F.z, g.r.y * F.x, g.r.y * F.y,
                     g.r.y * F.z, g.r.z * F.x, g.r.z * F.y, g.r.z * F.z};
    double* bulk = sums + geo.layers * lf::pair_pass1;
    for (int c = 0; c < 9; ++c) bulk[lf::rF + c] += rF_[c];
    // Branch segment from z_j to z_i shared among the layers it crosses by length.
    const double zi = x(i, 2), zj = x(j, 2);
    const double lo = zi < zj ? zi : zj, hi = zi < zj ? zj : zi;
    if (hi - lo < 1e-12 * geo.h) {
      const int k = layer_index(geo, 0.5 * (zi + zj));
      if (k >= 0 && k < geo.layers)
        for (int c = 0; c < 9; ++c) sums[k * lf::pair_pass1 + lf::rF + c] += rF_[c];
    } else {
      const int k_lo = layer_index(geo, lo) < 0 ? 0 : layer_index(geo, lo);
      const int k_hi = layer_index(geo, hi) >= geo.layers ? geo.layers - 1 : layer_index(geo, hi);
      for (int k = k_lo; k <= k_hi; ++k) {
        const double a = layer_lower(geo, k) > lo ? layer_lower(geo, k) : lo;
        const double b = layer_lower(geo, k) + geo.h < hi ? layer_lower(geo, k) + geo.h : hi;
        if (b <= a) continue;
        const double frac = (b - a) / (hi - lo);
        for (int c = 0; c < 9; ++c) sums[k * lf::pair_pass1 + lf::rF + c] += frac * rF_[c];
      }
    }
    // Coordination: one contact end for each free grain of the pair, in its layer.
    for (int end = 0; end < 2; ++end) {
      const int e = end == 0 ? i : j;
      if (type(e) != free_grain) continue;
      const int k = layer_index(geo, x(e, 2));
      if (k >= 0 && k < geo.layers) sums[k * lf::pair_pass1 + lf::contact_ends] += 1;
      bulk[lf::contact_ends] += 1;
    }
    // Fabric: contacts whose branch midpoint lies in the layer.
    const int km = layer_index(geo, zj + 0.5 * g.r.z);
    for (int pass = 0; pass < 2; ++pass) {
      const int slot = detail::slot_of(pass, km, geo.layers);
      if (slot < 0) continue;
      double* s = sums + slot * lf::pair_pass1;
      s[lf::contacts] += 1;
      detail::add_sym(s + lf::nn, 1.0, n, n);
    }
  }
};

// PairForce: p -> force on first from second (StoredPairForce, kernels/contact/pair_forces.hpp).
template <class PairForce>
struct PairPass2 : detail::ArrayReduce {
  DeviceView<double* [3]> x;
  DeviceView<double*> rad;
  DeviceView<int*> first, second;
  PairForce force;
  DeviceView<double* [6]> contact_anisotropy;  // a^c per slot (xx yy zz xy xz yz)
  DeviceView<double*> contact_count;           // N_c per slot
  LayerGeometry geo;
  double L = 1;

  explicit PairPass2(const PairForce& f) : force(f) {}

  KOKKOS_INLINE_FUNCTION void operator()(int p, double* sums) const {
    const int i = first(p), j = second(p);
    const detail::PairGeometry g = detail::pair_geometry(x, rad, i, j, L);
    if (!g.touching) return;
    const Vec3 F = force(p);
    const Vec3 n = g.r * (1.0 / g.dist);
    const double fn = dot(F, n);
    const Vec3 ft = F - n * fn;
    const double ft_mag = math::sqrt(norm2(ft));
    const int km = layer_index(geo, x(j, 2) + 0.5 * g.r.z);
    for (int pass = 0; pass < 2; ++pass) {
      const int slot = detail::slot_of(pass, km, geo.layers);
      if (slot < 0) continue;
      const double acnn = contact_anisotropy(slot, 0) * n.x * n.x + contact_anisotropy(slot, 1) * n.y * n.y +
                          contact_anisotropy(slot, 2) * n.z * n.z +
                          2 * (contact_anisotropy(slot, 3) * n.x * n.y + contact_anisotropy(slot, 4) * n.x * n.z +
                               contact_anisotropy(slot, 5) * n.y * n.z);
      const double w = 1.0 / (contact_count(slot) * (1.0 + acnn));
      double* s = sums + slot * lf::pair_pass2;
      detail::add_sym(s + lf::fn_nn, w * fn, n, n);
      detail::add_sym(s + lf::ft_nn, w * ft_mag, n, n);
      detail::add_sym(s + lf::ft_n, w, ft, n);
    }
  }
};

}  // namespace tremor
