#pragma once
// A packing a run starts from, read from a file (prepare.packing, or a checkpoint's): read,
// checked against the scene and for its health, and its saved state restored into the
// system after the first force evaluation.
#include <string>

#include "src/config/config.hpp"
#include "src/engine/run_system.hpp"
#include "src/io/packing_file.hpp"

namespace tremor {

class RunMessages;  // src/engine/run_messages.hpp

// prepare.packing read; errors name the key.
PackingData read_prepared_packing(const Config& config);

// The packing must be one of the scene the config describes (L, grain counts, density,
// diameters); `what` names its source in messages ("prepare.packing = FILE"). Throws
// std::runtime_error.
void check_packing_matches(const Config& config, const PackingData& packing, const std::string& what);

// After the first force evaluation of a system built from a saved packing (prepare.mode =
// "file", or a checkpoint; packing_scene with shear_params, so that it takes the steps the
// saved one would have): its contact history, forces and walls as saved; pairs of the saved
// history that are not neighbours are a warning of the run.
void restore_packing(RunSystem& system, const PackingData& packing, const std::string& what, RunMessages& messages);

// A packing read from a file must pass the health check before it is run: no non-finite
// values, duplicate grains or overlaps above check.max_overlap. Throws std::runtime_error.
void check_loaded_state(RunSystem& sys, const Config& config, const std::string& what);

}  // namespace tremor
