#include "src/engine/ensemble.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "kernels/sample/contacts.hpp"
#include "kernels/step.hpp"
#include "src/engine/simulation.hpp"
#include "src/observables/records.hpp"

namespace tremor {

namespace {

template <class V>
void copy_block(const V& dst, const V& src, int offset) {
  const auto range = std::make_pair(offset, offset + static_cast<int>(src.extent(0)));
  if constexpr (V::rank == 1)
    Kokkos::deep_copy(Kokkos::subview(dst, range), src);
  else
    Kokkos::deep_copy(Kokkos::subview(dst, range, Kokkos::ALL()), src);
}

// Copies a one-system state's grains to State indices [offset, offset + n) as system s:
// ids shift by offset, so id order (which owns each pair) is the lone system's.
void append_system(const Grains& g, const Grains& o, int offset, int s) {
  copy_block(g.position, o.position, offset);
  copy_block(g.velocity, o.velocity, offset);
  copy_block(g.omega, o.omega, offset);
  copy_block(g.force, o.force, offset);
  copy_block(g.torque, o.torque, offset);
  copy_block(g.radius, o.radius, offset);
  copy_block(g.mass, o.mass, offset);
  copy_block(g.inv_mass, o.inv_mass, offset);
  copy_block(g.inv_inertia, o.inv_inertia, offset);
  copy_block(g.type, o.type, offset);
  auto id = g.id, sys = g.system, one_id = o.id;
  Kokkos::parallel_for(
      "tremor::ensemble_ids", Kokkos::RangePolicy<ExecSpace>(0, o.count), KOKKOS_LAMBDA(int i) {
        id(offset + i) = one_id(i) + offset;
        sys(offset + i) = s;
      });
}

double largest_radius(const HostScene& scene) {
  double m = 0;
  for (const HostGrain& g : scene.grains) m = std::max(m, g.radius);
  return m;
}

}  // namespace

Ensemble::Ensemble(const std::vector<HostScene>& scenes, Damping damping, double skin, double near_skin,
                   KernelSetName kernels)
    : damping_(damping) {
  if (scenes.empty()) throw std::invalid_argument("Ensemble: no systems");
  const int k = static_cast<int>(scenes.size());
  L_ = scenes.front().params.L;
  offsets_.assign(1, 0);
  std::vector<double> max_diameters;
  for (int s = 0; s < k; ++s) {
    const HostScene& sc = scenes[static_cast<std::size_t>(s)];
    if (sc.grains.empty()) throw std::invalid_argument(fmt::format("Ensemble: system {} has no grains", s));
    // One L for the whole neighbour list (minimum image and wrapping in its update).
    if (sc.params.L != L_)
      throw std::invalid_argument(fmt::format(
          "Ensemble: system {} has L = {}, system 0 has L = {}; all systems need the same L", s, sc.params.L, L_));
    offsets_.push_back(offsets_.back() + static_cast<int>(sc.grains.size()));
    // 2 max R, as Simulation sizes a lone system's cutoff.
    max_diameters.push_back(2.0 * largest_radius(sc));
    friction_ = friction_ || sc.params.contact.friction > 0;
  }
  const int n = offsets_.back();
  state_.allocate_systems(k);
  state_.grains.allocate(n);
  Grains& g = state_.grains;
  for (int s = 0; s < k; ++s) {
    // to_state validates the scene and fills masses, inverse masses, inertia and ranges.
    const State one = to_state(scenes[static_cast<std::size_t>(s)]);
    const int off = offsets_[static_cast<std::size_t>(s)];
    append_system(g, one.grains, off, s);
    SystemParams p = one.params_host(0);
    for (int* r : {&p.grain_begin, &p.grain_end, &p.bottom_begin, &p.bottom_end, &p.top_begin, &p.top_end,
                   &p.free_begin, &p.free_end})
      *r += off;
    state_.params_host(s) = p;
    state_.walls_host(s) = one.walls_host(0);
  }
  Kokkos::fence();
  state_.upload_params();
  state_.upload_walls();

  double largest = 0;
  for (double d : max_diameters) largest = std::max(largest, d);
  neighbors_ = NeighborList(skin, largest, near_skin);
  neighbors_.set_systems(offsets_, max_diameters);
  kernels_ = kernels;
  with_kernel_set(kernels_, [&](auto set_tag) {
    using Set = typename decltype(set_tag)::type;
    with_contact_law(damping, friction_, [&](auto tag) {
      using Law = typename decltype(tag)::type;
      // The general kernels (KernelVariant<Law>): the specialised variants assume one system.
      advance_ = [](State& st, NeighborList& nl, PredictedVelocities& pv, double L, std::int64_t steps) {
        tremor::advance<Set, Law>(st, nl, pv, L, steps);
      };
      forces_ = [](State& st, NeighborList& nl, PredictedVelocities& pv) {
        tremor::compute_forces<Set, Law>(st, nl, pv);
      };
    });
  });
}

void Ensemble::initialize() {
  with_kernel_set(kernels_, [&](auto tag) { neighbors_.build<typename decltype(tag)::type>(state_.grains, L_); });
  forces_(state_, neighbors_, predicted_);
}

void Ensemble::advance(std::int64_t steps) {
  advance_(state_, neighbors_, predicted_, L_, steps);
  step_ += steps;
}

SystemParams Ensemble::params(int s) const { return state_.params_host(s); }

void Ensemble::set_params(int s, const SystemParams& params) {
  if (params.L != L_)
    throw std::invalid_argument(
        fmt::format("Ensemble::set_params: L = {} differs from the ensemble's L = {}", params.L, L_));
  state_.params_host(s) = with_grain_ranges_of(state_.params_host(s), params);
  state_.upload_params();
}

WallState Ensemble::walls(int s) {
  state_.download_walls();
  return state_.walls_host(s);
}

void Ensemble::set_walls(int s, const WallState& walls) {
  state_.download_walls();  // the others' current state, not a stale host copy
  state_.walls_host(s) = walls;
  state_.upload_walls();
}

std::vector<HostGrain> Ensemble::grains(int s) const { return download_grains(state_, offset(s), offset(s + 1)); }

double Ensemble::mu_wall(int s) { return wall_friction(walls(s)); }

ThermoRecord Ensemble::thermo(int s) {
  const SystemSlice sl = slice(s);
  const ThermoSums sums = with_kernel_set(kernels_, [&](auto tag) {
    return thermo_sums<typename decltype(tag)::type::execution_space>(state_, neighbors_.contacts(), sl.grain_begin,
                                                                      sl.grain_end, sl.pair_begin, sl.pair_end);
  });
  return thermo_record(step_, walls(s), sums, neighbors_.rebuilds_of(s));
}

SystemSlice Ensemble::slice(int s) const {
  // The system's grains are one block and its pairs are the rows of those grains.
  const ContactList& list = neighbors_.contacts();
  SystemSlice out;
  out.system = s;
  out.grain_begin = offset(s);
  out.grain_end = offset(s + 1);
  out.id_offset = offset(s);
  int bounds[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    const int row = k == 0 ? out.grain_begin : out.grain_end;
    Kokkos::View<int, HostSpace> host(&bounds[k]);
    Kokkos::deep_copy(host, Kokkos::subview(list.row_offset, row));
  }
  out.pair_begin = bounds[0];
  out.pair_end = bounds[1];
  return out;
}

int Ensemble::free_grains(int s) const {
  const SystemParams& p = state_.params_host(s);
  return p.free_end - p.free_begin;
}

void Ensemble::rebuild(int s) {
  with_kernel_set(kernels_,
                  [&](auto tag) { neighbors_.build_system<typename decltype(tag)::type>(state_.grains, L_, s); });
}

// A frictionless system (mu_g = 0) steps through the frictional law when others have
// friction: its forces are those of the frictionless law, bit for bit, but the law's Coulomb
// rescaling leaves a tangential history that only rounds to zero force. What is measured or
// saved of it therefore comes from the frictionless law, as alone: no history, and pair
// forces without a tangential part.
bool Ensemble::frictional(int s) const { return friction_ && state_.params_host(s).contact.friction > 0; }

LayerSums Ensemble::sample_layers(int s, LayerSampler& sampler) const {
  LayerSums out;
  with_kernel_set(kernels_, [&](auto set_tag) {
    using Space = typename decltype(set_tag)::type::execution_space;
    with_contact_law(damping_, frictional(s), [&](auto tag) {
      using Law = typename decltype(tag)::type;
      const ContactList& list = neighbors_.contacts();
      const StoredPairForce<Law> force(state_, list, predicted_);
      out = sampler.sample<StoredPairForce<Law>, Space>(state_, list, force, slice(s));
    });
  });
  return out;
}

DeviceView<double* [3]> Ensemble::pair_forces(int s) const {
  DeviceView<double* [3]> out;
  with_kernel_set(kernels_, [&](auto set_tag) {
    using Space = typename decltype(set_tag)::type::execution_space;
    with_contact_law(damping_, frictional(s), [&](auto tag) {
      using Law = typename decltype(tag)::type;
      out = stored_pair_forces<Law, Space>(state_, neighbors_.contacts(), predicted_);
    });
  });
  return out;
}

ContactFrame Ensemble::contacts(int s) const {
  ContactFrame out;
  with_kernel_set(kernels_, [&](auto set_tag) {
    using Set = typename decltype(set_tag)::type;
    with_contact_law(damping_, frictional(s), [&](auto tag) {
      using Law = typename decltype(tag)::type;
      const ContactList& list = neighbors_.contacts();
      out = gather_contacts<Set>(state_, list, StoredPairForce<Law>(state_, list, predicted_), slice(s));
    });
  });
  return out;
}

std::vector<ContactHistoryEntry> Ensemble::contact_history(int s) const {
  if (!frictional(s)) return {};
  return tremor::contact_history(state_, neighbors_.contacts(), slice(s));
}

std::size_t Ensemble::set_contact_history(int s, const std::vector<ContactHistoryEntry>& entries) {
  return tremor::set_contact_history(state_, neighbors_.contacts(), slice(s), entries, kernels_);
}

PackingData Ensemble::packing(int s, double density) const {
  return packing_from_state(state_, contact_history(s), density, slice(s));
}

void Ensemble::restore_packing_forces(int s, const PackingData& packing) {
  tremor::restore_packing_forces(state_, packing, slice(s));
}

}  // namespace tremor
