// Scene configuration: parsing, --set overrides, validation, derived numbers, to_toml.
// Expected derived values are computed here from physics.md's formulas, independently of
// src/config/config.cpp.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "src/config/config.hpp"
#include "src/config/scene_keys.hpp"

namespace {

using tremor::Config;
using tremor::ConfigError;
using tremor::parse_config;

constexpr double kPi = 3.14159265358979323846;
const std::string kShear = "[drive]\ninertial_number = 1e-3\n";

// The message of the ConfigError that parsing `text` throws ("" and a test failure if none).
std::string error_of(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    parse_config(text, "scene.toml", sets);
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a ConfigError: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return {};
}

void expect_near_rel(double actual, double expected, double rel = 1e-12) {
  EXPECT_NEAR(actual, expected, rel * std::abs(expected)) << "expected " << expected;
}

// Every field, including the derived numbers.
void expect_same(const Config& a, const Config& b) {
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.grains.count, b.grains.count);
  EXPECT_EQ(a.grains.distribution, b.grains.distribution);
  EXPECT_EQ(a.grains.diameter_min, b.grains.diameter_min);
  EXPECT_EQ(a.grains.diameter_max, b.grains.diameter_max);
  EXPECT_EQ(a.grains.diameter_small, b.grains.diameter_small);
  EXPECT_EQ(a.grains.diameter_large, b.grains.diameter_large);
  EXPECT_EQ(a.grains.fraction_large, b.grains.fraction_large);
  EXPECT_EQ(a.grains.density, b.grains.density);
  EXPECT_EQ(a.contact.kn, b.contact.kn);
  EXPECT_EQ(a.contact.kt_over_kn, b.contact.kt_over_kn);
  EXPECT_EQ(a.contact.damping, b.contact.damping);
  EXPECT_EQ(a.contact.restitution, b.contact.restitution);
  EXPECT_EQ(a.contact.gamma_n, b.contact.gamma_n);
  EXPECT_EQ(a.contact.gammat_over_gamman, b.contact.gammat_over_gamman);
  EXPECT_EQ(a.contact.friction, b.contact.friction);
  EXPECT_EQ(a.cell.L, b.cell.L);
  EXPECT_EQ(a.walls.diameter, b.walls.diameter);
  EXPECT_EQ(a.walls.spacing, b.walls.spacing);
  EXPECT_EQ(a.walls.jitter, b.walls.jitter);
  EXPECT_EQ(a.walls.top_mass, b.walls.top_mass);
  EXPECT_EQ(a.drive.pressure, b.drive.pressure);
  EXPECT_EQ(a.drive.wall_speed, b.drive.wall_speed);
  EXPECT_EQ(a.drive.inertial_number, b.drive.inertial_number);
  EXPECT_EQ(a.drive.gamma, b.drive.gamma);
  EXPECT_EQ(a.drive.amplitude, b.drive.amplitude);
  EXPECT_EQ(a.drive.frequency, b.drive.frequency);
  EXPECT_EQ(a.drive.gravity, b.drive.gravity);
  EXPECT_EQ(a.time.dt, b.time.dt);
  EXPECT_EQ(a.time.dt_over_tc, b.time.dt_over_tc);
  EXPECT_EQ(a.time.force_dt, b.time.force_dt);
  EXPECT_EQ(a.time.strain, b.time.strain);
  EXPECT_EQ(a.time.steps, b.time.steps);
  EXPECT_EQ(a.prepare.mode, b.prepare.mode);
  EXPECT_EQ(a.prepare.packing, b.prepare.packing);
  EXPECT_EQ(a.prepare.initial_fraction, b.prepare.initial_fraction);
  EXPECT_EQ(a.prepare.drag, b.prepare.drag);
  EXPECT_EQ(a.prepare.ke_tolerance, b.prepare.ke_tolerance);
  EXPECT_EQ(a.prepare.wall_speed_tolerance, b.prepare.wall_speed_tolerance);
  EXPECT_EQ(a.prepare.max_steps, b.prepare.max_steps);
  EXPECT_EQ(a.neighbor.skin, b.neighbor.skin);
  EXPECT_EQ(a.neighbor.near_skin, b.neighbor.near_skin);
  EXPECT_EQ(a.output.thermo_every, b.output.thermo_every);
  EXPECT_EQ(a.output.progress_interval, b.output.progress_interval);
  EXPECT_EQ(a.output.snapshot_every, b.output.snapshot_every);
  EXPECT_EQ(a.output.checkpoint_every, b.output.checkpoint_every);
  EXPECT_EQ(a.sample.every, b.sample.every);
  EXPECT_EQ(a.sample.layer_thickness, b.sample.layer_thickness);
  EXPECT_EQ(a.sample.layer_offset, b.sample.layer_offset);
  const auto& x = a.derived;
  const auto& y = b.derived;
  EXPECT_EQ(x.pressure, y.pressure);
  EXPECT_EQ(x.inertial_time, y.inertial_time);
  EXPECT_EQ(x.wall_speed, y.wall_speed);
  EXPECT_EQ(x.amplitude, y.amplitude);
  EXPECT_EQ(x.frequency, y.frequency);
  EXPECT_EQ(x.gap_estimate, y.gap_estimate);
  EXPECT_EQ(x.tc_min, y.tc_min);
  EXPECT_EQ(x.dt, y.dt);
  EXPECT_EQ(x.shear_steps, y.shear_steps);
  EXPECT_EQ(x.mass_top_wall, y.mass_top_wall);
  EXPECT_EQ(x.wall_grains_per_wall, y.wall_grains_per_wall);
}

TEST(Config, DefaultsResolveOnceAShearIsGiven) {
  // The defaults alone ask for strain 1 with no shear: that names the missing keys.
  Config plain;
  try {
    tremor::resolve(plain);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("time.strain needs a shear"), std::string::npos);
  }
  // With only the shear given every default resolves.
  Config c;
  c.drive.inertial_number = 1e-3;
  ASSERT_NO_THROW(tremor::resolve(c));
  EXPECT_GT(c.derived.dt, 0);
  EXPECT_GT(c.derived.shear_steps, 0);
  // An empty-but-for-the-shear file gives the same as the struct defaults.
  expect_same(parse_config(kShear, "min.toml"), c);
  // No shear, strain 0: preparation only.
  Config prep;
  prep.time.strain = 0;
  ASSERT_NO_THROW(tremor::resolve(prep));
  EXPECT_EQ(prep.derived.shear_steps, 0);
  EXPECT_EQ(prep.derived.wall_speed, 0);
}

TEST(Config, DerivedNumbersMatchHandComputation) {
  const Config c = parse_config(kShear, "min.toml");
  const auto& x = c.derived;
  // p = p~ kn / d, t_p = d sqrt(rho/p) with d = rho = kn = 1.
  expect_near_rel(x.pressure, 1e-4);
  expect_near_rel(x.inertial_time, 100.0);
  // Uniform [0.8, 1.2]: <D^3> = (b^4 - a^4)/(4 (b - a)) = 1.04.
  const double mean_d3 = (std::pow(1.2, 4) - std::pow(0.8, 4)) / (4 * 0.4);
  expect_near_rel(mean_d3, 1.04);
  const double H = 1000 * (kPi / 6 * mean_d3) / (0.6 * 10 * 10);
  expect_near_rel(x.gap_estimate, H);
  const double v = 1e-3 * H / 100.0;
  expect_near_rel(x.wall_speed, v);
  // Lightest pair: two 0.8 grains; e = 0.5 gives t_c = sqrt(pi^2 + ln^2 e) / w0.
  const double m_min = kPi / 6 * 0.8 * 0.8 * 0.8;
  const double w0 = std::sqrt(1.0 / (m_min / 2));
  const double tc = std::sqrt(kPi * kPi + std::log(0.5) * std::log(0.5)) / w0;
  expect_near_rel(x.tc_min, tc);
  expect_near_rel(x.dt, tc / 50);
  EXPECT_EQ(x.shear_steps, static_cast<std::int64_t>(std::ceil(1.0 * H / (v * (tc / 50)))));
  EXPECT_EQ(x.wall_grains_per_wall, 100);
  expect_near_rel(x.mass_top_wall, 100 * kPi / 6);
  EXPECT_EQ(x.amplitude, 0);
  EXPECT_EQ(x.frequency, 0);
}

TEST(Config, VibrationAndOtherDerivedPaths) {
  // Gamma and A: f = sqrt(Gamma p / (rho A)) / (2 pi).
  Config c = parse_config(kShear + "gamma = 10\namplitude = 0.1\n", "vib.toml");
  expect_near_rel(c.derived.amplitude, 0.1);
  expect_near_rel(c.derived.frequency, std::sqrt(10 * 1e-4 / 0.1) / (2 * kPi));
  // A and f directly.
  c = parse_config("[drive]\nwall_speed = 0.01\namplitude = 0.2\nfrequency = 0.05\n", "f.toml");
  expect_near_rel(c.derived.frequency, 0.05);
  expect_near_rel(c.derived.wall_speed, 0.01);
  // Explicit steps, dt, top mass; bidisperse and monodisperse gap estimates.
  c = parse_config(kShear +
                       "[time]\ndt = 0.01\nsteps = 1234\n[walls]\ntop_mass = 7\n"
                       "[grains]\ndistribution = \"bidisperse\"\ndiameter_small = 1\n"
                       "diameter_large = 1.4\nfraction_large = 0.25\ncount = 200\n",
                   "x.toml");
  EXPECT_EQ(c.derived.dt, 0.01);
  EXPECT_EQ(c.derived.shear_steps, 1234);
  EXPECT_EQ(c.derived.mass_top_wall, 7);
  const double mean_d3 = 0.75 * 1 + 0.25 * 1.4 * 1.4 * 1.4;
  expect_near_rel(c.derived.gap_estimate, 200 * kPi / 6 * mean_d3 / 60);
  c = parse_config(kShear + "[grains]\ndistribution = \"monodisperse\"\n", "m.toml");
  expect_near_rel(c.derived.gap_estimate, 1000 * kPi / 6 / 60);
  const double w0 = std::sqrt(1.0 / (kPi / 12));
  expect_near_rel(c.derived.tc_min, std::sqrt(kPi * kPi + std::log(0.5) * std::log(0.5)) / w0);
  // Wall speed gives I_wall = v t_p / H: nothing derived from inertial_number.
  c = parse_config("[drive]\nwall_speed = 0.02\n", "v.toml");
  expect_near_rel(c.derived.wall_speed, 0.02);
}

TEST(Config, LammpsDampingContactTime) {
  const Config c = parse_config(kShear, "l.toml", {"contact.damping=lammps", "contact.gamma_n=0.845"});
  EXPECT_EQ(c.contact.damping, tremor::Damping::lammps);
  const double m_eff = kPi / 6 * 0.512 / 2;
  const double w0sq = 1.0 / m_eff;
  expect_near_rel(c.derived.tc_min, kPi / std::sqrt(w0sq - 0.845 * 0.845 / 4));
  // gamma_n = 0: undamped.
  const Config u = parse_config(kShear, "l.toml", {"contact.damping=lammps"});
  expect_near_rel(u.derived.tc_min, kPi / std::sqrt(w0sq));
  // Overdamped lightest pair.
  const std::string msg = error_of(kShear, {"contact.damping=lammps", "contact.gamma_n=6"});
  EXPECT_NE(msg.find("contact.gamma_n"), std::string::npos) << msg;
}

struct BadCase {
  const char* what;
  std::string toml;
  std::vector<std::string> sets;
  std::vector<std::string> expected;  // substrings of the message
};

TEST(Config, BadInputsNameTheKey) {
  const std::vector<BadCase> cases = {
      {"unknown key", kShear + "[grains]\ncont = 5\n", {}, {"grains.cont", "count"}},
      {"unknown section", kShear + "[grain]\ncount = 5\n", {}, {"[grain]"}},
      {"unknown top-level key", "sed = 3\n" + kShear, {}, {"sed"}},
      {"nested table in a section", kShear + "[grains.extra]\na = 1\n", {}, {"grains.extra"}},
      {"section is not a table", "grains = 3\n" + kShear, {}, {"grains"}},
      {"float for an integer", kShear + "[grains]\ncount = 500.0\n", {}, {"grains.count"}},
      {"count too large", kShear + "[grains]\ncount = 1000000000\n", {}, {"grains.count"}},
      {"count zero", kShear + "[grains]\ncount = 0\n", {}, {"grains.count"}},
      {"string for a number", kShear + "[contact]\nrestitution = \"high\"\n", {}, {"contact.restitution"}},
      {"integer for a bool", kShear + "[time]\nforce_dt = 1\n", {}, {"time.force_dt"}},
      {"number for a string", "name = 3\n" + kShear, {}, {"name"}},
      {"NaN", kShear + "[contact]\nfriction = nan\n", {}, {"contact.friction", "finite"}},
      {"Inf", "[drive]\ninertial_number = 1e-3\npressure = inf\n", {}, {"drive.pressure"}},
      {"restitution > 1",
       kShear + "[contact]\nrestitution = 1.5\n",
       {},
       {"contact.restitution = 1.5: must be in (0, 1]"}},
      {"restitution 0", kShear + "[contact]\nrestitution = 0\n", {}, {"contact.restitution"}},
      {"negative friction", kShear + "[contact]\nfriction = -0.1\n", {}, {"contact.friction"}},
      {"pressure too high", "[drive]\ninertial_number = 1e-3\npressure = 0.2\n", {}, {"drive.pressure"}},
      {"pressure zero", "[drive]\ninertial_number = 1e-3\npressure = 0\n", {}, {"drive.pressure"}},
      {"initial fraction", kShear + "[prepare]\ninitial_fraction = 0.6\n", {}, {"prepare.initial_fraction"}},
      {"skin", kShear + "[neighbor]\nskin = 0\n", {}, {"neighbor.skin"}},
      {"near skin negative",
       kShear + "[neighbor]\nnear_skin = -0.01\n",
       {},
       {"neighbor.near_skin = -0.01: must be in [0, neighbor.skin = 0.2]"}},
      {"near skin above the skin",
       kShear + "[neighbor]\nskin = 0.1\nnear_skin = 0.2\n",
       {},
       {"neighbor.near_skin = 0.2: must be in [0, neighbor.skin = 0.1]"}},
      {"near skin NaN", kShear + "[neighbor]\nnear_skin = nan\n", {}, {"neighbor.near_skin"}},
      {"thermo_every", kShear + "[output]\nthermo_every = 0\n", {}, {"output.thermo_every"}},
      {"snapshot_every", kShear + "[output]\nsnapshot_every = -5\n", {}, {"output.snapshot_every"}},
      {"checkpoint_every", kShear + "[output]\ncheckpoint_every = -1\n", {}, {"output.checkpoint_every"}},
      {"checkpoint_every float", kShear + "[output]\ncheckpoint_every = 1.5e5\n", {}, {"output.checkpoint_every"}},
      {"sample every zero", kShear + "[sample]\nevery = 0\n", {}, {"sample.every = 0"}},
      {"sample every float", kShear + "[sample]\nevery = 10.0\n", {}, {"sample.every"}},
      {"layer thickness too small",
       kShear + "[sample]\nlayer_thickness = 0.01\n",
       {},
       {"sample.layer_thickness = 0.01: must be in [0.05, 10]"}},
      {"layer thickness too large",
       kShear + "[sample]\nlayer_thickness = 10.5\n",
       {},
       {"sample.layer_thickness = 10.5: must be in [0.05, 10]"}},
      {"layer thickness NaN", kShear + "[sample]\nlayer_thickness = nan\n", {}, {"sample.layer_thickness"}},
      {"unknown sample key",
       kShear + "[sample]\nthickness = 1\n",
       {},
       {"sample.thickness", "every, layer_thickness, layer_offset"}},
      {"negative steps", kShear + "[time]\nsteps = -1\n", {}, {"time.steps"}},
      {"negative seed", "seed = -1\n" + kShear, {}, {"seed"}},
      {"both wall_speed and inertial_number",
       "[drive]\nwall_speed = 0.01\ninertial_number = 1e-3\n",
       {},
       {"drive.wall_speed", "drive.inertial_number"}},
      {"gamma and frequency",
       "[drive]\ninertial_number = 1e-3\ngamma = 3\nfrequency = 0.1\namplitude = 0.1\n",
       {},
       {"drive.gamma", "drive.frequency"}},
      {"gamma without amplitude", "[drive]\ninertial_number = 1e-3\ngamma = 3\n", {}, {"drive.amplitude"}},
      {"amplitude alone", "[drive]\ninertial_number = 1e-3\namplitude = 0.1\n", {}, {"drive.amplitude"}},
      {"amplitude too large", "[drive]\ninertial_number = 1e-3\ngamma = 3\namplitude = 11\n", {}, {"drive.amplitude"}},
      {"gravity length", "[drive]\ninertial_number = 1e-3\ngravity = [0, 0]\n", {}, {"drive.gravity"}},
      {"gravity element", "[drive]\ninertial_number = 1e-3\ngravity = [0, 0, \"down\"]\n", {}, {"drive.gravity[2]"}},
      {"L too small", kShear + "[cell]\nL = 4\n", {}, {"cell.L", "4.8"}},
      {"L not a multiple of the spacing", kShear + "[cell]\nL = 10.5\n", {}, {"walls.spacing"}},
      {"jitter", kShear + "[walls]\njitter = 0.5\n", {}, {"walls.jitter"}},
      {"dt too large", kShear + "[time]\ndt = 1.0\n", {}, {"time.dt", "t_c,min/5 = "}},
      {"dt_over_tc too large", kShear + "[time]\ndt_over_tc = 0.5\n", {}, {"time.dt_over_tc"}},
      {"bad damping enum",
       kShear + "[contact]\ndamping = \"hertz\"\n",
       {},
       {"contact.damping", "\"restitution\", \"lammps\""}},
      {"bad distribution enum",
       kShear + "[grains]\ndistribution = \"gaussian\"\n",
       {},
       {"grains.distribution", "\"uniform\", \"monodisperse\", \"bidisperse\""}},
      {"bad prepare enum", kShear + "[prepare]\nmode = 3\n", {}, {"prepare.mode", "\"compress\", \"file\""}},
      {"file mode without packing", kShear + "[prepare]\nmode = \"file\"\n", {}, {"prepare.packing"}},
      {"diameter_min > diameter_max", kShear + "[grains]\ndiameter_min = 1.3\n", {}, {"grains.diameter_min"}},
      {"bidisperse small >= large",
       kShear + "[grains]\ndistribution = \"bidisperse\"\ndiameter_small = 1.2\n",
       {},
       {"grains.diameter_small"}},
      {"gamma_n in restitution mode", kShear + "[contact]\ngamma_n = 0.8\n", {}, {"contact.gamma_n"}},
      {"strain without shear", "[time]\nstrain = 2\n", {}, {"time.strain"}},
      {"override: unknown key", kShear, {"grains.cnt=5"}, {"grains.cnt"}},
      {"override: unknown section", kShear, {"foo.bar=1"}, {"foo.bar"}},
      {"override: unknown top-level key", kShear, {"colour=1"}, {"colour"}},
      {"override: no '='", kShear, {"drive.gamma"}, {"drive.gamma"}},
      {"override: float for count", kShear, {"grains.count=1.5"}, {"grains.count"}},
      {"override: word for a number", kShear, {"drive.pressure=high"}, {"drive.pressure"}},
      {"override: out of range", kShear, {"contact.restitution=2"}, {"contact.restitution"}},
      {"override: sample.every", kShear, {"sample.every=-3"}, {"sample.every"}},
      {"override: sample.layer_thickness", kShear, {"sample.layer_thickness=0"}, {"sample.layer_thickness"}},
      // The messages of the declared ranges (src/config/scene_keys.hpp).
      {"integer below its range",
       kShear + "[output]\nthermo_every = 0\n",
       {},
       {"scene.toml:4:16: output.thermo_every = 0: must be >= 1"}},
      {"integer range with its reason",
       kShear + "[output]\nsnapshot_every = -5\n",
       {},
       {"output.snapshot_every = -5: must be >= 0 (0 = no snapshots)"}},
      {"integer range with an upper end",
       kShear + "[grains]\ncount = 0\n",
       {},
       {"grains.count = 0: must be in [1, 100000000]"}},
      {"amplitude above its range",
       "[drive]\ninertial_number = 1e-3\ngamma = 3\namplitude = 11\n",
       {},
       {"drive.amplitude = 11: must be 0 (no vibration) or in [1e-09, 10]"}},
      {"amplitude below its range but not 0",
       "[drive]\ninertial_number = 1e-3\ngamma = 3\namplitude = 1e-10\n",
       {},
       {"drive.amplitude = 1e-10: must be 0 (no vibration) or in [1e-09, 10]"}},
      {"jitter above half the spacing",
       kShear + "[walls]\njitter = 0.5\n",
       {},
       {"walls.jitter = 0.5: must be in [0, 0.5 walls.spacing) = [0, 0.5)"}},
      {"kt_over_kn zero",
       kShear + "[contact]\nkt_over_kn = 0\n",
       {},
       {"contact.kt_over_kn = 0: must be in [1e-06, 1] (k_t = 0 leaves the sliding history undefined"}},
  };
  for (const BadCase& bc : cases) {
    SCOPED_TRACE(bc.what);
    const std::string msg = error_of(bc.toml, bc.sets);
    for (const std::string& part : bc.expected) {
      EXPECT_NE(msg.find(part), std::string::npos) << "message: " << msg;
    }
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "message is not one line: " << msg;
  }
}

// The message of the ConfigError that resolve() throws for `c` ("" and a failure if none).
std::string resolve_error_of(Config c) {
  try {
    tremor::resolve(c);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error from resolve()";
  return {};
}

TEST(Config, SampleSectionValidatedByResolve) {
  // Defaults, then bad values set directly on the struct (not through the parser).
  Config c;
  c.drive.inertial_number = 1e-3;
  ASSERT_NO_THROW(tremor::resolve(c));
  EXPECT_EQ(c.sample.every, 1000);
  EXPECT_EQ(c.sample.layer_thickness, 1.0);
  Config every = c;
  every.sample.every = 0;
  const std::string msg = resolve_error_of(every);
  EXPECT_NE(msg.find("sample.every = 0: must be >= 1"), std::string::npos) << msg;
  for (double h : {0.0499, 10.01, -1.0}) {
    Config thick = c;
    thick.sample.layer_thickness = h;
    const std::string m = resolve_error_of(thick);
    EXPECT_NE(m.find("sample.layer_thickness"), std::string::npos) << m;
  }
  for (double h : {0.05, 10.0}) {
    Config edge = c;
    edge.sample.layer_thickness = h;
    EXPECT_NO_THROW(tremor::resolve(edge)) << h;
  }
  EXPECT_EQ(c.sample.layer_offset, 0.0);
  for (double s : {-0.01, 1.0, 1.5, std::nan("")}) {
    Config offset = c;
    offset.sample.layer_offset = s;
    const std::string m = resolve_error_of(offset);
    EXPECT_NE(m.find("sample.layer_offset"), std::string::npos) << m;
    EXPECT_NE(m.find("[0, sample.layer_thickness = 1)"), std::string::npos) << m;
  }
  for (double s : {0.0, 0.5, 0.999}) {
    Config offset = c;
    offset.sample.layer_offset = s;
    EXPECT_NO_THROW(tremor::resolve(offset)) << s;
  }
}

// Every declared key (src/config/scene_keys.hpp) is read, written back by to_toml and
// checked against its range: a value just outside it is refused with the key's name, in a
// file and through --set, and by resolve() on a Config set directly.
TEST(SceneKeys, EveryDeclaredRangeIsCheckedWhereverTheValueComesFrom) {
  const std::string defaults = tremor::to_toml(parse_config(kShear, "min.toml"));
  int checked = 0;
  for (const tremor::DeclaredKey& d : tremor::scene_keys()) {
    const tremor::SceneKey& k = d.key;
    const std::string full = k.full_name();
    SCOPED_TRACE(full);
    // to_toml writes the key once, under its table.
    const std::string header = k.table.empty() ? std::string() : "[" + std::string(k.table) + "]\n";
    const std::size_t table_at = header.empty() ? 0 : defaults.find(header);
    ASSERT_NE(table_at, std::string::npos);
    const std::size_t next_table = defaults.find("\n[", table_at + 1);
    const std::string block =
        defaults.substr(table_at, next_table == std::string::npos ? std::string::npos : next_table - table_at);
    EXPECT_NE(block.find("\n" + std::string(k.name) + " = "), std::string::npos) << block;
    if (d.type != tremor::KeyType::integer && d.type != tremor::KeyType::number) continue;
    if (!k.range.hi_key.empty() || std::isinf(k.range.lo)) continue;
    // Below the lower end (at it, for an open end), as a file's value and as a --set.
    const double below = k.range.lo_open ? k.range.lo : k.range.lo - 1;
    if (k.range.or_zero && below == 0) continue;
    const std::string text = d.type == tremor::KeyType::integer ? std::to_string(static_cast<std::int64_t>(below))
                                                                : tremor::toml_double(below);
    // A drive key in a scene without a shear, where it is the only [drive] key.
    const std::string base = k.table == "drive" ? "[time]\nstrain = 0\n" : kShear;
    const std::string doc = k.table.empty() ? std::string(k.name) + " = " + text + "\n" + base
                                            : base + header + std::string(k.name) + " = " + text + "\n";
    const std::string from_file = error_of(doc);
    EXPECT_NE(from_file.find(full + " = "), std::string::npos) << from_file;
    EXPECT_NE(from_file.find("must be"), std::string::npos) << from_file;
    const std::string from_set = error_of(kShear, {full + "=" + text});
    EXPECT_NE(from_set.find("--set " + full + "="), std::string::npos) << from_set;
    ++checked;
  }
  EXPECT_GE(checked, 40);  // every numeric key but those bounded by another key's value
}

TEST(SceneKeys, ResolveChecksTheRangesOfAConfigSetDirectly) {
  Config c;
  c.drive.inertial_number = 1e-3;
  c.neighbor.sort_every = -1;  // no scene file can say this: its integer is checked as it is read
  EXPECT_NE(resolve_error_of(c).find("neighbor.sort_every = -1: must be >= 0"), std::string::npos);
  c.neighbor.sort_every = 0;
  c.seed = std::uint64_t{1} << 63;  // above what a scene file's integer holds
  EXPECT_NE(resolve_error_of(c).find("seed = 9223372036854775808: must be in [0, 9223372036854775807]"),
            std::string::npos);
  c.seed = 1;
  c.neighbor.near_skin = 0.3;  // above neighbor.skin = 0.2
  EXPECT_NE(resolve_error_of(c).find("neighbor.near_skin = 0.3: must be in [0, neighbor.skin = 0.2]"),
            std::string::npos);
}

TEST(Config, ParseErrorsGiveFileLineAndColumn) {
  const std::string msg = error_of("seed = 1\n[grains\ncount = 3\n");
  EXPECT_NE(msg.find("scene.toml:2:"), std::string::npos) << msg;
  // Type errors point at the value too.
  const std::string typed = error_of(kShear + "[grains]\ncount = 1.5\n");
  EXPECT_NE(typed.find("scene.toml:4:9"), std::string::npos) << typed;
  try {
    tremor::load_config("/nonexistent/scene.toml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/scene.toml"), std::string::npos);
  }
}

TEST(Config, IntegersAcceptedForFloats) {
  const Config c = parse_config(kShear + "[contact]\nfriction = 1\n[cell]\nL = 12\n", "i.toml");
  EXPECT_EQ(c.contact.friction, 1.0);
  EXPECT_EQ(c.cell.L, 12.0);
  EXPECT_EQ(c.derived.wall_grains_per_wall, 144);
}

TEST(Config, SetOverrides) {
  const std::string text = kShear + "[contact]\nfriction = 0.1\n";
  // TOML values, bare words for strings, replacing file values and filling absent sections.
  Config c = parse_config(
      text, "o.toml",
      {"drive.gamma=10", "drive.amplitude = 0.1", "contact.friction=0.3", "contact.damping=lammps",
       "contact.gamma_n=0.5", "name=2024", "seed=42", "time.force_dt=true", "drive.gravity=[0, 0, -1e-3]"});
  EXPECT_EQ(c.drive.gamma, 10.0);
  EXPECT_EQ(c.drive.amplitude, 0.1);
  EXPECT_EQ(c.contact.friction, 0.3);
  EXPECT_EQ(c.contact.damping, tremor::Damping::lammps);
  EXPECT_EQ(c.contact.gamma_n, 0.5);
  EXPECT_EQ(c.name, "2024");
  EXPECT_EQ(c.seed, 42u);
  EXPECT_TRUE(c.time.force_dt);
  EXPECT_EQ(c.drive.gravity[2], -1e-3);
  // Quoted TOML string; a path as a bare word.
  c = parse_config(
      text, "o.toml",
      {"contact.damping=\"lammps\"", "prepare.mode=file", "prepare.packing=/data/pack.h5", "name=\"with spaces\""});
  EXPECT_EQ(c.contact.damping, tremor::Damping::lammps);
  EXPECT_EQ(c.prepare.mode, tremor::PrepareMode::file);
  EXPECT_EQ(c.prepare.packing, "/data/pack.h5");
  EXPECT_EQ(c.name, "with spaces");
  // The last --set of a key wins; an override can remove a conflict in the file.
  c = parse_config("[drive]\nwall_speed = 0.01\n", "o.toml",
                   {"drive.wall_speed=0.02", "drive.wall_speed=0", "drive.inertial_number=0.01"});
  EXPECT_EQ(c.drive.wall_speed, 0.0);
  EXPECT_EQ(c.drive.inertial_number, 0.01);
  // The message says which --set was wrong.
  const std::string msg = error_of(kShear, {"grains.cnt=5"});
  EXPECT_NE(msg.find("--set grains.cnt=5"), std::string::npos) << msg;
}

TEST(Config, ToTomlRoundTrip) {
  // Awkward values: shortest round-trip doubles, escapes, non-default everything.
  const Config c = parse_config(
      "seed = 9007199254740993\nname = \"a \\\"quoted\\\" name\\nwith\\ttabs \\\\ ü\"\n"
      "[grains]\ncount = 777\ndistribution = \"bidisperse\"\ndiameter_small = 0.9\n"
      "diameter_large = 1.1000000000000001\nfraction_large = 0.30000000000000004\n"
      "density = 2.5\n"
      "[contact]\nkn = 3\ndamping = \"lammps\"\ngamma_n = 0.845\nfriction = 0.1\n"
      "kt_over_kn = 0.2857142857142857\n"
      "[cell]\nL = 7\n[walls]\nspacing = 0.5\njitter = 0.1\ndiameter = 0.5\n"
      "[drive]\npressure = 1e-5\nwall_speed = 3.3333333333333335e-3\nfrequency = 1e-3\n"
      "amplitude = 0.05\ngravity = [0.0, -0.0, -1e-300]\n"
      "[time]\ndt_over_tc = 0.01\nstrain = 0.1\n"
      "[prepare]\ninitial_fraction = 0.25\ndrag = 0.001\nmax_steps = 123456789012\n"
      "[neighbor]\nskin = 0.4\n[output]\nthermo_every = 17\nprogress_interval = 0\ncheckpoint_every = 0\n"
      "[sample]\nevery = 250\nlayer_thickness = 0.30000000000000004\nlayer_offset = 0.1\n",
      "rt.toml");
  const std::string text = tremor::to_toml(c);
  const Config back = parse_config(text, "to_toml");
  expect_same(back, c);
  EXPECT_EQ(tremor::to_toml(back), text);
  // Defaults too (with a shear), and every key is present.
  const Config d = parse_config(kShear, "min.toml");
  const std::string dt = tremor::to_toml(d);
  expect_same(parse_config(dt, "to_toml"), d);
  EXPECT_EQ(tremor::to_toml(parse_config(dt, "to_toml")), dt);
  for (const char* key : {"seed =",
                          "name =",
                          "[grains]",
                          "count =",
                          "[contact]",
                          "gamma_n =",
                          "[cell]",
                          "L =",
                          "[walls]",
                          "top_mass =",
                          "[drive]",
                          "gravity =",
                          "[time]",
                          "force_dt =",
                          "[prepare]",
                          "packing =",
                          "[neighbor]",
                          "skin =",
                          "[output]",
                          "progress_interval =",
                          "checkpoint_every =",
                          "[sample]",
                          "every =",
                          "layer_thickness ="}) {
    EXPECT_NE(dt.find(key), std::string::npos) << key;
  }
  // Floats stay floats.
  EXPECT_NE(dt.find("L = 10.0\n"), std::string::npos) << dt;
}

TEST(Config, DescribeDerived) {
  const Config c = parse_config(kShear + "gamma = 10\namplitude = 0.1\n", "vib.toml");
  const std::string text = tremor::describe_derived(c);
  for (const char* name : {"p ", "t_p", "v ", "I_wall", "A ", "f ", "Gamma", "H estimate", "t_c,min", "dt ",
                           "dt / t_c,min", "shear steps", "M_top", "wall grains"}) {
    EXPECT_NE(text.find(name), std::string::npos) << name << "\n" << text;
  }
  EXPECT_NE(text.find("0.02 "), std::string::npos) << text;  // dt / t_c,min
}

TEST(Config, InputFilesLoad) {
  const std::string dir = std::string(TREMOR_SOURCE_DIR) + "/inputs/";
  const Config quick = tremor::load_config(dir + "quick.toml");
  EXPECT_EQ(quick.grains.count, 500);
  EXPECT_EQ(quick.cell.L, 7.0);
  EXPECT_GT(quick.derived.frequency, 0);
  EXPECT_GT(quick.derived.shear_steps, 0);

  const Config novib = tremor::load_config(dir + "paper_novib.toml");
  EXPECT_EQ(novib.grains.count, 1100);
  EXPECT_EQ(novib.cell.L, 10.0);
  EXPECT_EQ(novib.drive.pressure, 1e-4);
  EXPECT_EQ(novib.drive.inertial_number, 1e-3);
  EXPECT_EQ(novib.contact.friction, 0.5);
  EXPECT_EQ(novib.contact.restitution, 0.5);
  EXPECT_EQ(novib.time.strain, 8.0);
  EXPECT_EQ(novib.derived.frequency, 0);

  const Config vib = tremor::load_config(dir + "paper_gamma10.toml");
  EXPECT_EQ(vib.drive.gamma, 10.0);
  EXPECT_EQ(vib.drive.amplitude, 0.1);
  expect_near_rel(vib.derived.frequency, std::sqrt(10 * 1e-4 / 0.1) / (2 * kPi));
  EXPECT_EQ(vib.grains.count, novib.grains.count);
  EXPECT_EQ(vib.derived.dt, novib.derived.dt);
  EXPECT_EQ(vib.derived.shear_steps, novib.derived.shear_steps);

  // Overrides on a file.
  const Config o = tremor::load_config(dir + "quick.toml", {"drive.gamma=0", "drive.amplitude=0"});
  EXPECT_EQ(o.derived.frequency, 0);
}

}  // namespace

TEST(ConfigWarnings, StroboscopicSamplingIsFlagged) {
  // quick.toml: f = 0.039, dt = 0.0236, a period is 1088.9 steps.
  const std::string path = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  const tremor::Config fine = tremor::load_config(path, {"sample.every=97"});
  EXPECT_TRUE(tremor::config_warnings(fine).empty());
  const tremor::Config strobe = tremor::load_config(path, {"sample.every=2178", "time.strain=0.3"});
  const auto w = tremor::config_warnings(strobe);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("sample.every"), std::string::npos);
  EXPECT_NE(tremor::describe_derived(strobe).find("warning: sample.every"), std::string::npos);
  const tremor::Config still = tremor::load_config(path, {"sample.every=2178", "drive.gamma=0", "drive.amplitude=0"});
  EXPECT_TRUE(tremor::config_warnings(still).empty());
}

TEST(ConfigWarnings, HighPressureNearTheOverlapLimitIsFlagged) {
  const std::string path = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  EXPECT_TRUE(tremor::config_warnings(tremor::load_config(path, {"drive.pressure=1e-3"})).empty());
  const auto w = tremor::config_warnings(tremor::load_config(path, {"drive.pressure=1e-2"}));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("check.max_overlap"), std::string::npos) << w[0];
  EXPECT_TRUE(
      tremor::config_warnings(tremor::load_config(path, {"drive.pressure=1e-2", "check.max_overlap=0.3"})).empty());
  EXPECT_TRUE(
      tremor::config_warnings(tremor::load_config(path, {"drive.pressure=1e-2", "check.enabled=false"})).empty());
}

TEST(Config, CheckSectionKeysAreValidated) {
  const std::string path = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  const tremor::Config c = tremor::load_config(path, {});
  EXPECT_TRUE(c.check.enabled);
  EXPECT_EQ(c.check.max_overlap, 0.1);
  EXPECT_EQ(c.check.ke_jump, 100.0);
  for (const auto& [set, key] :
       std::vector<std::pair<std::string, std::string>>{{"check.max_overlap=0", "check.max_overlap"},
                                                        {"check.max_overlap=1.5", "check.max_overlap"},
                                                        {"check.ke_jump=1", "check.ke_jump"},
                                                        {"check.gap_min=1", "check.gap_min"},
                                                        {"check.gap_max=0.9", "check.gap_max"},
                                                        {"check.every=-1", "check.every"},
                                                        {"check.enabled=3", "check.enabled"},
                                                        {"check.max_overlapp=0.2", "check.max_overlapp"}}) {
    try {
      tremor::load_config(path, {set});
      ADD_FAILURE() << set << " was accepted";
    } catch (const tremor::ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << set << ": " << e.what();
    }
  }
}

namespace tremor {
namespace {

// Which points can share one Ensemble (the batches' ensemble layout, docs/batch.md).
TEST(EnsembleMismatch, NamesTheKeyThatKeepsAPointOut) {
  const std::string quick = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
  const Config a = load_config(quick, {"neighbor.sort_every=0"});
  EXPECT_EQ(ensemble_mismatch(a, a), "");
  EXPECT_EQ(ensemble_mismatch(a, load_config(quick, {"neighbor.sort_every=0", "seed=2", "drive.gamma=10"})), "");
  EXPECT_NE(ensemble_mismatch(a, load_config(quick, {})).find("neighbor.sort_every = "), std::string::npos);
  EXPECT_NE(ensemble_mismatch(a, load_config(quick, {"neighbor.sort_every=0", "cell.L=6.0"})).find("cell.L = 6"),
            std::string::npos);
  EXPECT_NE(ensemble_mismatch(a, load_config(quick, {"neighbor.sort_every=0", "contact.damping=lammps"}))
                .find("contact.damping"),
            std::string::npos);
  EXPECT_NE(ensemble_mismatch(a, load_config(quick, {"neighbor.sort_every=0", "neighbor.skin=0.3"}))
                .find("neighbor.skin = 0.3"),
            std::string::npos);
  EXPECT_NE(ensemble_mismatch(a, load_config(quick, {"neighbor.sort_every=0", "neighbor.near_skin=0.0"}))
                .find("neighbor.near_skin = 0,"),
            std::string::npos);
}

}  // namespace
}  // namespace tremor

// A scene stored by an earlier Tremor (run.h5's /parameters/toml) is read as the current
// keys would hold it: check.every = 0 ("at output events only", before it had to be >= 1)
// reads as the default, which a scene file given to `tremor run` may not say.
TEST(StoredScene, CheckEveryZeroOfAnEarlierTremorReadsAsTheDefault) {
  const std::string stored = tremor::to_toml(parse_config(kShear, "min.toml"));
  const std::string key = "\nevery = " + std::to_string(Config{}.check.every) + "\n";
  const std::size_t at = stored.find(key, stored.find("[check]"));
  ASSERT_NE(at, std::string::npos);
  std::string old = stored;
  old.replace(at, key.size(), "\nevery = 0\n");
  EXPECT_NE(error_of(old).find("check.every = 0"), std::string::npos);
  const Config read = tremor::parse_stored_config(old, "run.h5:/parameters/toml");
  EXPECT_EQ(read.check.every, Config{}.check.every);
  EXPECT_EQ(tremor::to_toml(read), stored);
  // Every other value is held to the current ranges.
  std::string bad = old;
  bad.replace(bad.find("\nmax_overlap = "), 15, "\nmax_overlap = -");
  EXPECT_THROW(tremor::parse_stored_config(bad, "run.h5:/parameters/toml"), ConfigError);
}
