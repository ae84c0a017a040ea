// Layer geometry and derived per-layer quantities; formulas in layer_profile.hpp.
#include "src/observables/layer_profile.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>
#include <string>

namespace tremor {

namespace {

namespace lf = layer_fields;

// Margin above the top-wall grains' tops covered by the layers [d]: the top wall may rise.
constexpr double kTopMargin = 2.0;

// The members of LayerProfile in the order of observables::quantities.
// (A member pointer through an alias: see WallScalarMember in src/io/packing_file.cpp.)
using ProfileMember = std::vector<double> LayerProfile::*;
struct Member {
  const char* name;
  ProfileMember values;
};
constexpr Member kMembers[] = {
    {"count", &LayerProfile::count},
    {"packing_fraction", &LayerProfile::packing_fraction},
    {"coordination", &LayerProfile::coordination},
    {"velocity", &LayerProfile::velocity},
    {"temperature", &LayerProfile::temperature},
    {"stress_kinetic", &LayerProfile::stress_kinetic},
    {"stress_contact", &LayerProfile::stress_contact},
    {"contacts", &LayerProfile::contacts},
    {"fabric_contact", &LayerProfile::fabric_contact},
    {"fabric_normal", &LayerProfile::fabric_normal},
    {"fabric_tangential_lammps", &LayerProfile::fabric_tangential_lammps},
    {"fabric_tangential_vector", &LayerProfile::fabric_tangential_vector},
};

constexpr bool same_name(const char* a, const char* b) {
  for (; *a != '\0' && *a == *b; ++a, ++b) {}
  return *a == *b;
}

constexpr bool members_match_layout() {
  if (std::size(kMembers) != std::size(observables::quantities)) return false;
  for (std::size_t q = 0; q < std::size(kMembers); ++q)
    if (!same_name(kMembers[q].name, observables::quantities[q].name)) return false;
  return true;
}
static_assert(members_match_layout(), "LayerProfile members must follow observables::quantities");

// Quantity indices, for the components below.
enum Q : std::size_t {
  q_count,
  q_packing_fraction,
  q_coordination,
  q_velocity,
  q_temperature,
  q_stress_kinetic,
  q_stress_contact,
  q_contacts,
  q_fabric_contact,
  q_fabric_normal,
  q_fabric_tangential_lammps,
  q_fabric_tangential_vector,
};

constexpr int components(std::size_t q) { return observables::quantities[q].components; }

double ratio(double num, double den) { return den != 0 ? num / den : 0.0; }

void check_size(const std::vector<double>& v, int slots, int fields, const char* what) {
  const std::size_t want = static_cast<std::size_t>(slots) * static_cast<std::size_t>(fields);
  if (v.size() != want)
    throw std::invalid_argument(fmt::format("derive: LayerSums {} has {} values, expected {} ({} slots x {} fields)",
                                            what, v.size(), want, slots, fields));
}

}  // namespace

LayerGeometry layer_geometry(const Config& config, const WallState& at_shear_start, double amplitude) {
  const double h = config.sample.layer_thickness;
  const double L = config.cell.L;
  const double wall_radius = 0.5 * config.walls.diameter;
  const double z_bm = at_shear_start.z_bottom_mean, z_top = at_shear_start.z_top;
  if (!(h > 0) || !std::isfinite(h))
    throw std::invalid_argument(fmt::format("layer_geometry: sample.layer_thickness = {} must be > 0", h));
  if (!(L > 0) || !std::isfinite(L))
    throw std::invalid_argument(fmt::format("layer_geometry: cell.L = {} must be > 0", L));
  if (!std::isfinite(z_bm) || !std::isfinite(z_top) || !std::isfinite(amplitude) || !std::isfinite(wall_radius))
    throw std::invalid_argument(
        fmt::format("layer_geometry: non-finite walls (z_bottom_mean = {}, z_top = {}, amplitude = {}, "
                    "walls.diameter = {})",
                    z_bm, z_top, amplitude, config.walls.diameter));
  LayerGeometry geo;
  geo.z0 = z_bm + wall_radius;
  geo.h = h;
  geo.offset = config.sample.layer_offset;
  geo.area = L * L;
  const double edge0 = geo.z0 + geo.offset;
  const double lowest = z_bm - std::fabs(amplitude) - wall_radius;
  geo.k_min = static_cast<int>(std::floor((lowest - edge0) / h)) - 1;
  const double highest = z_top + wall_radius + kTopMargin;
  const int k_end = static_cast<int>(std::ceil((highest - edge0) / h));
  geo.layers = k_end - geo.k_min > 1 ? k_end - geo.k_min : 1;
  return geo;
}

BulkVolumes bulk_volumes(const Config& config, const WallState& walls) {
  const double area = config.cell.L * config.cell.L;
  return {area * (walls.z_top - walls.z_bottom - config.walls.diameter), area * (walls.z_top - walls.z_bottom)};
}

std::vector<double>& LayerProfile::values(std::size_t q) { return this->*kMembers[q].values; }
const std::vector<double>& LayerProfile::values(std::size_t q) const { return this->*kMembers[q].values; }

const std::vector<double>& LayerProfile::values(std::string_view name) const {
  for (std::size_t q = 0; q < quantity_count; ++q)
    if (name == kMembers[q].name) return values(q);
  throw std::invalid_argument(fmt::format("LayerProfile: no quantity '{}'", name));
}

const double* LayerProfile::at(std::size_t q, int slot) const {
  return values(q).data() + static_cast<std::size_t>(slot) * static_cast<std::size_t>(components(q));
}

LayerProfile derive(const LayerSums& sums, const LayerGeometry& geometry, const BulkVolumes& bulk) {
  const int K = geometry.layers;
  if (sums.layers != K || K < 1)
    throw std::invalid_argument(
        fmt::format("derive: LayerSums have {} layers, the geometry {}", sums.layers, geometry.layers));
  const int slots = K + 1;
  check_size(sums.grain1, slots, lf::grain_pass1, "grain pass 1");
  check_size(sums.grain2, slots, lf::grain_pass2, "grain pass 2");
  check_size(sums.pair1, slots, lf::pair_pass1, "pair pass 1");
  check_size(sums.pair2, slots, lf::pair_pass2, "pair pass 2");
  if (!(bulk.gap > 0) || !std::isfinite(bulk.gap) || !(bulk.span > 0) || !std::isfinite(bulk.span))
    throw std::invalid_argument(fmt::format("derive: bulk volumes (gap {}, span {}) must be > 0", bulk.gap, bulk.span));
  if (!(geometry.volume() > 0) || !std::isfinite(geometry.volume()))
    throw std::invalid_argument(fmt::format("derive: layer volume {} must be > 0", geometry.volume()));

  LayerProfile p;
  p.layers = K;
  for (std::size_t q = 0; q < LayerProfile::quantity_count; ++q)
    p.values(q).assign(static_cast<std::size_t>(slots) * static_cast<std::size_t>(components(q)), 0.0);
  auto out = [&p](std::size_t q, int slot) {
    return p.values(q).data() + static_cast<std::size_t>(slot) * static_cast<std::size_t>(components(q));
  };

  for (int s = 0; s < slots; ++s) {
    const double V = s < K ? geometry.volume() : bulk.span;       // stresses
    const double V_solid = s < K ? geometry.volume() : bulk.gap;  // packing fraction
    const double* g1 = sums.grain_pass1(s);
    const double* g2 = sums.grain_pass2(s);
    const double* p1 = sums.pair_pass1(s);
    const double* p2 = sums.pair_pass2(s);
    const double n = g1[lf::count];
    const double nc = p1[lf::contacts];
    out(q_count, s)[0] = n;
    out(q_packing_fraction, s)[0] = g1[lf::solid_volume] / V_solid;
    out(q_coordination, s)[0] = ratio(p1[lf::contact_ends], n);
    for (int a = 0; a < 3; ++a) out(q_velocity, s)[a] = ratio(g1[lf::momentum + a], g1[lf::mass]);
    for (int c = 0; c < 6; ++c) {
      out(q_temperature, s)[c] = ratio(g2[lf::dvdv + c], n);
      out(q_stress_kinetic, s)[c] = g2[lf::m_dvdv + c] / V;
      out(q_fabric_contact, s)[c] = ratio(p1[lf::nn + c], nc);
      out(q_fabric_normal, s)[c] = p2[lf::fn_nn + c];
      out(q_fabric_tangential_lammps, s)[c] = p2[lf::ft_nn + c];
      out(q_fabric_tangential_vector, s)[c] = p2[lf::ft_n + c];
    }
    for (int c = 0; c < 9; ++c) out(q_stress_contact, s)[c] = p1[lf::rF + c] / V;
    out(q_contacts, s)[0] = nc;
  }
  return p;
}

}  // namespace tremor
