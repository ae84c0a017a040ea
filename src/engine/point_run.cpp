#include "src/engine/point_run.hpp"

#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "src/engine/loaded_packing.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/io/run_log.hpp"
#include "src/observables/layer_profile.hpp"
#include "tremor/version.hpp"

namespace tremor {

namespace {

const char* backend_name() { return ExecSpace::name(); }

// The kernel set of a new run, and where its kernels launch, for the run's first line.
std::string kernels_line(KernelSetName kernels) {
  const int threads = ExecSpace().concurrency();
  return fmt::format("kernels {} on {} ({} {} of {})", kernel_set_label(kernels), kernel_set_space(kernels), threads,
                     threads == 1 ? "thread" : "threads", backend_name());
}

RunFileInfo run_file_info(const Config& config, const std::string& run_id, KernelSetName kernels) {
  RunFileInfo info;
  info.parameters_toml = to_toml(config);
  info.run_id = run_id;
  info.scene_hash = scene_hash_of(info.parameters_toml);
  info.tremor_version = version_string;
  info.kokkos_version =
      fmt::format("{}.{}.{}", KOKKOS_VERSION / 10000, (KOKKOS_VERSION / 100) % 100, KOKKOS_VERSION % 100);
  info.backend = backend_name();
  info.threads = ExecSpace().concurrency();
  info.kernels = kernel_set_label(kernels);
  info.author = config.output.author;
  return info;
}

}  // namespace

// The scene key's default is the library's (written in config.hpp, which knows no kernels).
static_assert(NeighborConfig{}.near_skin == default_near_skin, "neighbor.near_skin default differs from the kernels'");

Simulation new_simulation(const HostScene& scene, const Config& config, KernelSetName kernels) {
  const bool friction = config.contact.friction > 0;
  return Simulation(to_state(scene), config.contact.damping, friction, config.neighbor.skin, KernelChoice::specialised,
                    config.neighbor.near_skin, kernels);
}

// The checks of a resume, before anything in DIR is touched; nullopt (with a message unless
// quiet) when the run has already finished. Throws std::runtime_error naming the file.
std::optional<ResumeData> read_resume(const RunOptions& options) {
  namespace fs = std::filesystem;
  const fs::path dir(options.out_dir);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw std::runtime_error(fmt::format("--resume {}: no such directory", dir.string()));
  const fs::path path = checkpoint_path(dir);
  if (!fs::exists(path, ec))
    throw std::runtime_error(
        fmt::format("--resume {}: there is no {} (the run wrote no checkpoint: it stopped "
                    "before its first one, or output.checkpoint_every = 0)",
                    dir.string(), path.string()));
  ResumeData data;
  data.what = fmt::format("checkpoint file '{}'", path.string());
  data.checkpoint = read_checkpoint(path.string());
  const CheckpointData& c = data.checkpoint;
  try {
    data.config = parse_config(c.config_toml, path.string() + ":/config/toml");
  } catch (const ConfigError& e) {
    throw std::runtime_error(
        fmt::format("checkpoint file '{}': its configuration is not valid: {}", path.string(), e.what()));
  }
  const Config& config = data.config;
  if (config.derived.shear_steps != c.shear_steps_total)
    throw std::runtime_error(
        fmt::format("checkpoint file '{}': its configuration resolves to {} shear steps, the "
                    "checkpoint recorded {} (written by Tremor {}, this is {})",
                    path.string(), config.derived.shear_steps, c.shear_steps_total, c.tremor_version, version_string));
  // The checkpoint and run.h5 must be of one run, finished or not (a checkpoint copied in
  // from another run is refused, never taken as this run's).
  if (c.format_version >= 3) {
    const std::string run_h5 = (dir / "run.h5").string();
    const std::string id = read_run_id(run_h5);
    if (id != c.run_id)
      throw std::runtime_error(
          fmt::format("--resume {}: {} belongs to run {}, {} to run {}: they are not of one run "
                      "(was a file copied in from another run?)",
                      dir.string(), path.string(), c.run_id, run_h5, id.empty() ? "none" : id));
  } else {
    data.warnings.push_back(
        fmt::format("{} was written by Tremor {} without checksums or a run identity "
                    "(format_version {}): it cannot be checked for damage, nor against run.h5",
                    path.string(), c.tremor_version, c.format_version));
  }
  if (c.shear_steps_done >= c.shear_steps_total) {
    if (!options.quiet)
      std::fprintf(stderr, "%s\n",
                   fmt::format("tremor: the run in {} has already finished ({} of {} shear steps); nothing to do",
                               dir.string(), c.shear_steps_done, c.shear_steps_total)
                       .c_str());
    return std::nullopt;
  }
  const int threads = ExecSpace().concurrency();
  if (options.kernels && c.kernels != kernel_set_label(*options.kernels))
    data.warnings.push_back(
        fmt::format("the run was checkpointed with --kernels {} and resumes with --kernels {}: its "
                    "results will not be bit-identical to an uninterrupted run",
                    c.kernels, kernel_set_label(*options.kernels)));
  if (c.backend != backend_name() || c.threads != threads)
    data.warnings.push_back(
        fmt::format("the run was checkpointed on {} with {} threads and resumes on {} with {}: its "
                    "results will not be bit-identical to an uninterrupted run",
                    c.backend, c.threads, backend_name(), threads));
  if (config.output.snapshot_every > 0 && c.snapshots == 0)
    throw std::runtime_error(
        fmt::format("checkpoint file '{}': output.snapshot_every = {} but no snapshots were "
                    "recorded",
                    path.string(), config.output.snapshot_every));
  check_packing_matches(config, c.packing, data.what);
  return data;
}

std::optional<PackingData> start_of_run(const Config& config, std::vector<std::string>& warnings) {
  for (const std::string& w : config_warnings(config)) warnings.push_back(w);
  if (config.prepare.mode != PrepareMode::file) return std::nullopt;
  PackingData packing = read_prepared_packing(config);
  check_packing_matches(config, packing, "prepare.packing = " + config.prepare.packing);
  if (packing.format_version < 2)
    warnings.push_back(
        fmt::format("prepare.packing = {} was written by Tremor {} without checksums "
                    "(format_version 1): damage to it cannot be detected",
                    config.prepare.packing, packing.tremor_version));
  return packing;
}

// The system a run starts from: the scene's grains, or prepare.packing's.
HostScene initial_scene(const Config& config, const std::optional<PackingData>& packing) {
  return packing ? packing_scene(*packing, shear_params(config)) : build_scene(config);
}

void PointRun::open_log(const std::string& first_line) {
  const std::string kokkos =
      fmt::format("{}.{}.{}", KOKKOS_VERSION / 10000, (KOKKOS_VERSION / 100) % 100, KOKKOS_VERSION % 100);
  messages_.open_log(
      dir_ / "run.log",
      {first_line,
       "command: " + (command_line().empty() ? std::string("(the engine called as a library)") : command_line()),
       fmt::format("tremor {} (Kokkos {}), {}", version_string, kokkos, kernels_line(sys_.kernels())),
       fmt::format("scene_hash {}, run_id {}", scene_hash_of(to_toml(config_)),
                   run_id_.empty() ? std::string("none") : run_id_)});
  for (const std::string& w : warnings_) messages_.warning(w, warning_step_);
  warnings_.clear();
}

void NewRun::before_initialize() {
  if (packing_ == nullptr) sys_.set_params(preparation_params(config_));
}

void NewRun::start() {
  if (packing_ != nullptr) {
    const std::string what = "prepare.packing = " + config_.prepare.packing;
    restore_packing(sys_, *packing_, what, messages_);
    check_loaded_state(sys_, config_, what);
  }
  run_id_ = new_run_id();
  file_ = std::make_unique<RunFile>((dir_ / "run.h5").string(), run_file_info(config_, run_id_, sys_.kernels()));
  open_log("tremor run: a new run in " + dir_.string());
  attach_file();
  progress_ =
      std::make_unique<Progress>(config_.output.progress_interval, options_.quiet, sys_.grain_count(), &messages_);
  messages_.say(fmt::format("tremor: {} grains, {}", sys_.grain_count(), kernels_line(sys_.kernels())));
  if (packing_ != nullptr) {
    ThermoRecord r = sys_.thermo();  // the one phase-0 record: the packing as read
    r.time = 0;                      // at the start of this run (the packing's clock is its own run's)
    r.phase = 0;
    file_->append_thermo(r);
    begin_shear(0);
  } else {
    preparation_ = std::make_unique<Preparation>(config_, sys_, *file_, *progress_, health_, dir_);
    preparation_->start();
    phase_ = Phase::preparing;
  }
}

void NewRun::begin_shear(std::int64_t prep_steps) {
  file_->flush();
  // The shear starts in memory order by position: a packing file holds its grains in id
  // order, which makes every step of a large cell slower until the first sort_every
  // (docs/performance.md, "Spatial sorting"). The sort depends on positions and ids
  // only, so a run from this run's packing.h5 starts in the same order as this run.
  if (config_.neighbor.sort_every > 0) sys_.sort_spatially();
  const double density = packing_ != nullptr ? packing_->density : config_.grains.density;
  write_packing_of(sys_, density, (dir_ / "packing.h5").string(), run_id_, scene_hash_of(to_toml(config_)));

  // The shear starts where the preparation ended, on the run's one clock; a run from a
  // packing starts its clock with the shear.
  const ShearStart shear_start{prep_steps, packing_ != nullptr ? 0.0 : sys_.walls().time};
  file_->record_shear_start(shear_start);
  start_shear(sys_, config_);
  // In-situ layer measurements: layers fixed in the lab frame from the walls at the start.
  const LayerGeometry geometry = layer_geometry(config_, sys_.walls(), config_.derived.amplitude);
  run_ = std::make_unique<ShearRun>(config_, options_, faults_, dir_, sys_, *file_,
                                    file_->create_observables({config_.sample.every, geometry}), geometry);
  ShearRun& run = *run_;
  run.density = density;
  run.preparation_steps = prep_steps;
  run.health = &health_;
  run.overwritten = overwritten_;
  run.run_id = run_id_;
  run.shear_start = shear_start;
  run.messages = &messages_;
  {
    const WallState w = sys_.walls();
    run.shear_start_gap = w.z_top - w.z_bottom;
    health_.start_phase("shear", run.shear_start_gap, true);
  }
  // Particle snapshots (output.snapshot_every > 0), from the start of the shear.
  if (config_.output.snapshot_every > 0) {
    run.snapshots = std::make_unique<ParticleSnapshotWriter>(file_->file_id());
    append_snapshot(*run.snapshots, sys_, shear_start.step, shear_start);
    run.snapshot_steps.push_back(shear_start.step);
  }
  // Per-contact frames (output.contacts_every), beside the snapshots, from the start too.
  if (config_.output.contacts_every > 0) {
    run.contacts = std::make_unique<ContactSnapshotWriter>(file_->file_id());
    append_contacts(run, 0);
  }
  progress_->restart_phase(0);
  shear_from_here();
}

void ResumedRun::start() {
  namespace fs = std::filesystem;
  const CheckpointData& c = data_.checkpoint;
  run_id_ = c.run_id;
  warning_step_ = c.simulation_step;
  open_log(fmt::format("tremor run --resume: the run in {} resumed at shear step {} of {}", dir_.string(),
                       c.shear_steps_done, c.shear_steps_total));
  restore_packing(sys_, c.packing, data_.what, messages_);
  check_loaded_state(sys_, config_, data_.what);
  // The memory order the run had when it wrote the checkpoint (checkpoint() sorted then);
  // before the rebuild offset below, which then absorbs the sort's rebuild.
  if (config_.neighbor.sort_every > 0) sys_.sort_spatially();
  const LayerGeometry geometry = c.geometry;
  // run.h5 back to the rows it had at the checkpoint.
  const fs::path run_path = dir_ / "run.h5";
  file_ = std::make_unique<RunFile>(run_path.string(),
                                    RunFileResume{c.thermo_rows, c.config_toml, c.run_id, c.simulation_step});
  run_ = std::make_unique<ShearRun>(config_, options_, faults_, dir_, sys_, *file_,
                                    file_->resume_observables({config_.sample.every, geometry}, c.observable_samples),
                                    geometry);
  ShearRun& run = *run_;
  run.density = c.packing.density;
  run.preparation_steps = c.preparation_steps;
  run.step_offset = c.simulation_step;  // the restored simulation starts at step 0
  run.rebuild_offset = c.neighbor_rebuilds - sys_.rebuilds();
  run.done = c.shear_steps_done;
  run.shear_start = *file_->shear_start();  // RunFile's resume read it (or refused the file)
  run.health = &health_;
  run.run_id = c.run_id;
  run.messages = &messages_;
  attach_file();
  run.shear_start_gap = c.shear_start_gap;
  health_.start_phase("shear", c.shear_start_gap, true);
  if (config_.output.snapshot_every > 0) {
    run.snapshots = std::make_unique<ParticleSnapshotWriter>(file_->file_id(), c.snapshots, sys_.grain_count());
    const std::vector<double>& times = run.snapshots->times();
    const bool same = times.size() == c.snapshot_times.size() &&
                      std::memcmp(times.data(), c.snapshot_times.data(), times.size() * sizeof(double)) == 0;
    if (!same)
      throw std::runtime_error(
          fmt::format("run file '{}': the snapshot times differ from those of {} (the file "
                      "belongs to another run)",
                      run_path.string(), checkpoint_path(dir_).string()));
    run.snapshot_steps = c.snapshot_steps;
  }
  if (config_.output.contacts_every > 0)
    run.contacts = std::make_unique<ContactSnapshotWriter>(file_->file_id(), c.contact_frames);
  progress_ =
      std::make_unique<Progress>(config_.output.progress_interval, options_.quiet, sys_.grain_count(), &messages_);
  messages_.say(fmt::format("tremor: resuming {} at shear step {} of {} (strain {:.4g}), {}", dir_.string(), run.done,
                            c.shear_steps_total, sys_.walls().strain, kernels_line(sys_.kernels())));
  progress_->restart_phase(run.done);
  shear_from_here();
}

void ResumedRun::begin_shear(std::int64_t) { throw std::logic_error("ResumedRun: no preparation"); }

}  // namespace tremor
