// `tremor run` and `tremor run --resume` (src/engine/engine.hpp): one point's run in this
// process, a lone Simulation advanced between its events.
#include <cstdint>
#include <exception>
#include <filesystem>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "src/engine/engine.hpp"
#include "src/engine/point_run.hpp"
#include "src/engine/run_directory.hpp"
#include "src/engine/run_faults.hpp"
#include "src/engine/run_messages.hpp"
#include "src/engine/run_signals.hpp"
#include "src/engine/run_system.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/step_pacer.hpp"
#include "src/files/directory_lock.hpp"

namespace tremor {

int run_scene(const Config& config, const RunOptions& options) { return run_scene(config, options, RunFaults{}); }

int run_scene(const Config& config, const RunOptions& options, const RunFaults& faults) {
  const files::DirectoryLock lock = lock_run_directory(options.out_dir, "tremor run");
  // Every check first (the directory, its room, the scene's packing, which may lie in the
  // earlier run's directory); only then is an earlier run moved aside.
  const std::vector<std::string> earlier =
      prepare_output_directory(config, std::filesystem::path(options.out_dir), options.overwrite);
  SignalGuard signals;
  std::vector<std::string> warnings;
  const std::optional<PackingData> packing = start_of_run(config, warnings);
  Simulation sim =
      new_simulation(initial_scene(config, packing), config, options.kernels.value_or(default_kernel_set()));
  OverwrittenRun overwritten;
  if (!earlier.empty()) overwritten = OverwrittenRun(options.out_dir, earlier, options.quiet);
  LoneSystem system(sim);
  NewRun program(config, options, faults, system, packing ? &*packing : nullptr,
                 earlier.empty() ? nullptr : &overwritten, std::move(warnings));
  program.before_initialize();
  sim.initialize();
  try {
    program.start();
    StepPacer pacer(faults.poll_every_steps);
    while (!program.finished()) {
      run_between_events(sim, program.steps_to_event(), pacer, [&](std::int64_t left) { program.poll(left); });
      program.after_advance();
    }
  } catch (...) {
    program.log_end(end_text(std::current_exception()));
    throw;
  }
  return 0;
}

int resume_run(const RunOptions& options) { return resume_run(options, RunFaults{}); }

int resume_run(const RunOptions& options, const RunFaults& faults) {
  // DIR is locked, then everything is checked before run.h5 is touched.
  files::DirectoryLock lock;
  if (std::error_code ec; std::filesystem::is_directory(options.out_dir, ec))
    lock = files::DirectoryLock(options.out_dir, "tremor run --resume");
  const std::optional<ResumeData> data = read_resume(options);
  if (!data) return 0;
  const KernelSetName kernels = options.kernels ? *options.kernels : parse_kernel_set(data->checkpoint.kernels);
  Simulation sim =
      new_simulation(packing_scene(data->checkpoint.packing, shear_params(data->config)), data->config, kernels);
  LoneSystem system(sim);
  ResumedRun run(options, faults, system, *data);
  sim.initialize();
  SignalGuard signals;
  try {
    run.start();
    StepPacer pacer(faults.poll_every_steps);
    while (!run.finished()) {
      run_between_events(sim, run.steps_to_event(), pacer, [&](std::int64_t left) { run.poll(left); });
      run.after_advance();
    }
  } catch (...) {
    run.log_end(end_text(std::current_exception()));
    throw;
  }
  return 0;
}

}  // namespace tremor
