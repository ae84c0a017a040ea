// The portable kernels against the host-tuned ones (kernels/kernel_set.hpp) from the same
// state: one step agrees in every force and torque to 1e-13 of the grain's force scale (the
// two sets add a grain's contact forces in different orders) and in every history entry to
// 1e-13 relative, on a cell of the paper's size and on one of 1e5 grains; 1000 steps agree in
// every position to 1e-9. The portable set runs on the space with_kernel_set picks
// (Kokkos::Serial with one test thread, Kokkos::OpenMP with two: tests/CMakeLists.txt).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include <unistd.h>

#include <filesystem>
#include <string>

#include "src/analysis/profiles.hpp"
#include "src/analysis/run_data.hpp"
#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/io/packing_file.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/packings.hpp"
#include "tests/support/pair_data.hpp"
#include "tests/support/small_systems.hpp"

namespace tremor {
namespace {

// A sheared, vibrated dense packing of side^2 x layers free grains between two rough walls,
// stepped `steps` steps by the host-tuned kernels, so that contacts stick and slide and carry
// history.
PackingData sheared_packing(int side, int layers, std::int64_t steps, SystemParams& params) {
  Random rng(11);
  const double L = side;
  params = testing::contact_params(Damping::restitution, 0.5, 0.5, 0.02, L);
  params.pressure = 1e-2;
  params.wall_speed = 0.1;
  params.amplitude = 0.05;
  params.omega_vib = 1.0;
  HostScene scene;
  scene.grains = testing::wall_packing_grains(rng, side, layers);
  scene.params = params;
  scene.walls.z_bottom_mean = scene.walls.z_bottom = -0.5;
  scene.walls.z_top = 7.3 + (layers - 7) * 0.97;
  scene.walls.vx_top = params.wall_speed;
  Simulation source(to_state(scene), Damping::restitution, true, 0.3, KernelChoice::specialised, default_near_skin,
                    KernelSetName::host);
  source.initialize();
  source.advance(steps);
  source.rebuild_neighbors();  // the restored ones build their lists from these positions
  return packing_from_state(source.state(), source.contact_history(), 1.0);
}

Simulation restored(const PackingData& packing, const SystemParams& params, KernelSetName kernels) {
  Simulation sim(to_state(packing_scene(packing, params)), Damping::restitution, true, 0.3, KernelChoice::specialised,
                 default_near_skin, kernels);
  sim.initialize();
  EXPECT_EQ(sim.set_contact_history(scene_contact_history(packing)), 0u);
  restore_packing_forces(sim.state(), packing);
  return sim;
}

// Sum over each grain's contacts of |f|: the scale of its summed force (and, times its
// radius, of its torque).
std::vector<double> force_scale(Simulation& sim) {
  const std::vector<Vec3> f = testing::host_rows(sim.pair_forces());
  const ContactList& list = sim.neighbors().contacts();
  const auto first = Kokkos::create_mirror_view_and_copy(HostSpace(), list.first);
  const auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
  std::vector<double> scale(static_cast<std::size_t>(sim.state().grains.count), 0.0);
  for (int p = 0; p < list.pairs; ++p) {
    const double a = std::sqrt(norm2(f[static_cast<std::size_t>(p)]));
    scale[static_cast<std::size_t>(first(p))] += a;
    scale[static_cast<std::size_t>(second(p))] += a;
  }
  return scale;
}

void expect_one_step_agrees(int side, int layers, std::int64_t warmup) {
  SystemParams params;
  const PackingData packing = sheared_packing(side, layers, warmup, params);
  Simulation host = restored(packing, params, KernelSetName::host);
  Simulation portable = restored(packing, params, KernelSetName::portable);
  host.advance(1);
  portable.advance(1);
  ASSERT_EQ(host.neighbors().contacts().pairs, portable.neighbors().contacts().pairs);
  const std::vector<double> scale = force_scale(host);
  const auto radius = Kokkos::create_mirror_view_and_copy(HostSpace(), host.state().grains.radius);
  const std::vector<Vec3> fh = testing::host_rows(host.state().grains.force),
                          fp = testing::host_rows(portable.state().grains.force);
  const std::vector<Vec3> th = testing::host_rows(host.state().grains.torque),
                          tp = testing::host_rows(portable.state().grains.torque);
  double worst_f = 0, worst_t = 0;
  int touched = 0;
  for (std::size_t i = 0; i < fh.size(); ++i) {
    const double s = std::max(scale[i], 1e-300);
    touched += scale[i] > 0;
    worst_f = std::max(worst_f, std::sqrt(norm2(fh[i] - fp[i])) / s);
    worst_t = std::max(worst_t, std::sqrt(norm2(th[i] - tp[i])) / (s * radius(static_cast<int>(i))));
  }
  EXPECT_GT(touched, static_cast<int>(fh.size()) / 2);
  EXPECT_LE(worst_f, 1e-13);
  EXPECT_LE(worst_t, 1e-13);
  // History: the same pairs in the same order (one list build, one code path), each entry
  // computed from the same inputs.
  const std::vector<Vec3> hh = testing::host_rows(host.neighbors().contacts().shear);
  const std::vector<Vec3> hp = testing::host_rows(portable.neighbors().contacts().shear);
  const std::size_t pairs = static_cast<std::size_t>(host.neighbors().contacts().pairs);
  ASSERT_GE(hh.size(), pairs);
  ASSERT_GE(hp.size(), pairs);
  double worst_h = 0;
  int with_history = 0;
  for (std::size_t p = 0; p < pairs; ++p) {
    const double a = std::sqrt(norm2(hh[p]));
    with_history += a > 0;
    worst_h = std::max(worst_h, std::sqrt(norm2(hh[p] - hp[p])) / std::max(a, 1e-300));
  }
  EXPECT_GT(with_history, 100);
  EXPECT_LE(worst_h, 1e-13);
  std::printf(
      "N = %d, %d pairs (%d with history): largest differences %.3g (force), %.3g (torque), %.3g "
      "(history), relative\n",
      host.state().grains.count, host.neighbors().contacts().pairs, with_history, worst_f, worst_t, worst_h);
}

TEST(KernelAgreement, OneStepAgreesOnAPaperSizedCell) { expect_one_step_agrees(10, 11, 300); }

TEST(KernelAgreement, OneStepAgreesOnA1e5Cell) { expect_one_step_agrees(50, 40, 20); }

TEST(KernelAgreement, ThousandStepsAgreeInPositions) {
  SystemParams params;
  const PackingData packing = sheared_packing(10, 11, 300, params);
  Simulation host = restored(packing, params, KernelSetName::host);
  Simulation portable = restored(packing, params, KernelSetName::portable);
  host.advance(1000);
  portable.advance(1000);
  const std::vector<Vec3> xh = testing::host_rows(host.state().grains.position);
  const std::vector<Vec3> xp = testing::host_rows(portable.state().grains.position);
  double worst = 0;
  for (std::size_t i = 0; i < xh.size(); ++i) worst = std::max(worst, std::sqrt(norm2(xh[i] - xp[i])));
  std::printf("largest position difference after 1000 steps: %.3g d\n", worst);
  EXPECT_LE(worst, 1e-9);
  EXPECT_GT(host.neighbors().rebuilds(), 1);
}

}  // namespace
}  // namespace tremor

namespace tremor {
namespace {

// The vibrated paper scene (inputs/paper_gamma10.toml) sheared at I = 1e-2, so that its 1e6
// shear steps reach a strain of about 2.4, from one packing with each kernel set: the wall
// friction from strain 1 on agrees within 2 standard errors of the difference (block errors,
// as tremor analyze gives them). Label `long` (tests/CMakeLists.txt).
TEST(KernelAgreementLong, VibratedPaperSceneGivesTheSameWallFriction) {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("tremor_test_kernel_agreement_" + std::to_string(getpid()));
  fs::remove_all(root);
  const std::string scene = std::string(TREMOR_SOURCE_DIR) + "/inputs/paper_gamma10.toml";
  RunOptions prep;
  prep.out_dir = (root / "prep").string();
  prep.quiet = true;
  prep.kernels = KernelSetName::host;
  ASSERT_EQ(run_scene(load_config(scene, {"time.steps=1", "output.checkpoint_every=0"}), prep), 0);
  const std::int64_t steps = 1000000;
  const Config config =
      load_config(scene, {"prepare.mode=file", "prepare.packing=\"" + (root / "prep" / "packing.h5").string() + "\"",
                          "time.steps=" + std::to_string(steps), "drive.inertial_number=1e-2",
                          "output.checkpoint_every=0", "sample.every=100", "output.thermo_every=1000"});
  analysis::Estimate mu[2];
  for (const KernelSetName k : {KernelSetName::host, KernelSetName::portable}) {
    RunOptions o;
    o.out_dir = (root / kernel_set_label(k)).string();
    o.quiet = true;
    o.kernels = k;
    ASSERT_EQ(run_scene(config, o), 0) << kernel_set_label(k);
    const analysis::RunData run = analysis::read_run((root / kernel_set_label(k) / "run.h5").string());
    analysis::AnalysisOptions options;
    options.from_strain = 1.0;
    mu[static_cast<int>(k)] = analysis::analyze(run, options).mu_wall;
  }
  const double se = std::hypot(mu[0].error, mu[1].error);
  std::printf("mu_wall: host %.5f +- %.5f, portable %.5f +- %.5f: %.2f standard errors apart\n", mu[0].value,
              mu[0].error, mu[1].value, mu[1].error, (mu[1].value - mu[0].value) / se);
  EXPECT_GT(mu[0].value, 0.05);
  EXPECT_LE(std::fabs(mu[1].value - mu[0].value), 2 * se);
  fs::remove_all(root);
}

}  // namespace
}  // namespace tremor
