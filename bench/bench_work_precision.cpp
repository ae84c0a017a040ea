// Work-precision measurements of the time step on the library API (docs/work_precision.md),
// driven by bench/work_precision.py:
//
// (b) binary impacts: two grains (or a grain onto a wall grain) approaching head-on through
//     the full step kernels at dt = r t_c,min, r = dt/t_c of the scene's lightest pair
//     (diameters 0.8..1.2, e_n of the pair law); measured e = -v_rel,after / v_rel,before and
//     the contact time, against the analytic values of the damped Hookean oscillator. The
//     Hookean force has a kink at first touch and at separation, and where inside a step
//     these fall changes the measured e by O(dt) with either sign; so every dt is run at
//     `phases` contact onsets spread evenly over one step (the initial gap shifted by
//     v0 dt k/phases), and the mean, rms and largest error over them are reported.
// (c) energy drift: a closed, frictionless, undamped (e_n = 1) granular gas between two still
//     walls of wall grains, run for the same physical time at every dt; relative drift of the
//     total energy (translational + rotational kinetic + 0.5 k_n delta^2 over touching pairs,
//     wall contacts included). Frictionless because only then is the dynamics conservative:
//     a sliding Coulomb contact dissipates, and a sticking one stores energy in the
//     tangential spring that the contact list holds but that the engine does not report.
//
//   bench_work_precision --json out.json [--energy-tc 400] [--phases 16] [--ratios 0.2,0.1,...]
//
// Threads from OMP_NUM_THREADS or --kokkos-threads. Wall time (steady clock) and CPU time
// (getrusage, all threads) of every point are reported.
#include <sys/resource.h>

#include <Kokkos_Core.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "kernels/contact/hooke_history.hpp"
#include "src/engine/simulation.hpp"
#include "src/engine/state_transfer.hpp"
#include "src/scene/scene.hpp"
#include "tests/support/pair_data.hpp"
#include "tests/support/small_systems.hpp"

namespace {

using namespace tremor;
using testing::contact_params;
using testing::grain;
using testing::make_simulation;

double sphere_mass(double radius) { return 4.0 / 3.0 * pi * radius * radius * radius; }

double cpu_seconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// Wall and CPU seconds since construction.
class Stopwatch {
 public:
  Stopwatch() : wall_start_(std::chrono::steady_clock::now()), cpu_start_(cpu_seconds()) {}
  double wall() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start_).count(); }
  double cpu() const { return cpu_seconds() - cpu_start_; }

 private:
  std::chrono::steady_clock::time_point wall_start_;
  double cpu_start_;
};

// t_c of the lightest pair of the scenes (two grains of diameter 0.8) at restitution e.
double scene_tc_min(double restitution) {
  const double meff = 0.5 * sphere_mass(0.4);
  return contact_time(1.0, restitution_gamma_n(1.0, restitution, meff), meff);
}

struct ImpactCase {
  std::string label;
  double restitution;
  double r_upper, r_lower;  // the lower one is a wall grain if `wall`
  bool wall;
};

struct ImpactPoint {
  double restitution = 0, contact_time = 0;
  std::int64_t steps = 0;
};

// One head-on impact along z at relative speed v0 from the gap 0.01 + v0 dt onset_phase; the
// contact ends at the first step with the centres farther apart than the radius sum, after
// which no force acts.
ImpactPoint head_on_impact(const ImpactCase& c, double dt, double onset_phase) {
  const double v0 = 0.1, gap = 0.01 + v0 * dt * onset_phase;
  std::vector<HostGrain> grains;
  if (c.wall) {
    grains.push_back(grain(5, 5, 5, c.r_lower, bottom_wall_grain));
    HostGrain g = grain(5, 5, 5 + c.r_upper + c.r_lower + gap, c.r_upper);
    g.velocity[2] = -v0;
    grains.push_back(g);
  } else {
    HostGrain lower = grain(5, 5, 5, c.r_lower);
    HostGrain upper = grain(5, 5, 5 + c.r_upper + c.r_lower + gap, c.r_upper);
    lower.velocity[2] = 0.5 * v0;
    upper.velocity[2] = -0.5 * v0;
    grains.push_back(lower);
    grains.push_back(upper);
  }
  Simulation sim =
      make_simulation(grains, contact_params(Damping::restitution, c.restitution, 0.5, dt), Damping::restitution, true);
  ImpactPoint out;
  std::int64_t in_contact = 0;
  bool touched = false;
  const double radius_sum = c.r_upper + c.r_lower;
  for (std::int64_t s = 0; s < 10000000; ++s) {
    sim.advance(1);
    const auto g = download_grains(sim.state());
    const double distance = g[1].position[2] - g[0].position[2];
    if (distance < radius_sum) {
      ++in_contact;
      touched = true;
    } else if (touched) {
      out.restitution = (g[1].velocity[2] - g[0].velocity[2]) / v0;
      out.contact_time = static_cast<double>(in_contact) * dt;
      out.steps = s + 1;
      return out;
    }
  }
  throw std::runtime_error("bench_work_precision: impact '" + c.label + "' never ended");
}

// --- the elastic gas -------------------------------------------------------------------

struct GasCase {
  std::string label;
  double lattice;  // spacing of the initial simple-cubic lattice of free grains
  int per_side;    // free grains per side of a lattice layer (L = per_side * lattice)
  int layers;      // lattice layers
  double speed;    // initial velocity components uniform in [-speed, speed]
};

constexpr int wall_grains_per_side = 8;

std::vector<HostGrain> gas_grains(const GasCase& c, double* box, std::uint64_t seed) {
  Random rng(seed);
  const double L = c.per_side * c.lattice;
  *box = L;
  const double wall_spacing = L / wall_grains_per_side;
  const double z_bottom = 0.0, z_top = (c.layers + 1) * c.lattice;
  std::vector<HostGrain> g;
  for (int type : {bottom_wall_grain, top_wall_grain})
    for (int iy = 0; iy < wall_grains_per_side; ++iy)
      for (int ix = 0; ix < wall_grains_per_side; ++ix)
        g.push_back(grain((ix + 0.5) * wall_spacing, (iy + 0.5) * wall_spacing,
                          type == bottom_wall_grain ? z_bottom : z_top, 0.5, type));
  for (int iz = 0; iz < c.layers; ++iz)
    for (int iy = 0; iy < c.per_side; ++iy)
      for (int ix = 0; ix < c.per_side; ++ix) {
        HostGrain h =
            grain((ix + 0.5) * c.lattice, (iy + 0.5) * c.lattice, (iz + 1) * c.lattice, 0.5 * rng.uniform(0.8, 1.2));
        for (double& v : h.velocity) v = rng.uniform(-c.speed, c.speed);
        g.push_back(h);
      }
  return g;
}

double mechanical_energy(Simulation& sim, long* touching) {
  const Grains& g = sim.state().grains;
  auto v = Kokkos::create_mirror_view_and_copy(HostSpace(), g.velocity);
  auto w = Kokkos::create_mirror_view_and_copy(HostSpace(), g.omega);
  auto mass = Kokkos::create_mirror_view_and_copy(HostSpace(), g.mass);
  auto inv_inertia = Kokkos::create_mirror_view_and_copy(HostSpace(), g.inv_inertia);
  auto type = Kokkos::create_mirror_view_and_copy(HostSpace(), g.type);
  double e = 0;
  for (int i = 0; i < g.count; ++i) {
    if (type(i) != free_grain) continue;
    e += 0.5 * mass(i) * (v(i, 0) * v(i, 0) + v(i, 1) * v(i, 1) + v(i, 2) * v(i, 2));
    e += 0.5 * (w(i, 0) * w(i, 0) + w(i, 1) * w(i, 1) + w(i, 2) * w(i, 2)) / inv_inertia(i);
  }
  long n = 0;
  for (const auto& pair : testing::pair_records(sim))
    if (pair.touching()) {
      e += 0.5 * pair.overlap() * pair.overlap();  // k_n = 1
      ++n;
    }
  *touching = n;
  return e;
}

struct EnergyPoint {
  double dt_over_tc = 0;
  double drift_per_tc = 0;     // least-squares slope of (E - E0)/E0 against t, times t_c
  double rms_deviation = 0;    // rms of (E - E0)/E0 over the samples
  double max_deviation = 0;    // max |E - E0|/E0
  double final_deviation = 0;  // (E(T) - E0)/E0
  double mean_touching_per_grain = 0;
  double wall_s = 0, cpu_s = 0;  // of the steps alone
  std::int64_t steps = 0;
  long rebuilds = 0;
};

EnergyPoint energy_run(const GasCase& c, double ratio, double duration_tc) {
  double L = 0;
  const std::vector<HostGrain> grains = gas_grains(c, &L, 7);
  const double tc = scene_tc_min(1.0);  // undamped lightest pair
  const double dt = ratio * tc;
  SystemParams params = contact_params(Damping::restitution, 1.0, 0.0, dt, L);
  params.top_mass = 1e30;  // pressure 0 and amplitude 0: both walls stay put
  Simulation sim = make_simulation(grains, params, Damping::restitution, false);
  // One sample per t_c, at the same physical times for every dt.
  const auto every = static_cast<std::int64_t>(std::llround(1.0 / ratio));
  const auto samples = static_cast<std::int64_t>(std::llround(duration_tc));
  long touching = 0;
  const double e0 = mechanical_energy(sim, &touching);
  std::vector<double> t, rel;
  double touching_sum = 0;
  const int free_count = sim.free_grains();
  EnergyPoint out;
  for (std::int64_t k = 1; k <= samples; ++k) {
    // Only the steps are timed: the host-side energy sums of the samples cost the same at
    // every dt and would hide the cost of the time step.
    const Stopwatch clock;
    sim.advance(every);
    Kokkos::fence();
    out.wall_s += clock.wall();
    out.cpu_s += clock.cpu();
    const double e = mechanical_energy(sim, &touching);
    t.push_back(static_cast<double>(k * every) * ratio);  // in t_c
    rel.push_back((e - e0) / e0);
    touching_sum += static_cast<double>(touching) / free_count;
  }
  out.dt_over_tc = ratio;
  out.steps = samples * every;
  out.rebuilds = static_cast<long>(sim.neighbors().rebuilds());
  const double n = static_cast<double>(t.size());
  double t_mean = 0, e_mean = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    t_mean += t[k] / n;
    e_mean += rel[k] / n;
  }
  double num = 0, den = 0, sq = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    num += (t[k] - t_mean) * (rel[k] - e_mean);
    den += (t[k] - t_mean) * (t[k] - t_mean);
    sq += rel[k] * rel[k];
    out.max_deviation = std::max(out.max_deviation, std::fabs(rel[k]));
  }
  out.drift_per_tc = num / den;
  out.rms_deviation = std::sqrt(sq / n);
  out.final_deviation = rel.back();
  out.mean_touching_per_grain = touching_sum / n;
  return out;
}

std::vector<double> parse_ratios(const std::string& text) {
  std::vector<double> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, comma - start);
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !(value > 0 && value <= 1))
      throw std::runtime_error("--ratios: '" + item + "' is not a number in (0, 1]");
    out.push_back(value);
    start = comma + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  Kokkos::ScopeGuard kokkos(argc, argv);
  CLI::App app{"Work-precision measurements of the time step: binary-impact restitution and energy drift"};
  std::string json_path, ratios_text = "0.2,0.1,0.05,0.02,0.01,0.005";
  double energy_tc = 400;
  int phases = 16;
  app.add_option("--json", json_path, "Write the results as JSON to this file")->required();
  app.add_option("--ratios", ratios_text, "dt / t_c,min values, comma-separated");
  app.add_option("--energy-tc", energy_tc, "Simulated time of each energy run, in t_c,min (e_n = 1)")
      ->check(CLI::Range(10.0, 1e6));
  app.add_option("--phases", phases, "Contact onsets per step of each impact (b)")->check(CLI::Range(1, 10000));
  app.allow_extras();
  CLI11_PARSE(app, argc, argv);
  try {
    const std::vector<double> ratios = parse_ratios(ratios_text);
    std::string json =
        fmt::format("{{\n \"threads\": {},\n \"backend\": \"{}\",\n", Kokkos::DefaultExecutionSpace().concurrency(),
                    Kokkos::DefaultExecutionSpace::name());
    json += fmt::format(" \"tc_min_e05\": {:.17g},\n \"tc_min_e1\": {:.17g},\n \"impacts\": [\n", scene_tc_min(0.5),
                        scene_tc_min(1.0));
    const std::vector<ImpactCase> impacts = {
        {"pair 0.8+0.8, e_n = 0.5", 0.5, 0.4, 0.4, false},
        {"pair 1.2+0.8, e_n = 0.5", 0.5, 0.6, 0.4, false},
        {"grain 0.8 on wall grain, e_n = 0.5", 0.5, 0.4, 0.5, true},
        {"pair 0.8+0.8, e_n = 1", 1.0, 0.4, 0.4, false},
    };
    const double tc_scene = scene_tc_min(0.5);
    for (std::size_t k = 0; k < impacts.size(); ++k) {
      const ImpactCase& c = impacts[k];
      const double m_upper = sphere_mass(c.r_upper), m_lower = sphere_mass(c.r_lower);
      const double meff = c.wall ? m_upper : m_upper * m_lower / (m_upper + m_lower);
      const double tc_pair = contact_time(1.0, restitution_gamma_n(1.0, c.restitution, meff), meff);
      json += fmt::format(
          "  {{\"label\": \"{}\", \"restitution_target\": {:.17g}, \"contact_time_target\": {:.17g}, "
          "\"points\": [\n",
          c.label, c.restitution, tc_pair);
      for (std::size_t j = 0; j < ratios.size(); ++j) {
        const Stopwatch clock;
        double e_sum = 0, sq_sum = 0, max_error = 0, tc_sum = 0;
        std::int64_t steps = 0;
        for (int phase = 0; phase < phases; ++phase) {
          const ImpactPoint p = head_on_impact(c, ratios[j] * tc_scene, (phase + 0.5) / phases);
          const double error = p.restitution - c.restitution;
          e_sum += p.restitution;
          sq_sum += error * error;
          max_error = std::max(max_error, std::fabs(error));
          tc_sum += p.contact_time;
          steps += p.steps;
        }
        const double e_mean = e_sum / phases, rms = std::sqrt(sq_sum / phases), tc_mean = tc_sum / phases;
        std::printf(
            "impact %-36s dt = t_c/%-5.0f e = %.8f (target %.2f)  rms error %.2e  max %.2e  "
            "t_contact = %.5f (target %.5f)\n",
            c.label.c_str(), 1.0 / ratios[j], e_mean, c.restitution, rms, max_error, tc_mean, tc_pair);
        json += fmt::format(
            "   {{\"dt_over_tc\": {:.17g}, \"restitution\": {:.17g}, \"rms_error\": {:.6e}, "
            "\"max_error\": {:.6e}, \"contact_time\": {:.17g}, \"phases\": {}, \"steps\": {}, "
            "\"wall_s\": {:.6g}, \"cpu_s\": {:.6g}}}{}\n",
            ratios[j], e_mean, rms, max_error, tc_mean, phases, steps, clock.wall(), clock.cpu(),
            j + 1 < ratios.size() ? "," : "");
      }
      json += fmt::format("  ]}}{}\n", k + 1 < impacts.size() ? "," : "");
    }
    json += " ],\n \"energy\": [\n";
    // phi ~ 0.30: no initial overlaps; phi ~ 0.47: initial overlaps up to 0.15 d turn into
    // a hot dense gas (the energy is conserved either way; only the start differs).
    const std::vector<GasCase> gases = {
        {"gas phi 0.30", 1.22, 7, 12, 0.1},
        {"dense phi 0.47", 1.05, 8, 14, 0.1},
    };
    for (std::size_t k = 0; k < gases.size(); ++k) {
      const GasCase& c = gases[k];
      const int n_free = c.per_side * c.per_side * c.layers;
      const double L = c.per_side * c.lattice, height = (c.layers + 1) * c.lattice - 1.0;
      const double phi = n_free * (pi / 6.0) * 1.04 / (L * L * height);  // <D^3> = 1.04 for 0.8..1.2
      json += fmt::format(
          "  {{\"label\": \"{}\", \"free_grains\": {}, \"wall_grains\": {}, \"packing_fraction\": {:.4f}, "
          "\"duration_tc\": {:.17g}, \"friction\": 0, \"restitution\": 1, \"points\": [\n",
          c.label, n_free, 2 * wall_grains_per_side * wall_grains_per_side, phi, energy_tc);
      for (std::size_t j = 0; j < ratios.size(); ++j) {
        const EnergyPoint p = energy_run(c, ratios[j], energy_tc);
        std::printf(
            "energy %-16s dt = t_c/%-5.0f drift/t_c = %+.3e  rms = %.3e  max = %.3e  final = %+.3e  "
            "touching/grain = %.2f  cpu = %.2f s\n",
            c.label.c_str(), 1.0 / ratios[j], p.drift_per_tc, p.rms_deviation, p.max_deviation, p.final_deviation,
            p.mean_touching_per_grain, p.cpu_s);
        std::fflush(stdout);
        json += fmt::format(
            "   {{\"dt_over_tc\": {:.17g}, \"drift_per_tc\": {:.6e}, \"rms_deviation\": {:.6e}, "
            "\"max_deviation\": {:.6e}, \"final_deviation\": {:.6e}, \"mean_touching_per_grain\": {:.4f}, "
            "\"steps\": {}, \"rebuilds\": {}, \"wall_s\": {:.6g}, \"cpu_s\": {:.6g}, "
            "\"cpu_s_per_tc\": {:.6g}}}{}\n",
            ratios[j], p.drift_per_tc, p.rms_deviation, p.max_deviation, p.final_deviation, p.mean_touching_per_grain,
            p.steps, p.rebuilds, p.wall_s, p.cpu_s, p.cpu_s / energy_tc, j + 1 < ratios.size() ? "," : "");
      }
      json += fmt::format("  ]}}{}\n", k + 1 < gases.size() ? "," : "");
    }
    json += " ]\n}\n";
    std::ofstream out(json_path);
    if (!out) throw std::runtime_error("--json: cannot write " + json_path);
    out << json;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_work_precision: %s\n", e.what());
    return 1;
  }
  return 0;
}
