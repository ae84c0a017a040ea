// The `tremor` command line: `tremor run SCENE.toml` runs a scene, `tremor check
// SCENE.toml` prints the resolved scene and its derived numbers without running anything,
// `tremor analyze RUN_DIR` computes the steady-state layer profiles of a finished run;
// `tremor collapse CAMPAIGN_DIR` fits the paper's laws over a campaign's runs;
// `tremor run --resume DIR` continues an interrupted run from DIR/checkpoint.h5;
// `tremor sweep CAMPAIGN.toml` runs a campaign of scenes (docs/sweep.md).
// `tremor batch SCENE.toml...` runs several scenes in one process, advanced together (docs/batch.md).
// `tremor model` predicts Theta(z), I(z), v(z) and mu_wall with the closure (docs/model.md).
// `tremor validate-model CAMPAIGN_DIR` compares the closure with the runs it was not calibrated on.
// `tremor export RUN_DIR` writes the particle snapshots as extended XYZ or a LAMMPS dump (docs/export.md).
// Exit status: 0 success, 1 runtime failure, 2 bad scene or bad command line, 3 stopped by
// the health check (docs/robustness.md), 128 + signal when SIGINT/SIGTERM stopped a run.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <Kokkos_Core.hpp>

#include <cstdio>
#include <exception>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "kernels/kernel_set.hpp"
#include "src/analysis/report.hpp"
#include "src/collapse/collapse_cli.hpp"
#include "src/config/config.hpp"
#include "src/config/scene_keys.hpp"
#include "src/engine/engine.hpp"
#include "src/engine/health.hpp"
#include "src/io/export_cli.hpp"
#include "src/io/run_file.hpp"
#include "src/io/run_log.hpp"
#include "src/model/model_cli.hpp"
#include "src/model_validation/validation_cli.hpp"
#include "src/sweep/sweep.hpp"
#include "tremor/version.hpp"

namespace {

constexpr int kExitRuntime = 1;
constexpr int kExitUsage = 2;

std::string version_text() {
  return fmt::format("tremor {} (Kokkos {}.{}.{})", tremor::version_string, KOKKOS_VERSION / 10000,
                     KOKKOS_VERSION / 100 % 100, KOKKOS_VERSION % 100);
}

// Prefixes each line with "# " so that `tremor check` output stays a valid TOML file.
std::string as_comments(const std::string& text) {
  std::istringstream in(text);
  std::string out;
  std::string line;
  while (std::getline(in, line)) out += "# " + line + "\n";
  return out;
}

// The kernel set named on the command line ("" = the build's default), checked against what
// the build can run: a ConfigError (exit 2) naming --kernels otherwise.
tremor::KernelSetName kernels_option(const std::string& name) {
  try {
    const tremor::KernelSetName k = name.empty() ? tremor::default_kernel_set() : tremor::parse_kernel_set(name);
    tremor::check_kernel_set_available(k);
    return k;
  } catch (const std::invalid_argument& e) {
    throw tremor::ConfigError(name.empty() || std::string(e.what()).rfind("--kernels", 0) == 0
                                  ? e.what()
                                  : fmt::format("--kernels {}: must be host or portable", name));
  }
}

int check_scene(const std::string& scene, const std::vector<std::string>& sets, const std::string& kernels) {
  const tremor::Config config = tremor::load_config(scene, sets);
  const tremor::KernelSetName k = kernels_option(kernels);
  fmt::print(
      "{}\n# Derived numbers (simulation units: d = rho = kn/d = 1):\n{}"
      "# Kernels: {} ({}; this build: {} backend, {})\n",
      tremor::to_toml(config), as_comments(tremor::describe_derived(config)), tremor::kernel_set_label(k),
      kernels.empty() ? "the default, tremor run --kernels host|portable" : "--kernels", tremor::ExecSpace::name(),
      tremor::host_tuned_kernels_available ? "host and portable kernels" : "portable kernels only");
  std::fflush(stdout);
  return 0;
}

// Runs `body` with Kokkos initialised (threads > 0: that many host threads). A count above
// what the backend runs (given, or from the environment) is refused before Kokkos starts.
template <class Body>
int with_kokkos(int threads, Body body) {
  threads = tremor::checked_kokkos_threads(threads);
#if KOKKOS_VERSION >= 40000
  Kokkos::InitializationSettings settings;
  if (threads > 0) settings.set_num_threads(threads);
  Kokkos::ScopeGuard kokkos(settings);
#else
  Kokkos::InitArguments settings;
  if (threads > 0) settings.num_threads = threads;
  Kokkos::ScopeGuard kokkos(settings);
#endif
  return body();
}

int run_scene(const std::string& scene, const std::vector<std::string>& sets, const tremor::RunOptions& options,
              int threads) {
  // The scene is checked before Kokkos starts: a bad scene fails fast.
  const tremor::Config config = tremor::load_config(scene, sets);
  if (threads == 0) threads = tremor::default_run_threads(config);
  return with_kokkos(threads, [&] { return tremor::run_scene(config, options); });
}

int resume_run(const tremor::RunOptions& options, int threads) {
  if (threads == 0) threads = tremor::default_resume_threads(options);
  return with_kokkos(threads, [&] { return tremor::resume_run(options); });
}

// `tremor batch` (docs/batch.md).
struct BatchCommand {
  std::vector<std::string> scenes;
  std::vector<std::string> resume_dirs;
  std::vector<std::string> sets;
  std::string out_dir;
  bool in_place = false;
  bool overwrite = false;
  bool quiet = false;
  std::string layout = "auto";
  std::string kernels;  // --kernels; empty: the build's default
  int threads = 0;
};

// Each scene's run directory: DIR/<file stem> (--out DIR), or the scene file's own
// directory (--in-place, the layout of `tremor sweep`'s points).
std::string batch_run_dir(const BatchCommand& c, const std::string& scene) {
  namespace fs = std::filesystem;
  if (c.in_place) {
    const fs::path parent = fs::path(scene).parent_path();
    return parent.empty() ? std::string(".") : parent.string();
  }
  return (fs::path(c.out_dir) / fs::path(scene).stem()).string();
}

int batch_command(const BatchCommand& c) {
  if (c.scenes.empty() && c.resume_dirs.empty()) throw tremor::ConfigError("batch: give SCENE files, or --resume DIR");
  if (!c.scenes.empty() && c.in_place == !c.out_dir.empty())
    throw tremor::ConfigError(
        "batch: give exactly one of --out DIR (runs into DIR/<scene name>) and --in-place "
        "(runs into each scene file's directory)");
  // Every scene is checked before Kokkos starts: a bad one fails the batch at once.
  std::vector<tremor::BatchPoint> points;
  for (const std::string& scene : c.scenes) {
    tremor::BatchPoint p;
    p.config = tremor::load_config(scene, c.sets);
    p.options.out_dir = batch_run_dir(c, scene);
    p.options.overwrite = c.overwrite;
    p.options.quiet = true;  // the batch prints one progress line for all
    points.push_back(std::move(p));
  }
  if (!c.quiet)
    for (std::size_t k = 0; k < points.size(); ++k)
      for (const std::string& w : tremor::config_warnings(points[k].config))
        fmt::print(stderr, "tremor: warning: {}: {}\n", c.scenes[k], w);
  for (const std::string& dir : c.resume_dirs) {
    tremor::BatchPoint p;
    p.options.out_dir = dir;
    p.options.quiet = true;  // as the new points: the batch prints one progress line for all
    p.resume = true;
    points.push_back(std::move(p));
  }
  const tremor::KernelSetName kernels = kernels_option(c.kernels);
  return with_kokkos(c.threads, [&] {
    tremor::BatchOptions options;
    options.kernels = kernels;
    options.layout = tremor::default_batch_layout(kernels);
    if (c.layout == "host") options.layout = tremor::BatchLayout::host;
    if (c.layout == "ensemble") options.layout = tremor::BatchLayout::ensemble;
    options.quiet = c.quiet;
    const std::vector<tremor::BatchOutcome> outcomes = tremor::run_batch(points, options);
    int failed = 0, status = 0, signal_status = 0;
    for (std::size_t k = 0; k < outcomes.size(); ++k) {
      const tremor::BatchOutcome& o = outcomes[k];
      if (o.status == 0) continue;
      fmt::print(stderr, "tremor: batch point {} ({}): {}{}\n", k, points[k].options.out_dir,
                 o.status >= 128 ? "" : "error: ", o.message);
      if (o.status >= 128) signal_status = o.status;
      status = failed == 0 || status == o.status ? o.status : kExitRuntime;
      ++failed;
    }
    if (!c.quiet)
      fmt::print(stderr, "tremor batch: {} of {} points finished, {} failed or stopped ({} layout)\n",
                 outcomes.size() - static_cast<std::size_t>(failed), outcomes.size(), failed,
                 options.layout == tremor::BatchLayout::host ? "host" : "ensemble");
    return signal_status != 0 ? signal_status : status;
  });
}

}  // namespace

int main(int argc, char** argv) {
  tremor::prepare_process_for_file_errors();
  tremor::set_command_line(argc, argv);  // for the run.log of `tremor run` and `tremor batch`
  CLI::App app{
      "Tremor: discrete-element simulation of sheared, vibrated dense granular flows.\n"
      "A scene file (TOML, keys in docs/scene.md) sets grains, contacts, walls, driving and\n"
      "run length; `tremor check` shows what a scene resolves to, `tremor run` runs it.",
      "tremor"};
  app.set_version_flag("--version", version_text(), "Print the version and exit");
  app.require_subcommand(1);
  app.footer(
      "Exit status: 0 success, 1 run failed (a full disk included), 2 bad scene or command line\n"
      "(or its directory in use by another tremor process), 3 run stopped by the health check\n"
      "(DIR/blowup.h5, docs/robustness.md), 130/143 stopped by SIGINT/SIGTERM (checkpoint written\n"
      "in the shear phase).\n"
      "Run `tremor SUBCOMMAND --help` for the options of each subcommand.");

  std::string scene;
  std::vector<std::string> sets;
  tremor::RunOptions options;
  int threads = 0;
  std::string resume_dir;
  std::string kernels;
  const char* kernels_help =
      "Kernel set: host (tuned for CPU cores: row schedule, SIMD pair batches, near pairs) or portable "
      "(the kernels a GPU runs, here on the host backend); default: host on CPU backends, portable on a "
      "device backend (which has no other). Recorded in run.h5 /parameters (docs/gpu.md)";

  const char* scene_help = "Scene file (TOML); every key is described in docs/scene.md";
  const char* set_help =
      "Override one scene key, as section.key=value with the value in TOML syntax "
      "(drive.gamma=10, contact.damping=\"lammps\"; a bare word is a string: "
      "contact.damping=lammps; top-level keys without a section: seed=7). Repeat for "
      "more keys; applied in order, before validation";

  CLI::App* run = app.add_subcommand("run",
                                     "Prepare the packing (compress at the set pressure), then shear and vibrate it; "
                                     "writes DIR/run.h5 and prints progress");
  CLI::Option* scene_option =
      run->add_option("scene", scene, std::string(scene_help) + " (required unless --resume)")->type_name("SCENE.toml");
  CLI::Option* set_option = run->add_option("--set", sets, set_help)->type_name("KEY=VALUE")->allow_extra_args(false);
  CLI::Option* out_option =
      run->add_option("--out,-o", options.out_dir, "Output directory for run.h5 (created if missing)")
          ->type_name("DIR")
          ->capture_default_str();
  CLI::Option* resume_option =
      run->add_option("--resume", resume_dir,
                      "Continue the interrupted run in DIR from DIR/checkpoint.h5, with the scene stored there "
                      "(no SCENE, --set or --out); rows of DIR/run.h5 written after the checkpoint are dropped. "
                      "Same backend and --threads: bit-identical to an uninterrupted run");
  resume_option->type_name("DIR");
  run->add_option("--threads,-t", threads,
                  "Number of host threads for Kokkos (OpenMP backend); default: OMP_NUM_THREADS "
                  "if set, else 1 for cells below 8000 grains (a second thread slows small cells "
                  "down), else all cores; with --resume, the checkpoint's count")
      ->type_name("N")
      ->check(CLI::Range(1, 65536));
  run->add_option("--kernels", kernels, std::string(kernels_help) + "; with --resume, the checkpoint's unless given")
      ->type_name("host|portable");
  run->add_flag("--quiet,-q", options.quiet, "Print no progress lines (errors still go to stderr)");
  run->add_flag("--overwrite", options.overwrite,
                "Replace the outputs of an earlier run in --out DIR (run.h5, checkpoint.h5, ...) once every check "
                "of the new run has passed; they are kept in DIR/.tremor-overwritten until the new run's first "
                "checkpoint. Without it such a DIR is refused");
  bool force = false;
  run->add_flag("--force", force,
                "Allow a time step above t_c,min/5 (the same as --set time.force_dt=true); the health check "
                "still stops a run that goes unstable");

  CLI::App* check = app.add_subcommand("check",
                                       "Validate a scene and print it resolved (every key, defaults filled in) as "
                                       "TOML, followed by the derived numbers (dt, steps, frequency, ...) as "
                                       "comments; runs nothing");
  CLI::Option* check_scene_option = check->add_option("scene", scene, scene_help)->type_name("SCENE.toml");
  check->add_option("--set", sets, set_help)->type_name("KEY=VALUE")->allow_extra_args(false);
  bool list_keys = false;
  check
      ->add_flag("--keys", list_keys,
                 "Print every scene key instead (type, unit, default, allowed values, meaning; the key tables of "
                 "docs/scene.md), as a table per section; needs no SCENE")
      ->excludes(check_scene_option);
  check
      ->add_option("--kernels", kernels,
                   "The kernel set a run would use (see `tremor run --help`); checked against "
                   "this build")
      ->type_name("host|portable");

  tremor::analysis::AnalyzeCommand analyze_options;
  CLI::App* analyze =
      app.add_subcommand("analyze",
                         "Steady-state layer profiles of a run (docs/analysis.md): u_x, gammadot, stresses, "
                         "mu, I, Theta and fabric with block errors, exponential fits of Theta(z) and "
                         "consistency checks; writes RUN_DIR/analysis.h5 and prints a table");
  analyze->add_option("run_dir", analyze_options.run_dir, "Run directory holding run.h5 (or the run.h5 itself)")
      ->required()
      ->type_name("RUN_DIR");
  analyze
      ->add_option("--from-strain", analyze_options.from_strain,
                   "Start of the steady-state window: samples with strain >= this")
      ->type_name("STRAIN")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  analyze->add_option("--blocks", analyze_options.blocks, "Number of blocks for the block-average standard errors")
      ->type_name("N")
      ->capture_default_str()
      ->check(CLI::Range(2, 1000000));
  analyze->add_flag("--json", analyze_options.json, "Print one JSON object instead of the table (notes go to stderr)");
  analyze->add_flag("--plot", analyze_options.plot,
                    "Also draw RUN_DIR/profiles.png with scripts/plot_profiles.py (/usr/bin/python3)");

  // `tremor batch` (docs/batch.md).
  BatchCommand batch_options;
  CLI::App* batch =
      app.add_subcommand("batch",
                         "Run several scenes in one process (docs/batch.md), their systems advanced together: each "
                         "as `tremor run` runs it, with the same files in its own directory; on the same backend bit "
                         "for bit what `tremor run` writes");
  batch->add_option("scenes", batch_options.scenes, "Scene files (TOML, docs/scene.md)")->type_name("SCENE.toml ...");
  batch
      ->add_option("--resume", batch_options.resume_dirs,
                   "Also continue the interrupted run in DIR from DIR/checkpoint.h5, as `tremor run --resume DIR` "
                   "(repeat for more; a finished run is left as it is)")
      ->type_name("DIR")
      ->allow_extra_args(false);
  batch->add_option("--set", batch_options.sets, std::string(set_help) + "; applied to every scene")
      ->type_name("KEY=VALUE")
      ->allow_extra_args(false);
  batch
      ->add_option("--out,-o", batch_options.out_dir,
                   "Run each SCENE.toml into DIR/SCENE (its file name without .toml)")
      ->type_name("DIR");
  batch->add_flag("--in-place", batch_options.in_place,
                  "Run each scene into the directory of its file (the point directories of `tremor sweep`)");
  batch
      ->add_option("--layout", batch_options.layout,
                   "Where the systems live: host (lone systems, one per thread at a time; any scenes), ensemble "
                   "(one state, every kernel launch over all systems; same cell.L, contact.damping and "
                   "neighbor.skin, neighbor.sort_every = 0), auto: host with the host kernels, else ensemble")
      ->type_name("auto|host|ensemble")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "host", "ensemble"}));
  batch
      ->add_option("--threads,-t", batch_options.threads,
                   "Host threads for Kokkos; default: OMP_NUM_THREADS if set, else all cores (the host layout "
                   "steps one system per thread)")
      ->type_name("N")
      ->check(CLI::Range(1, 65536));
  batch->add_option("--kernels", batch_options.kernels, std::string(kernels_help) + "; every point's")
      ->type_name("host|portable");
  batch->add_flag("--quiet,-q", batch_options.quiet, "No progress lines (failed points are still reported)");
  batch->add_flag("--overwrite", batch_options.overwrite, "Replace the outputs of earlier runs in the run directories");

  // `tremor sweep` (docs/sweep.md).
  tremor::sweep::SweepOptions sweep_options;
  std::string sweep_shard = "0/1";
  CLI::App* sweep =
      app.add_subcommand("sweep",
                         "Run a campaign (docs/sweep.md): every point of its grid and list as `tremor run` + `tremor "
                         "analyze` in CAMPAIGN_DIR/<point>, --jobs at a time; resumable (run it again to continue) and "
                         "shardable; writes CAMPAIGN_DIR/index.csv");
  sweep->add_option("campaign", sweep_options.campaign_file, "Campaign file (TOML; keys in docs/sweep.md)")
      ->required()
      ->type_name("CAMPAIGN.toml");
  sweep
      ->add_option("--out,-o", sweep_options.out_dir,
                   "Campaign directory; default: the campaign's `output`, else its name, next to the campaign file")
      ->type_name("DIR");
  sweep
      ->add_option("--jobs,-j", sweep_options.jobs,
                   "Points (or batches) run at once; default: usable cores / --threads (1 for ensemble batches)")
      ->type_name("N")
      ->check(CLI::Range(1, 65536));
  sweep->add_option("--threads,-t", sweep_options.threads, "Host threads of each point's `tremor run`")
      ->type_name("N")
      ->capture_default_str()
      ->check(CLI::Range(1, 65536));
  sweep
      ->add_option("--shard", sweep_shard,
                   "Run only the points with index % n == i; shards may share one campaign directory")
      ->type_name("i/n");
  sweep->add_flag("--dry-run", sweep_options.dry_run,
                  "Print the expanded points with their cost (particle-steps, CPU hours); run nothing");
  sweep->add_flag("--status", sweep_options.status,
                  "Merge the shards' indexes into CAMPAIGN_DIR/index.csv and print the counts; run nothing");
  sweep->add_flag("--retry-failed", sweep_options.retry_failed, "Run the points that failed in an earlier sweep again");
  sweep->add_option("--kernels", sweep_options.kernels, std::string(kernels_help) + "; every point's")
      ->type_name("host|portable");
  sweep->add_flag("--quiet,-q", sweep_options.quiet, "No progress lines (failed points are still reported)");
  sweep
      ->add_option("--batch", sweep_options.batch,
                   "Run new points K at a time in one `tremor batch` process each (docs/batch.md; each batch "
                   "counts as one job of --threads threads); resumed points still run alone")
      ->type_name("K")
      ->check(CLI::Range(1, 1000000));
  std::string sweep_layout = "auto";
  sweep->add_option("--layout", sweep_layout, "The batches' layout (tremor batch --layout)")
      ->type_name("auto|host|ensemble")
      ->capture_default_str()
      ->check(CLI::IsMember({"auto", "host", "ensemble"}));
  // `tremor model` (src/model, docs/model.md): the closure's prediction from a calibration.
  tremor::model::ModelCommand model_options;
  CLI::App* model = tremor::model::add_model_subcommand(app, model_options);
  tremor::model::ValidationCommand validate_options;
  CLI::App* validate_model = tremor::model::add_validate_model_subcommand(app, validate_options);
  tremor::collapse::CollapseCommand collapse_options;
  CLI::App* collapse = tremor::collapse::add_collapse_subcommand(app, collapse_options);
  tremor::io::ExportCommand export_options;
  CLI::App* export_run = tremor::io::add_export_subcommand(app, export_options);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int status = app.exit(e);
    return status == 0 ? 0 : kExitUsage;
  }

  try {
    if (check->parsed()) {
      if (list_keys) {
        fmt::print("{}", tremor::scene_key_tables());
        return 0;
      }
      if (check_scene_option->count() == 0) {
        fmt::print(stderr,
                   "tremor: error: check: a SCENE file is required (or --keys)\nRun with --help for more "
                   "information.\n");
        return kExitUsage;
      }
      return check_scene(scene, sets, kernels);
    }
    if (sweep->parsed()) {
      tremor::check_host_threads(sweep_options.threads, "--threads");  // before any point's child is started
      sweep_options.shard = tremor::sweep::parse_shard(sweep_shard);
      const tremor::KernelSetName sweep_kernels = kernels_option(sweep_options.kernels);
      sweep_options.layout = sweep_layout != "auto" ? sweep_layout
                             : tremor::default_batch_layout(sweep_kernels) == tremor::BatchLayout::ensemble ? "ensemble"
                                                                                                            : "host";
      return tremor::sweep::sweep_command(sweep_options);
    }
    if (analyze->parsed()) return tremor::analysis::analyze_command(analyze_options);
    if (batch->parsed()) return batch_command(batch_options);
    if (model->parsed()) return tremor::model::model_command(model_options);
    if (collapse->parsed()) return tremor::collapse::collapse_command(collapse_options);
    if (validate_model->parsed()) return tremor::model::validate_model_command(validate_options);
    if (export_run->parsed()) return tremor::io::export_command(export_options);
    if (resume_option->count() > 0) {
      const char* conflict = scene_option->count() > 0 ? "SCENE file"
                             : set_option->count() > 0 ? "--set"
                             : out_option->count() > 0 ? "--out"
                                                       : nullptr;
      if (conflict != nullptr) {
        fmt::print(stderr,
                   "tremor: error: --resume takes no {}: the scene comes from DIR/checkpoint.h5 and the "
                   "output stays in DIR (only --threads, --kernels and --quiet may be given)\n",
                   conflict);
        return kExitUsage;
      }
      if (options.overwrite || force) {
        fmt::print(stderr, "tremor: error: --resume takes no {}\n", options.overwrite ? "--overwrite" : "--force");
        return kExitUsage;
      }
      options.out_dir = resume_dir;
      if (!kernels.empty()) options.kernels = kernels_option(kernels);
      return resume_run(options, threads);
    }
    if (scene_option->count() == 0) {
      fmt::print(stderr,
                 "tremor: error: run: a SCENE file is required (or --resume DIR)\nRun with --help for more "
                 "information.\n");
      return kExitUsage;
    }
    if (force) sets.push_back("time.force_dt=true");
    options.kernels = kernels_option(kernels);
    return run_scene(scene, sets, options, threads);
  } catch (const tremor::BlowUpError& e) {
    fmt::print(stderr, "tremor: error: {}\n", e.what());
    return tremor::kExitBlowUp;
  } catch (const tremor::InterruptedError& e) {
    fmt::print(stderr, "tremor: {}\n", e.what());
    return 128 + e.signal();
  } catch (const tremor::ConfigError& e) {
    fmt::print(stderr, "tremor: error: {}\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    fmt::print(stderr, "tremor: error: {}\n", e.what());
    return kExitRuntime;
  }
}
