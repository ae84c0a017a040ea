#pragma once
// Test seam of the engine: faults a test injects into a run to make it stop or go wrong at
// a chosen step (tests/test_resume.cpp, test_robustness.cpp, test_batch_run.cpp,
// test_sweep.cpp). No part of Tremor sets them: run_scene(config, options) runs with none.
#include <cstdint>
#include <vector>

#include "src/config/config.hpp"
#include "src/engine/engine.hpp"

namespace tremor {

struct RunFaults {
  // After this many checkpoints (0 = never) the run appends two more thermo rows and two
  // more samples (stopping earlier at the next checkpoint step or the end), flushes run.h5
  // and returns 0 as if it had been killed there: no final.h5, no run.xdmf, no further
  // checkpoint. `resume_run` then has rows to drop.
  std::int64_t stop_after_checkpoints = 0;
  // Right after shear step `kick_step` (an output event; -1 = never) the free grain with
  // permanent id `kick_id` gets velocity `kick_velocity`, to make a run go wrong.
  std::int64_t kick_step = -1;
  int kick_id = 0;
  double kick_velocity[3] = {0, 0, 0};
  // At most this many steps between two looks at signals and progress (0: about every 0.2 s
  // of wall time); the trajectory does not depend on it.
  std::int64_t poll_every_steps = 0;
};

// run_scene, resume_run and run_batch (src/engine/engine.hpp) with faults; run_batch takes
// one RunFaults per point, or none (empty) for every point.
int run_scene(const Config& config, const RunOptions& options, const RunFaults& faults);
int resume_run(const RunOptions& options, const RunFaults& faults);
std::vector<BatchOutcome> run_batch(const std::vector<BatchPoint>& points, const BatchOptions& options,
                                    const std::vector<RunFaults>& faults);

}  // namespace tremor
