#pragma once
// The plain data of the sampling kernels (no Kokkos): the layers they bin into, the field
// offsets of their raw per-layer sums, and the sums as the host receives them. The layer
// passes are kernels/sample/layers.hpp, their driver kernels/sample/layer_sampler.hpp, the
// thermo reductions kernels/sample/thermo.hpp; src/observables turns the sums into records.
#include <vector>

namespace tremor {

// Layers of thickness h fixed in the lab frame: layer k covers
// [z0 + offset + (k_min + k) h, z0 + offset + (k_min + k + 1) h) (layer_lower and
// layer_index in kernels/sample/layers.hpp, for the kernels).
struct LayerGeometry {
  double z0 = 0;      // z of the layer origin (mean bottom-wall surface)
  double h = 1;       // layer thickness
  double offset = 0;  // shift of the layer edges above z0 (sample.layer_offset)
  int k_min = -2;     // index of the first layer relative to z0, in layers
  int layers = 1;     // number of layers
  double area = 1;    // L^2

  // Centre of layer k relative to z0 (the /observables/layers/z values).
  double centre(int k) const { return offset + (k_min + k + 0.5) * h; }
  double volume() const { return area * h; }
};

// Field offsets of each pass (per slot).
namespace layer_fields {
// pass 1, grains: count, mass, momentum (3), solid volume inside the layer
inline constexpr int count = 0, mass = 1, momentum = 2, solid_volume = 5, grain_pass1 = 6;
// pass 2, grains: sum dv_a dv_b (6, xx yy zz xy xz yz) and sum m dv_a dv_b (6)
inline constexpr int dvdv = 0, m_dvdv = 6, grain_pass2 = 12;
// pass 1, pairs: contact stress sum r_a F_b (9, row-major a,b), contact ends on free grains,
// contacts (midpoint), sum n_a n_b (6)
inline constexpr int rF = 0, contact_ends = 9, contacts = 10, nn = 11, pair_pass1 = 17;
// pass 2, pairs (weighted by 1/(N_c(1 + a^c:nn))): sum w f_n nn (6), sum w |f_t| nn (6),
// sum w sym(f_t n) (6)
inline constexpr int fn_nn = 0, ft_nn = 6, ft_n = 12, pair_pass2 = 18;
}  // namespace layer_fields

// Raw sums of one sample: slot-major arrays of (layers + 1) x fields (slot `layers` = bulk).
struct LayerSums {
  int layers = 0;
  std::vector<double> grain1, grain2, pair1, pair2;

  const double* grain_pass1(int slot) const { return grain1.data() + slot * layer_fields::grain_pass1; }
  const double* grain_pass2(int slot) const { return grain2.data() + slot * layer_fields::grain_pass2; }
  const double* pair_pass1(int slot) const { return pair1.data() + slot * layer_fields::pair_pass1; }
  const double* pair_pass2(int slot) const { return pair2.data() + slot * layer_fields::pair_pass2; }
};

// Whole-system diagnostics of a thermo row (thermo_sums).
struct ThermoSums {
  double ke_translational = 0;
  double ke_rotational = 0;
  long contacts = 0;
  double max_overlap = 0;  // overlap / mean pair diameter
};

}  // namespace tremor
