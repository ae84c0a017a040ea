#pragma once
// Host copies of per-pair and per-grain data of a running Simulation, for physics tests
// that inspect forces, histories and overlaps step by step.
#include <cmath>
#include <vector>

#include "kernels/neighbor/contact_list.hpp"
#include "src/engine/simulation.hpp"

namespace tremor::testing {

// One candidate pair of the current contact list, as the pair kernel last saw it.
struct PairRecord {
  int first = 0, second = 0;        // grain indices (first has the lower id)
  int id_first = 0, id_second = 0;  // permanent ids
  Vec3 delta;                       // x_first - x_second (minimum image in x, y)
  double r = 0;                     // |delta|
  double radsum = 0;                // R_first + R_second
  Vec3 force;                       // pair force at the last evaluation: on first, from second
  Vec3 shear;                       // tangential history of first relative to second

  // The pair kernel's own test (rsq < radsum^2), not r < radsum, so the two never disagree.
  bool touching() const { return norm2(delta) < radsum * radsum; }
  double overlap() const { return radsum - r; }
  Vec3 normal() const { return delta * (1.0 / r); }  // from second to first
  double normal_force() const { return dot(force, normal()); }
  Vec3 tangential_force() const { return force - normal() * normal_force(); }
};

inline std::vector<PairRecord> pair_records(Simulation& sim) {
  const Grains& g = sim.state().grains;
  const ContactList& list = sim.neighbors().contacts();
  const double L = sim.params().L;
  auto x = Kokkos::create_mirror_view_and_copy(HostSpace(), g.position);
  auto rad = Kokkos::create_mirror_view_and_copy(HostSpace(), g.radius);
  auto id = Kokkos::create_mirror_view_and_copy(HostSpace(), g.id);
  auto first = Kokkos::create_mirror_view_and_copy(HostSpace(), list.first);
  auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
  auto shear = Kokkos::create_mirror_view_and_copy(HostSpace(), list.shear);
  auto force = Kokkos::create_mirror_view_and_copy(HostSpace(), sim.pair_forces());
  std::vector<PairRecord> out(static_cast<std::size_t>(list.pairs));
  for (int p = 0; p < list.pairs; ++p) {
    PairRecord& r = out[static_cast<std::size_t>(p)];
    r.first = first(p);
    r.second = second(p);
    r.id_first = id(r.first);
    r.id_second = id(r.second);
    // The same expressions as the pair kernel, so n is bit-identical to the kernel's.
    r.delta = Vec3{minimum_image(x(r.first, 0) - x(r.second, 0), L), minimum_image(x(r.first, 1) - x(r.second, 1), L),
                   x(r.first, 2) - x(r.second, 2)};
    r.r = std::sqrt(norm2(r.delta));
    r.radsum = rad(r.first) + rad(r.second);
    r.force = load3(force, p);
    r.shear = load3(shear, p);
  }
  return out;
}

// The record of the pair of grains with ids a and b (either order); nullptr if the pair is
// not in the current list.
inline const PairRecord* find_pair(const std::vector<PairRecord>& pairs, int a, int b) {
  for (const PairRecord& p : pairs)
    if ((p.id_first == a && p.id_second == b) || (p.id_first == b && p.id_second == a)) return &p;
  return nullptr;
}

// A [n][3] device view copied to the host as Vec3 rows.
template <class View>
std::vector<Vec3> host_rows(const View& v) {
  auto h = Kokkos::create_mirror_view_and_copy(HostSpace(), v);
  std::vector<Vec3> out(h.extent(0));
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = load3(h, static_cast<int>(i));
  return out;
}

// Writes host rows into a [n][3] device view.
template <class View>
void upload_rows(const View& v, const std::vector<Vec3>& rows) {
  auto h = Kokkos::create_mirror_view(v);
  for (std::size_t i = 0; i < rows.size(); ++i) store3(h, static_cast<int>(i), rows[i]);
  Kokkos::deep_copy(v, h);
}

// Sets one entry of a 1-D device view (e.g. a grain's inverse inertia).
template <class View>
void set_entry(const View& v, int i, typename View::non_const_value_type value) {
  auto h = Kokkos::create_mirror_view_and_copy(HostSpace(), v);
  h(i) = value;
  Kokkos::deep_copy(v, h);
}

inline double norm(const Vec3& a) { return std::sqrt(norm2(a)); }

}  // namespace tremor::testing
