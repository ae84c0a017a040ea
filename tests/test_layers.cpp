// Layer reductions (kernels/sample/layers.hpp) against a host reference computed from the
// same configuration, and the branch-split contact stress against the global virial.
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/sample/layer_sampler.hpp"
#include "tests/support/packings.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

namespace lf = layer_fields;

struct Reference {
  std::vector<double> g1, g2, p1, p2;
};

double slab(double zc, double R, double a, double b) {
  const double lo = std::max(a, zc - R), hi = std::min(b, zc + R);
  if (hi <= lo) return 0;
  // integral of pi (R^2 - (z - zc)^2) dz, by Simpson (exact for a quadratic)
  auto area = [&](double z) { return pi * (R * R - (z - zc) * (z - zc)); };
  return (hi - lo) / 6.0 * (area(lo) + 4 * area(0.5 * (lo + hi)) + area(hi));
}

// Host reference with the definitions of physics.md section 4, written independently.
// pair_force: each listed pair's force (Simulation::pair_forces).
Reference reference(const std::vector<HostGrain>& g, const ContactList& list, const DeviceView<double* [3]>& pair_force,
                    const LayerGeometry& geo, double L) {
  const int slots = geo.layers + 1;
  Reference r;
  r.g1.assign(slots * lf::grain_pass1, 0);
  r.g2.assign(slots * lf::grain_pass2, 0);
  r.p1.assign(slots * lf::pair_pass1, 0);
  r.p2.assign(slots * lf::pair_pass2, 0);
  auto layer = [&](double z) {
    const int k = static_cast<int>(std::floor((z - geo.z0 - geo.offset) / geo.h)) - geo.k_min;
    return k >= 0 && k < geo.layers ? k : -1;
  };
  auto sym = [](double* o, double w, const double* a, const double* b) {
    const int ia[6] = {0, 1, 2, 0, 0, 1}, ib[6] = {0, 1, 2, 1, 2, 2};
    for (int c = 0; c < 6; ++c) o[c] += w * 0.5 * (a[ia[c]] * b[ib[c]] + a[ib[c]] * b[ia[c]]);
  };
  for (const HostGrain& h : g) {
    if (h.type != free_grain) continue;
    for (int s : {layer(h.position[2]), geo.layers}) {
      if (s < 0) continue;
      double* o = &r.g1[s * lf::grain_pass1];
      o[lf::count] += 1;
      o[lf::mass] += h.mass;
      for (int a = 0; a < 3; ++a) o[lf::momentum + a] += h.mass * h.velocity[a];
    }
    r.g1[geo.layers * lf::grain_pass1 + lf::solid_volume] += 4.0 / 3.0 * pi * std::pow(h.radius, 3);
    for (int k = 0; k < geo.layers; ++k)
      r.g1[k * lf::grain_pass1 + lf::solid_volume] +=
          slab(h.position[2], h.radius, layer_lower(geo, k), layer_lower(geo, k) + geo.h);
  }
  for (const HostGrain& h : g) {
    if (h.type != free_grain) continue;
    for (int s : {layer(h.position[2]), geo.layers}) {
      if (s < 0) continue;
      const double* o = &r.g1[s * lf::grain_pass1];
      double dv[3];
      for (int a = 0; a < 3; ++a) dv[a] = h.velocity[a] - o[lf::momentum + a] / o[lf::mass];
      sym(&r.g2[s * lf::grain_pass2 + lf::dvdv], 1.0, dv, dv);
      sym(&r.g2[s * lf::grain_pass2 + lf::m_dvdv], h.mass, dv, dv);
    }
  }
  auto first = Kokkos::create_mirror_view_and_copy(HostSpace(), list.first);
  auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
  auto force = Kokkos::create_mirror_view_and_copy(HostSpace(), pair_force);
  struct Contact {
    double r[3], n[3], F[3];
    int mid;
  };
  std::vector<Contact> contacts;
  for (int p = 0; p < list.pairs; ++p) {
    const HostGrain &a = g[first(p)], &b = g[second(p)];
    double d[3];
    for (int c = 0; c < 3; ++c) d[c] = a.position[c] - b.position[c];
    for (int c = 0; c < 2; ++c) d[c] -= L * std::round(d[c] / L);
    const double dist = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (dist >= a.radius + b.radius) continue;
    Contact ct;
    for (int c = 0; c < 3; ++c) {
      ct.r[c] = d[c];
      ct.n[c] = d[c] / dist;
      ct.F[c] = force(p, c);
    }
    ct.mid = layer(b.position[2] + 0.5 * d[2]);
    contacts.push_back(ct);
    // stress: split by length, by brute force over all layers
    const double zlo = std::min(a.position[2], b.position[2]), zhi = std::max(a.position[2], b.position[2]);
    for (int k = 0; k < geo.layers; ++k) {
      const double lo = std::max(zlo, layer_lower(geo, k)), hi = std::min(zhi, layer_lower(geo, k) + geo.h);
      const double frac = zhi > zlo ? std::max(0.0, hi - lo) / (zhi - zlo) : (layer(zlo) == k ? 1.0 : 0.0);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r.p1[k * lf::pair_pass1 + lf::rF + 3 * i + j] += frac * ct.r[i] * ct.F[j];
    }
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.p1[geo.layers * lf::pair_pass1 + lf::rF + 3 * i + j] += ct.r[i] * ct.F[j];
    for (const HostGrain* e : {&a, &b}) {
      if (e->type != free_grain) continue;
      const int k = layer(e->position[2]);
      if (k >= 0) r.p1[k * lf::pair_pass1 + lf::contact_ends] += 1;
      r.p1[geo.layers * lf::pair_pass1 + lf::contact_ends] += 1;
    }
    for (int s : {ct.mid, geo.layers}) {
      if (s < 0) continue;
      r.p1[s * lf::pair_pass1 + lf::contacts] += 1;
      sym(&r.p1[s * lf::pair_pass1 + lf::nn], 1.0, ct.n, ct.n);
    }
  }
  for (const Contact& ct : contacts) {
    for (int s : {ct.mid, geo.layers}) {
      if (s < 0) continue;
      const double nc = r.p1[s * lf::pair_pass1 + lf::contacts];
      double ac[3][3];
      const int ia[6] = {0, 1, 2, 0, 0, 1}, ib[6] = {0, 1, 2, 1, 2, 2};
      for (int c = 0; c < 6; ++c) {
        const double v = 7.5 * (r.p1[s * lf::pair_pass1 + lf::nn + c] / nc - (c < 3 ? 1.0 / 3.0 : 0.0));
        ac[ia[c]][ib[c]] = ac[ib[c]][ia[c]] = v;
      }
      double acnn = 0;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) acnn += ac[i][j] * ct.n[i] * ct.n[j];
      const double w = 1.0 / (nc * (1 + acnn));
      const double fn = ct.F[0] * ct.n[0] + ct.F[1] * ct.n[1] + ct.F[2] * ct.n[2];
      double ft[3];
      for (int c = 0; c < 3; ++c) ft[c] = ct.F[c] - fn * ct.n[c];
      const double ftm = std::sqrt(ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2]);
      sym(&r.p2[s * lf::pair_pass2 + lf::fn_nn], w * fn, ct.n, ct.n);
      sym(&r.p2[s * lf::pair_pass2 + lf::ft_nn], w * ftm, ct.n, ct.n);
      sym(&r.p2[s * lf::pair_pass2 + lf::ft_n], w, ft, ct.n);
    }
  }
  return r;
}

// Dense random packing between two walls, with random velocities and spins, a few
// hundred steps in so that contacts carry normal and tangential forces.

void expect_close(const std::vector<double>& got, const std::vector<double>& want, const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  double scale = 0;
  for (double w : want) scale = std::max(scale, std::fabs(w));
  for (std::size_t k = 0; k < got.size(); ++k)
    EXPECT_NEAR(got[k], want[k], 1e-11 * std::max(scale, 1e-300)) << what << " entry " << k;
}

TEST(LayerSampler, MatchesHostReference) {
  for (std::uint64_t seed : {1u, 2u}) {
    Simulation sim = testing::random_packing(seed);
    LayerGeometry geo;
    geo.z0 = 0;
    geo.h = 0.8;
    geo.offset = seed == 2 ? 0.3 : 0.0;  // layer edges shifted by sample.layer_offset
    geo.k_min = -2;
    geo.layers = 14;
    geo.area = 36;
    LayerSampler sampler(geo);
    const LayerSums sums = sim.sample_layers(sampler);
    const Reference ref =
        reference(download_grains(sim.state()), sim.neighbors().contacts(), sim.pair_forces(), geo, 6.0);
    expect_close(sums.grain1, ref.g1, "grain pass 1");
    expect_close(sums.grain2, ref.g2, "grain pass 2");
    expect_close(sums.pair1, ref.p1, "pair pass 1");
    expect_close(sums.pair2, ref.p2, "pair pass 2");
    EXPECT_GT(sums.pair_pass1(geo.layers)[lf::contacts], 100);
  }
}

TEST(LayerSampler, BranchSplitStressSumsToVirial) {
  Simulation sim = testing::random_packing(3);
  for (double h : {1.0, 0.37, 2.5}) {
    LayerGeometry geo;
    geo.h = h;
    geo.offset = 0.45 * h;
    geo.k_min = static_cast<int>(std::floor(-1.2 / h));
    geo.layers = static_cast<int>(std::ceil(9.0 / h)) - geo.k_min;
    geo.area = 36;
    LayerSampler sampler(geo);
    const LayerSums sums = sim.sample_layers(sampler);
    for (int c = 0; c < 9; ++c) {
      double layered = 0;
      for (int k = 0; k < geo.layers; ++k) layered += sums.pair_pass1(k)[lf::rF + c];
      const double global = sums.pair_pass1(geo.layers)[lf::rF + c];
      EXPECT_NEAR(layered, global, 1e-12 * std::fabs(sums.pair_pass1(geo.layers)[lf::rF + 8]))
          << "component " << c << " h " << h;
    }
    double volume = 0;
    for (int k = 0; k < geo.layers; ++k) volume += sums.grain_pass1(k)[lf::solid_volume];
    EXPECT_NEAR(volume, sums.grain_pass1(geo.layers)[lf::solid_volume], 1e-10 * volume);
  }
}

}  // namespace
}  // namespace tremor
