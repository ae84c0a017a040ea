// Energy conservation of the step with e_n = 1 and mu_g = 0: then the damping is zero, the
// velocity predictor of the pair kernel has no effect and the scheme is plain velocity Verlet
// (second order, symplectic). Total energy = translational + rotational kinetic energy of the
// free grains + 0.5 kn delta^2 over touching pairs (wall contacts included). The walls are
// fixed: bottom amplitude 0, top wall of mass 1e30 under zero pressure (it moves by < 1e-30).
//
// Two packings of 216 free grains between two walls of 36 wall grains, periodic L = 6 in x, y,
// stacked as an FCC crystal with (001) layers parallel to the walls (layer = square lattice of
// spacing 1, next layer shifted by (1/2, 1/2) at height 1/sqrt(2); the wall layers continue the
// stacking), with jitter, random sizes, velocities and spins:
// - "persistent": diameters in [1.012, 1.018], so every nearest-neighbour pair overlaps by
//   0.6% .. 1.8% of d and no contact opens during the run. The force is then smooth along the
//   trajectory and velocity Verlet's energy error is bounded and O(dt^2): this packing carries
//   the second-order and no-drift checks.
// - "flickering": diameters in [0.99, 1.02], overlaps up to 2% of d, about a quarter of the
//   neighbour pairs open, and contacts keep opening and closing. The Hookean force has a kink
//   at delta = 0, so each contact event leaves an O(dt^2) energy error of random sign (for a
//   complete binary collision they cancel to O(dt^3)); the error then performs a random walk.
//   This is a property of velocity Verlet with Hookean contacts, not of this code: the test
//   shows the engine follows an independent textbook velocity Verlet step for step, and bounds
//   the error of the run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <utility>
#include <vector>

#include "tests/support/kernel_sets.hpp"
#include "tests/support/pair_data.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

using testing::contact_params;
using testing::grain;
using testing::make_simulation;
using testing::pair_records;

constexpr double box = 6.0;
constexpr int side = 6, layers = 6;

double mass_of(double r) { return 4.0 / 3.0 * pi * r * r * r; }

std::vector<HostGrain> fcc_packing(std::uint64_t seed, double dmin, double dmax, double jitter, double vmax,
                                   double wmax) {
  Random rng(seed);
  std::vector<HostGrain> g;
  const double h = std::sqrt(0.5);
  // Bottom wall = a "B" layer at z = 0, free layers alternate A (offset 0) and B (offset 1/2),
  // the top wall continues the stacking.
  for (int iy = 0; iy < side; ++iy)
    for (int ix = 0; ix < side; ++ix) g.push_back(grain(ix + 0.5, iy + 0.5, 0.0, 0.5, bottom_wall_grain));
  const double top_offset = layers % 2 == 0 ? 0.0 : 0.5;
  for (int iy = 0; iy < side; ++iy)
    for (int ix = 0; ix < side; ++ix)
      g.push_back(grain(ix + top_offset, iy + top_offset, (layers + 1) * h, 0.5, top_wall_grain));
  for (int iz = 0; iz < layers; ++iz)
    for (int iy = 0; iy < side; ++iy)
      for (int ix = 0; ix < side; ++ix) {
        const double o = iz % 2 == 0 ? 0.0 : 0.5;
        HostGrain q = grain(ix + o + rng.uniform(-jitter, jitter), iy + o + rng.uniform(-jitter, jitter),
                            (iz + 1) * h + rng.uniform(-jitter, jitter), 0.5 * rng.uniform(dmin, dmax));
        for (int c = 0; c < 3; ++c) {
          q.velocity[c] = rng.uniform(-vmax, vmax);
          q.omega[c] = rng.uniform(-wmax, wmax);
        }
        g.push_back(q);
      }
  return g;
}

std::vector<HostGrain> persistent_packing(std::uint64_t seed) {
  return fcc_packing(seed, 1.014, 1.02, 0.001, 0.004, 0.004);
}
std::vector<HostGrain> flickering_packing(std::uint64_t seed) {
  return fcc_packing(seed, 0.99, 1.02, 0.003, 0.005, 0.005);
}

// Contact time of the lightest pair (two of the smallest free grains) with e = 1.
double tc_min(const std::vector<HostGrain>& g) {
  double r = 1e300;
  for (const HostGrain& h : g)
    if (h.type == free_grain) r = std::min(r, h.radius);
  return contact_time(1.0, 0.0, 0.5 * mass_of(r));
}

SystemParams conservative_params(double dt) {
  SystemParams p = contact_params(Damping::restitution, 1.0, 0.0, dt, box);
  p.top_mass = 1e30;  // pressure 0, amplitude 0: both walls stay put
  return p;
}

using Touching = std::vector<std::pair<int, int>>;  // touching pairs by id, sorted

// Total mechanical energy; optionally the touching pairs (by id) and their count.
double energy(Simulation& sim, long* contacts = nullptr, Touching* touching = nullptr) {
  const Grains& g = sim.state().grains;
  const auto v = testing::host_rows(g.velocity);
  const auto w = testing::host_rows(g.omega);
  auto mass = Kokkos::create_mirror_view_and_copy(HostSpace(), g.mass);
  auto inv_i = Kokkos::create_mirror_view_and_copy(HostSpace(), g.inv_inertia);
  auto type = Kokkos::create_mirror_view_and_copy(HostSpace(), g.type);
  double e = 0;
  for (int i = 0; i < g.count; ++i)
    if (type(i) == free_grain) e += 0.5 * mass(i) * norm2(v[i]) + 0.5 * norm2(w[i]) / inv_i(i);
  long n = 0;
  if (touching) touching->clear();
  for (const auto& p : pair_records(sim))
    if (p.touching()) {
      e += 0.5 * p.overlap() * p.overlap();  // kn = 1
      ++n;
      if (touching) touching->emplace_back(p.id_first, p.id_second);
    }
  if (touching) std::sort(touching->begin(), touching->end());
  if (contacts) *contacts = n;
  return e;
}

// Elastic energy by brute force over all pairs of the downloaded grains (independent of the
// neighbour list), for cross-checking the list-based sum.
double brute_force_elastic(const std::vector<HostGrain>& g) {
  double e = 0;
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      if (g[i].type != free_grain && g[j].type != free_grain) continue;
      double d[3];
      for (int a = 0; a < 3; ++a) d[a] = g[i].position[a] - g[j].position[a];
      for (int a = 0; a < 2; ++a) d[a] -= box * std::round(d[a] / box);
      const double rs = g[i].radius + g[j].radius, r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
      if (r2 < rs * rs) {
        const double delta = rs - std::sqrt(r2);
        e += 0.5 * delta * delta;
      }
    }
  return e;
}

struct EnergyRun {
  double e0 = 0;
  double max_err = 0;    // max |E - E0| / E0 over the samples
  double drift = 0;      // least-squares slope of (E - E0)/E0 times the duration
  double amplitude = 0;  // max deviation of (E - E0)/E0 from that straight line
  long min_contacts = 0, max_contacts = 0;
  long contact_changes = 0;  // pairs that opened or closed between consecutive samples
};

// Runs for `duration` at time step dt, sampling the energy at fixed times (every `sample_dt`).
EnergyRun run_energy(const std::vector<HostGrain>& grains, double dt, double duration, double sample_dt,
                     bool count_changes) {
  Simulation sim = make_simulation(grains, conservative_params(dt), Damping::restitution, false);
  const auto every = static_cast<std::int64_t>(std::llround(sample_dt / dt));
  const auto steps = static_cast<std::int64_t>(std::llround(duration / dt));
  EnergyRun out;
  Touching before, now;
  long c = 0;
  out.e0 = energy(sim, &c, count_changes ? &before : nullptr);
  out.min_contacts = out.max_contacts = c;
  std::vector<double> t, err;
  for (std::int64_t s = 0; s < steps; s += every) {
    sim.advance(every);
    const double e = energy(sim, &c, count_changes ? &now : nullptr);
    t.push_back(static_cast<double>(s + every) * dt);
    err.push_back((e - out.e0) / out.e0);
    out.max_err = std::max(out.max_err, std::fabs(err.back()));
    out.min_contacts = std::min(out.min_contacts, c);
    out.max_contacts = std::max(out.max_contacts, c);
    if (count_changes) {
      Touching changed;
      std::set_symmetric_difference(before.begin(), before.end(), now.begin(), now.end(), std::back_inserter(changed));
      out.contact_changes += static_cast<long>(changed.size());
      std::swap(before, now);
    }
  }
  // The list-based elastic energy agrees with a brute-force sum (no touching pair missed).
  {
    const auto g = download_grains(sim.state());
    double elastic = 0;
    for (const auto& p : pair_records(sim))
      if (p.touching()) elastic += 0.5 * p.overlap() * p.overlap();
    EXPECT_NEAR(elastic, brute_force_elastic(g), 1e-12 * elastic);  // summation order only
  }
  const double n = static_cast<double>(t.size());
  double tm = 0, em = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    tm += t[k] / n;
    em += err[k] / n;
  }
  double num = 0, den = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    num += (t[k] - tm) * (err[k] - em);
    den += (t[k] - tm) * (t[k] - tm);
  }
  const double slope = num / den;
  out.drift = slope * (t.back() - t.front());
  for (std::size_t k = 0; k < t.size(); ++k)
    out.amplitude = std::max(out.amplitude, std::fabs(err[k] - em - slope * (t[k] - tm)));
  return out;
}

TEST(EnergyConservation, RestitutionOneMeansNoDamping) {
  EXPECT_EQ(restitution_damping(1.0), 0.0);
  HookeHistory<Damping::restitution> law{HookeHistoryParams{1.0, 2.0 / 7.0, restitution_damping(1.0), 0.5, 0.0}};
  EXPECT_EQ(law.normal_damping(0.3), 0.0);
}

// Second order and no secular drift, on the packing whose contacts all persist.
// Duration: 1e5 steps at dt = t_c/50 (the same physical time at t_c/25 and t_c/100): about
// 9 s with 1 or 2 threads on an idle machine (16 s on a loaded one).
TEST(EnergyConservation, PersistentContactsSecondOrderWithoutDrift) {
  const auto grains = persistent_packing(1);
  const double tc = tc_min(grains);
  const double duration = 1e5 * tc / 50.0;
  const double sample_dt = tc / 5.0;  // 10 samples per t_c at every dt, at the same times
  EnergyRun runs[3];
  const double factors[3] = {25.0, 50.0, 100.0};
  for (int k = 0; k < 3; ++k) runs[k] = run_energy(grains, tc / factors[k], duration, sample_dt, false);
  for (int k = 0; k < 3; ++k) {
    std::printf("[ info ] dt = t_c/%g: max |dE|/E0 = %.3e, drift = %.3e, amplitude = %.3e, contacts %ld..%ld\n",
                factors[k], runs[k].max_err, runs[k].drift, runs[k].amplitude, runs[k].min_contacts,
                runs[k].max_contacts);
    // The premise: every one of the 1440 nearest-neighbour contacts (1152 between free grains,
    // 288 with wall grains) stays closed all run long, so the force is smooth along the path.
    EXPECT_EQ(runs[k].min_contacts, 1440);
    EXPECT_EQ(runs[k].max_contacts, 1440);
  }
  const double r1 = runs[0].max_err / runs[1].max_err, r2 = runs[1].max_err / runs[2].max_err;
  std::printf("[ info ] max-error ratios: t_c/25 -> t_c/50 %.3f, t_c/50 -> t_c/100 %.3f\n", r1, r2);
  // Second order: halving dt divides the error by 4 asymptotically (measured 3.97 .. 4.05
  // over 4 seeds: the maxima fall on slightly different states at different dt).
  // A bound of exactly 4 would fail for a correct second-order scheme about half the time;
  // 3.7 keeps a 7% margin and is far from the ratio 2 of a first-order error.
  EXPECT_GT(r1, 3.7);
  EXPECT_GT(r2, 3.7);
  // No secular growth at the default dt = t_c/50: the linear trend over the whole run is
  // below 1e-5 of E0 (measured <= 1.1e-7 over 4 seeds; an energy-pumping step grows
  // linearly in time) and below a tenth of the bounded oscillation (measured <= 0.4%).
  EXPECT_LT(std::fabs(runs[1].drift), 1e-5);
  EXPECT_LT(std::fabs(runs[1].drift), 0.1 * runs[1].amplitude);
  // And the bounded error itself is small (measured 5.3e-5 of E0; E0 is mostly the static
  // elastic energy of the compressed crystal): 2e-4 flags a 4x larger error constant.
  EXPECT_LT(runs[1].max_err, 2e-4);
}

// With mu_g = 0 the frictional law caps the tangential force at exactly 0 (and resets the
// history to 0), so it must reproduce the frictionless law bit for bit, spins included.
TEST(EnergyConservation, FrictionalLawWithZeroMuIsTheFrictionlessLaw) {
  TREMOR_SKIP_UNLESS_DETERMINISTIC_SUMS();
  const auto grains = flickering_packing(2);
  const double dt = tc_min(grains) / 50.0;
  Simulation a = make_simulation(grains, conservative_params(dt), Damping::restitution, false);
  Simulation b = make_simulation(grains, conservative_params(dt), Damping::restitution, true);
  a.advance(3000);  // contacts open and close meanwhile (see the next test)
  b.advance(3000);
  const auto ga = download_grains(a.state()), gb = download_grains(b.state());
  for (std::size_t i = 0; i < ga.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      ASSERT_EQ(ga[i].position[c], gb[i].position[c]) << "grain " << i;
      ASSERT_EQ(ga[i].velocity[c], gb[i].velocity[c]) << "grain " << i;
      ASSERT_EQ(ga[i].omega[c], gb[i].omega[c]) << "grain " << i;
      if (grains[i].type == free_grain) {
        ASSERT_EQ(gb[i].omega[c], grains[i].omega[c]);  // no torque at all
      }
    }
  EXPECT_EQ(energy(a), energy(b));
}

// Textbook velocity Verlet on the host, O(N^2): Hookean normal force only, fixed wall grains.
struct ReferenceVerlet {
  std::vector<HostGrain> g;
  double dt;
  std::vector<Vec3> f;

  void forces() {
    f.assign(g.size(), Vec3{});
    for (std::size_t i = 0; i < g.size(); ++i)
      for (std::size_t j = i + 1; j < g.size(); ++j) {
        if (g[i].type != free_grain && g[j].type != free_grain) continue;
        Vec3 d{g[i].position[0] - g[j].position[0], g[i].position[1] - g[j].position[1],
               g[i].position[2] - g[j].position[2]};
        d.x -= box * std::round(d.x / box);
        d.y -= box * std::round(d.y / box);
        const double rs = g[i].radius + g[j].radius, r2 = norm2(d);
        if (r2 >= rs * rs) continue;
        const double r = std::sqrt(r2);
        const Vec3 F = d * ((rs - r) / r);
        f[i] += F;
        f[j] -= F;
      }
  }
  void kick(std::size_t i) {
    const double h = 0.5 * dt / g[i].mass;
    g[i].velocity[0] += h * f[i].x;
    g[i].velocity[1] += h * f[i].y;
    g[i].velocity[2] += h * f[i].z;
  }
  void step() {
    for (std::size_t i = 0; i < g.size(); ++i)
      if (g[i].type == free_grain) {
        kick(i);
        for (int a = 0; a < 3; ++a) g[i].position[a] += dt * g[i].velocity[a];
      }
    forces();
    for (std::size_t i = 0; i < g.size(); ++i)
      if (g[i].type == free_grain) kick(i);
  }
};

// Contact events: the engine is textbook velocity Verlet (checked against an independent
// implementation), and the random-walk energy error of 1e5 steps at t_c/50 stays small.
TEST(EnergyConservation, FlickeringContactsFollowTextbookVerletAndStayBounded) {
  const auto grains = flickering_packing(1);
  const double tc = tc_min(grains), dt = tc / 50.0;
  {
    Simulation sim = make_simulation(grains, conservative_params(dt), Damping::restitution, false);
    std::vector<HostGrain> init = grains;
    for (HostGrain& h : init) h.mass = mass_of(h.radius);
    ReferenceVerlet ref{init, dt, {}};
    ref.forces();
    const int steps = 1000;  // 20 t_c, with contact events; before chaos amplifies rounding
    for (int s = 0; s < steps; ++s) ref.step();
    sim.advance(steps);
    const auto g = download_grains(sim.state());
    double dx = 0, dv = 0;
    for (std::size_t i = 0; i < g.size(); ++i)
      for (int a = 0; a < 3; ++a) {
        double d = g[i].position[a] - ref.g[i].position[a];
        if (a < 2) d -= box * std::round(d / box);  // the engine wraps x, y into [0, L)
        dx = std::max(dx, std::fabs(d));
        dv = std::max(dv, std::fabs(g[i].velocity[a] - ref.g[i].velocity[a]));
      }
    std::printf("[ info ] engine vs reference Verlet after %d steps: max |dx| = %.2e, max |dv| = %.2e\n", steps, dx,
                dv);
    // Only the force summation order differs (rounding ~1e-17 per step), amplified by the
    // chaotic dynamics to ~1e-13 after 1000 steps (measured 2e-13); any difference in the
    // scheme (an O(dt^2) or O(dt^3) local error) would show at >= 1e-6.
    EXPECT_LT(dx, 1e-9);
    EXPECT_LT(dv, 1e-9);
  }
  const EnergyRun run = run_energy(grains, dt, 1e5 * dt, tc / 5.0, true);
  std::printf(
      "[ info ] flickering, dt = t_c/50, 1e5 steps: max |dE|/E0 = %.3e, drift = %.3e, amplitude = %.3e, "
      "contacts %ld..%ld, %ld contact changes seen\n",
      run.max_err, run.drift, run.amplitude, run.min_contacts, run.max_contacts, run.contact_changes);
  // The premise: many contact events (sampled every t_c/5, so a lower bound).
  EXPECT_GT(run.contact_changes, 10000);
  // Bounded: measured 2.4e-4 here and 1.5e-4 .. 3.3e-4 for 3 seeds of the same packing with
  // less jitter (a random walk of the per-event errors); 1e-3 leaves room for its spread. A first-order or dissipative
  // step would lose or gain energy of order (dt/t_c) per contact time, i.e. O(1) of E0 over this run.
  EXPECT_LT(run.max_err, 1e-3);
}

}  // namespace
}  // namespace tremor
