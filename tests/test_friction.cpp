// Coulomb friction through the full step kernels (physics.md section 2): the cap on every
// pair force (rebuilt from the history) during oblique impacts, Coulomb sliding and the 5/7 rolling law of a
// sphere on a flat wall, static sticking and its release at mu_g |F_n|, and the history
// reset when a contact opens.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>
#include <vector>

#include "tests/support/pair_data.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

using testing::contact_params;
using testing::find_pair;
using testing::grain;
using testing::host_rows;
using testing::make_simulation;
using testing::norm;
using testing::pair_records;
using testing::PairRecord;
using testing::upload_rows;

double mass_of(double r) { return 4.0 / 3.0 * pi * r * r * r; }

// dt = t_c / 50 for a restitution-mode pair of effective mass meff (physics.md section 2).
double step_for(double e, double meff) {
  const double gamma_n = restitution_gamma_n(1.0, e, meff);
  return contact_time(1.0, gamma_n, meff) / 50.0;
}

// Least-squares slope of y(t).
double slope(const std::vector<double>& t, const std::vector<double>& y) {
  const double n = static_cast<double>(t.size());
  double st = 0, sy = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    st += t[k];
    sy += y[k];
  }
  const double tm = st / n, ym = sy / n;
  double num = 0, den = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    num += (t[k] - tm) * (y[k] - ym);
    den += (t[k] - tm) * (t[k] - tm);
  }
  return num / den;
}

// ---------------------------------------------------------------------------------------
// Oblique impacts: grain a (free, or a bottom-wall grain) is hit by grain b at an angle;
// (mu_g, |v_t|/|v_n| at first touch, wall).
class ObliqueImpact : public ::testing::TestWithParam<std::tuple<double, double, bool>> {};

TEST_P(ObliqueImpact, TangentialPairForceNeverExceedsCoulombAndHistoryClearsOnRelease) {
  const auto [mu, ratio, wall] = GetParam();
  const double e = 0.5;  // damped: F_n changes sign near the end of the contact
  const double ra = 0.5, rb = wall ? 0.45 : 0.55;
  const double ma = mass_of(ra), mb = mass_of(rb);
  const double meff = wall ? mb : ma * mb / (ma + mb);
  const double dt = step_for(e, meff);
  // Line of centres at first touch (from a to b), tilted out of the axes, and a tangent.
  const double theta = 0.3;
  const Vec3 n0{std::sin(theta), 0.0, std::cos(theta)};
  Vec3 t0{std::cos(theta), 0.6, -std::sin(theta)};  // both terms are normal to n0
  t0 = t0 * (1.0 / norm(t0));
  const double vn0 = 0.1;
  const Vec3 vrel = n0 * (-vn0) + t0 * (ratio * vn0);  // v_b - v_a
  const Vec3 xa{5, 5, 5};
  const Vec3 xb = xa + n0 * (ra + rb + 0.01);
  HostGrain a = grain(xa.x, xa.y, xa.z, ra, wall ? bottom_wall_grain : free_grain);
  HostGrain b = grain(xb.x, xb.y, xb.z, rb);
  const Vec3 va = wall ? Vec3{} : vrel * (-mb / (ma + mb));
  const Vec3 vb = wall ? vrel : vrel * (ma / (ma + mb));
  for (int c = 0; c < 3; ++c) {
    a.velocity[c] = c == 0 ? va.x : c == 1 ? va.y : va.z;
    b.velocity[c] = c == 0 ? vb.x : c == 1 ? vb.y : vb.z;
  }
  Simulation sim = make_simulation({a, b}, contact_params(Damping::restitution, e, mu, dt), Damping::restitution, true);

  int contact_steps = 0, capped_steps = 0, failures = 0;
  bool history_seen = false, released = false;
  for (int s = 0; s < 20000 && !released; ++s) {
    sim.advance(1);
    const auto pairs = pair_records(sim);
    const PairRecord* p = find_pair(pairs, 0, 1);
    if (p != nullptr && p->touching()) {
      ++contact_steps;
      const double fn = std::fabs(p->normal_force());
      const double ft = norm(p->tangential_force());
      // Slack 1e-12 |F|: the cap itself is exact to ~1e-16 relative; F - (F.n) n and the
      // recomputed n add rounding of order 1e-16 |F|. Anything above is a real violation.
      if (ft > mu * fn + 1e-12 * norm(p->force) && failures++ < 5)
        ADD_FAILURE() << "step " << s << ": |F_t| = " << ft << " > mu |F_n| = " << mu * fn;
      if (ft >= mu * fn * (1 - 1e-9)) ++capped_steps;
      history_seen = history_seen || norm2(p->shear) > 0;
    } else if (contact_steps > 0) {
      released = true;
      // One step after the contact opened the gap is far below the skin: still listed.
      ASSERT_NE(p, nullptr) << "pair dropped from the list right after release";
      EXPECT_EQ(p->shear.x, 0.0);
      EXPECT_EQ(p->shear.y, 0.0);
      EXPECT_EQ(p->shear.z, 0.0);
      EXPECT_EQ(norm2(p->force), 0.0);
      // No contact left, so no torque on either grain.
      for (const Vec3& t : host_rows(sim.state().grains.torque)) EXPECT_EQ(norm2(t), 0.0);
    }
  }
  ASSERT_TRUE(released) << "the contact never ended";
  // t_c / dt = 50 for a head-on impact; at |v_t| = 5 |v_n| the grains roll and slide off
  // each other after ~12 steps. Either way the contact was resolved over many steps.
  EXPECT_GE(contact_steps, 10);
  EXPECT_TRUE(history_seen);
  // With |v_t| >= |v_n| the initial damping forces alone give |F_t| / |F_n| >= 1/2 >= mu:
  // these impacts must slide, so the cap was exercised.
  if (ratio >= 1.0) {
    EXPECT_GT(capped_steps, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(Ratios, ObliqueImpact,
                         ::testing::Combine(::testing::Values(0.1, 0.5), ::testing::Values(0.1, 0.5, 1.0, 2.0, 5.0),
                                            ::testing::Bool()));

// ---------------------------------------------------------------------------------------
// A grain of radius 1/2 resting on one huge bottom-wall grain (radius 1e6: over the <= 10d
// the grain travels the surface tilts by <= 1e-5 rad, i.e. a flat wall to far better than the
// tolerances below) under gravity g. Index 1 is the free grain.
constexpr double wall_radius = 1e6;
constexpr double grain_radius = 0.5;
constexpr double box = 40.0;

Simulation grain_on_flat_wall(double mu, double gx, double gz, double e) {
  const double m = mass_of(grain_radius);
  auto params = contact_params(Damping::restitution, e, mu, step_for(e, m), box);
  params.gravity[0] = gx;
  params.gravity[2] = gz;
  const double delta_eq = m * std::fabs(gz);  // kn = 1: starts at the static overlap
  std::vector<HostGrain> grains{grain(0.5 * box, 0.5 * box, -wall_radius, wall_radius, bottom_wall_grain),
                                grain(0.5 * box, 0.5 * box, grain_radius - delta_eq, grain_radius)};
  return make_simulation(grains, params, Damping::restitution, true);
}

class SphereOnFlatWall : public ::testing::TestWithParam<double> {};

TEST_P(SphereOnFlatWall, SlidesAtCoulombDecelerationThenRollsAtFiveSevenths) {
  const double mu = GetParam();
  const double g = 1e-3;  // static overlap m g / kn = 5.2e-4 d
  const double v0 = 0.05, R = grain_radius;
  Simulation sim = grain_on_flat_wall(mu, 0.0, -g, 0.5);
  const double dt = sim.params().dt;
  sim.advance(1000);  // settle for 20 t_c (it starts at the static overlap, at rest)
  auto v = host_rows(sim.state().grains.velocity);
  ASSERT_LT(norm(v[1]), 1e-8) << "the grain did not settle";
  v[1] = Vec3{v0, 0.0, 0.0};
  upload_rows(sim.state().grains.velocity, v);

  // Coulomb sliding: v = v0 - mu g t and R w = (5/2) mu g t until v = R w at t_s.
  const double ts = 2.0 * v0 / (7.0 * mu * g);
  const double t_end = ts + 150.0;
  const double kt = 2.0 / 7.0;
  const double eta_t = 0.5 * restitution_damping(0.5) * std::sqrt(mass_of(R));  // m_eff = m
  double max_reset_err = 0;
  std::vector<double> tw, vw;
  double t = 0, slip_at_08 = 0;
  std::vector<double> late_v, late_slip;
  while (t < t_end) {
    sim.advance(1);
    t += dt;
    const Vec3 vel = host_rows(sim.state().grains.velocity)[1];
    const Vec3 w = host_rows(sim.state().grains.omega)[1];
    const double slip = vel.x - R * w.y;  // contact-point velocity along x
    if (t > 0.1 * ts && t < 0.8 * ts) {
      tw.push_back(t);
      vw.push_back(vel.x);
      slip_at_08 = slip;
      // While sliding, the history is reset every step so that kt xi + eta_t v_t reproduces
      // the capped force (LAMMPS semantics). Pair: first = wall grain (id 0), second = grain.
      const auto pairs = pair_records(sim);
      const PairRecord* p = find_pair(pairs, 0, 1);
      ASSERT_NE(p, nullptr);
      const Vec3 n = p->normal();
      const Vec3 vrel = -vel;  // the wall grain is at rest
      const Vec3 vt = vrel - n * dot(vrel, n) - cross(w * R, n);
      const Vec3 model = -(p->shear * kt + vt * eta_t);
      max_reset_err = std::max(max_reset_err, norm(model - p->tangential_force()) / norm(p->tangential_force()));
    }
    if (t > t_end - 50.0) {
      late_v.push_back(vel.x);
      late_slip.push_back(std::fabs(slip));
    }
  }
  ASSERT_GT(tw.size(), 100u);
  // 1e-6: the kernel evaluates v_t with velocities predicted from the previous step's forces;
  // the end-of-step velocities used here differ by dt/2 dF/m (measured 1.1e-8 of |F_t|). A
  // reset that ignores the damping term would miss by eta_t |v_t| / |F_t| ~ 1 .. 30.
  EXPECT_LT(max_reset_err, 1e-6);
  std::printf("[ info ] mu %.2f: sliding history reset mismatch %.2e\n", mu, max_reset_err);
  EXPECT_GT(slip_at_08, 0.1 * v0) << "the grain stopped sliding too early";
  const double decel = -slope(tw, vw);
  // 2%: with F_n = m g to ~1e-6 and a flat wall to 1e-5, the sliding deceleration is
  // mu g up to the time-discretisation error of the cap (O(dt) only at the ends of the window).
  EXPECT_NEAR(decel / (mu * g), 1.0, 0.02) << "deceleration " << decel;
  double v_final = 0;
  for (double x : late_v) v_final += x;
  v_final /= static_cast<double>(late_v.size());
  // 2%: angular momentum about the contact line, m v R + I w, is conserved by any tangential
  // contact force, so v = (5/7) v0 once rolling; only the tilt (1e-5) and the decaying
  // tangential spring oscillation perturb it.
  EXPECT_NEAR(v_final / (5.0 / 7.0 * v0), 1.0, 0.02) << "rolling speed " << v_final;
  // Rolling without slipping at the end: the residual slip is the damped spring oscillation.
  EXPECT_LT(*std::max_element(late_slip.begin(), late_slip.end()), 1e-3 * v0);
  std::printf("[ info ] mu %.2f: deceleration / (mu g) = %.6f, v_final / (5/7 v0) = %.6f\n", mu, decel / (mu * g),
              v_final / (5.0 / 7.0 * v0));
}

INSTANTIATE_TEST_SUITE_P(Mu, SphereOnFlatWall, ::testing::Values(0.1, 0.5));

// ---------------------------------------------------------------------------------------
// Sticking. A sphere under a tangential body force applied at its centre does not stay at
// rest on a frictional plane: it rolls (a = 5/7 g_x, friction 2/7 m g_x). So the static test
// locks the grain's rotation (inverse inertia set to 0 on the device, a test-only change of
// state), which makes it a block on a plane; the rolling case is checked separately.
TEST(StaticFriction, NonRotatingGrainSticksBelowCoulombAndSlipsAboveAtMuFn) {
  const double mu = 0.5, g = 1e-3, m = mass_of(grain_radius);
  const double kt = 2.0 / 7.0;
  const double gx1 = 0.4 * mu * g;
  Simulation sim = grain_on_flat_wall(mu, gx1, -g, 0.5);
  testing::set_entry(sim.state().grains.inv_inertia, 1, 0.0);
  const double dt = sim.params().dt;
  // Settle: the tangential spring (period ~8.5) decays at rate eta_t / 2m ~ 0.15; 400 time
  // units leave ~e^-60 of the initial transient.
  sim.advance(static_cast<std::int64_t>(400.0 / dt));
  {
    const auto pairs = pair_records(sim);
    const PairRecord* p = find_pair(pairs, 0, 1);
    ASSERT_NE(p, nullptr);
    ASSERT_TRUE(p->touching());
    const Vec3 vel = host_rows(sim.state().grains.velocity)[1];
    // Static: compared with g_x times one spring period (~1.7e-3), the grain is at rest.
    EXPECT_LT(std::fabs(vel.x), 1e-9);
    const double fn = std::fabs(p->normal_force()), ft = norm(p->tangential_force());
    // 1e-6: equilibrium to the decayed transient; the normal tilt over the creep is ~1e-9.
    EXPECT_NEAR(fn, m * g, 1e-6 * m * g);
    EXPECT_NEAR(ft, m * gx1, 1e-6 * m * gx1);
    // The history holds the whole static load (v_t ~ 0): kt |xi| = m g_x.
    EXPECT_NEAR(kt * norm(p->shear), m * gx1, 1e-6 * m * gx1);
    EXPECT_LT(ft, mu * fn);
    std::printf("[ info ] stuck: v_x = %.3e, |F_t| / (m g_x) = %.9f, kt |xi| / (m g_x) = %.9f\n", vel.x, ft / (m * gx1),
                kt * norm(p->shear) / (m * gx1));
  }

  // Raise the tangential load above mu |F_n| (the history stays in the running simulation).
  const double gx2 = 1.5 * mu * g;
  SystemParams params = sim.params();
  params.gravity[0] = gx2;
  sim.set_params(params);
  int onset = -1;
  double ft_onset = 0, fn_onset = 0;
  std::vector<double> tw, vw;
  double t = 0;
  const int steps = static_cast<int>(100.0 / dt);
  for (int s = 0; s < steps; ++s) {
    sim.advance(1);
    t += dt;
    const auto pairs = pair_records(sim);
    const PairRecord* p = find_pair(pairs, 0, 1);
    ASSERT_TRUE(p != nullptr && p->touching());
    const double fn = std::fabs(p->normal_force()), ft = norm(p->tangential_force());
    // Never above the cap (same 1e-12 slack as the impacts).
    ASSERT_LE(ft, mu * fn + 1e-12 * norm(p->force)) << "step " << s;
    const bool capped = ft >= mu * fn * (1 - 1e-12);
    if (onset < 0 && capped) {
      onset = s;
      ft_onset = ft;
      fn_onset = fn;
    }
    // Once sliding it keeps sliding (the load exceeds the cap by 50%): capped every step.
    if (onset >= 0) {
      EXPECT_TRUE(capped) << "re-stuck at step " << s;
    }
    if (onset >= 0 && s > onset + 100) {
      tw.push_back(t);
      vw.push_back(host_rows(sim.state().grains.velocity)[1].x);
    }
  }
  ASSERT_GE(onset, 0) << "never slipped";
  // The spring has to stretch from 0.4 to 1.0 of the cap: well under one spring period.
  EXPECT_LT(onset * dt, 10.0);
  // The released force is mu |F_n|, and F_n is still the weight (1e-4: the normal
  // oscillation excited by the release is tiny).
  EXPECT_NEAR(ft_onset, mu * fn_onset, 1e-12 * mu * fn_onset);
  EXPECT_NEAR(ft_onset, mu * m * g, 1e-4 * mu * m * g);
  // Sliding block: a = g_x - mu g. 1%: F_n = m g to ~1e-4 while sliding.
  const double a = slope(tw, vw);
  EXPECT_NEAR(a / (gx2 - mu * g), 1.0, 0.01) << "sliding acceleration " << a;
  std::printf("[ info ] release after %d steps: |F_t| / (mu m g) = %.9f, a / (g_x - mu g) = %.6f\n", onset,
              ft_onset / (mu * m * g), a / (gx2 - mu * g));
}

TEST(StaticFriction, RollingGrainContactDoesNotSlipUnderSmallTangentialLoad) {
  const double mu = 0.5, g = 1e-3, m = mass_of(grain_radius), R = grain_radius;
  const double gx = 0.4 * mu * g;  // needs friction 2/7 m g_x = 0.11 mu m g: no slip
  Simulation sim = grain_on_flat_wall(mu, gx, -g, 0.5);
  const double dt = sim.params().dt;
  std::vector<double> tw, vw;
  double t = 0, max_slip = 0, v_last = 0, ft_last = 0;
  const int steps = static_cast<int>(200.0 / dt);
  for (int s = 0; s < steps; ++s) {
    sim.advance(1);
    t += dt;
    if (t < 50.0) continue;  // the spring transient (decay time ~7) has died out
    const Vec3 vel = host_rows(sim.state().grains.velocity)[1];
    const Vec3 w = host_rows(sim.state().grains.omega)[1];
    tw.push_back(t);
    vw.push_back(vel.x);
    max_slip = std::max(max_slip, std::fabs(vel.x - R * w.y));
    v_last = vel.x;
    const auto pairs = pair_records(sim);
    const PairRecord* p = find_pair(pairs, 0, 1);
    ASSERT_TRUE(p != nullptr && p->touching());
    ft_last = norm(p->tangential_force());
    ASSERT_LT(ft_last, mu * std::fabs(p->normal_force()));  // static friction, never capped
  }
  // Rolling without slipping: a = (5/7) g_x, static friction force (2/7) m g_x. 1%: the
  // residual spring oscillation after t = 50 is ~1e-3 of the friction force.
  const double a = slope(tw, vw);
  EXPECT_NEAR(a / (5.0 / 7.0 * gx), 1.0, 0.01);
  EXPECT_NEAR(ft_last / (2.0 / 7.0 * m * gx), 1.0, 0.01);
  EXPECT_LT(max_slip, 1e-3 * v_last);
  std::printf("[ info ] rolling: a / (5/7 g_x) = %.6f, |F_t| / (2/7 m g_x) = %.6f, max slip / v = %.2e\n",
              a / (5.0 / 7.0 * gx), ft_last / (2.0 / 7.0 * m * gx), max_slip / v_last);
}

}  // namespace
}  // namespace tremor
