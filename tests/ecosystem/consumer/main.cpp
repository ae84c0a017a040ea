// Runs a scene through the installed library, as another program would embed Tremor:
//   consumer SCENE.toml OUT_DIR [KEY=VALUE ...]
#include <Kokkos_Core.hpp>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "tremor/version.hpp"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: consumer SCENE.toml OUT_DIR [KEY=VALUE ...]\n");
    return 2;
  }
  try {
    const std::vector<std::string> sets(argv + 3, argv + argc);
    const tremor::Config config = tremor::load_config(argv[1], sets);
    tremor::RunOptions options;
    options.out_dir = argv[2];
    options.quiet = true;
    Kokkos::ScopeGuard kokkos;
    const int status = tremor::run_scene(config, options);
    std::printf("consumer: tremor %s on %s: %lld shear steps of %lld grains, status %d\n", tremor::version_string,
                Kokkos::DefaultExecutionSpace::name(), static_cast<long long>(config.derived.shear_steps),
                static_cast<long long>(tremor::total_grains(config)), status);
    return status;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: error: %s\n", e.what());
    return 1;
  }
}
