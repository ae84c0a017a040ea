#include "src/engine/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "kernels/sample/contacts.hpp"
#include "kernels/state/permute.hpp"
#include "kernels/step.hpp"
#include "src/observables/records.hpp"

namespace tremor {

namespace {
double max_radius(const Grains& g) {
  double m = 0;
  auto r = g.radius;
  Kokkos::parallel_reduce(
      "tremor::max_radius", Kokkos::RangePolicy<ExecSpace>(0, g.count),
      KOKKOS_LAMBDA(int i, double& acc) {
        if (r(i) > acc) acc = r(i);
      },
      Kokkos::Max<double>(m));
  return m;
}

}  // namespace

Simulation::Simulation(State state, Damping damping, bool friction, double skin, KernelChoice variant, double near_skin,
                       KernelSetName kernels)
    : state_(std::move(state)),
      damping_(damping),
      friction_(friction),
      kernels_(kernels),
      neighbors_(skin, 2.0 * max_radius(state_.grains), near_skin) {
  const bool specialised = variant == KernelChoice::specialised;
  flags_.angular = !(specialised && !friction);
  with_kernel_set(kernels_, [&](auto set_tag) {
    using Set = typename decltype(set_tag)::type;
    with_kernel_variant(damping, friction, flags_, [&](auto tag) {
      using Variant = typename decltype(tag)::type;
      advance_ = &tremor::advance<Set, Variant>;
      forces_ = &tremor::compute_forces<Set, Variant>;
      variant_name_ = Variant::angular ? "general" : "frictionless";
    });
  });
}

void Simulation::initialize() {
  rebuild_neighbors();
  forces_(state_, neighbors_, predicted_);
}

void Simulation::rebuild_neighbors() {
  with_kernel_set(kernels_, [&](auto tag) {
    neighbors_.build<typename decltype(tag)::type>(state_.grains, state_.params_host(0).L);
  });
}

void Simulation::advance(std::int64_t steps) {
  advance_(state_, neighbors_, predicted_, state_.params_host(0).L, steps);
  step_ += steps;
}

void Simulation::reorder(const std::vector<int>& old_index) {
  const int n = state_.grains.count;
  if (static_cast<int>(old_index.size()) != n) throw std::invalid_argument("reorder: permutation has the wrong size");
  Kokkos::View<int*, HostSpace> host("old_index_host", n);
  for (int i = 0; i < n; ++i) host(i) = old_index[static_cast<std::size_t>(i)];
  DeviceView<int*> dev("old_index", n);
  Kokkos::deep_copy(dev, host);
  permute_grains(state_.grains, dev);
  // The predicted velocities of the last evaluation go along, so that StoredPairForce stays
  // valid (they are not recomputed before the next step).
  if (static_cast<int>(predicted_.v.extent(0)) == n) detail::permute_rows(predicted_.v, dev);
  if (static_cast<int>(predicted_.rw.extent(0)) == n) detail::permute_rows(predicted_.rw, dev);
  with_kernel_set(kernels_, [&](auto tag) {
    neighbors_.reorder<typename decltype(tag)::type>(state_.grains, dev, state_.params_host(0).L);
  });
}

LayerSums Simulation::sample_layers(LayerSampler& sampler) const {
  LayerSums out;
  with_kernel_set(kernels_, [&](auto set_tag) {
    using Space = typename decltype(set_tag)::type::execution_space;
    with_contact_law(damping_, friction_, [&](auto tag) {
      using Law = typename decltype(tag)::type;
      const ContactList& list = neighbors_.contacts();
      const StoredPairForce<Law> force(state_, list, predicted_);
      out = sampler.sample<StoredPairForce<Law>, Space>(state_, list, force, whole_slice(state_, list));
    });
  });
  return out;
}

DeviceView<double* [3]> Simulation::pair_forces() const {
  DeviceView<double* [3]> out;
  with_kernel_set(kernels_, [&](auto set_tag) {
    using Space = typename decltype(set_tag)::type::execution_space;
    with_contact_law(damping_, friction_, [&](auto tag) {
      using Law = typename decltype(tag)::type;
      out = stored_pair_forces<Law, Space>(state_, neighbors_.contacts(), predicted_);
    });
  });
  return out;
}

ContactFrame Simulation::contacts() const {
  ContactFrame out;
  with_kernel_set(kernels_, [&](auto set_tag) {
    using Set = typename decltype(set_tag)::type;
    with_contact_law(damping_, friction_, [&](auto tag) {
      using Law = typename decltype(tag)::type;
      const ContactList& list = neighbors_.contacts();
      out =
          gather_contacts<Set>(state_, list, StoredPairForce<Law>(state_, list, predicted_), whole_slice(state_, list));
    });
  });
  return out;
}

bool Simulation::sort_spatially() {
  const Grains& g = state_.grains;
  const int n = g.count;
  if (n < 2) return false;
  auto x = Kokkos::create_mirror_view_and_copy(HostSpace(), g.position);
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), g.id);
  const SystemParams sp = state_.params_host(0);
  const double L = sp.L, h = neighbors_.cutoff();
  const int nxy = std::max(1, static_cast<int>(L / h));
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (int i = 0; i < n; ++i) {
    zmin = std::min(zmin, x(i, 2));
    zmax = std::max(zmax, x(i, 2));
  }
  // At most one z layer per grain: a blown-up grain makes the layers taller, no more.
  const double layers = (zmax - zmin) / h;
  const int nz = layers >= 0 && layers < n ? static_cast<int>(layers) + 1 : n;
  const double per_cell = nxy / L;
  std::vector<long> key(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    // CellGrid's clamping: a non-finite or far-away coordinate lands in an end cell.
    const double wx = x(i, 0) - L * std::floor(x(i, 0) / L), wy = x(i, 1) - L * std::floor(x(i, 1) / L);
    const long cx = CellGrid::clamp_cell(wx * per_cell, nxy), cy = CellGrid::clamp_cell(wy * per_cell, nxy);
    key[static_cast<std::size_t>(i)] = (cx * nxy + cy) * nz + CellGrid::clamp_cell((x(i, 2) - zmin) / h, nz);
  }
  std::vector<int> order(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) order[static_cast<std::size_t>(i)] = i;
  const std::pair<int, int> blocks[3] = {
      {sp.bottom_begin, sp.bottom_end}, {sp.top_begin, sp.top_end}, {sp.free_begin, sp.free_end}};
  for (const auto& [b, e] : blocks) {
    if (b < 0 || e > n || b > e) throw std::logic_error("sort_spatially: grain blocks outside the state");
    std::sort(order.begin() + b, order.begin() + e, [&](int a, int c) {
      const long ka = key[static_cast<std::size_t>(a)], kc = key[static_cast<std::size_t>(c)];
      return ka != kc ? ka < kc : id(a) < id(c);
    });
  }
  bool same = true;
  for (int i = 0; i < n && same; ++i) same = order[static_cast<std::size_t>(i)] == i;
  if (same) return false;
  reorder(order);
  return true;
}

std::vector<ContactHistoryEntry> contact_history(const State& state, const ContactList& list,
                                                 const SystemSlice& slice) {
  std::vector<ContactHistoryEntry> out;
  if (slice.pairs() == 0) return out;
  // The slice's rows only: its pairs join its grains (grain i is row i - grain_begin of id).
  const int b = slice.grain_begin;
  auto id = host_rows(state.grains.id, b, slice.grain_end);
  auto first = host_rows(list.first, slice.pair_begin, slice.pair_end);
  auto second = host_rows(list.second, slice.pair_begin, slice.pair_end);
  auto shear = host_rows(list.shear, slice.pair_begin, slice.pair_end);
  // -0.0 counts as history too, so that a restored list is bit-identical.
  auto nonzero = [](double h) { return HistoryCarry::nonzero(h); };
  for (int p = 0; p < slice.pairs(); ++p) {
    if (!nonzero(shear(p, 0)) && !nonzero(shear(p, 1)) && !nonzero(shear(p, 2))) continue;
    ContactHistoryEntry e;
    e.id_a = id(first(p) - b) - slice.id_offset;
    e.id_b = id(second(p) - b) - slice.id_offset;
    for (int a = 0; a < 3; ++a) e.shear[a] = shear(p, a);
    out.push_back(e);
  }
  return out;
}

std::size_t set_contact_history(const State& state, ContactList& list, const SystemSlice& slice,
                                const std::vector<ContactHistoryEntry>& entries, KernelSetName kernels) {
  using Key = std::pair<int, int>;  // (lower id, higher id)
  std::vector<std::pair<Key, std::size_t>> index;
  index.reserve(entries.size());
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const ContactHistoryEntry& e = entries[k];
    index.push_back({{std::min(e.id_a, e.id_b), std::max(e.id_a, e.id_b)}, k});
  }
  std::sort(index.begin(), index.end());
  for (std::size_t k = 1; k < index.size(); ++k)
    if (index[k].first == index[k - 1].first)
      throw std::invalid_argument("set_contact_history: two entries for the pair (" +
                                  std::to_string(index[k].first.first) + ", " + std::to_string(index[k].first.second) +
                                  ")");
  if (slice.pairs() == 0) return entries.size();
  const int g0 = slice.grain_begin;
  auto id = host_rows(state.grains.id, g0, slice.grain_end);
  auto first = host_rows(list.first, slice.pair_begin, slice.pair_end);
  auto second = host_rows(list.second, slice.pair_begin, slice.pair_end);
  const auto shear_rows = Kokkos::subview(list.shear, std::make_pair(slice.pair_begin, slice.pair_end), Kokkos::ALL());
  auto shear = Kokkos::create_mirror_view(shear_rows);
  std::size_t matched = 0;
  for (int p = 0; p < slice.pairs(); ++p) {
    const int a = id(first(p) - g0) - slice.id_offset, b = id(second(p) - g0) - slice.id_offset;
    const Key key{std::min(a, b), std::max(a, b)};
    const auto it = std::lower_bound(index.begin(), index.end(), std::make_pair(key, std::size_t{0}));
    double h[3] = {0, 0, 0};
    if (it != index.end() && it->first == key) {
      const ContactHistoryEntry& e = entries[it->second];
      const double sign = e.id_a == a ? 1.0 : -1.0;  // (b, a): the history of b relative to a
      for (int c = 0; c < 3; ++c) h[c] = sign * e.shear[c];
      ++matched;
    }
    for (int c = 0; c < 3; ++c) shear(p, c) = h[c];
  }
  Kokkos::deep_copy(shear_rows, shear);
  with_kernel_set(kernels,
                  [&](auto tag) { list.mark_active<typename decltype(tag)::type>(slice.pair_begin, slice.pair_end); });
  return entries.size() - matched;
}

std::vector<ContactHistoryEntry> Simulation::contact_history() const {
  return tremor::contact_history(state_, neighbors_.contacts(), whole_slice(state_, neighbors_.contacts()));
}

std::size_t Simulation::set_contact_history(const std::vector<ContactHistoryEntry>& entries) {
  ContactList& list = neighbors_.contacts();
  return tremor::set_contact_history(state_, list, whole_slice(state_, list), entries, kernels_);
}

int Simulation::free_grains() const {
  const SystemParams& p = state_.params_host(0);
  return p.free_end - p.free_begin;
}

void Simulation::set_params(const SystemParams& params) {
  // The grain ranges belong to the state's layout, not to the physics: keep them.
  state_.params_host(0) = with_grain_ranges_of(state_.params_host(0), params);
  state_.upload_params();
}

void Simulation::set_walls(const WallState& walls) {
  state_.walls_host(0) = walls;
  state_.upload_walls();
}

WallState Simulation::walls() {
  state_.download_walls();
  return state_.walls_host(0);
}

ThermoRecord Simulation::thermo() {
  const ThermoSums sums = with_kernel_set(kernels_, [&](auto tag) {
    return thermo_sums<typename decltype(tag)::type::execution_space>(state_, neighbors_.contacts());
  });
  return thermo_record(step_, walls(), sums, neighbors_.rebuilds());
}

}  // namespace tremor
