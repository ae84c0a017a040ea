// Runs a small sheared, vibrated cell with gravity for 2000 steps from a fixed seed with the
// kernel set KERNELS (host or portable) and writes the final state (by grain id) to a binary
// file. ctest runs it per kernel set on one thread and on two (OMP_NUM_THREADS); the
// test_backend_agreement test compares the files.
#include <Kokkos_Core.hpp>

#include <cstdio>
#include <vector>

#include "src/config/config.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/scene/scene.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s OUT.bin host|portable\n", argv[0]);
    return 2;
  }
  const tremor::KernelSetName kernels = tremor::parse_kernel_set(argv[2]);
  Kokkos::ScopeGuard kokkos(argc, argv);
  tremor::Config c;
  // L = 9 gives the pair kernel's row schedule 6 slabs (kernels/neighbor/row_schedule.hpp),
  // so with 2 threads two slabs of each phase run at once.
  c.grains.count = 970;
  c.cell.L = 9;
  c.drive.pressure = 1e-3;
  c.drive.wall_speed = 0.05;
  c.drive.gamma = 3;
  c.drive.amplitude = 0.1;
  c.drive.gravity = {0, 0, -0.05};
  c.time.steps = 2000;
  c.seed = 42;
  tremor::resolve(c);
  tremor::HostScene scene = tremor::build_scene(c);
  tremor::Random rng(5);
  for (auto& g : scene.grains)
    if (g.type == tremor::free_grain)
      for (double& v : g.velocity) v = rng.uniform(-0.05, 0.05);
  scene.walls.vx_top = c.derived.wall_speed;
  tremor::Simulation sim(tremor::to_state(scene), tremor::Damping::restitution, true, c.neighbor.skin,
                         tremor::KernelChoice::specialised, c.neighbor.near_skin, kernels);
  sim.initialize();
  sim.advance(c.derived.shear_steps);
  const auto rec = sim.thermo();
  std::fprintf(stderr, "%s: kernels %s on %s, %d threads, %ld contacts, %lld rebuilds\n", argv[0], argv[2],
               sim.kernel_space().c_str(), tremor::ExecSpace().concurrency(), static_cast<long>(rec.contacts),
               static_cast<long long>(rec.rebuilds));
  const auto grains = tremor::download_grains(sim.state());
  std::FILE* f = std::fopen(argv[1], "wb");
  if (!f) return 1;
  const long n = static_cast<long>(grains.size());
  std::fwrite(&n, sizeof n, 1, f);
  for (const auto& g : grains) {
    std::fwrite(g.position, sizeof(double), 3, f);
    std::fwrite(g.velocity, sizeof(double), 3, f);
    std::fwrite(g.omega, sizeof(double), 3, f);
  }
  return std::fclose(f) == 0 && rec.contacts > 0 ? 0 : 1;
}
