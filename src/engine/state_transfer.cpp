// Copies between host descriptions of grains and the device State (state_transfer.hpp).
#include "src/engine/state_transfer.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

namespace tremor {

State to_state(const HostScene& scene) {
  State state;
  state.allocate_systems(1);
  const int n = static_cast<int>(scene.grains.size());
  state.grains.allocate(n);
  Grains& g = state.grains;
  auto x = Kokkos::create_mirror_view(g.position);
  auto v = Kokkos::create_mirror_view(g.velocity);
  auto w = Kokkos::create_mirror_view(g.omega);
  auto rad = Kokkos::create_mirror_view(g.radius);
  auto mass = Kokkos::create_mirror_view(g.mass);
  auto inv_m = Kokkos::create_mirror_view(g.inv_mass);
  auto inv_i = Kokkos::create_mirror_view(g.inv_inertia);
  auto id = Kokkos::create_mirror_view(g.id);
  auto type = Kokkos::create_mirror_view(g.type);
  auto sys = Kokkos::create_mirror_view(g.system);
  SystemParams p = scene.params;
  p.grain_begin = 0;
  p.grain_end = n;
  p.bottom_begin = p.bottom_end = p.top_begin = p.top_end = p.free_begin = p.free_end = -1;
  int last_type = -1;
  for (int i = 0; i < n; ++i) {
    const HostGrain& h = scene.grains[static_cast<std::size_t>(i)];
    if (h.type < last_type) throw std::runtime_error("scene: grains must be ordered bottom wall, top wall, free");
    last_type = h.type;
    if (!(h.radius > 0)) throw std::runtime_error(fmt::format("scene: grain {} has radius {}", i, h.radius));
    for (int a = 0; a < 3; ++a) {
      x(i, a) = h.position[a];
      v(i, a) = h.velocity[a];
      w(i, a) = h.type == free_grain ? h.omega[a] : 0.0;
    }
    rad(i) = h.radius;
    mass(i) = h.mass > 0 ? h.mass : sphere_mass(h.radius, scene.density);
    const bool free = h.type == free_grain;
    inv_m(i) = free ? 1.0 / mass(i) : 0.0;
    inv_i(i) = free ? 1.0 / (0.4 * mass(i) * h.radius * h.radius) : 0.0;
    id(i) = i;
    type(i) = h.type;
    sys(i) = 0;
  }
  auto range = [&](int t, int& b, int& e) {
    b = 0;
    while (b < n && type(b) < t) ++b;
    e = b;
    while (e < n && type(e) == t) ++e;
  };
  range(bottom_wall_grain, p.bottom_begin, p.bottom_end);
  range(top_wall_grain, p.top_begin, p.top_end);
  range(free_grain, p.free_begin, p.free_end);
  Kokkos::deep_copy(g.position, x);
  Kokkos::deep_copy(g.velocity, v);
  Kokkos::deep_copy(g.omega, w);
  Kokkos::deep_copy(g.radius, rad);
  Kokkos::deep_copy(g.mass, mass);
  Kokkos::deep_copy(g.inv_mass, inv_m);
  Kokkos::deep_copy(g.inv_inertia, inv_i);
  Kokkos::deep_copy(g.id, id);
  Kokkos::deep_copy(g.type, type);
  Kokkos::deep_copy(g.system, sys);
  state.params_host(0) = p;
  state.walls_host(0) = scene.walls;
  state.upload_params();
  state.upload_walls();
  return state;
}

std::vector<HostGrain> download_grains(const State& state, int begin, int end) {
  const Grains& g = state.grains;
  auto x = host_rows(g.position, begin, end);
  auto v = host_rows(g.velocity, begin, end);
  auto w = host_rows(g.omega, begin, end);
  auto rad = host_rows(g.radius, begin, end);
  auto mass = host_rows(g.mass, begin, end);
  auto type = host_rows(g.type, begin, end);
  std::vector<HostGrain> out(static_cast<std::size_t>(end - begin));
  for (int i = 0; i < end - begin; ++i) {
    HostGrain& h = out[static_cast<std::size_t>(i)];
    for (int a = 0; a < 3; ++a) {
      h.position[a] = x(i, a);
      h.velocity[a] = v(i, a);
      h.omega[a] = w(i, a);
    }
    h.radius = rad(i);
    h.mass = mass(i);
    h.type = type(i);
  }
  return out;
}

std::vector<HostGrain> download_grains(const State& state) { return download_grains(state, 0, state.grains.count); }

PackingData packing_from_state(const State& state, std::vector<ContactHistoryEntry> contacts, double density,
                               const SystemSlice& slice) {
  // Only the system's rows are copied (row k of these is state grain grain_begin + k).
  const Grains& g = state.grains;
  const int b = slice.grain_begin, e = slice.grain_end;
  const std::vector<HostGrain> grains = download_grains(state, b, e);
  auto id = host_rows(g.id, b, e);
  auto force = host_rows(g.force, b, e);
  auto torque = host_rows(g.torque, b, e);
  auto walls = Kokkos::create_mirror_view_and_copy(HostSpace(), state.walls);
  std::vector<int> order(static_cast<std::size_t>(slice.grains()));
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int x, int y) { return id(x) < id(y); });

  PackingData p;
  const SystemParams& params = state.params_host(slice.system);
  p.L = params.L;
  p.density = density;
  p.top_mass = params.top_mass;
  p.walls = walls(slice.system);
  for (const int i : order) {
    p.grains.push_back(grains[static_cast<std::size_t>(i)]);
    p.ids.push_back(id(i) - slice.id_offset);
    p.force.push_back({force(i, 0), force(i, 1), force(i, 2)});
    p.torque.push_back({torque(i, 0), torque(i, 1), torque(i, 2)});
  }
  std::sort(contacts.begin(), contacts.end(), contact_entry_less);
  p.contacts = std::move(contacts);
  return p;
}

PackingData packing_from_state(const State& state, std::vector<ContactHistoryEntry> contacts, double density) {
  if (state.systems != 1) throw std::invalid_argument("packing_from_state: the state must hold one system");
  return packing_from_state(state, std::move(contacts), density, whole_grains(state));
}

void restore_packing_forces(State& state, const PackingData& packing, const SystemSlice& slice) {
  Grains& g = state.grains;
  if (static_cast<std::size_t>(slice.grains()) != packing.grains.size())
    throw std::invalid_argument(fmt::format("restore_packing_forces: the system has {} grains, the packing {}",
                                            slice.grains(), packing.grains.size()));
  const auto rows = std::make_pair(slice.grain_begin, slice.grain_end);
  const auto force_rows = Kokkos::subview(g.force, rows, Kokkos::ALL());
  const auto torque_rows = Kokkos::subview(g.torque, rows, Kokkos::ALL());
  auto force = Kokkos::create_mirror_view(force_rows);
  auto torque = Kokkos::create_mirror_view(torque_rows);
  for (int k = 0; k < slice.grains(); ++k)
    for (int a = 0; a < 3; ++a) {
      force(k, a) = packing.force[static_cast<std::size_t>(k)][static_cast<std::size_t>(a)];
      torque(k, a) = packing.torque[static_cast<std::size_t>(k)][static_cast<std::size_t>(a)];
    }
  Kokkos::deep_copy(force_rows, force);
  Kokkos::deep_copy(torque_rows, torque);
  state.download_walls();  // the other systems' current walls
  state.walls_host(slice.system) = packing.walls;
  state.upload_walls();
}

void restore_packing_forces(State& state, const PackingData& packing) {
  restore_packing_forces(state, packing, whole_grains(state));
}

}  // namespace tremor
