#pragma once
// The O(N^2) reference for the neighbour search: every pair (i < j, grain indices) with a
// free grain in it whose centres are closer than R_i + R_j + skin, minimum image in x and y.
#include <cmath>
#include <set>
#include <utility>
#include <vector>

#include "src/scene/scene.hpp"

namespace tremor::testing {

inline std::set<std::pair<int, int>> brute_force_pairs(const std::vector<HostGrain>& g, double L, double skin) {
  std::set<std::pair<int, int>> out;
  auto wrap = [L](double d) { return d - L * std::round(d / L); };
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = i + 1; j < g.size(); ++j) {
      if (g[i].type != free_grain && g[j].type != free_grain) continue;
      const double dx = wrap(g[i].position[0] - g[j].position[0]);
      const double dy = wrap(g[i].position[1] - g[j].position[1]);
      const double dz = g[i].position[2] - g[j].position[2];
      const double cut = g[i].radius + g[j].radius + skin;
      if (dx * dx + dy * dy + dz * dz < cut * cut) out.insert({static_cast<int>(i), static_cast<int>(j)});
    }
  return out;
}

}  // namespace tremor::testing
