#include "src/engine/run_system.hpp"

#include <stdexcept>
#include <utility>

namespace tremor {

namespace {

// The ids of grains [begin, end), less id_offset (the ids the grains have alone).
std::vector<int> ids_alone(const Grains& g, int begin, int end, int id_offset) {
  auto id = host_rows(g.id, begin, end);
  std::vector<int> out;
  out.reserve(static_cast<std::size_t>(end - begin));
  for (int k = 0; k < end - begin; ++k) out.push_back(id(k) - id_offset);
  return out;
}

// Sets the velocity of the grain among [begin, end) whose id alone is `id`.
void set_velocity_of(Grains& g, int begin, int end, int id_offset, int id, const double velocity[3]) {
  auto ids = host_rows(g.id, begin, end);
  const auto rows = Kokkos::subview(g.velocity, std::make_pair(begin, end), Kokkos::ALL());
  auto v = Kokkos::create_mirror_view_and_copy(HostSpace(), rows);
  for (int k = 0; k < end - begin; ++k)
    if (ids(k) - id_offset == id)
      for (int a = 0; a < 3; ++a) v(k, a) = velocity[a];
  Kokkos::deep_copy(rows, v);
}

}  // namespace

std::vector<int> LoneSystem::ids() { return ids_alone(sim_.state().grains, 0, sim_.state().grains.count, 0); }

void LoneSystem::set_velocity(int id, const double velocity[3]) {
  set_velocity_of(sim_.state().grains, 0, sim_.state().grains.count, 0, id, velocity);
}

std::optional<BlowUp> EnsembleMember::check_health(HealthMonitor& monitor, std::int64_t phase_step,
                                                   const double* kinetic_energy) {
  if (!monitor.enabled()) return std::nullopt;
  NeighborList& list = ens_.neighbors();
  CheckedSystem c;
  c.state = &ens_.state();
  c.list = &list.contacts();
  c.slice = ens_.slice(s_);
  c.walls = ens_.walls(s_);
  c.step = ens_.step();
  c.skin = list.skin();
  c.skin_overruns = list.skin_overruns_of(s_);
  c.largest_overrun = list.largest_overrun_of(s_);
  list.reset_overruns_of(s_);
  Ensemble& ens = ens_;
  const int s = s_;
  c.pair_forces = [&ens, s] { return ens.pair_forces(s); };
  c.kernels = ens.kernels();
  return monitor.check(c, phase_step, kinetic_energy);
}

bool EnsembleMember::sort_spatially() {
  throw std::logic_error("EnsembleMember::sort_spatially: the systems of an ensemble cannot be re-ordered");
}

std::vector<int> EnsembleMember::ids() {
  const int b = ens_.offset(s_);
  return ids_alone(ens_.state().grains, b, ens_.offset(s_ + 1), b);
}

void EnsembleMember::set_velocity(int id, const double velocity[3]) {
  const int b = ens_.offset(s_);
  set_velocity_of(ens_.state().grains, b, ens_.offset(s_ + 1), b, id, velocity);
}

}  // namespace tremor
