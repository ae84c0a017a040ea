// `tremor batch` (run_batch, src/engine/engine.hpp): several points' runs advanced together,
// each to the nearest event of any point, in one of two layouts.
#include <algorithm>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "src/engine/engine.hpp"
#include "src/engine/ensemble.hpp"
#include "src/engine/health.hpp"
#include "src/engine/point_run.hpp"
#include "src/engine/run_directory.hpp"
#include "src/engine/run_faults.hpp"
#include "src/engine/run_messages.hpp"
#include "src/engine/run_progress.hpp"
#include "src/engine/run_signals.hpp"
#include "src/engine/run_system.hpp"
#include "src/engine/simulation_batch.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/engine/step_pacer.hpp"
#include "src/io/packing_file.hpp"

namespace tremor {

namespace {

// The exit status and message of a point's exception, as `tremor run` reports them.
BatchOutcome outcome_of(const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const BlowUpError& e) {
    return {kExitBlowUp, e.what()};
  } catch (const InterruptedError& e) {
    return {128 + e.signal(), e.what()};
  } catch (const ConfigError& e) {
    return {2, e.what()};
  } catch (const std::exception& e) {
    return {1, e.what()};
  }
}

// The one-State layout's requirements (the host layout takes any points).
// configs: each point's (a resume's from its checkpoint), nullptr for a point without a
// system (a resume that failed or is finished).
void check_batch(const std::vector<BatchPoint>& points, const std::vector<const Config*>& configs, BatchLayout layout) {
  if (points.empty()) throw ConfigError("batch: no points");
  const Config* first = nullptr;
  for (const Config* c : configs)
    if (first == nullptr) first = c;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const std::string point = fmt::format("batch point {} ({})", k, points[k].options.out_dir);
    for (std::size_t j = 0; j < k; ++j)
      if (std::filesystem::path(points[j].options.out_dir).lexically_normal() ==
          std::filesystem::path(points[k].options.out_dir).lexically_normal())
        throw ConfigError(fmt::format("{}: the same output directory as batch point {}", point, j));
    if (layout != BatchLayout::ensemble || configs[k] == nullptr) continue;
    if (const std::string why = ensemble_mismatch(*first, *configs[k]); !why.empty())
      throw ConfigError(fmt::format("{}: {}", point, why));
  }
}

// The batch's systems in one Ensemble (device backends). A finished or failed system stays
// in the ensemble, which cannot drop it, but takes no more steps that change it: with
// dt = 0 no grain, wall or history moves.
class EnsembleLayout {
 public:
  EnsembleLayout(const std::vector<HostScene>& scenes, const Config& first, KernelSetName kernels)
      : ens_(scenes, first.contact.damping, first.neighbor.skin, first.neighbor.near_skin, kernels) {
    for (int s = 0; s < ens_.systems(); ++s) members_.push_back(std::make_unique<EnsembleMember>(ens_, s));
  }
  RunSystem& member(int s) { return *members_[static_cast<std::size_t>(s)]; }
  void initialize() { ens_.initialize(); }
  std::int64_t step() const { return ens_.step(); }
  void advance(std::int64_t steps) { ens_.advance(steps); }
  void retire(int s) {
    SystemParams p = ens_.params(s);
    p.dt = 0;
    ens_.set_params(s, p);
  }

 private:
  Ensemble ens_;
  std::vector<std::unique_ptr<EnsembleMember>> members_;
};

// The batch's systems as lone Simulations in a SimulationBatch (host backends): each as
// `tremor run` builds it; a finished or failed one takes no more steps.
class HostLayout {
 public:
  HostLayout(const std::vector<HostScene>& scenes, const std::vector<const Config*>& configs, KernelSetName kernels)
      : batch_(simulations(scenes, configs, kernels)) {
    for (int s = 0; s < batch_.systems(); ++s) members_.push_back(std::make_unique<LoneSystem>(batch_.system(s)));
  }
  RunSystem& member(int s) { return *members_[static_cast<std::size_t>(s)]; }
  void initialize() { batch_.initialize(); }
  std::int64_t step() const { return batch_.step(); }
  void advance(std::int64_t steps) { batch_.advance(steps); }
  void retire(int s) { batch_.set_active(s, false); }

 private:
  static std::vector<Simulation> simulations(const std::vector<HostScene>& scenes,
                                             const std::vector<const Config*>& configs, KernelSetName kernels) {
    std::vector<Simulation> out;
    out.reserve(scenes.size());
    for (std::size_t k = 0; k < scenes.size(); ++k) out.push_back(new_simulation(scenes[k], *configs[k], kernels));
    return out;
  }
  SimulationBatch batch_;
  std::vector<std::unique_ptr<LoneSystem>> members_;
};

// A point of the batch that has a system: what its run starts from.
struct BatchMember {
  const Config* config = nullptr;
  const RunOptions* options = nullptr;
  const RunFaults* faults = nullptr;
  const PackingData* packing = nullptr;   // prepare.packing of a new run in file mode
  const ResumeData* resume = nullptr;     // a resumed run's checkpoint
  OverwrittenRun* overwritten = nullptr;  // --overwrite: the earlier run, set aside
  BatchOutcome* outcome = nullptr;
  std::vector<std::string> warnings;  // start_of_run's, for a new run
};

// Steps the layout's systems through their runs: every advance goes to the nearest event
// of any running point, which then gets its events; a point that finishes or throws is
// retired. `members` are the points of the layout's systems, in order.
template <class Layout>
void drive_batch(Layout& layout, const std::vector<BatchMember>& members, BatchProgress& progress) {
  const int count = static_cast<int>(members.size());
  StepPacer pacer(0);
  std::vector<std::unique_ptr<PointRun>> runs;
  for (int s = 0; s < count; ++s) {
    const BatchMember& m = members[static_cast<std::size_t>(s)];
    if (m.resume != nullptr)
      runs.push_back(std::make_unique<ResumedRun>(*m.options, *m.faults, layout.member(s), *m.resume));
    else
      runs.push_back(std::make_unique<NewRun>(*m.config, *m.options, *m.faults, layout.member(s), m.packing,
                                              m.overwritten, m.warnings));
    runs.back()->before_initialize();
  }
  layout.initialize();
  // The layout's step at which each running point reaches its next event; -1 once it is
  // over (finished or failed).
  constexpr std::int64_t over = -1;
  std::vector<std::int64_t> event_at(static_cast<std::size_t>(count), over);
  auto handle = [&](int s, auto&& action) {
    PointRun& run = *runs[static_cast<std::size_t>(s)];
    std::int64_t& at = event_at[static_cast<std::size_t>(s)];
    try {
      action(run);
      at = run.finished() ? over : layout.step() + run.steps_to_event();
    } catch (...) {
      *members[static_cast<std::size_t>(s)].outcome = outcome_of(std::current_exception());
      run.log_end(end_text(std::current_exception()));
      at = over;
    }
    if (at == over) layout.retire(s);
  };
  for (int s = 0; s < count; ++s) handle(s, [](PointRun& r) { r.start(); });
  auto report = [&](bool force) {
    int running = 0, failed = 0;
    std::int64_t left = 0;
    for (int s = 0; s < count; ++s) {
      if (event_at[static_cast<std::size_t>(s)] != over) {
        ++running;
        left = std::max(left, runs[static_cast<std::size_t>(s)]->known_steps_left());
      } else if (members[static_cast<std::size_t>(s)].outcome->status != 0) {
        ++failed;
      }
    }
    progress.report(layout.step(), running, count - running - failed, failed, left, force);
  };
  for (;;) {
    std::int64_t next = std::numeric_limits<std::int64_t>::max(), running_grains = 0;
    for (int s = 0; s < count; ++s)
      if (const std::int64_t at = event_at[static_cast<std::size_t>(s)]; at != over) {
        next = std::min(next, at);
        running_grains += layout.member(s).grain_count();
      }
    if (next == std::numeric_limits<std::int64_t>::max()) break;
    progress.advanced(next - layout.step(), running_grains);
    run_between_events(layout, next - layout.step(), pacer, [&](std::int64_t left) {
      // Every running point polls with its own steps to go (its next event may be later).
      for (int s = 0; s < count; ++s) {
        std::int64_t& at = event_at[static_cast<std::size_t>(s)];
        if (at == over) continue;
        try {
          runs[static_cast<std::size_t>(s)]->poll(at - (next - left));
        } catch (...) {
          *members[static_cast<std::size_t>(s)].outcome = outcome_of(std::current_exception());
          runs[static_cast<std::size_t>(s)]->log_end(end_text(std::current_exception()));
          at = over;
          layout.retire(s);
        }
      }
    });
    for (int s = 0; s < count; ++s)
      if (event_at[static_cast<std::size_t>(s)] == next) handle(s, [](PointRun& r) { r.after_advance(); });
    report(false);
  }
  report(true);
}

}  // namespace

BatchLayout default_batch_layout(KernelSetName kernels) {
  return kernels == KernelSetName::host ? BatchLayout::host : BatchLayout::ensemble;
}

std::vector<BatchOutcome> run_batch(const std::vector<BatchPoint>& points, const BatchOptions& options) {
  return run_batch(points, options, {});
}

std::vector<BatchOutcome> run_batch(const std::vector<BatchPoint>& points, const BatchOptions& options,
                                    const std::vector<RunFaults>& faults) {
  if (!faults.empty() && faults.size() != points.size())
    throw std::invalid_argument(fmt::format("run_batch: {} faults for {} points", faults.size(), points.size()));
  const RunFaults no_faults;
  const BatchLayout layout = options.layout;
  std::vector<BatchOutcome> outcomes(points.size());
  // The configuration of each point: its own, or for a resume its checkpoint's (a point
  // whose checkpoint cannot be read fails here; a finished one is done).
  std::vector<std::unique_ptr<ResumeData>> resumes(points.size());
  std::vector<const Config*> configs(points.size(), nullptr);
  // What can be refused without a directory (no points, two points in one directory, new
  // points the layout cannot hold) is refused before any directory is made for the locks.
  {
    std::vector<const Config*> new_configs(points.size(), nullptr);
    for (std::size_t k = 0; k < points.size(); ++k)
      if (!points[k].resume) new_configs[k] = &points[k].config;
    check_batch(points, new_configs, layout);
  }
  // Every point's directory owned for the whole batch; a point whose directory another
  // process writes fails alone (exit status 2), as `tremor run` would.
  std::vector<files::DirectoryLock> locks(points.size());
  for (std::size_t k = 0; k < points.size(); ++k) {
    const BatchPoint& p = points[k];
    try {
      if (!p.resume)
        locks[k] = lock_run_directory(p.options.out_dir, "tremor batch");
      else if (std::error_code ec; std::filesystem::is_directory(p.options.out_dir, ec))
        locks[k] = files::DirectoryLock(p.options.out_dir, "tremor batch --resume");
    } catch (...) {
      outcomes[k] = outcome_of(std::current_exception());
      continue;
    }
    if (!p.resume) {
      configs[k] = &p.config;
      continue;
    }
    try {
      if (std::optional<ResumeData> data = read_resume(p.options)) {
        resumes[k] = std::make_unique<ResumeData>(std::move(*data));
        configs[k] = &resumes[k]->config;
      }
    } catch (...) {
      outcomes[k] = outcome_of(std::current_exception());
    }
  }
  check_batch(points, configs, layout);
  SignalGuard signals;
  // Each new point's output directory and packing, as `tremor run` prepares them; a point
  // that fails here is left out of the batch.
  std::vector<BatchMember> members;
  std::vector<std::unique_ptr<PackingData>> packings;
  std::vector<std::unique_ptr<OverwrittenRun>> overwritten;
  std::vector<HostScene> scenes;
  std::vector<const Config*> member_configs;
  for (std::size_t k = 0; k < points.size(); ++k) {
    const BatchPoint& p = points[k];
    if (configs[k] == nullptr) continue;  // a resume that failed or had nothing to do
    BatchMember m;
    m.config = configs[k];
    m.options = &p.options;
    m.faults = faults.empty() ? &no_faults : &faults[k];
    m.outcome = &outcomes[k];
    try {
      if (p.resume) {
        m.resume = resumes[k].get();
        scenes.push_back(packing_scene(m.resume->checkpoint.packing, shear_params(*m.config)));
      } else {
        const std::vector<std::string> earlier =
            prepare_output_directory(p.config, std::filesystem::path(p.options.out_dir), p.options.overwrite);
        std::optional<PackingData> packing = start_of_run(p.config, m.warnings);
        scenes.push_back(initial_scene(p.config, packing));
        if (!earlier.empty()) {
          overwritten.push_back(std::make_unique<OverwrittenRun>(p.options.out_dir, earlier, p.options.quiet));
          m.overwritten = overwritten.back().get();
        }
        if (packing) {
          packings.push_back(std::make_unique<PackingData>(std::move(*packing)));
          m.packing = packings.back().get();
        }
      }
    } catch (...) {
      outcomes[k] = outcome_of(std::current_exception());
      continue;
    }
    members.push_back(m);
    member_configs.push_back(m.config);
  }
  if (members.empty()) return outcomes;
  BatchProgress progress(options.quiet, options.progress_interval, static_cast<int>(members.size()));
  if (layout == BatchLayout::ensemble) {
    EnsembleLayout ensemble(scenes, *member_configs.front(), options.kernels);
    scenes.clear();
    drive_batch(ensemble, members, progress);
  } else {
    HostLayout host(scenes, member_configs, options.kernels);
    scenes.clear();
    drive_batch(host, members, progress);
  }
  return outcomes;
}

}  // namespace tremor
