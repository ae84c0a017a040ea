#pragma once
// The resolved scene configuration: every key of a scene file, with every default filled
// in, plus the numbers derived from them (physics.md sections 1-3). docs/scene.md
// documents each key with unit, default and allowed range.
#include <array>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "kernels/contact/hooke_params.hpp"  // Damping

namespace tremor {

// Bad input: the message names the key (or grain and step) and the allowed values.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class SizeDistribution { uniform, monodisperse, bidisperse };
enum class PrepareMode { compress, file };

struct GrainsConfig {
  int count = 1000;                                           // grains.count: free grains
  SizeDistribution distribution = SizeDistribution::uniform;  // grains.distribution
  double diameter_min = 0.8;                                  // grains.diameter_min [d], uniform
  double diameter_max = 1.2;                                  // grains.diameter_max [d], uniform
  double diameter_small = 0.8;                                // grains.diameter_small [d], bidisperse
  double diameter_large = 1.2;                                // grains.diameter_large [d], bidisperse
  double fraction_large = 0.5;                                // grains.fraction_large, bidisperse number fraction
  double density = 1.0;                                       // grains.density [rho]
};

struct ContactConfig {
  double kn = 1.0;                         // contact.kn [E d]
  double kt_over_kn = 2.0 / 7.0;           // contact.kt_over_kn
  Damping damping = Damping::restitution;  // contact.damping (kernels/contact/hooke_params.hpp)
  double restitution = 0.5;                // contact.restitution (e_n), restitution mode
  double gamma_n = 0.0;                    // contact.gamma_n [1/time], lammps mode (required there)
  double gammat_over_gamman = 0.5;         // contact.gammat_over_gamman
  double friction = 0.5;                   // contact.friction (mu_g), grain-grain and grain-wall
};

struct CellConfig {
  double L = 10.0;  // cell.L [d]: periodic side in x and y
};

struct WallsConfig {
  double diameter = 1.0;  // walls.diameter [d]: wall grains
  double spacing = 1.0;   // walls.spacing [d]: square lattice spacing
  double jitter = 0.2;    // walls.jitter [d]: lateral random offset, +-
  double top_mass = 0.0;  // walls.top_mass [rho d^3]; 0 = sum of its grain masses
};

struct DriveConfig {
  double pressure = 1e-4;  // drive.pressure: p~ = p/E
  // Exactly one of wall_speed / inertial_number sets the shear (0 for both: no shear).
  double wall_speed = 0.0;       // drive.wall_speed [d/t]: top-wall x velocity v
  double inertial_number = 0.0;  // drive.inertial_number: I_wall = (v/H) d sqrt(rho/p)
  // Vibration: Gamma and amplitude (A~), or amplitude and frequency; Gamma = 0: none.
  double gamma = 0.0;                            // drive.gamma: Gamma = rho d A (2 pi f)^2 / p
  double amplitude = 0.0;                        // drive.amplitude: A~ = A/d
  double frequency = 0.0;                        // drive.frequency [1/t]: alternative to gamma
  std::array<double, 3> gravity{0.0, 0.0, 0.0};  // drive.gravity [d/t^2]
};

struct TimeConfig {
  double dt = 0.0;           // time.dt [t]; 0 = t_c,min * dt_over_tc
  double dt_over_tc = 0.02;  // time.dt_over_tc: default dt = t_c,min / 50
  bool force_dt = false;     // time.force_dt: allow dt > t_c,min / 5
  double strain = 1.0;       // time.strain: shear strain to run after preparation
  std::int64_t steps = 0;    // time.steps: if > 0, run this many steps instead
};

struct PrepareConfig {
  PrepareMode mode = PrepareMode::compress;  // prepare.mode
  std::string packing;                       // prepare.packing: HDF5 packing file, mode = "file"
  double initial_fraction = 0.3;             // prepare.initial_fraction: insertion packing fraction
  double drag = 0.0;                         // prepare.drag [1/t]; 0 = 0.1 / t_p (a tenth of the inertial rate)
  double ke_tolerance = 1e-8;                // prepare.ke_tolerance: stop when KE/(N p d^3) below
  double wall_speed_tolerance = 1e-5;        // prepare.wall_speed_tolerance: |vz_top| t_p / d below
  std::int64_t max_steps = 2000000;          // prepare.max_steps: give up (error) after this many
};

struct NeighborConfig {
  double skin = 0.2;  // neighbor.skin [d] (docs/work_precision.md, docs/performance.md)
  // neighbor.sort_every [steps]: grains re-ordered in space (Simulation::sort_spatially)
  // every this many steps, and at every checkpoint; 0 = never.
  std::int64_t sort_every = 10000;
  // neighbor.near_skin [d]: the pair kernel walks only the listed pairs closer than
  // R_i + R_j + near_skin, found again whenever a grain has moved near_skin / 2 (host
  // backends; same results bit for bit; docs/performance.md, "Near pairs"). 0 = every
  // listed pair each step, as is near_skin = skin. At most neighbor.skin. The same default
  // as default_near_skin (kernels/neighbor/contact_list.hpp; src/engine/point_run.cpp asserts it).
  double near_skin = 0.01;
};

struct OutputConfig {
  std::int64_t thermo_every = 1000;        // output.thermo_every [steps]
  double progress_interval = 1.0;          // output.progress_interval [s] of wall time
  std::int64_t snapshot_every = 0;         // output.snapshot_every [steps]: H5MD particle snapshots; 0 = none
  std::int64_t checkpoint_every = 100000;  // output.checkpoint_every [shear steps]: checkpoint.h5; 0 = none
  std::int64_t contacts_every = 0;  // output.contacts_every [shear steps]: per-contact frames in run.h5; 0 = none
  std::string author;               // output.author: /h5md/author of run.h5; empty = the login name
};

// In-situ layer measurements of the shear phase (physics.md section 4; docs/output.md).
struct SampleConfig {
  std::int64_t every = 1000;     // sample.every [steps] between samples
  double layer_thickness = 1.0;  // sample.layer_thickness [d]: layer thickness h
  double layer_offset = 0.0;     // sample.layer_offset [d]: layer edges at z = offset + k h
};

// The run-time health check (docs/robustness.md): what counts as a run gone wrong.
struct CheckConfig {
  bool enabled = true;         // check.enabled
  std::int64_t every = 1000;   // check.every [steps]: checks between the output events too
  double max_overlap = 0.1;    // check.max_overlap: of the pair's mean diameter
  double ke_jump = 100.0;      // check.ke_jump: KE factor within one thermo interval
  double gap_min = 0.5;        // check.gap_min, gap_max: the wall gap's range, as
  double gap_max = 2.0;        //   fractions of the gap when the shear starts
  bool keep_last_good = true;  // check.keep_last_good: a host copy of the last good state
};

// Numbers derived from the keys, in simulation units (d = rho = kn/d = 1 by default).
struct DerivedConfig {
  double pressure = 0;           // p = p~ * kn / d
  double inertial_time = 0;      // t_p = d sqrt(rho/p)
  double wall_speed = 0;         // v
  double amplitude = 0;          // A
  double frequency = 0;          // f
  double gap_estimate = 0;       // H estimated from N, L and packing fraction 0.6
  double tc_min = 0;             // contact time of the lightest pair (grain-grain or wall)
  double dt = 0;                 // time step
  std::int64_t shear_steps = 0;  // steps of the shear phase
  double mass_top_wall = 0;      // M_top
  int wall_grains_per_wall = 0;  // wall grains in each wall
};

struct Config {
  GrainsConfig grains;
  ContactConfig contact;
  CellConfig cell;
  WallsConfig walls;
  DriveConfig drive;
  TimeConfig time;
  PrepareConfig prepare;
  NeighborConfig neighbor;
  OutputConfig output;
  SampleConfig sample;
  CheckConfig check;
  std::uint64_t seed = 1;       // seed: random number seed
  std::string name = "tremor";  // name: free text stored with the run
  DerivedConfig derived;        // filled by resolve()
};

// Parse a scene file, apply --set overrides ("section.key=value", the value in TOML
// syntax), validate every key and resolve the derived numbers. Throws ConfigError.
Config load_config(const std::string& path, const std::vector<std::string>& overrides = {});
Config parse_config(const std::string& toml_text, const std::string& source_name,
                    const std::vector<std::string>& overrides = {});

// A scene stored in a file that an earlier Tremor wrote (run.h5's /parameters/toml): the
// values whose meaning or range has changed since are read as the current keys would hold
// them (check.every = 0, "at output events only" before it had to be >= 1, reads as the
// default), then it is parsed as parse_config does. Throws ConfigError.
Config parse_stored_config(const std::string& toml_text, const std::string& source_name);

// Validates and fills `derived`; throws ConfigError naming the key on bad values.
void resolve(Config& config);

// The resolved configuration as TOML text (every key, defaults filled in): stored in
// run.h5 under /parameters and printed by `tremor check`. parse_config(to_toml(c)) == c.
std::string to_toml(const Config& config);

// TOML text helpers for the files Tremor writes: the shortest text that reads back to the
// same double and that TOML reads as a float (nan, inf, -inf included), and a quoted
// basic string with every control character escaped.
std::string toml_double(double x);
std::string toml_string(std::string_view s);
// Legal but doubtful settings (e.g. samples commensurate with the vibration), one line each.
std::vector<std::string> config_warnings(const Config& config);

// Whether `c` can share one Ensemble (a batch's ensemble layout, docs/batch.md) with `first`:
// "" when it can (same cell.L, contact.damping and neighbor.skin, and neighbor.sort_every =
// 0, since the ensemble's state is not re-ordered), else what stops it, naming the key.
// ensemble_mismatch(c, c) checks c alone.
std::string ensemble_mismatch(const Config& first, const Config& c);
// The derived numbers as human-readable lines ("dt = ..."), for `tremor check`; ends with
// the config_warnings() lines prefixed "warning: ".
std::string describe_derived(const Config& config);
// Grains of the scene: the free ones and both walls' grains.
std::int64_t total_grains(const Config& config);

}  // namespace tremor
