#pragma once
// Runs the four layer passes of kernels/sample/layers.hpp on a sample step and returns the
// raw per-layer sums on the host. Nothing here runs on other steps; the small device
// arrays it needs between passes are allocated once.
#include <utility>
#include <vector>

#include "kernels/sample/layers.hpp"
#include "kernels/state/system_slice.hpp"

namespace tremor {

class LayerSampler {
 public:
  LayerSampler() = default;
  explicit LayerSampler(const LayerGeometry& geometry)
      : geo_(geometry),
        mean_velocity_("layer_mean_velocity", geometry.layers + 1),
        contact_anisotropy_("layer_contact_anisotropy", geometry.layers + 1),
        contact_count_("layer_contact_count", geometry.layers + 1) {}

  const LayerGeometry& geometry() const { return geo_; }

  // force: p -> the force of pair p at the last evaluation (StoredPairForce,
  // kernels/contact/pair_forces.hpp; Simulation::sample_layers passes the run's law).
  // slice: the system sampled (whole_slice for a one-system state).
  // Space: the execution space of the reductions.
  template <class PairForce, class Space = ExecSpace>
  LayerSums sample(const State& state, const ContactList& list, const PairForce& force, const SystemSlice& slice) {
    const int slots = geo_.layers + 1;
    LayerSums out;
    out.layers = geo_.layers;
    const Grains& g = state.grains;
    const double L = state.params_host(slice.system).L;
    const std::pair<int, int> grains{slice.grain_begin, slice.grain_end}, pairs{slice.pair_begin, slice.pair_end};

    GrainPass1 g1;
    g1.value_count = static_cast<unsigned>(slots * layer_fields::grain_pass1);
    g1.x = g.position;
    g1.v = g.velocity;
    g1.rad = g.radius;
    g1.mass = g.mass;
    g1.type = g.type;
    g1.geo = geo_;
    out.grain1 = reduce<Space>(g1, grains);

    // Mean velocities, then fluctuations about them.
    auto mean = Kokkos::create_mirror_view(mean_velocity_);
    for (int s = 0; s < slots; ++s) {
      const double* a = out.grain_pass1(s);
      for (int c = 0; c < 3; ++c)
        mean(s, c) = a[layer_fields::mass] > 0 ? a[layer_fields::momentum + c] / a[layer_fields::mass] : 0.0;
    }
    Kokkos::deep_copy(mean_velocity_, mean);
    GrainPass2 g2;
    g2.value_count = static_cast<unsigned>(slots * layer_fields::grain_pass2);
    g2.x = g.position;
    g2.v = g.velocity;
    g2.mass = g.mass;
    g2.type = g.type;
    g2.mean_velocity = mean_velocity_;
    g2.geo = geo_;
    out.grain2 = reduce<Space>(g2, grains);

    PairPass1<PairForce> p1(force);
    p1.value_count = static_cast<unsigned>(slots * layer_fields::pair_pass1);
    p1.x = g.position;
    p1.rad = g.radius;
    p1.type = g.type;
    p1.first = list.first;
    p1.second = list.second;
    p1.geo = geo_;
    p1.L = L;
    out.pair1 = reduce<Space>(p1, pairs);

    // Contact anisotropy a^c = (15/2)(phi - I/3) per slot weights the force fabrics.
    auto ac = Kokkos::create_mirror_view(contact_anisotropy_);
    auto nc = Kokkos::create_mirror_view(contact_count_);
    for (int s = 0; s < slots; ++s) {
      const double* a = out.pair_pass1(s);
      const double n = a[layer_fields::contacts];
      nc(s) = n > 0 ? n : 1.0;
      for (int c = 0; c < 6; ++c) {
        const double phi = n > 0 ? a[layer_fields::nn + c] / n : 0.0;
        ac(s, c) = n > 0 ? 7.5 * (phi - (c < 3 ? 1.0 / 3.0 : 0.0)) : 0.0;
      }
    }
    Kokkos::deep_copy(contact_anisotropy_, ac);
    Kokkos::deep_copy(contact_count_, nc);
    PairPass2<PairForce> p2(force);
    p2.value_count = static_cast<unsigned>(slots * layer_fields::pair_pass2);
    p2.x = g.position;
    p2.rad = g.radius;
    p2.first = list.first;
    p2.second = list.second;
    p2.contact_anisotropy = contact_anisotropy_;
    p2.contact_count = contact_count_;
    p2.geo = geo_;
    p2.L = L;
    out.pair2 = reduce<Space>(p2, pairs);
    return out;
  }

 private:
  template <class Space, class Functor>
  static std::vector<double> reduce(const Functor& f, std::pair<int, int> range) {
    std::vector<double> sums(f.value_count, 0.0);
    Kokkos::View<double*, HostSpace, Kokkos::MemoryTraits<Kokkos::Unmanaged>> result(sums.data(), sums.size());
    Kokkos::parallel_reduce("tremor::layer_pass", Kokkos::RangePolicy<Space>(range.first, range.second), f, result);
    return sums;
  }

  LayerGeometry geo_;
  DeviceView<double* [3]> mean_velocity_;
  DeviceView<double* [6]> contact_anisotropy_;
  DeviceView<double*> contact_count_;
};

}  // namespace tremor
