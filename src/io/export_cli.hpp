#pragma once
// The `tremor export` subcommand's command line (CLI11), for src/cli/main.cpp.
#include <CLI/CLI.hpp>

#include "src/io/export.hpp"

namespace tremor::io {

// Adds `export` to `app`; the parsed options land in `command`.
inline CLI::App* add_export_subcommand(CLI::App& app, ExportCommand& command) {
  CLI::App* sub = app.add_subcommand(
      "export",
      "Write a run's particle snapshots (run.h5 /particles/all, else final.h5) as extended XYZ (ASE, OVITO) or "
      "a LAMMPS dump (LAMMPS read_dump, OVITO): positions, radius, type, id, velocity, omega and the box "
      "(docs/export.md)");
  sub->add_option("run_dir", command.run_dir, "Run directory (or its run.h5 or final.h5)")
      ->required()
      ->type_name("RUN_DIR");
  sub->add_option("--format", command.format,
                  "extxyz: one XYZ frame per snapshot with Lattice, Origin and pbc; lammps-dump: a LAMMPS text "
                  "dump (ids and types from 1: 1 bottom wall, 2 top wall, 3 free); required unless --contacts")
      ->type_name("extxyz|lammps-dump")
      ->check(CLI::IsMember({"extxyz", "lammps-dump"}));
  sub->add_flag("--contacts", command.contacts,
                "Write the contact frames (output.contacts_every) instead, as a LAMMPS dump local file: per contact "
                "the two ids, the normal and tangential force, the branch vector and the overlap; default file "
                "RUN_DIR/contacts.dump");
  sub->add_option("--frames", command.frames,
                  "Snapshots to write: all, last, N, or N:M:K as a Python slice (0-based, M excluded, negative "
                  "from the end, e.g. ::10 or -5:)")
      ->type_name("all|last|N:M:K")
      ->capture_default_str();
  sub->add_option("--out,-o", command.out,
                  "Output file; default RUN_DIR/particles.xyz (extxyz) or RUN_DIR/particles.lammpstrj (lammps-dump)")
      ->type_name("FILE");
  return sub;
}

}  // namespace tremor::io
