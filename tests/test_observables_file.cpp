// Layer observables: derive() against hand-computed values, layer_geometry() against its
// formula and the wall grains it must cover, /observables in run.h5 read back with the
// HDF5 C API (shapes, values, attributes), and the static-packing check of physics.md
// section 4: sigma_zz(z) = p in every bulk layer of a packing compressed under p.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/sample/layer_sampler.hpp"
#include "src/config/config.hpp"
#include "src/h5/appendable.hpp"
#include "src/h5/handle.hpp"
#include "src/io/observables_file.hpp"
#include "src/io/run_file.hpp"
#include "src/observables/layer_profile.hpp"
#include "src/observables/layout.hpp"
#include "tests/support/packings.hpp"
#include "tests/support/temp_dir.hpp"

namespace fs = std::filesystem;

namespace tremor {
namespace {

using namespace h5;
namespace lf = layer_fields;
namespace obs = observables;

constexpr std::size_t kQuantities = LayerProfile::quantity_count;

std::size_t quantity_index(const char* name) {
  for (std::size_t q = 0; q < kQuantities; ++q)
    if (std::string(obs::quantities[q].name) == name) return q;
  throw std::invalid_argument(name);
}

void expect_values(const LayerProfile& p, const char* name, int slot, const std::vector<double>& want) {
  const std::size_t q = quantity_index(name);
  ASSERT_EQ(static_cast<int>(want.size()), obs::quantities[q].components) << name;
  const double* got = p.at(q, slot);
  for (std::size_t c = 0; c < want.size(); ++c)
    EXPECT_NEAR(got[c], want[c], 1e-14 * std::max(1.0, std::fabs(want[c])))
        << name << " slot " << slot << " [" << c << "]";
}

// ---------------------------------------------------------------------------------------
// derive()

// Two layers (h = 0.5, area 4: V = 2) and the bulk (gap volume 8). Layer 0 holds two grains
// of masses 1 and 3 with velocities (1, 0, 2) and (-1, 2, 0); layer 1 is empty.
//   u = (1 (1, 0, 2) + 3 (-1, 2, 0)) / 4 = (-0.5, 1.5, 0.5)
//   dv1 = (1.5, -1.5, 1.5), dv2 = (-0.5, 0.5, -0.5)
//   sum dv dv   = (2.5, 2.5, 2.5, -2.5, 2.5, -2.5)      (xx yy zz xy xz yz)
//   sum m dv dv = (3, 3, 3, -3, 3, -3)
struct Synthetic {
  LayerGeometry geo;
  LayerSums sums;
};

Synthetic synthetic() {
  Synthetic s;
  s.geo.z0 = 0;
  s.geo.h = 0.5;
  s.geo.k_min = -1;
  s.geo.layers = 2;
  s.geo.area = 4;
  LayerSums& m = s.sums;
  m.layers = 2;
  m.grain1.assign(3 * lf::grain_pass1, 0.0);
  m.grain2.assign(3 * lf::grain_pass2, 0.0);
  m.pair1.assign(3 * lf::pair_pass1, 0.0);
  m.pair2.assign(3 * lf::pair_pass2, 0.0);
  for (int slot : {0, 2}) {  // the bulk holds the same two grains (and one more contact)
    double* g1 = &m.grain1[slot * lf::grain_pass1];
    g1[lf::count] = 2;
    g1[lf::mass] = 4;
    g1[lf::momentum + 0] = -2;
    g1[lf::momentum + 1] = 6;
    g1[lf::momentum + 2] = 2;
    g1[lf::solid_volume] = slot == 0 ? 0.5 : 2.0;
    double* g2 = &m.grain2[slot * lf::grain_pass2];
    const double dvdv[6] = {2.5, 2.5, 2.5, -2.5, 2.5, -2.5};
    for (int c = 0; c < 6; ++c) {
      g2[lf::dvdv + c] = dvdv[c];
      g2[lf::m_dvdv + c] = 1.2 * dvdv[c];
    }
    double* p1 = &m.pair1[slot * lf::pair_pass1];
    const double rF[9] = {0.2, 0.0, 0.4, 0.0, 0.6, 0.0, 0.4, 0.0, 1.0};
    for (int c = 0; c < 9; ++c) p1[lf::rF + c] = (slot == 0 ? 1.0 : 2.0) * rF[c];
    p1[lf::contact_ends] = slot == 0 ? 3 : 4;
    p1[lf::contacts] = slot == 0 ? 2 : 4;
    const double nn[6] = {1.0, 0.5, 0.5, 0.25, -0.25, 0.0};
    for (int c = 0; c < 6; ++c) p1[lf::nn + c] = (slot == 0 ? 1.0 : 2.0) * nn[c];
    double* p2 = &m.pair2[slot * lf::pair_pass2];
    for (int c = 0; c < 18; ++c) p2[c] = (slot == 0 ? 1.0 : -1.0) * 0.01 * (c + 1);
  }
  return s;
}

TEST(LayerObservables, DeriveHandComputed) {
  const Synthetic s = synthetic();
  const LayerProfile p = derive(s.sums, s.geo, BulkVolumes{8.0, 10.0});
  ASSERT_EQ(p.layers, 2);
  for (std::size_t q = 0; q < kQuantities; ++q)
    EXPECT_EQ(p.values(q).size(), 3u * static_cast<std::size_t>(obs::quantities[q].components))
        << obs::quantities[q].name;

  // Layer 0, V = 2.
  expect_values(p, "count", 0, {2});
  expect_values(p, "packing_fraction", 0, {0.25});
  expect_values(p, "coordination", 0, {1.5});
  expect_values(p, "velocity", 0, {-0.5, 1.5, 0.5});
  expect_values(p, "temperature", 0, {1.25, 1.25, 1.25, -1.25, 1.25, -1.25});
  expect_values(p, "stress_kinetic", 0, {1.5, 1.5, 1.5, -1.5, 1.5, -1.5});
  expect_values(p, "stress_contact", 0, {0.1, 0, 0.2, 0, 0.3, 0, 0.2, 0, 0.5});
  expect_values(p, "contacts", 0, {2});
  expect_values(p, "fabric_contact", 0, {0.5, 0.25, 0.25, 0.125, -0.125, 0});
  expect_values(p, "fabric_normal", 0, {0.01, 0.02, 0.03, 0.04, 0.05, 0.06});
  expect_values(p, "fabric_tangential_lammps", 0, {0.07, 0.08, 0.09, 0.10, 0.11, 0.12});
  expect_values(p, "fabric_tangential_vector", 0, {0.13, 0.14, 0.15, 0.16, 0.17, 0.18});

  // Layer 1 is empty: every quantity 0, none NaN.
  for (std::size_t q = 0; q < kQuantities; ++q)
    for (int c = 0; c < obs::quantities[q].components; ++c) EXPECT_EQ(p.at(q, 1)[c], 0.0) << obs::quantities[q].name;

  // Bulk: the gap volume 8 for the packing fraction, the wall-centre span 10 for stresses.
  expect_values(p, "count", 2, {2});
  expect_values(p, "packing_fraction", 2, {0.25});
  expect_values(p, "coordination", 2, {2});
  expect_values(p, "velocity", 2, {-0.5, 1.5, 0.5});
  expect_values(p, "temperature", 2, {1.25, 1.25, 1.25, -1.25, 1.25, -1.25});
  expect_values(p, "stress_kinetic", 2, {0.3, 0.3, 0.3, -0.3, 0.3, -0.3});
  expect_values(p, "stress_contact", 2, {0.04, 0, 0.08, 0, 0.12, 0, 0.08, 0, 0.2});
  expect_values(p, "contacts", 2, {4});
  expect_values(p, "fabric_contact", 2, {0.5, 0.25, 0.25, 0.125, -0.125, 0});
  expect_values(p, "fabric_normal", 2, {-0.01, -0.02, -0.03, -0.04, -0.05, -0.06});

  // Access by name is the same vector.
  EXPECT_EQ(&p.values("stress_contact"), &p.stress_contact);
  EXPECT_EQ(&p.values(quantity_index("fabric_tangential_vector")), &p.fabric_tangential_vector);
  EXPECT_THROW(p.values("pressure"), std::invalid_argument);
}

TEST(LayerObservables, DeriveEmptySystemGivesZeros) {
  Synthetic s = synthetic();
  for (auto* v : {&s.sums.grain1, &s.sums.grain2, &s.sums.pair1, &s.sums.pair2}) std::fill(v->begin(), v->end(), 0.0);
  const LayerProfile p = derive(s.sums, s.geo, BulkVolumes{8.0, 8.0});
  for (std::size_t q = 0; q < kQuantities; ++q)
    for (double v : p.values(q)) EXPECT_EQ(v, 0.0) << obs::quantities[q].name;
}

TEST(LayerObservables, DeriveRejectsInconsistentInput) {
  Synthetic s = synthetic();
  for (double bad : {0.0, -1.0, double(NAN)}) {
    EXPECT_THROW(derive(s.sums, s.geo, BulkVolumes{bad, 8.0}), std::invalid_argument);
    EXPECT_THROW(derive(s.sums, s.geo, BulkVolumes{8.0, bad}), std::invalid_argument);
  }
  LayerGeometry three = s.geo;
  three.layers = 3;
  EXPECT_THROW(derive(s.sums, three, BulkVolumes{8.0, 8.0}), std::invalid_argument);
  s.sums.pair2.pop_back();
  EXPECT_THROW(derive(s.sums, s.geo, BulkVolumes{8.0, 8.0}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------
// layer_geometry()

Config geometry_config(double h, double L = 6.0) {
  Config c;
  c.cell.L = L;
  c.walls.diameter = 1.0;
  c.sample.layer_thickness = h;
  return c;
}

TEST(LayerObservables, GeometryFormula) {
  WallState w;
  w.z_bottom_mean = -0.5;
  w.z_top = 7.3;
  // z0 = 0; k_min = floor((-0.5 - 0.3 - 0.5) / 0.8) - 1 = -3;
  // layers = ceil((7.3 + 0.5 + 2) / 0.8) - k_min = 13 + 3 = 16.
  const LayerGeometry g = layer_geometry(geometry_config(0.8), w, 0.3);
  EXPECT_EQ(g.z0, 0.0);
  EXPECT_EQ(g.h, 0.8);
  EXPECT_EQ(g.k_min, -3);
  EXPECT_EQ(g.layers, 16);
  EXPECT_EQ(g.area, 36.0);
  for (double h : {0.05, 0.37, 1.0, 2.5, 10.0})
    for (double A : {0.0, 0.05, 1.0})
      for (double zbm : {-0.5, 3.25, -20.0})
        for (double offset_fraction : {0.0, 0.5, 0.9}) {
          WallState ws;
          ws.z_bottom_mean = zbm;
          ws.z_top = zbm + 11.7;
          Config c = geometry_config(h);
          c.sample.layer_offset = offset_fraction * h;
          const LayerGeometry geo = layer_geometry(c, ws, A);
          SCOPED_TRACE("h " + std::to_string(h) + " A " + std::to_string(A) + " z_bm " + std::to_string(zbm) +
                       " offset " + std::to_string(c.sample.layer_offset));
          EXPECT_EQ(geo.offset, c.sample.layer_offset);
          EXPECT_DOUBLE_EQ(geo.z0, zbm + 0.5);
          // The lowest bottom-wall grain bottom is at least one layer above the first layer.
          EXPECT_LE(layer_lower(geo, 0), zbm - A - 0.5 - h + 1e-9);
          EXPECT_GT(layer_lower(geo, 1), zbm - A - 0.5 - 2 * h - 1e-9);
          // The top-wall grains' tops plus 2 d are inside, with less than one layer to spare.
          EXPECT_GE(layer_lower(geo, geo.layers), ws.z_top + 0.5 + 2.0 - 1e-9);
          EXPECT_LT(layer_lower(geo, geo.layers - 1), ws.z_top + 0.5 + 2.0);
          // Layer edges sit at z0 + offset + k h; the centres written to /observables/layers/z
          // are relative to z0, and a grain at a centre is in that layer.
          EXPECT_NEAR(layer_lower(geo, 0) - geo.z0, geo.offset + geo.k_min * h, 1e-9);
          for (int k : {0, 1, geo.layers - 1}) {
            EXPECT_NEAR(geo.centre(k), layer_lower(geo, k) + 0.5 * h - geo.z0, 1e-9);
            EXPECT_EQ(layer_index(geo, geo.z0 + geo.centre(k)), k);
          }
        }
  EXPECT_THROW(layer_geometry(geometry_config(0.0), w, 0.0), std::invalid_argument);
  EXPECT_THROW(layer_geometry(geometry_config(1.0, 0.0), w, 0.0), std::invalid_argument);
}

// Every touching pair's branch segment lies in [lower(0), lower(K)], for the packing as it
// is and with the bottom wall anywhere in [z_bm - A, z_bm + A]; the layered contact stress
// then sums to the bulk one.
TEST(LayerObservables, GeometryCoversWallContacts) {
  Simulation sim = testing::random_packing(4);
  const WallState w = sim.walls();
  for (double A : {0.0, 0.4}) {
    const Config c = geometry_config(0.8);
    const LayerGeometry geo = layer_geometry(c, w, A);
    const std::vector<HostGrain> g = download_grains(sim.state());
    const ContactList& list = sim.neighbors().contacts();
    auto first = Kokkos::create_mirror_view_and_copy(HostSpace(), list.first);
    auto second = Kokkos::create_mirror_view_and_copy(HostSpace(), list.second);
    int touching = 0, wall_contacts = 0;
    for (double shift : {-A, 0.0, A}) {
      for (int p = 0; p < list.pairs; ++p) {
        const HostGrain &a = g[first(p)], &b = g[second(p)];
        double d[3];
        for (int k = 0; k < 3; ++k) d[k] = a.position[k] - b.position[k];
        for (int k = 0; k < 2; ++k) d[k] -= 6.0 * std::round(d[k] / 6.0);
        if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= (a.radius + b.radius) * (a.radius + b.radius)) continue;
        auto z = [&](const HostGrain& e) { return e.position[2] + (e.type == bottom_wall_grain ? shift : 0.0); };
        const double lo = std::min(z(a), z(b)), hi = std::max(z(a), z(b));
        EXPECT_GE(lo, layer_lower(geo, 0)) << "pair " << p;
        EXPECT_LE(hi, layer_lower(geo, geo.layers)) << "pair " << p;
        if (shift == 0.0) {
          ++touching;
          if (a.type != free_grain || b.type != free_grain) ++wall_contacts;
        }
      }
    }
    EXPECT_GT(touching, 100);
    EXPECT_GT(wall_contacts, 20);
    LayerSampler sampler(geo);
    const LayerSums sums = sim.sample_layers(sampler);
    const BulkVolumes volumes = bulk_volumes(c, w);
    const LayerProfile prof = derive(sums, geo, volumes);
    EXPECT_NEAR(volumes.gap, 36.0 * (w.z_top - w.z_bottom - 1.0), 1e-12);
    const double V = volumes.span;
    EXPECT_NEAR(V, 36.0 * (w.z_top - w.z_bottom), 1e-12);
    for (int comp = 0; comp < 9; ++comp) {
      double layered = 0;
      for (int k = 0; k < geo.layers; ++k) layered += prof.at(quantity_index("stress_contact"), k)[comp] * geo.volume();
      const double bulk = prof.at(quantity_index("stress_contact"), geo.layers)[comp] * V;
      EXPECT_NEAR(layered, bulk, 1e-12 * std::fabs(sums.pair_pass1(geo.layers)[lf::rF + 8])) << comp;
    }
    // Every free grain has its centre in a layer.
    double counted = 0;
    for (int k = 0; k < geo.layers; ++k) counted += prof.count[static_cast<std::size_t>(k)];
    EXPECT_EQ(counted, static_cast<double>(sim.free_grains()));
    EXPECT_EQ(prof.count[static_cast<std::size_t>(geo.layers)], static_cast<double>(sim.free_grains()));
  }
}

// ---------------------------------------------------------------------------------------
// /observables in run.h5

using tremor::testing::TempDir;

RunFileInfo info() {
  RunFileInfo i;
  i.parameters_toml = "name = \"observables test\"\n";
  i.tremor_version = "0.1.0";
  i.kokkos_version = "3.4.1";
  i.backend = "OpenMP";
  i.threads = 1;
  return i;
}

// Read-side helpers (HDF5 C API).
H5File open_file(const std::string& path) {
  return h5_take<H5File>(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), "H5Fopen", path);
}

std::vector<hsize_t> shape_of(hid_t file, const std::string& name) {
  const auto ds = h5_take<H5Dataset>(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "H5Dopen2", name);
  const auto space = h5_take<H5Dataspace>(H5Dget_space(ds.get()), "H5Dget_space", name);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return dims;
}

bool has_type(hid_t file, const std::string& name, hid_t type) {
  const auto ds = h5_take<H5Dataset>(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "H5Dopen2", name);
  const auto t = h5_take<H5Datatype>(H5Dget_type(ds.get()), "H5Dget_type", name);
  return H5Tequal(t.get(), type) > 0;
}

template <class T>
std::vector<T> read_all(hid_t file, const std::string& name) {
  std::size_t n = 1;
  for (hsize_t d : shape_of(file, name)) n *= static_cast<std::size_t>(d);
  std::vector<T> out(n);
  const auto ds = h5_take<H5Dataset>(H5Dopen2(file, name.c_str(), H5P_DEFAULT), "H5Dopen2", name);
  if (n > 0)
    h5_check(H5Dread(ds.get(), H5Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), "H5Dread", name);
  return out;
}

// A unit is a fixed-length ASCII string (the H5MD units module), a description variable-length.
std::string string_attribute(hid_t owner, const char* name) {
  const auto attr = h5_take<H5Attribute>(H5Aopen(owner, name, H5P_DEFAULT), "H5Aopen", name);
  const auto type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", name);
  if (std::string(name) == "unit") {
    EXPECT_EQ(H5Tis_variable_str(type.get()), 0) << name;
    EXPECT_EQ(H5Tget_cset(type.get()), H5T_CSET_ASCII) << name;
    std::string out(H5Tget_size(type.get()), '\0');
    h5_check(H5Aread(attr.get(), type.get(), out.data()), "H5Aread", name);
    return out.substr(0, out.find('\0'));
  }
  EXPECT_TRUE(H5Tis_variable_str(type.get()) > 0) << name;
  char* text = nullptr;
  h5_check(H5Aread(attr.get(), type.get(), &text), "H5Aread", name);
  std::string out = text != nullptr ? text : "";
  H5free_memory(text);
  return out;
}

std::string dataset_string_attribute(hid_t file, const std::string& dataset, const char* name) {
  const auto ds = h5_take<H5Dataset>(H5Dopen2(file, dataset.c_str(), H5P_DEFAULT), "H5Dopen2", dataset);
  return string_attribute(ds.get(), name);
}

template <class T>
T numeric_attribute(hid_t owner, const char* name, hid_t file_type) {
  const auto attr = h5_take<H5Attribute>(H5Aopen(owner, name, H5P_DEFAULT), "H5Aopen", name);
  const auto type = h5_take<H5Datatype>(H5Aget_type(attr.get()), "H5Aget_type", name);
  EXPECT_TRUE(H5Tequal(type.get(), file_type) > 0) << name;
  T value{};
  h5_check(H5Aread(attr.get(), H5Types<T>::memory(), &value), "H5Aread", name);
  return value;
}

struct Samples {
  Config config;
  LayerGeometry geo;
  std::vector<SampleRecord> records;
};

// Three samples of a random packing, 25 steps apart.
Samples real_samples() {
  Samples s;
  s.config = geometry_config(0.8);
  Simulation sim = testing::random_packing(7);
  s.geo = layer_geometry(s.config, sim.walls(), 0.25);
  LayerSampler sampler(s.geo);
  for (int k = 0; k < 3; ++k) {
    if (k > 0) sim.advance(25);
    const WallState w = sim.walls();
    const LayerSums sums = sim.sample_layers(sampler);
    s.records.push_back(sample_record(sim.step(), w, derive(sums, s.geo, bulk_volumes(s.config, w))));
  }
  return s;
}

// Every dataset of /observables has `rows` rows and the values of `records`.
void expect_file_matches(const std::string& path, const ObservablesHeader& header,
                         const std::vector<SampleRecord>& records) {
  const H5File file = open_file(path);
  const hid_t f = file.get();
  const auto S = static_cast<hsize_t>(records.size());
  const int K = header.geometry.layers;
  const auto k = static_cast<hsize_t>(K);
  {
    const auto g = h5_take<H5Group>(H5Gopen2(f, obs::group, H5P_DEFAULT), "H5Gopen2", obs::group);
    EXPECT_EQ(numeric_attribute<std::int64_t>(g.get(), "every", H5T_STD_I64LE), header.every);
    EXPECT_EQ(numeric_attribute<double>(g.get(), "layer_thickness", H5T_IEEE_F64LE), header.geometry.h);
    EXPECT_EQ(numeric_attribute<double>(g.get(), "z0", H5T_IEEE_F64LE), header.geometry.z0);
    EXPECT_EQ(numeric_attribute<std::int64_t>(g.get(), "k_min", H5T_STD_I64LE), header.geometry.k_min);
    EXPECT_EQ(numeric_attribute<std::int64_t>(g.get(), "layers", H5T_STD_I64LE), K);
    EXPECT_EQ(numeric_attribute<double>(g.get(), "area", H5T_IEEE_F64LE), header.geometry.area);
  }
  // layers/z
  const std::string zname = std::string(obs::layers_group) + "/z";
  EXPECT_EQ(shape_of(f, zname), std::vector<hsize_t>{k});
  const std::vector<double> z = read_all<double>(f, zname);
  for (int i = 0; i < K && static_cast<std::size_t>(i) < z.size(); ++i)
    EXPECT_DOUBLE_EQ(z[static_cast<std::size_t>(i)],
                     header.geometry.offset + (header.geometry.k_min + i + 0.5) * header.geometry.h);
  EXPECT_EQ(dataset_string_attribute(f, zname, "unit"), "d");

  // time, step, strain, walls/*
  struct Scalar {
    std::string name, unit;
    double (*get)(const SampleRecord&);
  };
  const Scalar scalars[] = {
      {"/samples/time", "tau", [](const SampleRecord& r) { return r.time; }},
      {"/samples/strain", "1", [](const SampleRecord& r) { return r.strain; }},
      {"/samples/walls/z_top", "d", [](const SampleRecord& r) { return r.z_top; }},
      {"/samples/walls/z_bottom", "d", [](const SampleRecord& r) { return r.z_bottom; }},
  };
  for (const Scalar& sc : scalars) {
    SCOPED_TRACE(sc.name);
    EXPECT_EQ(shape_of(f, sc.name), std::vector<hsize_t>{S});
    EXPECT_TRUE(has_type(f, sc.name, H5T_IEEE_F64LE));
    const std::vector<double> v = read_all<double>(f, sc.name);
    ASSERT_EQ(v.size(), records.size());
    for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], sc.get(records[i]));
    EXPECT_EQ(dataset_string_attribute(f, sc.name, "unit"), sc.unit);
    EXPECT_FALSE(dataset_string_attribute(f, sc.name, "description").empty());
  }
  {
    const std::string name = "/samples/step";
    EXPECT_EQ(shape_of(f, name), std::vector<hsize_t>{S});
    EXPECT_TRUE(has_type(f, name, H5T_STD_I64LE));
    const std::vector<std::int64_t> v = read_all<std::int64_t>(f, name);
    ASSERT_EQ(v.size(), records.size());
    for (std::size_t i = 0; i < v.size(); ++i) EXPECT_EQ(v[i], records[i].step);
    EXPECT_EQ(dataset_string_attribute(f, name, "unit"), "1");
    EXPECT_FALSE(dataset_string_attribute(f, name, "description").empty());
  }
  // /walls is the same group as /observables/walls, which links the sample time, step and
  // strain: one object under each name, with every row.
  {
    auto same = [&](const std::string& a, const std::string& b) {
#if H5_VERSION_GE(1, 12, 0)
      H5O_info2_t ia{}, ib{};
      EXPECT_GE(H5Oget_info_by_name3(f, a.c_str(), &ia, H5O_INFO_BASIC, H5P_DEFAULT), 0) << a;
      EXPECT_GE(H5Oget_info_by_name3(f, b.c_str(), &ib, H5O_INFO_BASIC, H5P_DEFAULT), 0) << b;
      int cmp = 1;
      EXPECT_GE(H5Otoken_cmp(f, &ia.token, &ib.token, &cmp), 0);
      return cmp == 0;
#else
      H5O_info_t ia{}, ib{};
      EXPECT_GE(H5Oget_info_by_name2(f, a.c_str(), &ia, H5O_INFO_BASIC, H5P_DEFAULT), 0) << a;
      EXPECT_GE(H5Oget_info_by_name2(f, b.c_str(), &ib, H5O_INFO_BASIC, H5P_DEFAULT), 0) << b;
      return ia.fileno == ib.fileno && ia.addr == ib.addr;
#endif
    };
    EXPECT_TRUE(same(obs::walls_alias, obs::walls_group));
    for (const char* series : {"time", "step", "strain"}) {
      EXPECT_TRUE(same(std::string(obs::walls_alias) + "/" + series, std::string(obs::group) + "/" + series));
      EXPECT_EQ(shape_of(f, std::string(obs::walls_alias) + "/" + series), std::vector<hsize_t>{S}) << series;
    }
    EXPECT_EQ(read_all<double>(f, "/walls/z_top"), read_all<double>(f, "/samples/walls/z_top"));
  }
  for (const char* which : {"force_top", "force_bottom"}) {
    const std::string name = std::string(obs::walls_group) + "/" + which;
    SCOPED_TRACE(name);
    EXPECT_EQ(shape_of(f, name), (std::vector<hsize_t>{S, 3}));
    const std::vector<double> v = read_all<double>(f, name);
    ASSERT_EQ(v.size(), 3 * records.size());
    for (std::size_t i = 0; i < records.size(); ++i)
      for (std::size_t a = 0; a < 3; ++a)
        EXPECT_EQ(v[3 * i + a],
                  std::string(which) == "force_top" ? records[i].force_top[a] : records[i].force_bottom[a]);
    EXPECT_EQ(dataset_string_attribute(f, name, "unit"), "kn d");
  }

  // layers/<quantity> [S][K](c) and bulk/<quantity> [S](c)
  for (std::size_t q = 0; q < kQuantities; ++q) {
    const obs::Quantity& quantity = obs::quantities[q];
    const auto c = static_cast<std::size_t>(quantity.components);
    const std::string lname = std::string(obs::layers_group) + "/" + quantity.name;
    const std::string bname = std::string(obs::bulk_group) + "/" + quantity.name;
    SCOPED_TRACE(quantity.name);
    std::vector<hsize_t> lshape{S, k}, bshape{S};
    if (c > 1) {
      lshape.push_back(c);
      bshape.push_back(c);
    }
    EXPECT_EQ(shape_of(f, lname), lshape);
    EXPECT_EQ(shape_of(f, bname), bshape);
    EXPECT_TRUE(has_type(f, lname, H5T_IEEE_F64LE));
    EXPECT_TRUE(has_type(f, bname, H5T_IEEE_F64LE));
    EXPECT_EQ(dataset_string_attribute(f, lname, "unit"), quantity.unit);
    EXPECT_EQ(dataset_string_attribute(f, lname, "description"), quantity.description);
    EXPECT_EQ(dataset_string_attribute(f, bname, "unit"), quantity.unit);
    EXPECT_NE(dataset_string_attribute(f, bname, "description").find(quantity.description), std::string::npos);
    const std::vector<double> lv = read_all<double>(f, lname);
    const std::vector<double> bv = read_all<double>(f, bname);
    ASSERT_EQ(lv.size(), records.size() * static_cast<std::size_t>(K) * c);
    ASSERT_EQ(bv.size(), records.size() * c);
    for (std::size_t i = 0; i < records.size(); ++i) {
      const std::vector<double>& want = records[i].profile.values(q);
      for (std::size_t j = 0; j < static_cast<std::size_t>(K) * c; ++j)
        ASSERT_EQ(lv[i * static_cast<std::size_t>(K) * c + j], want[j]) << "sample " << i << " value " << j;
      for (std::size_t j = 0; j < c; ++j)
        ASSERT_EQ(bv[i * c + j], want[static_cast<std::size_t>(K) * c + j]) << "sample " << i << " bulk " << j;
    }
  }
}

TEST(ObservablesFile, ThreeRealSamplesReadBack) {
  const Samples s = real_samples();
  // The samples are physical: grains in the layers, contacts, finite values.
  const LayerProfile& p0 = s.records[0].profile;
  EXPECT_EQ(p0.count[static_cast<std::size_t>(s.geo.layers)], 252.0);
  EXPECT_GT(p0.contacts[static_cast<std::size_t>(s.geo.layers)], 100.0);
  for (const SampleRecord& r : s.records)
    for (std::size_t q = 0; q < kQuantities; ++q)
      for (double v : r.profile.values(q)) ASSERT_TRUE(std::isfinite(v)) << obs::quantities[q].name;
  EXPECT_LT(s.records[0].step, s.records[1].step);

  TempDir dir("tremor_test_observables");
  const std::string path = dir.file("run.h5");
  const ObservablesHeader header{25, s.geo};
  {
    RunFile file(path, info());
    EXPECT_EQ(file.observables(), nullptr);
    ObservablesWriter& w = file.create_observables(header);
    EXPECT_EQ(file.observables(), &w);
    EXPECT_THROW(file.create_observables(header), std::logic_error);
    for (const SampleRecord& r : s.records) w.append(r);
    EXPECT_EQ(w.samples(), 3);
    // A profile of another geometry is refused, and leaves the file as it was.
    SampleRecord wrong = s.records[0];
    wrong.profile.layers += 1;
    EXPECT_THROW(w.append(wrong), std::invalid_argument);
    wrong = s.records[0];
    wrong.profile.velocity.pop_back();
    EXPECT_THROW(w.append(wrong), std::invalid_argument);
    EXPECT_EQ(w.samples(), 3);
  }  // closing the RunFile writes the buffered samples
  expect_file_matches(path, header, s.records);
}

TEST(ObservablesFile, FlushOfTheRunFileWritesSamples) {
  const Samples s = real_samples();
  TempDir dir("tremor_test_observables");
  const std::string path = dir.file("run.h5");
  const std::string copy = dir.file("copy.h5");
  const ObservablesHeader header{10, s.geo};
  RunFile file(path, info());
  ObservablesWriter& w = file.create_observables(header);
  w.append(s.records[0]);
  w.append(s.records[1]);
  file.flush();
  fs::copy_file(path, copy);  // what another process reads from disk after the flush
  expect_file_matches(copy, header, {s.records[0], s.records[1]});
  w.append(s.records[2]);
  w.flush();
  file.flush();
  fs::remove(copy);
  fs::copy_file(path, copy);
  expect_file_matches(copy, header, s.records);
}

TEST(ObservablesFile, ZeroSamples) {
  TempDir dir("tremor_test_observables");
  const std::string path = dir.file("run.h5");
  LayerGeometry geo;
  geo.z0 = 0.5;
  geo.h = 1.0;
  geo.k_min = -3;
  geo.layers = 14;
  geo.area = 49;
  const ObservablesHeader header{1000, geo};
  {
    RunFile file(path, info());
    file.create_observables(header);
  }
  expect_file_matches(path, header, {});
}

TEST(ObservablesFile, StandaloneWriterOnAnOpenFile) {
  const Samples s = real_samples();
  TempDir dir("tremor_test_observables");
  const std::string path = dir.file("plain.h5");
  const ObservablesHeader header{5, s.geo};
  {
    H5File f = h5_take<H5File>(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "H5Fcreate", path);
    ObservablesWriter w(f.get(), path, header);
    for (const SampleRecord& r : s.records) w.append(r);
    w.close();
    EXPECT_THROW(w.append(s.records[0]), std::logic_error);
    h5_check(f.close(), "H5Fclose", path);
  }
  expect_file_matches(path, header, s.records);
}

// ---------------------------------------------------------------------------------------
// Static packing: sigma_zz = p in every bulk layer (physics.md section 4).

TEST(LayerObservables, StaticPackingCarriesThePressure) {
  const Config config = parse_config(
      "seed = 3\n"
      "[grains]\ncount = 360\n"
      "[cell]\nL = 6\n"
      "[drive]\npressure = 1e-3\n"
      "[time]\nstrain = 0\n"
      "[sample]\nlayer_thickness = 1.0\n",
      "static.toml");
  std::int64_t steps = 0;
  Simulation sim = testing::compressed_packing(config, 500, &steps);
  const WallState w = sim.walls();
  const LayerGeometry geo = layer_geometry(config, w, 0.0);
  LayerSampler sampler(geo);
  const LayerProfile prof = derive(sim.sample_layers(sampler), geo, bulk_volumes(config, w));
  const double p = config.derived.pressure;
  const double r_w = 0.5 * config.walls.diameter;
  const std::size_t sk = quantity_index("stress_kinetic"), sc = quantity_index("stress_contact");
  std::printf("static packing: %d free grains, %lld steps, gap %.3f d, p = %g\n", sim.free_grains(),
              static_cast<long long>(steps), w.z_top - w.z_bottom - config.walls.diameter, p);
  // Layers fully between the wall surfaces, less the first one next to each wall.
  std::vector<int> bulk;
  for (int k = 0; k < geo.layers; ++k)
    if (layer_lower(geo, k) >= w.z_bottom + r_w - 1e-9 && layer_lower(geo, k) + geo.h <= w.z_top - r_w + 1e-9)
      bulk.push_back(k);
  ASSERT_GE(bulk.size(), 4u);
  bulk.erase(bulk.begin());
  bulk.pop_back();
  for (int k = 0; k < geo.layers; ++k) {
    const double szz = prof.at(sk, k)[2] + prof.at(sc, k)[8];
    const bool in_bulk = std::find(bulk.begin(), bulk.end(), k) != bulk.end();
    std::printf("  layer %2d z %6.2f..%6.2f  count %4.0f  phi %.3f  sigma_zz/p %.5f%s\n", k,
                layer_lower(geo, k) - geo.z0, layer_lower(geo, k) + geo.h - geo.z0,
                prof.count[static_cast<std::size_t>(k)], prof.packing_fraction[static_cast<std::size_t>(k)], szz / p,
                in_bulk ? "  (bulk)" : "");
    if (in_bulk) {
      EXPECT_NEAR(szz / p, 1.0, 0.01) << "layer " << k;
    }
  }
  const double bulk_szz = prof.at(sk, geo.layers)[2] + prof.at(sc, geo.layers)[8];
  // The bulk stress is the whole-system virial over the wall-grain-centre span.
  std::printf("  bulk sigma_zz/p %.5f; top wall F_z/(p L^2) %.5f\n", bulk_szz / p, w.force_top[2] / (p * geo.area));
  EXPECT_NEAR(bulk_szz / p, 1.0, 0.01);
  EXPECT_NEAR(w.force_top[2] / (p * geo.area), 1.0, 0.01);
}

}  // namespace
}  // namespace tremor
