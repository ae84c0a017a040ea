#pragma once
// The layers of a run and the physical quantities of one sample (physics.md section 4),
// from the raw per-layer sums of the layer sampler (kernels/sample/sample_data.hpp). Names, shapes, component
// orders and units are those of src/observables/layout.hpp (docs/output.md).
#include <cstddef>
#include <iterator>
#include <string_view>
#include <vector>

#include "kernels/sample/sample_data.hpp"
#include "kernels/state/system_params.hpp"
#include "src/config/config.hpp"
#include "src/observables/layout.hpp"

namespace tremor {

// The lab-frame layers of the shear phase, fixed for the whole run:
//   z0     = z_bottom_mean + walls.diameter / 2 (the mean bottom-wall surface),
//   h      = sample.layer_thickness, s = sample.layer_offset (layer edges at z0 + s + k h),
//   k_min  = floor((z_bottom_mean - amplitude - wall_radius - z0 - s) / h) - 1, so that the
//            bottom-wall grains' branch segments stay inside the layers at any phase,
//   layers = ceil((z_top + wall_radius + 2 d - z0 - s) / h) - k_min (the top wall may rise),
//   area   = cell.L^2.
// `at_shear_start` is the wall state when the shear starts (z_bottom_mean, z_top);
// `amplitude` the bottom-wall amplitude A (config.derived.amplitude). Throws
// std::invalid_argument for a non-positive thickness or cell side, or non-finite walls.
LayerGeometry layer_geometry(const Config& config, const WallState& at_shear_start, double amplitude);

// The two volumes of the bulk slot of a sample (instantaneous wall heights):
//   gap  = cell.L^2 (z_top - z_bottom - walls.diameter), between the wall surfaces: the
//          region of the free grains, for packing_fraction;
//   span = cell.L^2 (z_top - z_bottom), between the wall-grain centres: the region the
//          branch segments of all contacts (wall contacts included) span, for both stresses,
//          so that the bulk stress is the global virial / span and a static packing under p
//          has bulk sigma_zz = p.
struct BulkVolumes {
  double gap = 0;
  double span = 0;
};
BulkVolumes bulk_volumes(const Config& config, const WallState& walls);

// Quantities of one sample: one flat vector per quantity of observables::quantities, of
// (layers + 1) x components values, slot-major (slot `layers` is the whole system, the
// "bulk"); components in the orders of src/observables/layout.hpp. Empty layers give 0.
struct LayerProfile {
  int layers = 0;                                // K
  std::vector<double> count;                     // [1]
  std::vector<double> packing_fraction;          // [1]
  std::vector<double> coordination;              // [1]
  std::vector<double> velocity;                  // [3]
  std::vector<double> temperature;               // [6] xx yy zz xy xz yz
  std::vector<double> stress_kinetic;            // [6]
  std::vector<double> stress_contact;            // [9] row-major
  std::vector<double> contacts;                  // [1]
  std::vector<double> fabric_contact;            // [6]
  std::vector<double> fabric_normal;             // [6]
  std::vector<double> fabric_tangential_lammps;  // [6]
  std::vector<double> fabric_tangential_vector;  // [6]

  // Quantity q of observables::quantities (the same order); q < quantity_count.
  std::vector<double>& values(std::size_t q);
  const std::vector<double>& values(std::size_t q) const;
  // By name ("stress_contact"); throws std::invalid_argument for an unknown name.
  const std::vector<double>& values(std::string_view name) const;
  // The components of quantity q in `slot` (a layer, or `layers` for the bulk).
  const double* at(std::size_t q, int slot) const;

  static constexpr std::size_t quantity_count = std::size(observables::quantities);
};

// The physical quantities of the raw sums `sums` (LayerSampler::sample with `geometry`):
//   count, contacts                  as summed
//   packing_fraction                 solid volume / V
//   coordination                     contact ends on free grains / count
//   velocity                         momentum / mass
//   temperature                      sum dv_a dv_b / count
//   stress_kinetic, stress_contact   sum m dv_a dv_b / V, sum r_a F_b / V
//   fabric_contact                   sum n_a n_b / contacts
//   fabric_normal, fabric_tangential_lammps, fabric_tangential_vector   the weighted sums
// with V = geometry.volume() for a layer; for the bulk slot V = bulk.gap in packing_fraction
// and V = bulk.span in the stresses. A ratio whose denominator is zero (an empty layer) is 0.
// Throws std::invalid_argument if the sums do not have the geometry's layers or a bulk
// volume is not positive.
LayerProfile derive(const LayerSums& sums, const LayerGeometry& geometry, const BulkVolumes& bulk);

}  // namespace tremor
