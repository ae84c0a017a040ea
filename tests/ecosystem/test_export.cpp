// `tremor export` (src/io/export): the --frames selection, and both text formats written from
// a synthetic run.h5 (RunFile + ParticleSnapshotWriter, as `tremor run` writes it) and from
// final.h5, read back here value for value; the bad inputs, each refused with the file or
// option named. The files are read by ASE and LAMMPS themselves in test_export_readers.py.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/config/config.hpp"
#include "src/h5/handle.hpp"
#include "src/io/export.hpp"
#include "src/io/packing_file.hpp"
#include "src/io/particle_snapshots.hpp"
#include "src/io/run_file.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace tremor;
using tremor::io::ExportCommand;
using tremor::io::select_frames;
using tremor::testing::TempDir;

namespace {

const std::string kQuickScene = std::string(TREMOR_SOURCE_DIR) + "/inputs/quick.toml";
constexpr int kGrains = 6;
constexpr double kL = 7.0;
const std::int64_t kSteps[] = {0, 100, 200};
const double kTimes[] = {0.0, 0.75, 1.5};

int type_of(int id) { return id < 2 ? bottom_wall_grain : id < 4 ? top_wall_grain : free_grain; }

// Grain `id` of snapshot `s`: values that need all 17 digits to read back exactly.
HostGrain make_grain(int id, int s) {
  HostGrain g;
  const double i = id + 1.0 / 3.0, t = s + 1.0 / 7.0;
  g.position[0] = std::fmod(1.1 * i + 0.1 * t, kL);
  g.position[1] = std::fmod(0.7 * i, kL);
  g.position[2] = type_of(id) == bottom_wall_grain ? -0.1 : type_of(id) == top_wall_grain ? 9.0 + t / 10 : 1 + i;
  g.velocity[0] = t * i / 3;
  g.velocity[1] = -i / 11;
  g.velocity[2] = 1e-7 * t;
  if (type_of(id) == free_grain) {
    g.omega[0] = i / 9;
    g.omega[1] = -t / 13;
    g.omega[2] = 2.5e-3 * i * t;
  }
  g.radius = type_of(id) == free_grain ? 0.4 + id / 30.0 : 0.5;
  g.mass = 1.0;
  g.type = type_of(id);
  return g;
}

std::string scene_toml() { return to_toml(load_config(kQuickScene)); }

// RUN_DIR/run.h5 as `tremor run` writes it, with `snapshots` snapshots (0: /h5md only).
void write_run(const fs::path& dir, int snapshots) {
  fs::create_directories(dir);
  RunFileInfo info;
  info.parameters_toml = scene_toml();
  info.tremor_version = "0.1.0";
  info.kokkos_version = "3.4.1";
  info.backend = "OpenMP";
  RunFile run((dir / "run.h5").string(), info);
  ParticleSnapshotWriter writer(run.file_id(), "Test Author");
  for (int s = 0; s < snapshots; ++s) {
    std::vector<HostGrain> grains;
    std::vector<int> ids;
    for (int id = kGrains - 1; id >= 0; --id) {  // any order: the writer sorts by id
      grains.push_back(make_grain(id, s));
      ids.push_back(id);
    }
    writer.append(kSteps[s], kTimes[s], kL, -0.1, 9.0 + (s + 1.0 / 7.0) / 10, grains, ids);
  }
  writer.close();
}

void write_final(const fs::path& dir) {
  PackingData p;
  p.L = kL;
  p.top_mass = 2.0;
  for (int id = 0; id < kGrains; ++id) {
    p.grains.push_back(make_grain(id, 2));
    p.ids.push_back(id);
    p.force.push_back({0, 0, 0});
    p.torque.push_back({0, 0, 0});
  }
  p.walls.time = 12.5;
  p.walls.z_bottom = -0.1;
  p.walls.z_top = 9.2;
  write_packing((dir / "final.h5").string(), p);
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<double> numbers(const std::string& line) {
  std::istringstream in(line);
  std::vector<double> out;
  for (std::string word; in >> word;) out.push_back(std::strtod(word.c_str(), nullptr));
  return out;
}

std::string error_of(const ExportCommand& c) {
  try {
    io::export_run(c);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

// Checks one grain row against make_grain: extxyz columns are x y z r type id v w, LAMMPS
// id+1 type+1 r x y z v w.
void expect_row(const std::vector<double>& row, int id, int s, bool lammps) {
  const HostGrain g = make_grain(id, s);
  ASSERT_EQ(row.size(), 12u);
  const std::size_t x = lammps ? 3 : 0;
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(row[x + a], g.position[a]) << "grain " << id << " snapshot " << s;
    EXPECT_EQ(row[6 + a], g.velocity[a]);
    EXPECT_EQ(row[9 + a], g.omega[a]);
  }
  EXPECT_EQ(row[lammps ? 2 : 3], g.radius);
  EXPECT_EQ(row[lammps ? 1 : 4], g.type + (lammps ? 1 : 0));
  EXPECT_EQ(row[lammps ? 0 : 5], id + (lammps ? 1 : 0));
}

}  // namespace

TEST(ExportFrames, Selections) {
  using V = std::vector<std::size_t>;
  EXPECT_EQ(select_frames("all", 4), (V{0, 1, 2, 3}));
  EXPECT_EQ(select_frames("last", 4), (V{3}));
  EXPECT_EQ(select_frames("2", 4), (V{2}));
  EXPECT_EQ(select_frames("-1", 4), (V{3}));
  EXPECT_EQ(select_frames("::2", 5), (V{0, 2, 4}));
  EXPECT_EQ(select_frames("1:3", 5), (V{1, 2}));
  EXPECT_EQ(select_frames("1:", 3), (V{1, 2}));
  EXPECT_EQ(select_frames("-2:", 5), (V{3, 4}));
  EXPECT_EQ(select_frames(":-3", 5), (V{0, 1}));
  EXPECT_EQ(select_frames("0:100:3", 7), (V{0, 3, 6}));
  EXPECT_EQ(select_frames("last", 1), (V{0}));
}

TEST(ExportFrames, BadSelectionsAreRefusedWithTheText) {
  for (const char* bad : {"", "first", "1:2:0", "1:2:-1", "a:b", "1.5", "1:2:3:4"}) {
    try {
      select_frames(bad, 4);
      ADD_FAILURE() << "accepted --frames '" << bad << "'";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("--frames ") + bad), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(select_frames("4", 4), ConfigError);
  EXPECT_THROW(select_frames("-5", 4), ConfigError);
  EXPECT_THROW(select_frames("3:1", 4), ConfigError);  // empty
  EXPECT_THROW(select_frames("all", 0), ConfigError);
  EXPECT_THROW(select_frames("99999999999999999999", 4), ConfigError);
}

TEST(Export, ExtxyzFromSnapshotsValueForValue) {
  TempDir tmp("tremor_export");
  write_run(tmp.path(), 3);
  ExportCommand c;
  c.run_dir = tmp.path().string();
  c.format = "extxyz";
  c.frames = "1:";
  const io::ExportSummary s = io::export_run(c);
  EXPECT_EQ(s.out, (tmp.path() / "particles.xyz").string());
  EXPECT_EQ(s.frames, 2u);
  EXPECT_EQ(s.first_step, 100);
  EXPECT_EQ(s.last_step, 200);
  const std::vector<std::string> lines = lines_of(read_text(s.out));
  ASSERT_EQ(lines.size(), 2u * (kGrains + 2));
  for (int f = 0; f < 2; ++f) {
    const int snap = f + 1;
    const std::size_t head = static_cast<std::size_t>(f) * (kGrains + 2);
    EXPECT_EQ(lines[head], std::to_string(kGrains));
    const std::string& comment = lines[head + 1];
    EXPECT_NE(comment.find("pbc=\"T T F\""), std::string::npos) << comment;
    EXPECT_NE(comment.find("Step=" + std::to_string(kSteps[snap]) + " "), std::string::npos) << comment;
    EXPECT_NE(comment.find("Properties=pos:R:3:radius:R:1:type:I:1:id:I:1:velo:R:3:omega:R:3"), std::string::npos);
    // The cell spans the spheres in z, from the bottom wall's lowest surface.
    double z_low = 1e300, z_high = -1e300;
    for (int id = 0; id < kGrains; ++id) {
      const HostGrain g = make_grain(id, snap);
      z_low = std::min(z_low, g.position[2] - g.radius);
      z_high = std::max(z_high, g.position[2] + g.radius);
      expect_row(numbers(lines[head + 2 + id]), id, snap, false);
    }
    EXPECT_NE(comment.find("Origin=\"0 0 " + fmt::format("{}", z_low) + "\""), std::string::npos) << comment;
    EXPECT_NE(comment.find(fmt::format("Lattice=\"{} 0 0 0 {} 0 0 0 {}\"", kL, kL, z_high - z_low)), std::string::npos)
        << comment;
  }
}

TEST(Export, LammpsDumpFromSnapshotsValueForValue) {
  TempDir tmp("tremor_export");
  write_run(tmp.path(), 3);
  ExportCommand c;
  c.run_dir = (tmp.path() / "run.h5").string();  // the file itself also works
  c.format = "lammps-dump";
  c.out = tmp.file("out.dump");
  const io::ExportSummary s = io::export_run(c);
  EXPECT_EQ(s.frames, 3u);
  const std::vector<std::string> lines = lines_of(read_text(s.out));
  const std::size_t per_frame = 11 + kGrains;
  ASSERT_EQ(lines.size(), 3 * per_frame);
  for (int f = 0; f < 3; ++f) {
    const std::size_t h = static_cast<std::size_t>(f) * per_frame;
    EXPECT_EQ(lines[h], "ITEM: TIME");
    EXPECT_EQ(std::strtod(lines[h + 1].c_str(), nullptr), kTimes[f]);
    EXPECT_EQ(lines[h + 2], "ITEM: TIMESTEP");
    EXPECT_EQ(lines[h + 3], std::to_string(kSteps[f]));
    EXPECT_EQ(lines[h + 5], std::to_string(kGrains));
    EXPECT_EQ(lines[h + 6], "ITEM: BOX BOUNDS pp pp ff");
    EXPECT_EQ(numbers(lines[h + 7]), (std::vector<double>{0, kL}));
    EXPECT_EQ(numbers(lines[h + 8]), (std::vector<double>{0, kL}));
    EXPECT_EQ(lines[h + 10], "ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz");
    for (int id = 0; id < kGrains; ++id) expect_row(numbers(lines[h + 11 + id]), id, f, true);
  }
}

TEST(Export, FinalStateWhenTheRunHasNoSnapshots) {
  TempDir tmp("tremor_export");
  write_run(tmp.path(), 0);
  write_final(tmp.path());
  ExportCommand c;
  c.run_dir = tmp.path().string();
  c.format = "lammps-dump";
  const io::ExportSummary s = io::export_run(c);
  EXPECT_EQ(s.out, (tmp.path() / "particles.lammpstrj").string());
  EXPECT_EQ(s.frames, 1u);
  EXPECT_EQ(s.source, (tmp.path() / "final.h5").string());
  // The step of the final state is the run's last shear step, from the scene in run.h5.
  EXPECT_EQ(s.first_step, load_config(kQuickScene).derived.shear_steps);
  const std::vector<std::string> lines = lines_of(read_text(s.out));
  ASSERT_EQ(lines.size(), 11u + kGrains);
  EXPECT_EQ(std::strtod(lines[1].c_str(), nullptr), 12.5);
  for (int id = 0; id < kGrains; ++id) expect_row(numbers(lines[11 + id]), id, 2, true);
  c.frames = "1";
  EXPECT_NE(error_of(c).find("--frames 1: out of range"), std::string::npos) << error_of(c);
}

TEST(Export, BadInputIsRefusedNamingTheFile) {
  TempDir tmp("tremor_export");
  ExportCommand c;
  c.format = "extxyz";
  c.run_dir = tmp.file("missing");
  EXPECT_NE(error_of(c).find("no such run directory or file"), std::string::npos) << error_of(c);

  c.run_dir = tmp.path().string();  // empty directory
  EXPECT_NE(error_of(c).find("final.h5"), std::string::npos) << error_of(c);

  write_run(tmp.path(), 0);  // no snapshots and no final.h5 yet
  EXPECT_NE(error_of(c).find("output.snapshot_every = 0"), std::string::npos) << error_of(c);
  EXPECT_NE(error_of(c).find("has not finished"), std::string::npos) << error_of(c);

  c.format = "pdb";
  EXPECT_THROW(io::export_run(c), ConfigError);
  c.format = "extxyz";

  {  // a damaged final.h5
    std::ofstream out(tmp.path() / "final.h5");
    out << "not an HDF5 file\n";
  }
  EXPECT_NE(error_of(c).find("final.h5: not an HDF5 file"), std::string::npos) << error_of(c);

  // A non-finite value in a snapshot is refused with the dataset and the snapshot.
  TempDir nan_dir("tremor_export");
  write_run(nan_dir.path(), 2);
  {
    h5::disable_hdf5_error_printing();
    const hid_t file = H5Fopen((nan_dir.path() / "run.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    const hid_t ds = H5Dopen2(file, "/particles/all/velocity/value", H5P_DEFAULT);
    const hid_t space = H5Dget_space(ds);
    const hsize_t start[3] = {1, 2, 1}, count[3] = {1, 1, 1};
    H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
    const hsize_t one = 1;
    const hid_t memory = H5Screate_simple(1, &one, nullptr);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    EXPECT_GE(H5Dwrite(ds, H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, &nan), 0);
    H5Sclose(memory);
    H5Sclose(space);
    H5Dclose(ds);
    H5Fclose(file);
  }
  ExportCommand n;
  n.run_dir = nan_dir.path().string();
  n.format = "extxyz";
  n.frames = "0";
  EXPECT_NO_THROW(io::export_run(n));
  n.frames = "all";
  const std::string e = error_of(n);
  EXPECT_NE(e.find("/particles/all/velocity/value has the non-finite value nan"), std::string::npos) << e;
  EXPECT_NE(e.find("run.h5"), std::string::npos) << e;

  // An output that cannot be written: the error names it, and no file is left behind.
  n.frames = "0";
  n.out = (nan_dir.path() / "no" / "such" / "dir" / "x.xyz").string();
  EXPECT_NE(error_of(n).find(n.out), std::string::npos) << error_of(n);
  EXPECT_FALSE(fs::exists(n.out + ".tmp"));
}
