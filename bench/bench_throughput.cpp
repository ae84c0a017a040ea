// Throughput of the shear phase in particle-steps per second (grains, wall grains included,
// times steps, over wall-clock seconds), and a per-stage time split like LAMMPS's timing table.
// How to run it and the measured numbers: docs/performance.md.
//
// Cases (all from one preparation of the scene file, done before any benchmark runs):
//   paper_novib    the scene file as given (inputs/paper_novib.toml: 1100 free grains, L = 10)
//   paper_gamma10  the same packing sheared with vibration, drive.gamma = 10, amplitude = 0.1
//   tiled_10x10    the prepared packing tiled 10 x 10 in x and y (L = 100, ~1.3e5 grains)
//   *_sorted       the same, grains re-ordered in space once (Simulation::sort_spatially, what
//                  `tremor run` does every neighbor.sort_every steps) before timing: shows
//                  what spatial ordering is worth (paper_novib, paper_gamma10, the tiled cell)
//   paper_novib_general, paper_gamma10_general  the first two with the general kernels
//                  forced (KernelChoice::general): against the kernel variant the scene picks
//                  (kernels/contact/variant.hpp; the row label names it), they show its gain,
//                  e.g. with --set=contact.friction=0 or --set=grains.distribution="monodisperse"
//   ensemble/SCENE/K  K copies of the prepared packing in one tremor::Ensemble (batched
//                  systems, src/engine/ensemble.hpp), copy k sheared at v (1 + k / K); SCENE
//                  is novib or gamma10 as above. p-steps/s counts all K systems' grains, so it
//                  compares across K (K = 1 runs the one-system kernels of Simulation);
//                  every K times steps 100 to 600 of the shear; cpu_s is the process's
//                  user + sys time over them (docs/performance.md, "Batched ensembles")
//   batch/SCENE/K  the same K systems as K Simulations in one tremor::SimulationBatch (host
//                  layout, src/engine/simulation_batch.hpp: one launch over the systems, each
//                  work item steps a whole system), each sorted in space as `tremor run`
//                  sorts; same window and counters. batch/SCENE/1 is one lone system on one
//                  thread, what one process per core runs
// launch/exec_space, launch/serial, launch/step_for: one launch of an empty one-item kernel
//                  on ExecSpace, on Kokkos::Serial, and as the step launches (kernels/launch.hpp)
// health/<case> times the run-time health check (kernels/check/health.hpp) and the host copy
// of the last good state that `tremor run` makes at every output event, against the steps
// between two events (docs/robustness.md).
// The preparation copies the loop of src/engine/preparation.cpp (compress under p with a viscous
// drag until KE and the top-wall speed have decayed). The shear then starts as there:
// shear_params(config), drive clock and strain zeroed, top-wall speed v.
//
// Options (besides Google Benchmark's --benchmark_* and Kokkos' --kokkos-*):
//   --scene=PATH        scene file (default: inputs/paper_novib.toml of the source tree)
//   --set=KEY=VALUE     scene override, as `tremor run --set` (repeatable), e.g. --set=drive.pressure=1e-3
//   --tiles=N           tiles per direction of the large cell (default 10)
//   --packing-cache=FILE  reuse the prepared packing from FILE if it was made from the same
//                       resolved scene by this build, else prepare and write it there
//   --write-packing=FILE  write the tiled cell (--tiles) as a packing file and exit, e.g. for
//                       bench/vs_lammps/compare.py --packing FILE --set cell.L=... at large N
//   --copies=K1,K2,...  systems per ensemble/ and batch/ case (default 1,4,16,64 and
//                       1,2,4,16,64), e.g. --copies=256 for the GPU batch of 256
//   --steps=N           short fixed run for instruction counts (valgrind --tool=callgrind):
//                       every shear/ case does 100 warm-up steps and one timed iteration of N
//   --warmup=N          warm-up steps of every shear/ case instead (with --steps: the cache
//                       simulator's runs of the 1e6-grain cell, where each step is slow)
//   --kernels=host|portable  the kernel set of every case (kernels/kernel_set.hpp; default:
//                       the build's, host on CPU backends); the label of each row names it
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <Kokkos_Core.hpp>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <utility>
#include <vector>

#include "kernels/check/health.hpp"
#include "kernels/launch.hpp"
#include "kernels/step.hpp"
#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/ensemble.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/simulation_batch.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/io/packing_file.hpp"
#include "src/io/run_file.hpp"
#include "src/scene/scene.hpp"
#include "tremor/version.hpp"

#ifndef TREMOR_SOURCE_DIR
#define TREMOR_SOURCE_DIR "."
#endif

namespace {

using Clock = std::chrono::steady_clock;
using tremor::Config;
using tremor::HostGrain;
using tremor::HostScene;
using tremor::Simulation;
using tremor::SystemParams;
using tremor::Vec3;
using tremor::WallState;

// --kernels: the kernel set of every simulation the benchmark builds.
tremor::KernelSetName g_kernels = tremor::default_kernel_set();

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

tremor::Damping damping_of(const Config& c) { return c.contact.damping; }
bool friction_of(const Config& c) { return c.contact.friction > 0; }

// ---------------------------------------------------------------------------------------
// Preparation (a copy of the loop in src/engine/preparation.cpp) and the prepared packing.

// Tangential history by pair of grain ids (first id < second id), as ContactList stores it.
using HistoryMap = std::unordered_map<std::uint64_t, Vec3>;
std::uint64_t pair_key(int i, int j) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(i)) << 32) | static_cast<std::uint32_t>(j);
}

struct Packing {
  std::vector<HostGrain> grains;  // bottom wall, top wall, free; index == id
  WallState walls;                // at the end of the preparation
  HistoryMap history;             // non-zero tangential histories
  int bottom = 0, top = 0, free = 0;
  std::int64_t steps = 0, rebuilds = 0;
  double seconds = 0, ke_ratio = 0;
};

Packing prepare(const Config& config) {
  const tremor::DerivedConfig& d = config.derived;
  if (config.prepare.mode == tremor::PrepareMode::file)
    throw std::runtime_error("bench: prepare.mode = \"file\" is not supported; use \"compress\"");
  const auto t0 = Clock::now();
  Simulation sim(tremor::to_state(tremor::build_scene(config)), damping_of(config), friction_of(config),
                 config.neighbor.skin, tremor::KernelChoice::specialised, config.neighbor.near_skin, g_kernels);
  SystemParams prep = tremor::shear_params(config);
  prep.wall_speed = 0;
  prep.amplitude = 0;
  prep.omega_vib = 0;
  prep.drag = config.prepare.drag > 0 ? config.prepare.drag : 0.1 / d.inertial_time;
  sim.set_params(prep);
  sim.initialize();
  const int n_free = sim.free_grains();
  const std::int64_t every = config.output.thermo_every;
  const double ke_scale = std::max(n_free, 1) * d.pressure;  // N p d^3
  Packing out;
  for (;;) {
    sim.advance(every);
    out.steps += every;
    const tremor::ThermoRecord r = sim.thermo();
    out.ke_ratio = r.ke_translational / ke_scale;
    const bool settled = out.ke_ratio < config.prepare.ke_tolerance &&
                         std::fabs(sim.walls().vz_top) * d.inertial_time < config.prepare.wall_speed_tolerance;
    if (settled) break;
    if (out.steps >= config.prepare.max_steps)
      throw std::runtime_error("bench: preparation did not settle within prepare.max_steps");
  }
  out.seconds = seconds_since(t0);
  out.rebuilds = sim.neighbors().rebuilds();
  out.grains = tremor::download_grains(sim.state());
  out.walls = sim.walls();
  const SystemParams p = sim.params();
  out.bottom = p.bottom_end - p.bottom_begin;
  out.top = p.top_end - p.top_begin;
  out.free = p.free_end - p.free_begin;
  // Ids equal indices here (to_state numbers grains by index and nothing re-ordered them).
  const tremor::ContactList& list = sim.neighbors().contacts();
  auto first = Kokkos::create_mirror_view_and_copy(tremor::HostSpace(), list.first);
  auto second = Kokkos::create_mirror_view_and_copy(tremor::HostSpace(), list.second);
  auto shear = Kokkos::create_mirror_view_and_copy(tremor::HostSpace(), list.shear);
  for (int q = 0; q < list.pairs; ++q) {
    const Vec3 h{shear(q, 0), shear(q, 1), shear(q, 2)};
    if (tremor::norm2(h) > 0) out.history[pair_key(first(q), second(q))] = h;
  }
  return out;
}

// Optional cache of the prepared packing (--packing-cache=FILE): a raw binary dump for this
// build only, keyed by the resolved scene TOML; a missing or different file is (re)written.
constexpr char cache_magic[8] = {'T', 'R', 'M', 'P', 'A', 'C', 'K', '1'};

template <class T>
void put(std::FILE* f, const T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  std::fwrite(&v, sizeof v, 1, f);
}
template <class T>
bool get(std::FILE* f, T& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  return std::fread(&v, sizeof v, 1, f) == 1;
}

void save_packing(const std::string& path, const std::string& key, const Packing& pk) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw std::runtime_error("bench: cannot write " + path);
  std::fwrite(cache_magic, 1, sizeof cache_magic, f);
  put(f, key.size());
  std::fwrite(key.data(), 1, key.size(), f);
  put(f, pk.bottom);
  put(f, pk.top);
  put(f, pk.free);
  put(f, pk.steps);
  put(f, pk.rebuilds);
  put(f, pk.seconds);
  put(f, pk.ke_ratio);
  put(f, pk.walls);
  put(f, pk.grains.size());
  for (const HostGrain& g : pk.grains) put(f, g);
  put(f, pk.history.size());
  for (const auto& [k, h] : pk.history) {
    put(f, k);
    put(f, h);
  }
  if (std::fclose(f) != 0) throw std::runtime_error("bench: cannot write " + path);
}

bool load_packing(const std::string& path, const std::string& key, Packing& pk) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  char magic[sizeof cache_magic];
  std::size_t n = 0;
  bool ok = std::fread(magic, 1, sizeof magic, f) == sizeof magic &&
            std::equal(magic, magic + sizeof magic, cache_magic) && get(f, n) && n == key.size();
  std::string stored(ok ? n : 0, '\0');
  ok = ok && std::fread(stored.data(), 1, n, f) == n && stored == key;
  ok = ok && get(f, pk.bottom) && get(f, pk.top) && get(f, pk.free) && get(f, pk.steps) && get(f, pk.rebuilds) &&
       get(f, pk.seconds) && get(f, pk.ke_ratio) && get(f, pk.walls) && get(f, n);
  if (ok) pk.grains.resize(n);
  for (std::size_t i = 0; ok && i < n; ++i) ok = get(f, pk.grains[i]);
  ok = ok && get(f, n);
  for (std::size_t i = 0; ok && i < n; ++i) {
    std::uint64_t k = 0;
    Vec3 h;
    ok = get(f, k) && get(f, h);
    if (ok) pk.history[k] = h;
  }
  std::fclose(f);
  return ok && static_cast<std::size_t>(pk.bottom + pk.top + pk.free) == pk.grains.size();
}

// The wall state at the start of the shear phase (as start_shear, src/engine/shear_loop.cpp, sets it).
WallState shear_walls(const Packing& pk, const Config& c) {
  WallState w = pk.walls;
  w.time = 0;
  w.strain = 0;
  w.vx_top = c.derived.wall_speed;
  w.z_bottom_mean = w.z_bottom;
  return w;
}

// The packing tiled tiles x tiles in x and y, in the block order to_state requires (all
// bottom-wall grains, all top-wall grains, all free grains; tile-major within a block).
// small_of[i]: the packing index that grain i copies.
HostScene tiled_scene(const Packing& pk, const Config& c, int tiles, std::vector<int>& small_of) {
  const double L = c.cell.L;
  HostScene s;
  s.density = c.grains.density;
  s.params = tremor::shear_params(c);
  s.params.L = tiles * L;
  s.walls = shear_walls(pk, c);
  const int blocks[4] = {0, pk.bottom, pk.bottom + pk.top, pk.bottom + pk.top + pk.free};
  small_of.clear();
  double top_mass = 0;
  for (int b = 0; b < 3; ++b)
    for (int ty = 0; ty < tiles; ++ty)
      for (int tx = 0; tx < tiles; ++tx)
        for (int k = blocks[b]; k < blocks[b + 1]; ++k) {
          HostGrain g = pk.grains[static_cast<std::size_t>(k)];
          const int shift[2] = {tx, ty};
          for (int a = 0; a < 2; ++a) {
            double x = g.position[a] - L * std::floor(g.position[a] / L);
            if (x >= L) x -= L;
            g.position[a] = x + shift[a] * L;
          }
          if (g.type == tremor::top_wall_grain) top_mass += g.mass;
          s.grains.push_back(g);
          small_of.push_back(k);
        }
  // M_top: the sum of its grain masses (walls.top_mass = 0), else the given mass per tile.
  if (tiles > 1) s.params.top_mass = c.walls.top_mass > 0 ? s.params.top_mass * tiles * tiles : top_mass;
  return s;
}

// Copies the packing's tangential history onto the pairs of a fresh list (a tiled pair
// (I, J) is the packing's pair (small_of[I], small_of[J]); the history is odd under i <-> j).
// Returns the number of pairs that got a history.
std::size_t restore_history(tremor::ContactList& list, const HistoryMap& history, const std::vector<int>& small_of) {
  auto first = Kokkos::create_mirror_view_and_copy(tremor::HostSpace(), list.first);
  auto second = Kokkos::create_mirror_view_and_copy(tremor::HostSpace(), list.second);
  auto shear = Kokkos::create_mirror_view_and_copy(tremor::HostSpace(), list.shear);
  std::size_t found = 0;
  for (int q = 0; q < list.pairs; ++q) {
    int i = small_of[static_cast<std::size_t>(first(q))], j = small_of[static_cast<std::size_t>(second(q))];
    double sign = 1;
    if (i > j) {
      std::swap(i, j);
      sign = -1;
    }
    const auto it = history.find(pair_key(i, j));
    const Vec3 h = it == history.end() ? Vec3{} : it->second * sign;
    if (it != history.end()) ++found;
    shear(q, 0) = h.x;
    shear(q, 1) = h.y;
    shear(q, 2) = h.z;
  }
  Kokkos::deep_copy(list.shear, shear);
  return found;
}

// ---------------------------------------------------------------------------------------
// Cases and their simulations.

struct Case {
  std::string name;
  const Config* config = nullptr;
  int tiles = 1;
  bool sort = false;
  tremor::KernelChoice kernels = tremor::KernelChoice::specialised;
  std::int64_t warmup = 0;          // shear steps before timing
  std::int64_t steps_per_iter = 0;  // steps per benchmark iteration
  int iterations = 1;
  std::int64_t split_steps = 0;  // steps of the instrumented loop (0: none)
};

struct Context {
  Config novib, vib;
  Packing packing;
  int tiles = 10;
  std::string tmp_dir = "/tmp";
};
Context* g_ctx = nullptr;

std::unique_ptr<Simulation> make_sim(const Case& c) {
  const Config& cfg = *c.config;
  std::vector<int> small_of;
  std::unique_ptr<Simulation> sim;
  {
    // The host scene is freed before the first list build, so that the peak resident size
    // counts the engine's own storage (docs/performance.md, "Memory per grain").
    const HostScene scene = tiled_scene(g_ctx->packing, cfg, c.tiles, small_of);
    sim = std::make_unique<Simulation>(tremor::to_state(scene), damping_of(cfg), friction_of(cfg), cfg.neighbor.skin,
                                       c.kernels, cfg.neighbor.near_skin, g_kernels);
  }
  sim->initialize();
  const std::size_t found = restore_history(sim->neighbors().contacts(), g_ctx->packing.history, small_of);
  sim->initialize();  // forces again, now with the history (the rebuild carries it over)
  const std::size_t expected = g_ctx->packing.history.size() * static_cast<std::size_t>(c.tiles * c.tiles);
  if (found != expected)
    std::fprintf(stderr, "bench: %s: restored the tangential history of %zu pairs, expected %zu\n", c.name.c_str(),
                 found, expected);
  if (c.sort) sim->sort_spatially();  // as `tremor run` does every neighbor.sort_every steps
  return sim;
}

void set_common_counters(benchmark::State& st, const Simulation& sim) {
  const SystemParams p = sim.params();
  const int n = sim.state().grains.count;
  st.counters["N"] = n;
  st.counters["N_free"] = p.free_end - p.free_begin;
  st.counters["N_wall"] = (p.bottom_end - p.bottom_begin) + (p.top_end - p.top_begin);
  st.counters["threads"] = tremor::ExecSpace().concurrency();
  st.counters["dt"] = p.dt;
  st.SetLabel(std::string(tremor::ExecSpace::name()) + ", kernels: " + tremor::kernel_set_label(sim.kernels()) + " " +
              sim.kernel_variant());
}

// Pair-list size and touching pairs after the run; flags a broken state.
void finish(benchmark::State& st, Simulation& sim) {
  const tremor::ThermoRecord r = sim.thermo();
  st.counters["pairs"] = sim.neighbors().contacts().pairs;
  st.counters["near"] = sim.neighbors().contacts().near.count();
  st.counters["contacts"] = static_cast<double>(r.contacts);
  // All digits of the final state, so that two builds can be checked for bit-identical runs.
  std::fprintf(stderr, "bench: final state: KE %.17g, KE_rot %.17g, z_top %.17g, F_top (%.17g, %.17g, %.17g)\n",
               r.ke_translational, r.ke_rotational, r.z_top, r.force_top[0], r.force_top[1], r.force_top[2]);
  if (!(std::isfinite(r.ke_translational) && std::isfinite(r.z_top) && r.max_overlap < 0.2))
    st.SkipWithError("state not finite or overlaps above 20% after the run");
}

void bm_shear(benchmark::State& st, const Case& c) {
  auto sim = make_sim(c);
  sim->advance(c.warmup);
  Kokkos::fence();
  const std::int64_t r0 = sim->neighbors().rebuilds();
  const std::int64_t n0 = sim->neighbors().contacts().near.builds;
  std::int64_t steps = 0;
  const auto t0 = Clock::now();
  for (auto _ : st) {
    sim->advance(c.steps_per_iter);
    Kokkos::fence();
    steps += c.steps_per_iter;
  }
  const double wall = seconds_since(t0);
  const std::int64_t rebuilds = sim->neighbors().rebuilds() - r0;
  const double psteps = static_cast<double>(sim->state().grains.count) * static_cast<double>(steps);
  set_common_counters(st, *sim);
  st.counters["p_steps/s"] = benchmark::Counter(psteps, benchmark::Counter::kIsRate);
  st.counters["steps"] = static_cast<double>(steps);
  st.counters["rebuilds/1k"] =
      1000.0 * static_cast<double>(rebuilds) / static_cast<double>(std::max<std::int64_t>(steps, 1));
  // Launches that found the near pairs again (ContactList::NearPairs), per 1000 steps.
  st.counters["near_builds/1k"] = 1000.0 * static_cast<double>(sim->neighbors().contacts().near.builds - n0) /
                                  static_cast<double>(std::max<std::int64_t>(steps, 1));
  std::fprintf(stderr, "bench: %s (kernels: %s %s): %lld steps in %.3f s, %.4g p-steps/s (chrono), %lld rebuilds\n",
               c.name.c_str(), tremor::kernel_set_label(sim->kernels()), sim->kernel_variant().c_str(),
               static_cast<long long>(steps), wall, psteps / wall, static_cast<long long>(rebuilds));
  finish(st, *sim);
}

// One neighbour-list rebuild (NeighborList::build: wrap, bin, list, carry the history over,
// row schedule) of the warmed-up state, per iteration; the same positions each time, so
// every rebuild lists the same pairs.
void bm_rebuild(benchmark::State& st, const Case& c) {
  auto sim = make_sim(c);
  sim->advance(c.warmup);
  Kokkos::fence();
  double seconds = 0;
  int calls = 0;
  for (auto _ : st) {
    const auto t0 = Clock::now();
    sim->rebuild_neighbors();
    Kokkos::fence();
    seconds += seconds_since(t0);
    ++calls;
  }
  set_common_counters(st, *sim);
  const double n = sim->state().grains.count;
  st.counters["rebuild_ms"] = 1e3 * seconds / calls;
  st.counters["ns_per_grain"] = 1e9 * seconds / calls / n;
  st.counters["pairs"] = sim->neighbors().contacts().pairs;
}

// The health check and the last-good copy, per call, and their cost relative to the 1000
// steps between output events at the default thermo_every / sample.every.
void bm_health(benchmark::State& st, const Case& c) {
  auto sim = make_sim(c);
  sim->advance(c.warmup);
  Kokkos::fence();
  auto t0 = Clock::now();
  sim->advance(c.steps_per_iter);
  Kokkos::fence();
  const double step_seconds = seconds_since(t0) / static_cast<double>(c.steps_per_iter);
  double check_seconds = 0, copy_seconds = 0;
  int calls = 0;
  for (auto _ : st) {
    t0 = Clock::now();
    const tremor::HealthCounts h =
        tremor::check_health(sim->state(), sim->neighbors().contacts(), tremor::HealthLimits{});
    Kokkos::fence();
    check_seconds += seconds_since(t0);
    if (!h.ok()) st.SkipWithError("the health check failed on the benchmark state");
    t0 = Clock::now();
    const tremor::PackingData copy = tremor::packing_from_state(sim->state(), sim->contact_history(), 1.0);
    copy_seconds += seconds_since(t0);
    benchmark::DoNotOptimize(copy.grains.data());
    ++calls;
  }
  set_common_counters(st, *sim);
  check_seconds /= calls;
  copy_seconds /= calls;
  st.counters["check_ms"] = 1e3 * check_seconds;
  st.counters["last_good_ms"] = 1e3 * copy_seconds;
  st.counters["step_ms"] = 1e3 * step_seconds;
  st.counters["overhead_per_1000_steps_%"] = 100.0 * (check_seconds + copy_seconds) / (1000.0 * step_seconds);
  std::fprintf(stderr, "bench: %s: health check %.3g ms, last-good copy %.3g ms, step %.3g ms: %.3g%% of 1000 steps\n",
               c.name.c_str(), 1e3 * check_seconds, 1e3 * copy_seconds, 1e3 * step_seconds,
               100.0 * (check_seconds + copy_seconds) / (1000.0 * step_seconds));
}

// ---------------------------------------------------------------------------------------
// Batched ensembles: K copies of the packing in one State.

double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct EnsembleCase {
  std::string name;
  const Config* config = nullptr;
  int copies = 1;
  std::int64_t warmup = 0, steps_per_iter = 0;
  int iterations = 1;
};

// K copies of the packing, copy k sheared at v (1 + k / K).
std::vector<HostScene> ensemble_scenes(const EnsembleCase& c, std::vector<int>& small_of) {
  const Config& cfg = *c.config;
  const HostScene one = tiled_scene(g_ctx->packing, cfg, 1, small_of);
  std::vector<HostScene> scenes;
  for (int k = 0; k < c.copies; ++k) {
    HostScene s = one;
    s.params.wall_speed = cfg.derived.wall_speed * (1.0 + static_cast<double>(k) / c.copies);
    s.walls.vx_top = s.params.wall_speed;
    scenes.push_back(s);
  }
  return scenes;
}

std::unique_ptr<tremor::Ensemble> make_ensemble(const EnsembleCase& c) {
  const Config& cfg = *c.config;
  std::vector<int> small_of;
  const std::vector<HostScene> scenes = ensemble_scenes(c, small_of);
  auto ens =
      std::make_unique<tremor::Ensemble>(scenes, damping_of(cfg), cfg.neighbor.skin, cfg.neighbor.near_skin, g_kernels);
  ens->initialize();
  std::vector<int> packing_of;  // ensemble index -> packing index
  for (int k = 0; k < c.copies; ++k)
    for (int i = 0; i < ens->grains_of(k); ++i) packing_of.push_back(small_of[static_cast<std::size_t>(i)]);
  const std::size_t found = restore_history(ens->neighbors().contacts(), g_ctx->packing.history, packing_of);
  ens->initialize();  // forces again, with the history
  const std::size_t expected = g_ctx->packing.history.size() * static_cast<std::size_t>(c.copies);
  if (found != expected)
    std::fprintf(stderr, "bench: %s: restored the tangential history of %zu pairs, expected %zu\n", c.name.c_str(),
                 found, expected);
  return ens;
}

std::unique_ptr<tremor::SimulationBatch> make_batch(const EnsembleCase& c) {
  const Config& cfg = *c.config;
  std::vector<int> small_of;
  auto batch =
      std::make_unique<tremor::SimulationBatch>(ensemble_scenes(c, small_of), damping_of(cfg), cfg.neighbor.skin,
                                                tremor::KernelChoice::specialised, cfg.neighbor.near_skin, g_kernels);
  batch->initialize();
  std::size_t found = 0;
  for (int k = 0; k < c.copies; ++k)
    found += restore_history(batch->system(k).neighbors().contacts(), g_ctx->packing.history, small_of);
  batch->initialize();  // forces again, with the history
  for (int k = 0; k < c.copies; ++k) batch->system(k).sort_spatially();
  const std::size_t expected = g_ctx->packing.history.size() * static_cast<std::size_t>(c.copies);
  if (found != expected)
    std::fprintf(stderr, "bench: %s: restored the tangential history of %zu pairs, expected %zu\n", c.name.c_str(),
                 found, expected);
  return batch;
}

// What the timed window needs of each layout of K systems.
std::int64_t rebuild_count(tremor::Ensemble& e) { return e.neighbors().rebuilds(); }  // rebuild events
std::int64_t rebuild_count(tremor::SimulationBatch& b) {  // rebuilds of all systems together
  std::int64_t r = 0;
  for (int k = 0; k < b.systems(); ++k) r += b.system(k).neighbors().rebuilds();
  return r;
}
std::string layout_label(const tremor::Ensemble& e) {
  return std::string(tremor::ExecSpace::name()) + ", kernels: " + tremor::kernel_set_label(e.kernels());
}
std::string layout_label(tremor::SimulationBatch& b) {
  return std::string(tremor::ExecSpace::name()) + ", kernels: " + tremor::kernel_set_label(b.system(0).kernels()) +
         " " + b.system(0).kernel_variant();
}

// The warm-up, the timed window and the counters of bm_ensemble and bm_batch.
template <class Layout>
void time_systems(benchmark::State& st, const EnsembleCase& c, Layout& systems) {
  systems.advance(c.warmup);
  Kokkos::fence();
  const std::int64_t r0 = rebuild_count(systems);
  std::int64_t steps = 0;
  const double cpu0 = process_cpu_seconds();
  const auto t0 = Clock::now();
  for (auto _ : st) {
    systems.advance(c.steps_per_iter);
    Kokkos::fence();
    steps += c.steps_per_iter;
  }
  const double wall = seconds_since(t0);
  const double cpu = process_cpu_seconds() - cpu0;
  const int n = systems.total_grains();
  const double psteps = static_cast<double>(n) * static_cast<double>(steps);
  st.counters["K"] = c.copies;
  st.counters["N"] = n;
  st.counters["N_per_system"] = systems.grains_of(0);
  st.counters["threads"] = tremor::ExecSpace().concurrency();
  st.counters["dt"] = systems.params(0).dt;
  st.SetLabel(layout_label(systems));
  st.counters["p_steps/s"] = benchmark::Counter(psteps, benchmark::Counter::kIsRate);
  st.counters["p_steps/cpu_s"] = psteps / cpu;
  st.counters["cpu_s"] = cpu;
  st.counters["steps"] = static_cast<double>(steps);
  // Ensemble: rebuild events (one or more systems rebuilt at a step); batch: the rebuilds of
  // all systems together; per 1000 steps.
  st.counters["rebuilds/1k"] =
      1000.0 * static_cast<double>(rebuild_count(systems) - r0) / static_cast<double>(std::max<std::int64_t>(steps, 1));
  std::fprintf(stderr, "bench: %s: K = %d, N = %d, %lld steps in %.3f s (cpu %.3f s), %.4g p-steps/s, %.4g per cpu-s\n",
               c.name.c_str(), c.copies, n, static_cast<long long>(steps), wall, cpu, psteps / wall, psteps / cpu);
  bool ok = true;
  for (int k = 0; k < c.copies; ++k) {
    const tremor::ThermoRecord r = systems.thermo(k);
    ok = ok && std::isfinite(r.ke_translational) && std::isfinite(r.z_top) && r.max_overlap < 0.2;
  }
  if (!ok) st.SkipWithError("a system is not finite or overlaps above 20% after the run");
}

void bm_batch(benchmark::State& st, const EnsembleCase& c) {
  auto batch = make_batch(c);
  time_systems(st, c, *batch);
}

void bm_ensemble(benchmark::State& st, const EnsembleCase& c) {
  auto ens = make_ensemble(c);
  time_systems(st, c, *ens);
}

// ---------------------------------------------------------------------------------------
// Instrumented loop: advance<Variant>'s stage calls one by one, fenced and timed.

enum Stage { integration, walls, neighbour, pair_forces, body_and_kick, output, stages };
const char* const stage_names[stages] = {"integration",  "walls",          "neighbour",
                                         "forces: pair", "forces: finish", "output"};

struct SplitResult {
  std::string name;
  int n = 0, n_free = 0, threads = 1;
  std::string backend, kernels;
  double dt = 0;
  std::int64_t steps = 0, rebuilds = 0, thermo_rows = 0, thermo_every = 0;
  int pairs = 0;
  double total = 0;
  std::array<double, stages> seconds{};
};
std::vector<SplitResult> g_splits;

template <class Set, class Variant>
void split_loop(Simulation& sim, std::int64_t steps, std::int64_t thermo_every, tremor::RunFile& file,
                SplitResult& out) {
  tremor::State& state = sim.state();
  tremor::NeighborList& nl = sim.neighbors();
  tremor::PredictedVelocities pred;
  const double L = sim.params().L;
  auto& t = out.seconds;
  auto timed = [&](Stage s, auto&& f) {
    const auto t0 = Clock::now();
    f();
    Kokkos::fence();
    t[s] += seconds_since(t0);
  };
  const Set set;
  // As advance<Set, Variant> does: without angular work nothing else writes the torques.
  if constexpr (!Variant::angular) Kokkos::deep_copy(state.grains.torque, 0.0);
  const std::int64_t step0 = sim.step();
  // As advance<Set, Variant> does, one advance() per thermo row: the second half-kick shares
  // the next step's first pass (integration) but at a row and after the last step.
  double d2 = 0;
  tremor::NearDisplacement near;  // the kick's near-pair test (NearDisplacement)
  const auto first_half = [&](bool finish_before) {
    timed(walls, [&] { tremor::advance_wall_states_first_half(set, state); });
    timed(integration, [&] {
      d2 = finish_before ? tremor::finish_kick_drift_predict<Variant::angular>(set, state, pred, nl.build_positions(),
                                                                               &nl.contacts(), &near)
                         : tremor::kick_drift_predict<Variant::angular>(set, state, pred, nl.build_positions(),
                                                                        &nl.contacts(), &near);
    });
  };
  first_half(false);
  for (std::int64_t s = 1; s <= steps; ++s) {
    timed(neighbour, [&] { nl.update_after_check<Set>(state.grains, L, d2); });
    timed(pair_forces,
          [&] { tremor::compute_pair_forces<Variant>(set, state, nl.contacts(), nl.schedule(), pred, near); });
    timed(walls, [&] { tremor::reduce_wall_forces(set, state); });
    timed(walls, [&] { tremor::advance_wall_states_second_half(set, state); });
    const bool row = s % thermo_every == 0;
    if (!row && s < steps) {
      first_half(true);
      continue;
    }
    timed(body_and_kick, [&] { tremor::finish_forces_and_kick<Variant::angular>(set, state); });
    if (row)
      timed(output, [&] {
        tremor::ThermoRecord r = sim.thermo();
        r.step = step0 + s;  // this loop bypasses Simulation::advance and its step counter
        r.phase = 1;
        file.append_thermo(r);
      });
    if (s < steps) first_half(false);
  }
  timed(walls, [&] { tremor::set_top_wall_grain_velocity(set, state); });
  timed(output, [&] { file.flush(); });
}

// The cost of one launch of an empty one-item kernel: on ExecSpace, on Kokkos::Serial, and
// through detail::step_for of the --kernels set, which the step uses (kernels/launch.hpp:
// Serial when the host pool has one thread). docs/performance.md, "Launch overhead".
enum class LaunchKind { exec_space, serial, step_for };

// One step_for launch of kernel set Set (a device lambda cannot be defined in a generic lambda).
template <class Set>
void launch_once(const Kokkos::View<double*, tremor::MemSpace>& out) {
  tremor::detail::step_for<Set>(
      "bench::launch", 0, 1, KOKKOS_LAMBDA(int i) { out(i) += 1; });
}

void bm_launch(benchmark::State& st, LaunchKind kind) {
  Kokkos::View<double*, tremor::MemSpace> out("bench_launch", 1);
  for (auto _ : st) {
    switch (kind) {
      case LaunchKind::exec_space:
        Kokkos::parallel_for(
            "bench::launch", Kokkos::RangePolicy<tremor::ExecSpace>(0, 1), KOKKOS_LAMBDA(int i) { out(i) += 1; });
        break;
      case LaunchKind::serial:
#if defined(KOKKOS_ENABLE_SERIAL)
        if constexpr (tremor::host_tuned_kernels_available) {
          Kokkos::parallel_for("bench::launch", Kokkos::RangePolicy<Kokkos::Serial>(0, 1), [=](int i) { out(i) += 1; });
          break;
        }
#endif
        st.SkipWithError("no Kokkos::Serial on this backend");
        return;
      case LaunchKind::step_for:
        tremor::with_kernel_set(g_kernels, [&](auto tag) { launch_once<typename decltype(tag)::type>(out); });
        break;
    }
  }
  Kokkos::fence();
  st.counters["threads"] = tremor::ExecSpace().concurrency();
  st.SetLabel(tremor::ExecSpace::name());
}

void bm_split(benchmark::State& st, const Case& c) {
  const Config& cfg = *c.config;
  auto sim = make_sim(c);
  sim->advance(c.warmup);
  Kokkos::fence();
  tremor::RunFileInfo info;
  info.parameters_toml = tremor::to_toml(cfg);
  info.tremor_version = tremor::version_string;
  info.kokkos_version = std::to_string(KOKKOS_VERSION / 10000) + "." + std::to_string((KOKKOS_VERSION / 100) % 100) +
                        "." + std::to_string(KOKKOS_VERSION % 100);
  info.backend = tremor::ExecSpace::name();
  info.threads = tremor::ExecSpace().concurrency();
  const std::string path =
      g_ctx->tmp_dir + "/tremor_bench_" + std::to_string(static_cast<long>(getpid())) + "_" + c.name + ".h5";
  SplitResult res;
  res.name = c.name;
  res.kernels = std::string(tremor::kernel_set_label(sim->kernels())) + " " + sim->kernel_variant();
  const SystemParams p = sim->params();
  res.n = sim->state().grains.count;
  res.n_free = p.free_end - p.free_begin;
  res.threads = info.threads;
  res.backend = info.backend;
  res.dt = p.dt;
  res.steps = c.split_steps;
  // Thermo every output.thermo_every steps, or once at the end of a shorter loop.
  res.thermo_every = std::min<std::int64_t>(cfg.output.thermo_every, c.split_steps);
  const std::int64_t r0 = sim->neighbors().rebuilds();
  {
    tremor::RunFile file(path, info);
    for (auto _ : st) {
      const auto t0 = Clock::now();
      tremor::with_kernel_set(sim->kernels(), [&](auto set_tag) {
        using Set = typename decltype(set_tag)::type;
        tremor::with_kernel_variant(damping_of(cfg), friction_of(cfg), sim->kernel_flags(), [&](auto tag) {
          using Variant = typename decltype(tag)::type;
          split_loop<Set, Variant>(*sim, c.split_steps, res.thermo_every, file, res);
        });
      });
      res.total += seconds_since(t0);
    }
    res.thermo_rows = file.thermo_count();
  }
  std::error_code ec;
  std::filesystem::remove(path, ec);
  res.rebuilds = sim->neighbors().rebuilds() - r0;
  res.pairs = sim->neighbors().contacts().pairs;
  set_common_counters(st, *sim);
  const double psteps =
      static_cast<double>(res.n) * static_cast<double>(res.steps) * static_cast<double>(st.iterations());
  st.counters["p_steps/s"] = benchmark::Counter(psteps, benchmark::Counter::kIsRate);
  st.counters["steps"] = static_cast<double>(res.steps * st.iterations());
  st.counters["rebuilds/1k"] = 1000.0 * static_cast<double>(res.rebuilds) /
                               static_cast<double>(std::max<std::int64_t>(res.steps * st.iterations(), 1));
  const double forces = res.seconds[pair_forces] + res.seconds[body_and_kick];
  st.counters["%integ"] = 100 * res.seconds[integration] / res.total;
  st.counters["%walls"] = 100 * res.seconds[walls] / res.total;
  st.counters["%neigh"] = 100 * res.seconds[neighbour] / res.total;
  st.counters["%forces"] = 100 * forces / res.total;
  st.counters["%output"] = 100 * res.seconds[output] / res.total;
  g_splits.push_back(res);
  finish(st, *sim);  // its thermo is not part of the split
}

void print_splits() {
  for (const SplitResult& r : g_splits) {
    std::printf(
        "\nTime split: %s, N = %d (%d free + %d wall), %d thread(s), %s, kernels: %s, dt = %.5g, %lld "
        "steps, %lld rebuilds, %d pairs in the list, thermo every %lld steps (%lld rows)\n",
        r.name.c_str(), r.n, r.n_free, r.n - r.n_free, r.threads, r.backend.c_str(), r.kernels.c_str(), r.dt,
        static_cast<long long>(r.steps), static_cast<long long>(r.rebuilds), r.pairs,
        static_cast<long long>(r.thermo_every), static_cast<long long>(r.thermo_rows));
    std::printf("  %-22s %10s %8s %14s\n", "stage", "seconds", "%", "us/step");
    double sum = 0;
    auto row = [&](const char* name, double s) {
      std::printf("  %-22s %10.4f %8.2f %14.3f\n", name, s, 100 * s / r.total,
                  1e6 * s / static_cast<double>(std::max<std::int64_t>(r.steps, 1)));
    };
    for (int s = 0; s < stages; ++s) {
      if (s == pair_forces) row("forces (pair + finish)", r.seconds[pair_forces] + r.seconds[body_and_kick]);
      row(s == pair_forces || s == body_and_kick ? (std::string("  ") + stage_names[s]).c_str() : stage_names[s],
          r.seconds[s]);
      sum += r.seconds[s];
    }
    row("other (timers, loop)", r.total - sum);
    row("total", r.total);
    std::printf("  %.4g p-steps/s in this instrumented loop (fenced stages, output included)\n",
                static_cast<double>(r.n) * static_cast<double>(r.steps) / r.total);
  }
  std::fflush(stdout);
}

// Removes "--name=value" options from argv; returns the values.
std::vector<std::string> take_option(int& argc, char** argv, const std::string& name) {
  std::vector<std::string> values;
  const std::string prefix = "--" + name + "=";
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind(prefix, 0) == 0)
      values.push_back(a.substr(prefix.size()));
    else
      argv[out++] = argv[i];
  }
  argc = out;
  argv[argc] = nullptr;
  return values;
}

}  // namespace

int main(int argc, char** argv) {
  Kokkos::ScopeGuard kokkos(argc, argv);
  benchmark::Initialize(&argc, argv);
  const std::vector<std::string> scene_opt = take_option(argc, argv, "scene");
  const std::vector<std::string> sets = take_option(argc, argv, "set");
  const std::vector<std::string> tiles_opt = take_option(argc, argv, "tiles");
  const std::vector<std::string> cache_opt = take_option(argc, argv, "packing-cache");
  const std::vector<std::string> steps_opt = take_option(argc, argv, "steps");
  const std::vector<std::string> warmup_opt = take_option(argc, argv, "warmup");
  const std::vector<std::string> write_packing_opt = take_option(argc, argv, "write-packing");
  const std::vector<std::string> copies_opt = take_option(argc, argv, "copies");
  const std::vector<std::string> kernels_opt = take_option(argc, argv, "kernels");
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  if (!kernels_opt.empty()) {
    try {
      g_kernels = tremor::parse_kernel_set(kernels_opt.back());
      tremor::check_kernel_set_available(g_kernels);
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "bench: error: --kernels=%s: %s\n", kernels_opt.back().c_str(), e.what());
      return 2;
    }
  }
  // Systems per ensemble and batch case: --copies=K1,K2,... (default 1, 4, 16, 64 for the
  // one-State ensemble and 1, 2, 4, 16, 64 for the batch).
  std::vector<int> ensemble_copies = {1, 4, 16, 64}, batch_copies = {1, 2, 4, 16, 64};
  if (!copies_opt.empty()) {
    std::vector<int> list;
    std::string item;
    bool ok = true;
    const std::string text = copies_opt.back() + ",";
    for (const char ch : text) {
      if (ch != ',') {
        item += ch;
        continue;
      }
      std::size_t used = 0;
      int k = 0;
      try {
        k = std::stoi(item, &used);
      } catch (const std::exception&) {
        ok = false;
      }
      ok = ok && used == item.size() && k > 0;
      list.push_back(k);
      item.clear();
    }
    if (!ok) {
      std::fprintf(stderr, "bench: error: --copies=%s is not a comma-separated list of positive integers\n",
                   copies_opt.back().c_str());
      return 2;
    }
    ensemble_copies = batch_copies = list;
  }

  Context ctx;
  g_ctx = &ctx;
  const std::string scene =
      scene_opt.empty() ? std::string(TREMOR_SOURCE_DIR) + "/inputs/paper_novib.toml" : scene_opt.back();
  try {
    if (!tiles_opt.empty()) ctx.tiles = std::stoi(tiles_opt.back());
    ctx.novib = tremor::load_config(scene, sets);
    std::vector<std::string> vib_sets = sets;
    vib_sets.emplace_back("drive.gamma=10");
    vib_sets.emplace_back("drive.amplitude=0.1");
    ctx.vib = tremor::load_config(scene, vib_sets);
    const std::string key = tremor::to_toml(ctx.novib);
    if (!cache_opt.empty() && load_packing(cache_opt.back(), key, ctx.packing)) {
      std::fprintf(stderr, "bench: packing read from %s\n", cache_opt.back().c_str());
    } else {
      std::fprintf(stderr, "bench: preparing %s (%d free grains, L = %g, p~ = %g) on %s with %d thread(s) ...\n",
                   scene.c_str(), ctx.novib.grains.count, ctx.novib.cell.L, ctx.novib.drive.pressure,
                   tremor::ExecSpace::name(), tremor::ExecSpace().concurrency());
      ctx.packing = prepare(ctx.novib);
      if (!cache_opt.empty()) save_packing(cache_opt.back(), key, ctx.packing);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench: error: %s\n", e.what());
    return 1;
  }
  const Packing& pk = ctx.packing;
  std::fprintf(stderr,
               "bench: prepared in %lld steps, %.1f s, %lld rebuilds, KE/(N p d^3) = %.3g, %zu pairs with history; "
               "dt = %.5g, v = %.4g, shear %s\n",
               static_cast<long long>(pk.steps), pk.seconds, static_cast<long long>(pk.rebuilds), pk.ke_ratio,
               pk.history.size(), ctx.novib.derived.dt, ctx.novib.derived.wall_speed,
               ctx.vib.derived.frequency > 0 ? "with and without vibration" : "");
  benchmark::AddCustomContext("tremor_backend", tremor::ExecSpace::name());
  benchmark::AddCustomContext("tremor_threads", std::to_string(tremor::ExecSpace().concurrency()));
  benchmark::AddCustomContext("tremor_kernels", tremor::kernel_set_label(g_kernels));
  benchmark::AddCustomContext("tremor_kernel_space", tremor::kernel_set_space(g_kernels));
  benchmark::AddCustomContext("tremor_scene", scene);
  benchmark::AddCustomContext("tremor_prepare_steps", std::to_string(pk.steps));
  benchmark::AddCustomContext("tremor_prepare_seconds", std::to_string(pk.seconds));

  const std::string tiled = "tiled_" + std::to_string(ctx.tiles) + "x" + std::to_string(ctx.tiles);
  // name, config, tiles, sort, kernels, warm-up, steps per iteration, iterations, instrumented steps
  const tremor::KernelChoice variant = tremor::KernelChoice::specialised, general = tremor::KernelChoice::general;
  std::vector<Case> cases = {
      {"paper_novib", &ctx.novib, 1, false, variant, 1000, 2000, 5, 10000},
      {"paper_novib_general", &ctx.novib, 1, false, general, 1000, 2000, 5, 10000},
      {"paper_novib_sorted", &ctx.novib, 1, true, variant, 1000, 2000, 5, 10000},
      {"paper_gamma10", &ctx.vib, 1, false, variant, 1000, 2000, 5, 10000},
      {"paper_gamma10_sorted", &ctx.vib, 1, true, variant, 1000, 2000, 5, 10000},
      {"paper_gamma10_general", &ctx.vib, 1, false, general, 1000, 2000, 5, 10000},
      {tiled, &ctx.novib, ctx.tiles, false, variant, 50, 200, 2, 500},
      {tiled + "_sorted", &ctx.novib, ctx.tiles, true, variant, 50, 200, 2, 500},
  };
  if (!write_packing_opt.empty()) {
    // The tiled cell's state as a packing file (prepare.mode = "file"), e.g. for
    // bench/vs_lammps/compare.py --packing at N = 1e4 to 1e6; nothing is timed.
    const Case tiled_case{tiled, &ctx.novib, ctx.tiles, false, variant, 0, 0, 1, 0};
    auto sim = make_sim(tiled_case);
    const std::string& path = write_packing_opt.back();
    try {
      tremor::write_prepared_packing(*sim, ctx.novib.grains.density, path);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bench: error: --write-packing=%s: %s\n", path.c_str(), e.what());
      return 1;
    }
    std::fprintf(stderr, "bench: wrote %s: the packing tiled %d x %d (L = %g, %d grains)\n", path.c_str(), ctx.tiles,
                 ctx.tiles, sim->params().L, sim->state().grains.count);
    return 0;
  }
  if (!steps_opt.empty()) {
    long steps = 0;
    try {
      steps = std::stol(steps_opt.back());
    } catch (const std::exception&) {
      steps = 0;
    }
    if (steps <= 0) {
      std::fprintf(stderr, "bench: error: --steps=%s is not a positive integer\n", steps_opt.back().c_str());
      return 2;
    }
    for (Case& c : cases) {
      c.warmup = std::min<std::int64_t>(c.warmup, 100);
      c.steps_per_iter = steps;
      c.iterations = 1;
    }
  }
  if (!warmup_opt.empty()) {
    long warmup = -1;
    try {
      std::size_t used = 0;
      warmup = std::stol(warmup_opt.back(), &used);
      if (used != warmup_opt.back().size()) warmup = -1;
    } catch (const std::exception&) {
      warmup = -1;
    }
    if (warmup < 0) {
      std::fprintf(stderr, "bench: error: --warmup=%s is not a non-negative integer\n", warmup_opt.back().c_str());
      return 2;
    }
    for (Case& c : cases) c.warmup = warmup;
  }
  for (const Case& c : cases)
    benchmark::RegisterBenchmark(("shear/" + c.name).c_str(), bm_shear, c)
        ->Iterations(c.iterations)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  for (const Case& c : cases)
    if (!c.sort && c.kernels == variant)
      benchmark::RegisterBenchmark(("health/" + c.name).c_str(), bm_health, c)
          ->Iterations(10)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
  for (const Case& c : cases)
    if (c.kernels == variant)
      benchmark::RegisterBenchmark(("rebuild/" + c.name).c_str(), bm_rebuild, c)
          ->Iterations(c.tiles == 1 ? 200 : 5)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
  // name, config, copies, warm-up, timed steps, iterations. Every K times the same window
  // of the shear start-up (steps 100 to 600: the vibrated cell dilates in its first
  // periods, so a later window is a cheaper state), from a fresh ensemble each repetition.
  std::vector<EnsembleCase> ensembles, batches;
  for (const auto& [scene_name, config] : {std::make_pair("novib", &ctx.novib), std::make_pair("gamma10", &ctx.vib)}) {
    for (int copies : ensemble_copies)
      ensembles.push_back(
          {"ensemble/" + std::string(scene_name) + "/" + std::to_string(copies), config, copies, 100, 500, 1});
    // The same systems in the host layout (K = 2: one system per thread on two cores).
    for (int copies : batch_copies)
      batches.push_back(
          {"batch/" + std::string(scene_name) + "/" + std::to_string(copies), config, copies, 100, 500, 1});
  }
  if (!steps_opt.empty()) {
    for (EnsembleCase& c : ensembles) c.steps_per_iter = cases.front().steps_per_iter;
    for (EnsembleCase& c : batches) c.steps_per_iter = cases.front().steps_per_iter;
  }
  for (const EnsembleCase& c : ensembles)
    benchmark::RegisterBenchmark(c.name.c_str(), bm_ensemble, c)
        ->Iterations(c.iterations)
        ->Repetitions(c.copies <= 4 ? 5 : 1)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  for (const EnsembleCase& c : batches) {
    benchmark::RegisterBenchmark(c.name.c_str(), bm_batch, c)
        ->Iterations(c.iterations)
        ->Repetitions(c.copies <= 4 ? 5 : 1)
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime();
  }
  for (const Case& c : cases)
    if (c.split_steps > 0)
      benchmark::RegisterBenchmark(("split/" + c.name).c_str(), bm_split, c)
          ->Iterations(1)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
  for (const auto& [name, kind] :
       {std::make_pair("launch/exec_space", LaunchKind::exec_space),
        std::make_pair("launch/serial", LaunchKind::serial), std::make_pair("launch/step_for", LaunchKind::step_for)})
    benchmark::RegisterBenchmark(name, bm_launch, kind)
        ->Iterations(100000)
        ->Unit(benchmark::kMicrosecond)
        ->UseRealTime();
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  print_splits();
  return 0;
}
