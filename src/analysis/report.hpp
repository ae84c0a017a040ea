#pragma once
// Reports of `tremor analyze` (docs/analysis.md): RUN_DIR/analysis.h5, the table on
// stdout, the JSON object (--json) and the plot (--plot, scripts/plot_profiles.py).
#include <cstddef>
#include <cstdio>
#include <string>
#include <vector>

#include "src/analysis/profiles.hpp"

namespace tremor::analysis {

// Writes every profile with its errors, the fits, the diagnostics and the window to
// `path` (via `path`.tmp and a rename). Throws std::runtime_error naming the file.
void write_analysis_file(const Analysis& analysis, const std::string& path);

// The human-readable report (window, global numbers, the per-layer table, the paper's
// layers, the fits and the diagnostics).
std::string format_table(const Analysis& analysis);

// One JSON object (non-finite numbers as null).
std::string format_json(const Analysis& analysis);

// JSON helpers, exposed for the tests: a quoted, escaped string; a number or null.
std::string json_string(const std::string& text);
std::string json_number(double value);

// The plotting script: TREMOR_SOURCE_DIR/scripts (if defined at compile time), the source
// tree this file was compiled from, or next to the executable (.../plot_profiles.py,
// ../scripts/, ../share/tremor/). Empty if none exists.
std::string find_plot_script();
// The same search for any script of scripts/ (e.g. "plot_collapse.py").
std::string find_script(const std::string& file_name);

// Runs scripts/<script_name> (found by find_script) with /usr/bin/python3 and `arguments`,
// its output on stderr. Prints to `notes` "wrote <written>", or why there is no figure
// (no python, no script, numpy/h5py/matplotlib missing: the script's exit status 3), and
// returns 0; returns 1, with an error on stderr, when the script failed.
int run_plot_script(const std::string& script_name, const std::vector<std::string>& arguments,
                    const std::string& written, std::FILE* notes);

// `s` quoted for /bin/sh (single quotes; embedded quotes escaped).
std::string shell_quote(const std::string& s);

struct AnalyzeCommand {
  std::string run_dir;  // RUN_DIR (or a path to its run.h5)
  double from_strain = 1.0;
  std::size_t blocks = 10;
  bool json = false;
  bool plot = false;
};

// `tremor analyze`: reads RUN_DIR/run.h5, writes RUN_DIR/analysis.h5, prints the table
// (or the JSON object) and optionally draws RUN_DIR/profiles.png. Returns the exit
// status (0, or 1 if the plot script failed); throws on errors.
int analyze_command(const AnalyzeCommand& command);

}  // namespace tremor::analysis
