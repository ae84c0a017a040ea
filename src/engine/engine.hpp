#pragma once
// Run phases of `tremor run`: build the scene, prepare (compress under p with drag),
// shear and vibrate, write thermo to DIR/run.h5 and print progress.
#include <string>

#include "src/config/config.hpp"

namespace tremor {

struct RunOptions {
  std::string out_dir = "out";   // --out DIR
  bool quiet = false;            // no progress lines
};

// Runs the scene; returns the process exit status (0 on success). Throws ConfigError or
// std::runtime_error with a message for the user.
int run_scene(const Config& config, const RunOptions& options);

}  // namespace tremor
