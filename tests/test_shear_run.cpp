// A short shear run of the quick scene through the whole engine (preparation, shear,
// output): finite friction in a plausible range, every grain still between the walls.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <vector>

#include <fmt/format.h>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/io/packing_file.hpp"
#include "tests/support/kernel_sets.hpp"

namespace tremor {
namespace {

std::vector<double> read_column(hid_t file, const char* name) {
  hid_t ds = H5Dopen2(file, name, H5P_DEFAULT);
  EXPECT_GE(ds, 0) << name;
  hid_t space = H5Dget_space(ds);
  hsize_t n = 0;
  H5Sget_simple_extent_dims(space, &n, nullptr);
  std::vector<double> out(n);
  H5Dread(ds, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data());
  H5Sclose(space);
  H5Dclose(ds);
  return out;
}

TEST(QuickScene, ShortShearRunHasPlausibleFrictionAndKeepsGrains) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / fmt::format("tremor_shear_run_{}", ::getpid());
  fs::remove_all(dir);
  Config config = load_config(std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml", {"time.strain=0.3"});
  RunOptions options;
  options.kernels = testing::kernels();
  options.out_dir = dir.string();
  options.quiet = true;
  ASSERT_EQ(run_scene(config, options), 0);

  hid_t file = H5Fopen((dir / "run.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const auto mu = read_column(file, "/thermo/mu_wall");
  const auto phase = read_column(file, "/thermo/phase");
  const auto strain = read_column(file, "/thermo/strain");
  H5Fclose(file);
  // Time average of mu_wall over the second half of the shear phase.
  double sum = 0;
  int n = 0;
  for (std::size_t k = 0; k < mu.size(); ++k)
    if (phase[k] == 1 && strain[k] > 0.15) {
      ASSERT_TRUE(std::isfinite(mu[k]));
      sum += mu[k];
      ++n;
    }
  ASSERT_GT(n, 10);
  const double mu_wall = sum / n;
  EXPECT_GE(mu_wall, 0.1);
  EXPECT_LE(mu_wall, 0.8);
  std::printf("quick scene: mu_wall = %.4f over %d thermo rows\n", mu_wall, n);

  const PackingData end = read_packing((dir / "final.h5").string());
  const double z_bottom = end.walls.z_bottom, z_top = end.walls.z_top;
  int free = 0;
  for (const HostGrain& g : end.grains) {
    if (g.type != free_grain) continue;
    ++free;
    for (double c : g.position) ASSERT_TRUE(std::isfinite(c));
    EXPECT_GT(g.position[2], z_bottom) << "grain below the bottom wall";
    EXPECT_LT(g.position[2], z_top) << "grain above the top wall";
    EXPECT_GE(g.position[0], 0.0);
    EXPECT_LT(g.position[0], end.L);
    EXPECT_GE(g.position[1], 0.0);
    EXPECT_LT(g.position[1], end.L);
  }
  EXPECT_EQ(free, config.grains.count);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tremor
