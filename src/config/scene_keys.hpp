#pragma once
// The scene keys, each declared once, in for_each_scene_key below: its table, name, unit,
// allowed values, description and the Config member it fills (its type is the member's).
// Parsing and --set (src/config/config.cpp), the range checks of resolve(), to_toml,
// `tremor check --keys` and the key tables of docs/scene.md (checked by
// scripts/scene_doc.py) all walk this one list, in its order.
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "src/config/config.hpp"

namespace tremor {

// The allowed values of a numeric key: from lo to hi, each end open or closed (an infinite
// hi: no upper bound). With hi_key the upper bound is hi_scale times that key's value
// instead (neighbor.near_skin <= neighbor.skin). or_zero: 0 is allowed besides the range.
struct KeyRange {
  double lo = -std::numeric_limits<double>::infinity();
  bool lo_open = false;
  double hi = std::numeric_limits<double>::infinity();
  bool hi_open = false;
  std::string_view hi_key;
  double hi_scale = 1;
  bool or_zero = false;
};

enum class KeyType { integer, number, boolean, string, choice, vector3 };

// One key's declaration. The setters return the key, so that a declaration reads as one
// expression: key("grains", "count").in(1, 1e8).describe("number of free grains N").
struct SceneKey {
  std::string_view table;  // "grains"; "" for a top-level key
  std::string_view name;   // "count"
  std::string_view unit_text = "-";
  KeyRange range;                // numeric keys: checked by resolve(), with `why`
  std::string_view why;          // said after a range error, in parentheses (with or_zero: what 0 means)
  std::string_view rule;         // what else resolve() requires, in words (docs/scene.md)
  std::string_view description;  // docs/scene.md's "meaning"
  const std::string_view* choice_names = nullptr;  // a choice's names, in the order of its enum's values
  std::size_t choice_count = 0;

  SceneKey& unit(std::string_view u) {
    unit_text = u;
    return *this;
  }
  SceneKey& in(double lo, double hi) {
    range.lo = lo;
    range.hi = hi;
    return *this;
  }  // [lo, hi]
  SceneKey& at_least(double lo) {
    range.lo = lo;
    return *this;
  }  // >= lo
  SceneKey& above(double lo) {
    range.lo = lo;
    range.lo_open = true;
    return *this;
  }  // > lo
  SceneKey& at_most(double hi) {
    range.hi = hi;
    range.hi_open = false;
    return *this;
  }
  SceneKey& below(double hi) {
    range.hi = hi;
    range.hi_open = true;
    return *this;
  }
  SceneKey& at_most_key(std::string_view key) {
    range.hi_key = key;
    range.hi_open = false;
    return *this;
  }
  SceneKey& below_key(std::string_view key, double scale = 1) {
    range.hi_key = key;
    range.hi_scale = scale;
    range.hi_open = true;
    return *this;
  }
  SceneKey& or_zero() {
    range.or_zero = true;
    return *this;
  }
  SceneKey& because(std::string_view text) {
    why = text;
    return *this;
  }
  SceneKey& requires_that(std::string_view text) {
    rule = text;
    return *this;
  }
  SceneKey& describe(std::string_view text) {
    description = text;
    return *this;
  }
  template <std::size_t N>
  SceneKey& choices(const std::array<std::string_view, N>& names) {
    choice_names = names.data();
    choice_count = N;
    return *this;
  }

  // "grains.count"; "seed" for a top-level key.
  std::string full_name() const {
    return table.empty() ? std::string(name) : std::string(table) + "." + std::string(name);
  }
};

inline SceneKey key(std::string_view table, std::string_view name) {
  SceneKey k;
  k.table = table;
  k.name = name;
  return k;
}

// The names of the choices, in the order of the enums' values.
inline constexpr std::array<std::string_view, 3> kDistributionNames = {"uniform", "monodisperse", "bidisperse"};
inline constexpr std::array<std::string_view, 2> kDampingNames = {"restitution", "lammps"};
inline constexpr std::array<std::string_view, 2> kPrepareNames = {"compress", "file"};

// The ranges of the dimensional keys, in units of d, rho and E: wide enough for any scene,
// narrow enough that masses, contact times and the other derived numbers stay finite and
// positive (5e-324 or 1e300 would not).
inline constexpr double kMinDiameter = 1e-3, kMaxDiameter = 1e3;    // grain and wall diameters [d]
inline constexpr double kMinUnitScale = 1e-6, kMaxUnitScale = 1e6;  // grains.density [rho], contact.kn [E d]
inline constexpr double kMaxCellSide = 1e5;                         // cell.L [d]
inline constexpr double kMinPressure = 1e-12;                       // drive.pressure (p~)
inline constexpr double kMinAmplitude = 1e-9;                       // drive.amplitude when not 0 [d]
inline constexpr std::int64_t kMaxGrains = 100000000;               // grains.count, and wall grains per wall

// Calls f(key, member) for every scene key, in the order of the scene file, with `config`'s
// member of that key (Config& or const Config&: the member is then const too). Tables in
// the order of their first key; a table's keys together.
template <class C, class F>
void for_each_scene_key(C& c, F&& f) {
  static_assert(std::is_same_v<std::remove_const_t<C>, Config>, "for_each_scene_key walks a Config");
  f(key("", "seed").at_least(0).requires_that("at most 2^63-1").describe("random number seed (insertion, wall jitter)"),
    c.seed);
  f(key("", "name").describe("free text stored with the run"), c.name);

  f(key("grains", "count").in(1, static_cast<double>(kMaxGrains)).describe("number of free grains N"), c.grains.count);
  f(key("grains", "distribution").choices(kDistributionNames).describe("size distribution"), c.grains.distribution);
  f(key("grains", "diameter_min")
        .unit("d")
        .in(kMinDiameter, kMaxDiameter)
        .requires_that("<= diameter_max")
        .describe("uniform: smallest diameter"),
    c.grains.diameter_min);
  f(key("grains", "diameter_max").unit("d").in(kMinDiameter, kMaxDiameter).describe("uniform: largest diameter"),
    c.grains.diameter_max);
  f(key("grains", "diameter_small")
        .unit("d")
        .in(kMinDiameter, kMaxDiameter)
        .requires_that("< diameter_large")
        .describe("bidisperse: small diameter"),
    c.grains.diameter_small);
  f(key("grains", "diameter_large").unit("d").in(kMinDiameter, kMaxDiameter).describe("bidisperse: large diameter"),
    c.grains.diameter_large);
  f(key("grains", "fraction_large").in(0, 1).describe("bidisperse: number fraction of large grains"),
    c.grains.fraction_large);
  f(key("grains", "density")
        .unit("rho")
        .in(kMinUnitScale, kMaxUnitScale)
        .describe("material density of grains and wall grains"),
    c.grains.density);

  f(key("contact", "kn").unit("E d").in(kMinUnitScale, kMaxUnitScale).describe("normal stiffness k_n"), c.contact.kn);
  f(key("contact", "kt_over_kn")
        .in(kMinUnitScale, 1)
        .because("k_t = 0 leaves the sliding history undefined: it is divided by k_t")
        .describe("tangential stiffness k_t / k_n (2/7 by default; not 0: a sliding contact's history is reset to "
                  "-(F_cap + eta_t v_t) / k_t)"),
    c.contact.kt_over_kn);
  f(key("contact", "damping").choices(kDampingNames).describe("normal damping mode"), c.contact.damping);
  f(key("contact", "restitution")
        .above(0)
        .at_most(1)
        .describe("e_n: restitution of every pair, `\"restitution\"` mode"),
    c.contact.restitution);
  f(key("contact", "gamma_n")
        .unit("1/t")
        .at_least(0)
        .requires_that("0 with `\"restitution\"`; `\"lammps\"`: < 2 w0 of the lightest pair")
        .describe("global normal damping rate, `\"lammps\"` mode"),
    c.contact.gamma_n);
  f(key("contact", "gammat_over_gamman").in(0, 1).describe("gamma_t / gamma_n"), c.contact.gammat_over_gamman);
  f(key("contact", "friction").in(0, 10).describe("mu_g, grain-grain and grain-wall Coulomb friction"),
    c.contact.friction);

  f(key("cell", "L")
        .unit("d")
        .above(0)
        .at_most(kMaxCellSide)
        .requires_that(">= max(4 D_max, 2 (D_max + neighbor.skin)); a multiple of walls.spacing")
        .describe("periodic side in x and y"),
    c.cell.L);

  f(key("walls", "diameter").unit("d").in(kMinDiameter, kMaxDiameter).describe("diameter of the wall grains"),
    c.walls.diameter);
  f(key("walls", "spacing")
        .unit("d")
        .above(0)
        .requires_that("cell.L = n spacing (within 1e-9 L)")
        .describe("square-lattice spacing"),
    c.walls.spacing);
  f(key("walls", "jitter")
        .unit("d")
        .at_least(0)
        .below_key("walls.spacing", 0.5)
        .describe("random lateral offset of each wall grain, +-"),
    c.walls.jitter);
  f(key("walls", "top_mass")
        .unit("rho d^3")
        .at_least(0)
        .describe("mass M_top of the top wall; 0 = the sum of its grain masses"),
    c.walls.top_mass);

  f(key("drive", "pressure").unit("E").in(kMinPressure, 0.1).describe("p~ = p/E, load on the top wall"),
    c.drive.pressure);
  f(key("drive", "wall_speed").unit("d/t").at_least(0).describe("top-wall x velocity v"), c.drive.wall_speed);
  f(key("drive", "inertial_number").in(0, 1).describe("target I_wall = (v/H) d sqrt(rho/p); sets v"),
    c.drive.inertial_number);
  f(key("drive", "gamma").at_least(0).describe("Gamma = rho d A (2 pi f)^2 / p; sets f"), c.drive.gamma);
  f(key("drive", "amplitude")
        .unit("d")
        .in(kMinAmplitude, 10)
        .or_zero()
        .because("no vibration")
        .describe("A~ = A/d, bottom-wall amplitude"),
    c.drive.amplitude);
  f(key("drive", "frequency").unit("1/t").at_least(0).describe("f, instead of gamma"), c.drive.frequency);
  f(key("drive", "gravity").unit("d/t^2").describe("gravitational acceleration"), c.drive.gravity);

  f(key("time", "dt")
        .unit("t")
        .at_least(0)
        .requires_that("<= t_c,min/5 unless force_dt")
        .describe("time step; 0 = dt_over_tc t_c,min"),
    c.time.dt);
  f(key("time", "dt_over_tc")
        .above(0)
        .at_most(1)
        .requires_that("<= 0.2 unless force_dt")
        .describe("default dt = t_c,min / 50"),
    c.time.dt_over_tc);
  f(key("time", "force_dt").describe("allow dt > t_c,min / 5"), c.time.force_dt);
  f(key("time", "strain").at_least(0).describe("shear strain of the run after preparation"), c.time.strain);
  f(key("time", "steps").unit("steps").at_least(0).describe("if > 0: run this many steps instead of `strain`"),
    c.time.steps);

  f(key("prepare", "mode")
        .choices(kPrepareNames)
        .describe("make a packing, or read one: `\"file\"` starts the shear from `packing` with no compression"),
    c.prepare.mode);
  f(key("prepare", "packing")
        .requires_that("required for \"file\", empty for \"compress\"")
        .describe("packing file: the `packing.h5` of an earlier run (docs/output.md), same `cell.L`, `grains.count` "
                  "and wall grains; a relative path is relative to the current directory"),
    c.prepare.packing);
  f(key("prepare", "initial_fraction").above(0).at_most(0.5).describe("packing fraction of the random insertion"),
    c.prepare.initial_fraction);
  f(key("prepare", "drag").unit("1/t").at_least(0).describe("viscous drag during compression; 0 = 0.1 / t_p"),
    c.prepare.drag);
  f(key("prepare", "ke_tolerance").above(0).describe("done when KE / (N p d^3) is below this ..."),
    c.prepare.ke_tolerance);
  f(key("prepare", "wall_speed_tolerance").above(0).describe("... and |v_z,top| t_p / d is below this"),
    c.prepare.wall_speed_tolerance);
  f(key("prepare", "max_steps").unit("steps").at_least(1).describe("give up (error) after this many steps"),
    c.prepare.max_steps);

  f(key("neighbor", "skin")
        .unit("d")
        .above(0)
        .at_most(1)
        .describe("neighbour-list skin: pairs closer than R_i + R_j + skin are listed, and the list is rebuilt when "
                  "a grain has moved skin/2. Only the cost depends on it (docs/work_precision.md, skin section)"),
    c.neighbor.skin);
  f(key("neighbor", "sort_every")
        .unit("steps")
        .at_least(0)
        .describe("grains re-ordered in memory by position (x slabs, then y, then z, within each block of wall and "
                  "free grains) every this many steps of the preparation and of the shear, when the shear starts "
                  "(also from a packing file, whose grains are in id order) and at every checkpoint; 0 = never. "
                  "Only the memory order changes (ids, outputs and physics do not), so the results change by "
                  "rounding only; it keeps the pair kernel's memory accesses local (docs/performance.md, "
                  "\"Spatial sorting\")"),
    c.neighbor.sort_every);
  f(key("neighbor", "near_skin")
        .unit("d")
        .at_least(0)
        .at_most_key("neighbor.skin")
        .describe("the pair kernel walks only the listed pairs closer than R_i + R_j + near_skin (\"near pairs\"), "
                  "found again, in a walk over every listed pair, whenever a grain has moved near_skin/2 since. No "
                  "other listed pair can touch meanwhile, so the results are the same bit for bit; only the cost "
                  "changes (host backends; a GPU walks every listed pair). 0 (or `skin` itself) = every listed pair "
                  "at every step (docs/performance.md, \"Near pairs\")"),
    c.neighbor.near_skin);

  f(key("output", "thermo_every").unit("steps").at_least(1).describe("steps between thermo rows in run.h5"),
    c.output.thermo_every);
  f(key("output", "progress_interval").unit("s (wall time)").at_least(0).describe("seconds between progress lines"),
    c.output.progress_interval);
  f(key("output", "snapshot_every")
        .unit("steps")
        .at_least(0)
        .because("0 = no snapshots")
        .describe("steps between H5MD particle snapshots in run.h5 (shear phase; 0 = none), with a run.xdmf sidecar "
                  "for ParaView"),
    c.output.snapshot_every);
  f(key("output", "checkpoint_every")
        .unit("steps")
        .at_least(0)
        .because("0 = no checkpoints")
        .describe("shear steps between checkpoints, `DIR/checkpoint.h5` (0 = none); `tremor run --resume DIR` "
                  "continues from the last one (docs/output.md, \"Checkpoints\")"),
    c.output.checkpoint_every);
  f(key("output", "contacts_every")
        .unit("steps")
        .at_least(0)
        .because("0 = no contacts")
        .requires_that("a multiple of `snapshot_every`")
        .describe("shear steps between per-contact frames in run.h5, written with the snapshots of those steps (0 = "
                  "none): each touching pair's ids, normal and tangential force, branch vector and overlap "
                  "(docs/output.md, \"Contacts\"; `tremor export --contacts`)"),
    c.output.contacts_every);
  f(key("output", "author")
        .describe("the author of the run, `/h5md/author@name` of run.h5 (docs/output.md, \"H5MD\"); `\"\"` = the "
                  "login name"),
    c.output.author);

  f(key("sample", "every").unit("steps").at_least(1).describe("steps between samples of `/samples` in run.h5"),
    c.sample.every);
  f(key("sample", "layer_thickness")
        .unit("d")
        .in(0.05, 10)
        .describe("thickness h of the layers, stacked from z = 0 at the mean bottom-wall surface"),
    c.sample.layer_thickness);
  f(key("sample", "layer_offset")
        .unit("d")
        .at_least(0)
        .below_key("sample.layer_thickness")
        .describe("shift s of the layer edges: layers cover [s + k h, s + (k+1) h); with h = 1 and s = 0.5 the layers "
                  "are centred at z = 1d, 2d, 3d, ..., so the paper's layers at 2d, 4d, 6d are layers of their own "
                  "(`tremor analyze` otherwise reports the nearest)"),
    c.sample.layer_offset);

  f(key("check", "enabled")
        .describe("check the state at every output event (thermo row, sample, snapshot, checkpoint) before anything "
                  "is written"),
    c.check.enabled);
  f(key("check", "every")
        .unit("steps")
        .at_least(1)
        .because("the check runs every this many steps, and at every output event")
        .describe("the check also runs every this many steps of both phases, whatever the output intervals (so a "
                  "run with a huge `output.thermo_every` is still checked)"),
    c.check.every);
  f(key("check", "max_overlap")
        .above(0)
        .at_most(1)
        .describe("largest pair overlap allowed, as a fraction of the pair's mean diameter"),
    c.check.max_overlap);
  f(key("check", "ke_jump")
        .above(1)
        .describe("largest rise of the kinetic energy from one thermo row to the next, as a factor of max(previous, "
                  "N p d^3)"),
    c.check.ke_jump);
  f(key("check", "gap_min")
        .at_least(0)
        .below(1)
        .describe("shear phase: smallest wall gap z_top - z_bottom, as a fraction of the gap when the shear started"),
    c.check.gap_min);
  f(key("check", "gap_max")
        .above(1)
        .describe("largest wall gap, as a fraction of the gap when the phase started (preparation and shear)"),
    c.check.gap_max);
  f(key("check", "keep_last_good")
        .describe("keep a host copy of the state at the last passed check, written as checkpoint.h5 when a check "
                  "fails"),
    c.check.keep_last_good);
}

// The type of a key whose member has type T.
template <class T>
constexpr KeyType key_type_of() {
  if constexpr (std::is_same_v<T, bool>)
    return KeyType::boolean;
  else if constexpr (std::is_enum_v<T>)
    return KeyType::choice;
  else if constexpr (std::is_integral_v<T>)
    return KeyType::integer;
  else if constexpr (std::is_floating_point_v<T>)
    return KeyType::number;
  else if constexpr (std::is_same_v<T, std::string>)
    return KeyType::string;
  else {
    static_assert(std::is_same_v<T, std::array<double, 3>>,
                  "a scene key's member is a number, bool, string, enum or 3-vector");
    return KeyType::vector3;
  }
}

// Every key's declaration with its type, in for_each_scene_key's order.
struct DeclaredKey {
  SceneKey key;
  KeyType type;
};
std::vector<DeclaredKey> scene_keys();
// The tables in order ("" first: the top-level keys), each once.
std::vector<std::string_view> scene_tables();

// The key tables of docs/scene.md: for each table a line "[grains]" ("[top level]" for the
// top-level keys), then a Markdown table of its keys (key, type, unit, default, allowed,
// meaning), then an empty line. `tremor check --keys` prints it.
std::string scene_key_tables();

}  // namespace tremor
