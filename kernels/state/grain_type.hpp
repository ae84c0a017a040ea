#pragma once
// The kinds of grain (no Kokkos: host descriptions of scenes and packings use it too).

namespace tremor {

// Values give the storage order within a system: bottom wall, top wall, free grains.
enum GrainType : int { bottom_wall_grain = 0, top_wall_grain = 1, free_grain = 2 };

}  // namespace tremor
