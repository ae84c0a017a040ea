#pragma once
// Binary head-on impacts through the full step kernels (test_contact_law.cpp checks them
// against the analytic restitution and contact time; test_stress.cpp sweeps dt with them).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "kernels/contact/hooke_history.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor::testing {

inline double mass_of(double r) { return 4.0 / 3.0 * pi * r * r * r; }

struct ImpactResult {
  double restitution;
  double contact_time;
};

// Two free grains (or a grain onto a wall grain) approaching head-on along z.
inline ImpactResult head_on(Damping mode, double e_or_gamma, double r1, double r2, bool wall, double dt_over_tc,
                            double* tc_out = nullptr) {
  const double m1 = mass_of(r1), m2 = mass_of(r2);
  const double meff = wall ? m1 : m1 * m2 / (m1 + m2);
  // restitution mode: restitution_damping(e) = eta_n / sqrt(kn meff) = gamma_n / w0
  const double gamma_n = mode == Damping::restitution ? restitution_gamma_n(1.0, e_or_gamma, meff) : e_or_gamma;
  const double tc = contact_time(1.0, gamma_n, meff);
  if (tc_out) *tc_out = tc;
  const double dt = tc * dt_over_tc;
  const double gap = 0.01, v0 = 0.1;
  std::vector<HostGrain> grains;
  if (wall) {
    grains.push_back(grain(5, 5, 5, r2, bottom_wall_grain));
    HostGrain g = grain(5, 5, 5 + r1 + r2 + gap, r1);
    g.velocity[2] = -v0;
    grains.push_back(g);
  } else {
    HostGrain a = grain(5, 5, 5, r2);
    HostGrain b = grain(5, 5, 5 + r1 + r2 + gap, r1);
    a.velocity[2] = +0.5 * v0;
    b.velocity[2] = -0.5 * v0;
    grains.push_back(a);
    grains.push_back(b);
  }
  Simulation sim = make_simulation(grains, contact_params(mode, e_or_gamma, 0.5, dt), mode, true);
  int steps_in_contact = 0;
  bool touched = false;
  for (int s = 0; s < 100000; ++s) {
    sim.advance(1);
    auto g = download_grains(sim.state());
    const double dist = g[1].position[2] - g[0].position[2];
    const bool touching = dist < r1 + r2;
    if (touching) {
      ++steps_in_contact;
      touched = true;
    } else if (touched) {
      const double vrel = g[1].velocity[2] - g[0].velocity[2];
      return {vrel / v0, steps_in_contact * dt};
    }
  }
  ADD_FAILURE() << "the contact never ended";
  return {0, 0};
}

}  // namespace tremor::testing
