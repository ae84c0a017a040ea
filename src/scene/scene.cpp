#include "src/scene/scene.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "kernels/constants.hpp"
#include "kernels/contact/hooke_params.hpp"

namespace tremor {

namespace {

std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

// Uniform hash grid on the host, for the insertion's overlap test.
class InsertionGrid {
 public:
  InsertionGrid(double L, double z_lo, double z_hi, double cell) : L_(L), z_lo_(z_lo) {
    n_ = std::max(1, static_cast<int>(L / cell));
    nz_ = std::max(1, static_cast<int>((z_hi - z_lo) / cell) + 1);
    h_ = L / n_;
    hz_ = cell;
    cells_.resize(static_cast<std::size_t>(n_) * n_ * nz_);
  }
  void add(int index, const double* x) { cells_[cell_of(x)].push_back(index); }
  template <class F>
  bool any_near(const double* x, const F& overlaps) const {
    const int ix = coord(x[0] / h_, n_), iy = coord(x[1] / h_, n_), iz = coord((x[2] - z_lo_) / hz_, nz_);
    const int sx = n_ >= 3 ? 1 : 0;
    for (int dz = -1; dz <= 1; ++dz) {
      const int jz = iz + dz;
      if (jz < 0 || jz >= nz_) continue;
      for (int dy = -sx; dy <= sx; ++dy)
        for (int dx = -sx; dx <= sx; ++dx) {
          const int jx = (ix + dx + n_) % n_, jy = (iy + dy + n_) % n_;
          for (int j : cells_[jx + n_ * (jy + n_ * jz)])
            if (overlaps(j)) return true;
        }
    }
    return false;
  }

 private:
  static int coord(double s, int n) { return std::clamp(static_cast<int>(std::floor(s)), 0, n - 1); }
  std::size_t cell_of(const double* x) const {
    return static_cast<std::size_t>(coord(x[0] / h_, n_) +
                                    n_ * (coord(x[1] / h_, n_) + n_ * coord((x[2] - z_lo_) / hz_, nz_)));
  }
  double L_, z_lo_, h_ = 1, hz_ = 1;
  int n_ = 1, nz_ = 1;
  std::vector<std::vector<int>> cells_;
};

double draw_diameter(const GrainsConfig& g, Random& rng) {
  switch (g.distribution) {
    case SizeDistribution::monodisperse:
      return 1.0;
    case SizeDistribution::bidisperse:
      return rng.uniform() < g.fraction_large ? g.diameter_large : g.diameter_small;
    case SizeDistribution::uniform:
      break;
  }
  return rng.uniform(g.diameter_min, g.diameter_max);
}

void add_wall(HostScene& scene, const Config& c, Random& rng, double z, int type) {
  const int n = static_cast<int>(std::lround(c.cell.L / c.walls.spacing));
  for (int iy = 0; iy < n; ++iy)
    for (int ix = 0; ix < n; ++ix) {
      HostGrain g;
      g.type = type;
      g.radius = 0.5 * c.walls.diameter;
      g.mass = sphere_mass(g.radius, c.grains.density);
      double px = (ix + 0.5) * c.walls.spacing + rng.uniform(-c.walls.jitter, c.walls.jitter);
      double py = (iy + 0.5) * c.walls.spacing + rng.uniform(-c.walls.jitter, c.walls.jitter);
      g.position[0] = px - c.cell.L * std::floor(px / c.cell.L);
      g.position[1] = py - c.cell.L * std::floor(py / c.cell.L);
      g.position[2] = z;
      scene.grains.push_back(g);
    }
}

}  // namespace

double sphere_mass(double radius, double density) { return density * 4.0 / 3.0 * pi * radius * radius * radius; }

Random::Random(std::uint64_t seed) {
  std::uint64_t x = seed;
  for (auto& s : s_) s = splitmix64(x);
}

std::uint64_t Random::next() {  // xoshiro256**
  const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const std::uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Random::uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
double Random::uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }

SystemParams shear_params(const Config& c) {
  SystemParams p;
  const auto& d = c.derived;
  p.L = c.cell.L;
  p.pressure = d.pressure;
  p.wall_speed = d.wall_speed;
  p.amplitude = d.amplitude;
  p.omega_vib = 2.0 * pi * d.frequency;
  p.top_mass = d.mass_top_wall;
  p.wall_diameter = c.walls.diameter;
  for (int a = 0; a < 3; ++a) p.gravity[a] = c.drive.gravity[a];
  p.drag = 0;
  p.dt = d.dt;
  p.contact.kn = c.contact.kn;
  p.contact.kt = c.contact.kn * c.contact.kt_over_kn;
  p.contact.damping =
      c.contact.damping == Damping::restitution ? restitution_damping(c.contact.restitution) : c.contact.gamma_n;
  p.contact.gammat_over_gamman = c.contact.gammat_over_gamman;
  p.contact.friction = c.contact.friction;
  return p;
}

HostScene build_scene(const Config& c) {
  HostScene scene;
  scene.density = c.grains.density;
  scene.params = shear_params(c);
  Random rng(c.seed);
  const double L = c.cell.L;
  const double wall_r = 0.5 * c.walls.diameter;

  std::vector<double> diameters(static_cast<std::size_t>(c.grains.count));
  double volume = 0, dmax = 0;
  for (double& dia : diameters) {
    dia = draw_diameter(c.grains, rng);
    volume += pi * dia * dia * dia / 6.0;
    dmax = std::max(dmax, dia);
  }
  // Bottom-wall grain centres at -wall_r, so z = 0 is the mean bottom-wall surface.
  const double z_bottom = -wall_r;
  const double z_lo = 0.0;
  double height = volume / (c.prepare.initial_fraction * L * L) + dmax;

  add_wall(scene, c, rng, z_bottom, bottom_wall_grain);
  const std::size_t top_first = scene.grains.size();
  add_wall(scene, c, rng, 0.0, top_wall_grain);  // z set below, once the height is known
  const std::size_t free_first = scene.grains.size();

  // Random sequential insertion, largest grains first so the small ones fill the gaps.
  std::vector<std::size_t> order(diameters.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return diameters[a] > diameters[b]; });
  std::vector<HostGrain> inserted(diameters.size());
  for (int attempt_height = 0;; ++attempt_height) {
    InsertionGrid grid(L, z_lo, z_lo + height, std::max(dmax, 1e-9));
    bool ok = true;
    for (std::size_t k = 0; k < order.size() && ok; ++k) {
      const std::size_t gi = order[k];
      HostGrain g;
      g.radius = 0.5 * diameters[gi];
      g.mass = sphere_mass(g.radius, c.grains.density);
      bool placed = false;
      for (int tries = 0; tries < 2000 && !placed; ++tries) {
        g.position[0] = rng.uniform(0, L);
        g.position[1] = rng.uniform(0, L);
        g.position[2] = rng.uniform(z_lo + g.radius, z_lo + height - g.radius);
        const bool hit = grid.any_near(g.position, [&](int j) {
          const HostGrain& o = inserted[order[static_cast<std::size_t>(j)]];
          double dx = g.position[0] - o.position[0], dy = g.position[1] - o.position[1];
          dx -= L * std::round(dx / L);
          dy -= L * std::round(dy / L);
          const double dz = g.position[2] - o.position[2];
          const double rs = g.radius + o.radius;
          return dx * dx + dy * dy + dz * dz < rs * rs;
        });
        if (!hit) placed = true;
      }
      if (!placed) {
        ok = false;
        break;
      }
      inserted[gi] = g;
      grid.add(static_cast<int>(k), g.position);
    }
    if (ok) break;
    if (attempt_height > 20) throw std::runtime_error("scene: random insertion failed; lower prepare.initial_fraction");
    height *= 1.2;
  }
  for (std::size_t k = top_first; k < free_first; ++k) scene.grains[k].position[2] = z_lo + height + wall_r;
  for (const HostGrain& g : inserted) scene.grains.push_back(g);

  scene.walls.z_bottom_mean = z_bottom;
  scene.walls.z_bottom = z_bottom;
  scene.walls.z_top = z_lo + height + wall_r;
  return scene;
}

}  // namespace tremor
