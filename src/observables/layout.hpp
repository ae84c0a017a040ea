#pragma once
// Names and shapes of the in-situ measurements in run.h5 (docs/output.md). The writer
// (src/io/observables_file) and `tremor analyze` (src/analysis) both use these names.
//
// S = samples (one every sample.every steps of the shear phase), K = layers.
// Symmetric tensors have 6 components in the order xx, yy, zz, xy, xz, yz; full tensors
// 9, row-major (ab = xx, xy, xz, yx, yy, yz, zx, zy, zz).
//
// /samples                           attributes: every (steps), layer_thickness h, z0,
//                                     k_min, layers K, area L^2
//   time [S], step [S], strain [S]   of each sample (the run's time and step: run_file.hpp)
//   walls/z_top [S], walls/z_bottom [S], walls/force_top [S][3], walls/force_bottom [S][3]
//   layers/z [K]                     layer centres, relative to z0 (mean bottom-wall surface)
//   layers/<quantity> [S][K](...)    per layer, quantities below
//   bulk/<quantity>   [S](...)       the same over the whole system
//
// Quantities (per layer; grains by centre, except packing_fraction which slices spheres):
//   count                 grains with their centre in the layer
//   packing_fraction      solid volume inside the layer / layer volume
//   coordination          contact ends on free grains in the layer / count
//   velocity [3]          mass-weighted mean velocity u
//   temperature [6]       T_ab = < (v_a - u_a)(v_b - u_b) > over grains (number average)
//   stress_kinetic [6]    (1/V) sum m dv_a dv_b
//   stress_contact [9]    (1/V) sum of r_a F_b (r from j to i, F on i), each contact's
//                         share by the length of its branch segment inside the layer;
//                         compressive positive. The shear stress carried across a z-plane
//                         is the zx component (index 6); sigma_zz is index 8.
//   contacts              contacts whose branch midpoint lies in the layer (N_c)
//   fabric_contact [6]    phi_ab = < n_a n_b > over those contacts
//   fabric_normal [6]     N_ab = sum w f_n n_a n_b, w = 1 / (N_c (1 + a^c : nn))
//   fabric_tangential_lammps [6]  sum w |f_t| n_a n_b
//   fabric_tangential_vector [6]  sum w sym(f_t,a n_b)
// V is the layer volume L^2 h (bulk: L^2 times the gap between the wall surfaces).
#include <cstdint>

namespace tremor::observables {

// The group's name: `/samples`, out of H5MD's reserved `observables` (docs/output.md says why);
// files of format 1 (legacy_group) called it /observables.
inline constexpr const char* group = "/samples";
inline constexpr const char* layers_group = "/samples/layers";
inline constexpr const char* bulk_group = "/samples/bulk";
inline constexpr const char* walls_group = "/samples/walls";
inline constexpr const char* legacy_group = "/observables";
inline constexpr std::int64_t legacy_group_before_format = 2;
// A second name of walls_group (an HDF5 hard link), which also links time, step and strain.
inline constexpr const char* walls_alias = "/walls";

struct Quantity {
  const char* name;
  int components;  // 1 = scalar
  const char* unit;
  const char* description;
};

inline constexpr Quantity quantities[] = {
    {"count", 1, "1", "grains with their centre in the layer"},
    {"packing_fraction", 1, "1", "solid volume fraction (spheres sliced by the layer)"},
    {"coordination", 1, "1", "contact ends on free grains per grain"},
    {"velocity", 3, "d tau-1", "mass-weighted mean velocity"},
    {"temperature", 6, "d+2 tau-2", "velocity fluctuation tensor <dv_a dv_b> (xx yy zz xy xz yz)"},
    {"stress_kinetic", 6, "kn d-1", "kinetic stress (1/V) sum m dv_a dv_b (xx yy zz xy xz yz)"},
    {"stress_contact", 9, "kn d-1", "contact stress (1/V) sum r_a F_b, branch-split (row-major ab)"},
    {"contacts", 1, "1", "contacts with their branch midpoint in the layer"},
    {"fabric_contact", 6, "1", "phi_ab = <n_a n_b>"},
    {"fabric_normal", 6, "kn d", "sum w f_n n_a n_b"},
    {"fabric_tangential_lammps", 6, "kn d", "sum w |f_t| n_a n_b"},
    {"fabric_tangential_vector", 6, "kn d", "sum w sym(f_t,a n_b)"},
};

}  // namespace tremor::observables
