#pragma once
// Run phases of `tremor run`: build the scene, prepare (compress under p with drag),
// shear and vibrate, write thermo to DIR/run.h5 and print progress.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/kernel_set.hpp"
#include "src/config/config.hpp"

namespace tremor {

// `tremor run` without --threads (nor OMP_NUM_THREADS or KOKKOS_NUM_THREADS) uses one thread
// for a cell of fewer grains (free + wall) than this: there the launches and the cache lines
// shared between threads cost more than a second thread gains (docs/performance.md,
// "Threads for small cells"). Larger cells get Kokkos' own choice.
inline constexpr std::int64_t one_thread_below_grains = 8000;

struct RunOptions {
  std::string out_dir = "out";  // --out DIR (--resume DIR)
  // --kernels (kernels/kernel_set.hpp); unset: default_kernel_set() for a new run, the set
  // recorded in the checkpoint for a resume.
  std::optional<KernelSetName> kernels;
  bool quiet = false;      // no progress lines
  bool overwrite = false;  // --overwrite: replace the run outputs already in DIR
};
// (Tests make runs stop or go wrong through the test seam of src/engine/run_faults.hpp.)

// Thrown when SIGINT or SIGTERM stopped a run; the engine has flushed run.h5 and, in the
// shear phase, written DIR/checkpoint.h5. `signal` is the signal number (exit 128 + signal).
class InterruptedError : public std::runtime_error {
 public:
  InterruptedError(int signal, const std::string& what) : std::runtime_error(what), signal_(signal) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};

// Runs the scene; returns the process exit status (0 on success). Throws ConfigError or
// std::runtime_error with a message for the user; BlowUpError (src/engine/health.hpp) when
// the health check stopped the run, InterruptedError on SIGINT/SIGTERM. DIR must not hold
// the outputs of an earlier run unless options.overwrite (ConfigError otherwise). Every output.checkpoint_every shear
// steps, and at the end, it writes DIR/checkpoint.h5 (docs/output.md); it removes an older one first.
int run_scene(const Config& config, const RunOptions& options);

// `tremor run --resume DIR` (DIR = options.out_dir): continues the run in DIR from
// DIR/checkpoint.h5 with the configuration stored there. run.h5 loses the rows written after
// the checkpoint, and the run goes on as the interrupted one would have: on the same backend
// and thread count its results are bit-identical to a run that was never interrupted. A
// finished run is left as it is (returns 0). Throws std::runtime_error naming the file for a
// missing, truncated or damaged checkpoint.h5 or run.h5, or one that does not fit.
int resume_run(const RunOptions& options);

// The thread count `tremor run` starts Kokkos with when none is given (0: Kokkos' own
// choice): none when the environment sets one (OMP_NUM_THREADS, KOKKOS_NUM_THREADS);
// else for a scene, 1 below one_thread_below_grains; for a resume (options.out_dir), the
// count in its checkpoint, with which it continues bit for bit (0 if the checkpoint cannot
// be read: resume_run then reports why). Neither needs Kokkos.
int default_run_threads(const Config& config);
int default_resume_threads(const RunOptions& options);

// The most host threads Kokkos can run here: the OpenMP backend's thread pool has this many
// slots (Kokkos 3.4 to 4.x; a larger count overruns it and crashes), the Serial backend one.
int max_host_threads();
// Throws ConfigError, naming `source` ("--threads", "OMP_NUM_THREADS", "the checkpoint") and
// the limit, when `threads` is not in [1, max_host_threads()].
void check_host_threads(std::int64_t threads, const std::string& source);
// The thread count to start Kokkos with for `requested` (0: the default): `requested`
// checked; else, when the environment sets a count (KOKKOS_NUM_THREADS, OMP_NUM_THREADS's
// first level), that count checked and 0 returned (Kokkos reads it); else 0, or
// max_host_threads() where the usable cores are more. Throws ConfigError as above.
int checked_kokkos_threads(int requested);

// One point of a batch (run_batch): its configuration and run options (its own out_dir);
// resume = true continues the run in options.out_dir from its checkpoint, as `tremor run
// --resume` (config is then not used).
struct BatchPoint {
  Config config;
  RunOptions options;
  bool resume = false;
};

// How a point of a batch ended: the exit status `tremor run` would have returned (0; 1 for
// a runtime error; 2 for bad input; kExitBlowUp, src/engine/health.hpp; 128 + the signal
// number) and the error message (empty on success).
struct BatchOutcome {
  int status = 0;
  std::string message;
};

// Where a batch's systems live (docs/ensemble.md):
// - ensemble: one Ensemble, one State of all grains, every system advanced by the same kernel
//   launches (device backends). Needs every point with the same cell.L, contact.damping and
//   neighbor.skin, and neighbor.sort_every = 0 (its state is not re-ordered); a point that
//   finishes or fails keeps its place with dt = 0 until the batch ends.
// - host: a SimulationBatch of lone Simulations, one system per thread at a time (host
//   backends; per core as fast as one process per point). Any points; a finished point
//   takes no more steps.
enum class BatchLayout { ensemble, host };
// host on a host backend (OpenMP, Serial), else ensemble.
// host for the host-tuned kernels (SimulationBatch), ensemble for the portable ones.
BatchLayout default_batch_layout(KernelSetName kernels = default_kernel_set());

// Runs the points as one batch (`tremor batch`): each point with the preparation, events,
// health checks, checkpoints and files of `tremor run` in its own out_dir, the systems
// advanced together to the nearest event of any point. On a backend whose reductions do not
// depend on where a system's grains sit in the state (Serial, OpenMP; tests at 1 and 2
// threads), every point's files are bit for bit those `tremor run` writes for it
// (tests/test_batch_run.cpp). A point that fails stops alone (its outcome says why); the
// others go on. Throws ConfigError naming the point and key, before anything runs, for no
// points, two points with one out_dir, or points the layout cannot hold. Returns one
// outcome per point, in order. SIGINT / SIGTERM: each point stops at its next event as
// `tremor run` does (a checkpoint in the shear phase).
struct BatchOptions {
  KernelSetName kernels = default_kernel_set();  // of every point
  BatchLayout layout = default_batch_layout();
  bool quiet = false;             // no progress lines (the points' own are set by their options)
  double progress_interval = 10;  // [s] of wall time between progress lines
};
std::vector<BatchOutcome> run_batch(const std::vector<BatchPoint>& points, const BatchOptions& options = {});

class Simulation;

// Writes the state of `sim` as a packing file (prepare.mode = "file", packing.h5 and
// final.h5 of a run) after rebuilding its neighbour list from the current positions, so
// that a simulation restored from the file builds the same list; `sim` goes on from the
// rebuilt list too. density: the grains' (stored in the file).
void write_prepared_packing(Simulation& sim, double density, const std::string& path);

}  // namespace tremor
