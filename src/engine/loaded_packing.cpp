#include "src/engine/loaded_packing.hpp"

#include <cmath>
#include <cstdint>
#include <stdexcept>

#include <fmt/format.h>

#include "kernels/constants.hpp"
#include "src/engine/health.hpp"
#include "src/engine/run_messages.hpp"

namespace tremor {

PackingData read_prepared_packing(const Config& config) {
  try {
    return read_packing(config.prepare.packing);  // a relative path is relative to the current directory
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(fmt::format("prepare.packing: {}", e.what()));
  }
}

void check_packing_matches(const Config& config, const PackingData& packing, const std::string& what) {
  const double L = config.cell.L;
  if (!(std::fabs(packing.L - L) <= 1e-12 * std::fabs(L)))
    throw std::runtime_error(fmt::format("{}: the packing has L = {}, the scene has cell.L = {}", what, packing.L, L));
  std::int64_t count[3] = {0, 0, 0};
  for (const HostGrain& g : packing.grains) ++count[g.type];
  if (count[free_grain] != config.grains.count)
    throw std::runtime_error(
        fmt::format("{}: the packing has {} free grains, the scene has "
                    "grains.count = {}",
                    what, count[free_grain], config.grains.count));
  const int per_wall = config.derived.wall_grains_per_wall;
  if (count[bottom_wall_grain] != per_wall || count[top_wall_grain] != per_wall)
    throw std::runtime_error(
        fmt::format("{}: the packing has {} bottom-wall and {} top-wall grains, "
                    "the scene has {} per wall ((cell.L / walls.spacing)^2)",
                    what, count[bottom_wall_grain], count[top_wall_grain], per_wall));
  // The grains themselves must be the scene's: its density, its size distribution, its wall
  // grains (the run and run.h5 take these from the scene, so a packing that contradicts
  // them would run silently as something else).
  const GrainsConfig& g = config.grains;
  const auto same = [](double a, double b) { return std::fabs(a - b) <= 1e-9 * std::fabs(b); };
  if (!same(packing.density, g.density))
    throw std::runtime_error(fmt::format("{}: the packing's grains have density {}, the scene has grains.density = {}",
                                         what, packing.density, g.density));
  for (std::size_t k = 0; k < packing.grains.size(); ++k) {
    const HostGrain& grain = packing.grains[k];
    const int id = k < packing.ids.size() ? packing.ids[k] : static_cast<int>(k);
    const double d = 2 * grain.radius;
    const double mass = g.density * 4.0 / 3.0 * pi * grain.radius * grain.radius * grain.radius;
    if (!same(grain.mass, mass))
      throw std::runtime_error(
          fmt::format("{}: grain id {} has mass {}, but its diameter {} and grains.density = {} "
                      "give {}",
                      what, id, grain.mass, d, g.density, mass));
    std::string expected;
    if (grain.type != free_grain) {
      if (!same(d, config.walls.diameter)) expected = fmt::format("walls.diameter = {}", config.walls.diameter);
    } else if (g.distribution == SizeDistribution::monodisperse) {
      if (!same(d, 1.0)) expected = "1 (grains.distribution = \"monodisperse\")";
    } else if (g.distribution == SizeDistribution::bidisperse) {
      if (!same(d, g.diameter_small) && !same(d, g.diameter_large))
        expected =
            fmt::format("grains.diameter_small = {} or grains.diameter_large = {}", g.diameter_small, g.diameter_large);
    } else if (!(d >= g.diameter_min * (1 - 1e-9) && d <= g.diameter_max * (1 + 1e-9))) {
      expected =
          fmt::format("in [grains.diameter_min, grains.diameter_max] = [{}, {}]", g.diameter_min, g.diameter_max);
    }
    if (!expected.empty())
      throw std::runtime_error(fmt::format("{}: {} grain id {} has diameter {}; the scene's are {}", what,
                                           grain.type == free_grain ? "free" : "wall", id, d, expected));
  }
}

void restore_packing(RunSystem& system, const PackingData& packing, const std::string& what, RunMessages& messages) {
  const std::size_t dropped = system.set_contact_history(scene_contact_history(packing));
  system.restore_packing_forces(packing);
  if (dropped > 0)
    messages.warning(fmt::format("{}: ignored the history of {} pairs that are not neighbours", what, dropped));
}

void check_loaded_state(RunSystem& sys, const Config& config, const std::string& what) {
  HealthMonitor health(config);
  if (!health.enabled()) return;
  const WallState w = sys.walls();
  health.start_phase("loading", w.z_top - w.z_bottom, false);
  if (const auto blowup = sys.check_health(health, 0, nullptr)) {
    std::string text = fmt::format("{}: the packing is not fit to run: {}", what, blowup->condition);
    for (std::size_t k = 0; k < blowup->grains.size() && k < 4; ++k)
      text += fmt::format("; grain id {} {}", blowup->grains[k].id, blowup->grains[k].reason);
    throw std::runtime_error(text);
  }
}

}  // namespace tremor
