// Analytic checks of the Hookean contact law: the evaluator called on the host, then
// binary head-on impacts (grain-grain and grain-wall) run through the full step kernels.
#include <gtest/gtest.h>

#include <cmath>

#include "kernels/contact/hooke_history.hpp"
#include "tests/support/impacts.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

using testing::contact_params;
using testing::grain;
using testing::make_simulation;

using testing::head_on;
using testing::ImpactResult;
using testing::mass_of;

TEST(HookeHistoryEvaluator, StaticOverlapGivesHookeForce) {
  HookeHistory<Damping::restitution> law{HookeHistoryParams{1.0, 2.0 / 7.0, restitution_damping(0.5), 0.5, 0.5}};
  Vec3 shear;
  const double r = 0.95;
  const ContactForce c = law.evaluate(Vec3{0, 0, r}, r * r, 1.0, Vec3{}, Vec3{}, 0.1, 0.01, shear);
  EXPECT_NEAR(c.normal, 0.05, 1e-15);
  EXPECT_NEAR(c.force.z, 0.05, 1e-15);
  EXPECT_EQ(c.force.x, 0.0);
  EXPECT_EQ(norm2(shear), 0.0);
}

TEST(HookeHistoryEvaluator, RestitutionDampingMatchesFormula) {
  const double e = 0.3, meff = 0.2, kn = 2.0;
  HookeHistory<Damping::restitution> law{HookeHistoryParams{kn, 2.0 / 7.0 * kn, restitution_damping(e), 0.5, 0.5}};
  const double w0 = std::sqrt(kn / meff);
  const double gamma_n = 2 * w0 * (-std::log(e)) / std::sqrt(pi * pi + std::log(e) * std::log(e));
  EXPECT_NEAR(law.normal_damping(meff), meff * gamma_n, 1e-14);
  HookeHistory<Damping::lammps> global{HookeHistoryParams{kn, 2.0 / 7.0 * kn, 0.845, 0.5, 0.5}};
  EXPECT_DOUBLE_EQ(global.normal_damping(meff), 0.845 * meff);
}

TEST(HookeHistoryEvaluator, TangentialForceCappedAtCoulomb) {
  const double mu = 0.3;
  HookeHistory<Damping::restitution> law{HookeHistoryParams{1.0, 2.0 / 7.0, restitution_damping(0.5), 0.5, mu}};
  Vec3 shear;
  // Large sliding velocity along x, overlap along z.
  const ContactForce c = law.evaluate(Vec3{0, 0, 0.9}, 0.81, 1.0, Vec3{5.0, 0, 0}, Vec3{}, 0.5, 0.05, shear);
  const double ft = std::sqrt(c.force.x * c.force.x + c.force.y * c.force.y);
  EXPECT_NEAR(ft, mu * std::fabs(c.normal), 1e-12);
  EXPECT_LT(c.force.x, 0.0);  // opposes the sliding
  // The history was reset so that kt*xi + eta_t*vt reproduces the capped force.
  const double eta_t = 0.5 * law.normal_damping(0.5);
  EXPECT_NEAR(-(law.params.kt * shear.x + eta_t * 5.0), c.force.x, 1e-12);
}

class HeadOnImpact : public ::testing::TestWithParam<std::tuple<double, double, double, bool>> {};

TEST_P(HeadOnImpact, RestitutionAndContactTimeMatchAnalytic) {
  const auto [e, r1, r2, wall] = GetParam();
  double tc = 0;
  const ImpactResult res = head_on(Damping::restitution, e, r1, r2, wall, 1.0 / 50.0, &tc);
  EXPECT_NEAR(res.restitution, e, 0.005 * e) << "e_n = " << e;
  EXPECT_NEAR(res.contact_time, tc, 2 * tc / 50.0);
}

INSTANTIATE_TEST_SUITE_P(Pairs, HeadOnImpact,
                         ::testing::Values(std::make_tuple(0.5, 0.5, 0.5, false), std::make_tuple(0.5, 0.4, 0.6, false),
                                           std::make_tuple(0.9, 0.5, 0.5, false),
                                           std::make_tuple(0.2, 0.6, 0.45, false),
                                           std::make_tuple(0.99, 0.5, 0.5, false), std::make_tuple(0.5, 0.5, 0.5, true),
                                           std::make_tuple(0.2, 0.4, 0.5, true), std::make_tuple(0.9, 0.6, 0.5, true)));

TEST(LammpsDamping, GlobalGammaGivesMassDependentRestitution) {
  const double gamma_n = 0.845;
  for (double r : {0.4, 0.5, 0.6}) {
    const double meff = mass_of(r) / 2;
    const double w0sq = 1.0 / meff;
    const double expected = std::exp(-0.5 * gamma_n * pi / std::sqrt(w0sq - 0.25 * gamma_n * gamma_n));
    double tc = 0;
    const ImpactResult res = head_on(Damping::lammps, gamma_n, r, r, false, 1.0 / 50.0, &tc);
    EXPECT_NEAR(res.restitution, expected, 0.005 * expected) << "r = " << r;
    EXPECT_NEAR(res.contact_time, tc, 2 * tc / 50.0);
  }
}

}  // namespace
}  // namespace tremor
