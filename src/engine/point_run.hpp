#pragma once
// New and resumed runs of one point (`tremor run`, `tremor run --resume`, and each point of
// `tremor batch`): what a run starts from, and its phases between the caller's advances
// (PointRun: the preparation, then the shear loop; NewRun and ResumedRun).
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "kernels/kernel_set.hpp"
#include "src/config/config.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/health.hpp"
#include "src/engine/preparation.hpp"
#include "src/engine/run_directory.hpp"
#include "src/engine/run_faults.hpp"
#include "src/engine/run_messages.hpp"
#include "src/engine/run_progress.hpp"
#include "src/engine/run_system.hpp"
#include "src/engine/shear_loop.hpp"
#include "src/engine/simulation.hpp"
#include "src/io/checkpoint.hpp"
#include "src/io/packing_file.hpp"
#include "src/io/run_file.hpp"
#include "src/scene/scene.hpp"

namespace tremor {

// The Simulation a run builds for a scene: the scene's contact law, skins and kernel set.
Simulation new_simulation(const HostScene& scene, const Config& config, KernelSetName kernels);

// The configuration's warnings (config_warnings), appended to `warnings` (NewRun says them),
// and prepare.packing read: a bad packing fails before run.h5 is created.
std::optional<PackingData> start_of_run(const Config& config, std::vector<std::string>& warnings);

// The system a run starts from: the scene's grains, or prepare.packing's.
HostScene initial_scene(const Config& config, const std::optional<PackingData>& packing);

// What `tremor run --resume DIR` continues from: DIR/checkpoint.h5 and its configuration.
struct ResumeData {
  Config config;
  CheckpointData checkpoint;
  std::string what;                   // "checkpoint file 'DIR/checkpoint.h5'", for messages
  std::vector<std::string> warnings;  // of the checks, said when the run starts
};

// The checks of a resume, before anything in DIR is touched; nullopt (with a message unless
// quiet) when the run has already finished. Throws std::runtime_error naming the file.
std::optional<ResumeData> read_resume(const RunOptions& options);

// One point's run between the caller's advances: the caller builds the system (the scene's
// grains, or a packing's or a checkpoint's with shear_params: initial_scene), calls
// before_initialize(), evaluates the first forces (Simulation::initialize), calls start(),
// and then advances the system by steps_to_event() before each after_advance() until
// finished(). NewRun is `tremor run`, ResumedRun `tremor run --resume`.
class PointRun {
 public:
  virtual ~PointRun() = default;
  PointRun(const PointRun&) = delete;
  PointRun& operator=(const PointRun&) = delete;

  virtual void before_initialize() {}
  virtual void start() = 0;
  bool finished() const { return phase_ == Phase::finished; }
  std::int64_t steps_to_event() const {
    return phase_ == Phase::preparing ? preparation_->steps_to_event() : shear_->steps_to_event();
  }
  void after_advance() {
    if (phase_ == Phase::preparing) {
      if (preparation_->after_advance()) begin_shear(preparation_->steps());
    } else if (shear_->after_advance()) {
      phase_ = Phase::finished;
    }
  }
  // Between two events, `left` steps before the next: signals and progress (see
  // run_between_events); throws InterruptedError.
  void poll(std::int64_t left) {
    if (phase_ == Phase::preparing)
      preparation_->poll(left);
    else if (phase_ == Phase::shearing)
      shear_->poll(left);
  }
  // Steps left that are known: the shear's (all of them while preparing, whose length is not).
  std::int64_t known_steps_left() const {
    if (phase_ == Phase::finished) return 0;
    return config_.derived.shear_steps - (phase_ == Phase::shearing ? run_->done : 0);
  }
  // The error that ended the run, for its run.log (the caller reports it on stderr).
  void log_end(const std::string& what) { messages_.log(what); }

 protected:
  enum class Phase { preparing, shearing, finished };

  // warnings: what the checks before the run found (start_of_run, read_resume), said in start().
  PointRun(const Config& config, const RunOptions& options, const RunFaults& faults, RunSystem& system,
           std::vector<std::string> warnings)
      : config_(config),
        options_(options),
        faults_(faults),
        dir_(options.out_dir),
        sys_(system),
        health_(config),
        messages_(options.quiet),
        warnings_(std::move(warnings)) {}

  // The log's header (the command line, the version and kernels, the scene's hash and the
  // run's id), then the warnings of the checks (kept for run.h5 until attach_file()).
  void open_log(const std::string& first_line);
  // run.h5 from now on gets the warnings, those said before included.
  void attach_file() { messages_.attach(file_.get()); }

  // The new run's shear phase once prepared (NewRun).
  virtual void begin_shear(std::int64_t prep_steps) = 0;
  // The shear loop of run_ from run_->done.
  void shear_from_here() {
    shear_ = std::make_unique<ShearLoop>(*run_, *progress_);
    phase_ = shear_->start() ? Phase::finished : Phase::shearing;
  }

  const Config& config_;
  const RunOptions& options_;
  const RunFaults& faults_;
  std::filesystem::path dir_;
  RunSystem& sys_;
  HealthMonitor health_;
  Phase phase_ = Phase::preparing;
  std::unique_ptr<RunFile> file_;
  std::unique_ptr<Progress> progress_;
  std::unique_ptr<Preparation> preparation_;
  std::unique_ptr<ShearRun> run_;
  std::unique_ptr<ShearLoop> shear_;
  std::string run_id_;  // the run's identity, in run.h5, packing.h5, checkpoint.h5 and final.h5
  RunMessages messages_;
  std::vector<std::string> warnings_;  // of the checks before start(), until said
  std::int64_t warning_step_ = -1;     // the run's step of those warnings (-1: before its first)
};

// A new run of a scene into its (prepared) output directory: the preparation, then the shear.
class NewRun final : public PointRun {
 public:
  // packing: prepare.packing as read (prepare.mode = "file"), else nullptr; kept by pointer.
  // overwritten: the earlier run of --overwrite (nullptr: none), discarded at the first checkpoint.
  // warnings: start_of_run's.
  NewRun(const Config& config, const RunOptions& options, const RunFaults& faults, RunSystem& system,
         const PackingData* packing, OverwrittenRun* overwritten, std::vector<std::string> warnings)
      : PointRun(config, options, faults, system, std::move(warnings)), packing_(packing), overwritten_(overwritten) {}

  void before_initialize() override;
  void start() override;

 private:
  void begin_shear(std::int64_t prep_steps) override;

  const PackingData* packing_;
  OverwrittenRun* overwritten_;
};

// A run continued from its checkpoint (read_resume): the shear from the step it had reached,
// run.h5 back to the rows it had then.
class ResumedRun final : public PointRun {
 public:
  ResumedRun(const RunOptions& options, const RunFaults& faults, RunSystem& system, const ResumeData& data)
      : PointRun(data.config, options, faults, system, data.warnings), data_(data) {}

  void start() override;

 private:
  void begin_shear(std::int64_t) override;

  const ResumeData& data_;
};

}  // namespace tremor
