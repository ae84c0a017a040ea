#pragma once
// packing.h5: a prepared granular packing (grains, walls, contact history), written after
// the preparation phase of `tremor run` and read back by prepare.mode = "file". Layout in
// docs/output.md ("packing.h5"):
//   /            attributes format = "tremor-packing", format_version = 1, L, density,
//                top_mass, tremor_version
//   /grains/     id, type, radius, mass, position, velocity, omega, force, torque
//   /walls       one float64 attribute per WallState field
//   /contacts/   pair [m][2] (permanent ids, first < second), shear [m][3]
// A simulation restored from the file (packing_scene, Simulation::set_contact_history,
// restore_packing_forces of src/engine/state_transfer.hpp) takes the same next steps, bit for bit, as the one that was
// saved, provided that one's neighbour list was rebuilt just before it was saved.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/state/system_params.hpp"
#include "src/scene/scene.hpp"

namespace tremor {

// Tangential history of one pair of grains, by permanent ids: that of id_a relative to
// id_b (ContactList::shear of the pair (first, second) with first = id_a).
struct ContactHistoryEntry {
  int id_a = 0;  // the lower id
  int id_b = 0;
  double shear[3] = {0, 0, 0};
};

struct PackingData {
  double L = 0;                   // periodic side in x and y
  double density = 1.0;           // grain density the masses were computed with
  double top_mass = 0;            // M_top of the run that wrote the file
  std::vector<HostGrain> grains;  // bottom wall, top wall, free (types in this order)
  std::vector<int> ids;           // permanent id of each grain (unique)
  // Force and torque on each grain at the saved instant (the last evaluation, which the
  // next step's first half-kick and velocity prediction use).
  std::vector<std::array<double, 3>> force;
  std::vector<std::array<double, 3>> torque;
  WallState walls;                            // every field, forces included
  std::vector<ContactHistoryEntry> contacts;  // id_a < id_b, both in `ids`
  std::string tremor_version;                 // of the program that wrote the file; set by read_packing
  // The run that wrote it (packing.h5, final.h5 and a checkpoint's /packing; empty for a
  // packing written otherwise, or by format_version 1): checkpoint.h5's run_id and scene_hash.
  std::string run_id;
  std::string scene_hash;
  std::int64_t format_version = 2;  // set by read_packing: 1 = written without checksums
};

// Writes `path` atomically (to path + ".tmp", then renamed over `path`). Throws
// std::runtime_error naming the file if the data are inconsistent or writing fails.
void write_packing(const std::string& path, const PackingData& packing);

// Reads and validates a packing file. Throws std::runtime_error naming the file and the
// problem: not an HDF5 file, missing object, wrong format or version, inconsistent
// shapes, non-finite values, non-positive radius or mass, grain types out of order,
// duplicate ids, contact pairs with unknown or unordered ids.
PackingData read_packing(const std::string& path);

// The same layout in a group of another HDF5 file (checkpoint.h5 keeps one in /packing, its
// root attributes on the group): `file_id` is an open HDF5 file (an hid_t), `group` an
// absolute path below the root. write_packing_group validates the data and creates the
// group; read_packing_group reads and validates it. Both throw std::runtime_error naming
// the object and the problem (the caller names the file).
void write_packing_group(std::int64_t file_id, const std::string& group, const PackingData& packing);
PackingData read_packing_group(std::int64_t file_id, const std::string& group);

// The scene of a packing, grains in file order, with `params` (e.g. shear_params(config)).
// to_state() numbers grains by index, so grain k of the scene gets id k, not ids[k]:
// scene_contact_history() gives the history with those ids.
HostScene packing_scene(const PackingData& packing, const SystemParams& params);
std::vector<ContactHistoryEntry> scene_contact_history(const PackingData& packing);
// The order of PackingData::contacts: by id_a, then id_b.
bool contact_entry_less(const ContactHistoryEntry& a, const ContactHistoryEntry& b);

}  // namespace tremor
