// The physics of `tremor analyze`; every equation is in docs/analysis.md.
#include "src/analysis/profiles.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "src/analysis/run_data.hpp"
#include "src/analysis/statistics.hpp"
#include "src/observables/layout.hpp"

namespace tremor::analysis {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Component indices (src/observables/layout.hpp).
namespace sym {
constexpr std::size_t xx = 0, yy = 1, zz = 2, xz = 4;
}
namespace full {
constexpr std::size_t zx = 6, zz = 8;
}

bool finite(double x) { return std::isfinite(x); }

double strain_tolerance(double from_strain) { return 1e-9 * std::max(1.0, std::abs(from_strain)); }

// Means over the samples window[begin, end) of everything the derived quantities need.
struct RangeMeans {
  std::map<std::string, std::vector<double>> layer;  // quantity -> [K][C] means
  std::vector<double> mu_ratio;                      // [K] mean of sigma_xz/sigma_zz per sample
  std::array<double, 3> force_top{};
  double z_top = nan;
  std::array<double, 9> virial_layers{}, virial_bulk{};
};

struct Context {
  std::vector<double> z;
  double pressure = nan, density = nan, diameter = 1, z_origin = 0, wall_diameter = 1, area = 1, h = 1;
};

// Shear stress in the mu_wall sign convention (docs/analysis.md): Tremor's stresses are
// compressive-positive, and -sigma_zx is the x traction that the material above a z-plane
// exerts on the material below it, positive for a top wall moving in +x.
double shear_stress(const Series& kinetic, const Series& contact, std::size_t s, std::size_t k) {
  return -(kinetic(s, k, sym::xz) + contact(s, k, full::zx));
}
double normal_stress(const Series& kinetic, const Series& contact, std::size_t s, std::size_t k) {
  return kinetic(s, k, sym::zz) + contact(s, k, full::zz);
}

RangeMeans range_means(const RunData& run, const Context& ctx, const std::vector<std::size_t>& window,
                       std::size_t begin, std::size_t end) {
  const ObservablesData& o = run.observables;
  const std::size_t K = o.layer_count();
  const auto n = static_cast<double>(end - begin);
  RangeMeans m;
  for (const auto& [name, series] : o.layers) {
    std::vector<double> sum(K * series.components, 0.0);
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t s = window[i];
      const double* row = series.data.data() + s * K * series.components;
      for (std::size_t j = 0; j < sum.size(); ++j) sum[j] += row[j];
    }
    for (double& v : sum) v /= n;
    m.layer.emplace(name, std::move(sum));
  }
  const Series& sk = o.layer("stress_kinetic");
  const Series& sc = o.layer("stress_contact");
  m.mu_ratio.assign(K, 0.0);
  for (std::size_t i = begin; i < end; ++i)
    for (std::size_t k = 0; k < K; ++k) {
      const double szz = normal_stress(sk, sc, window[i], k);
      m.mu_ratio[k] += szz != 0 ? shear_stress(sk, sc, window[i], k) / szz : nan;
    }
  for (double& v : m.mu_ratio) v /= n;

  const Series& bulk_sc = o.bulk_series("stress_contact");
  double z_top = 0;
  for (std::size_t i = begin; i < end; ++i) {
    const std::size_t s = window[i];
    for (std::size_t c = 0; c < 3; ++c) m.force_top[c] += o.force_top[3 * s + c];
    z_top += o.z_top[s];
    // The height of the bulk slot's stress volume: the wall-centre span, or (older files)
    // the gap between the wall surfaces.
    const double bulk_height = o.z_top[s] - o.z_bottom[s] - (o.bulk_stress_span != 0 ? 0.0 : ctx.wall_diameter);
    for (std::size_t c = 0; c < 9; ++c) {
      double layer_sum = 0;
      for (std::size_t k = 0; k < K; ++k) layer_sum += sc(s, k, c);
      m.virial_layers[c] += layer_sum * ctx.area * ctx.h;
      m.virial_bulk[c] += bulk_sc(s, 0, c) * ctx.area * bulk_height;
    }
  }
  for (double& v : m.force_top) v /= n;
  for (double& v : m.virial_layers) v /= n;
  for (double& v : m.virial_bulk) v /= n;
  m.z_top = z_top / n;
  return m;
}

Sym6 sym_at(const std::vector<double>& tensor6, std::size_t k) {
  Sym6 a{};
  for (std::size_t c = 0; c < 6; ++c) a[c] = tensor6[6 * k + c];
  return a;
}

double trace(const Sym6& a) { return a[sym::xx] + a[sym::yy] + a[sym::zz]; }

// Everything derived from the means of one sample range.
struct Derived {
  std::map<std::string, std::vector<double>> profiles;  // [K]
  std::map<std::string, std::vector<double>> tensors;   // [K][6]
  double mu_wall = nan;
  double gap = nan;
  std::array<double, 9> virial_layers{}, virial_bulk{};
};

Derived derive(const RangeMeans& m, const Context& ctx) {
  const std::size_t K = ctx.z.size();
  Derived d;
  auto& P = d.profiles;
  auto profile = [&](const char* name) -> std::vector<double>& { return P[name] = std::vector<double>(K, nan); };
  auto scalar_layer = [&](const char* name) { P[name] = m.layer.at(name); };
  scalar_layer("count");
  scalar_layer("packing_fraction");
  scalar_layer("coordination");
  scalar_layer("contacts");

  const std::vector<double>& vel = m.layer.at("velocity");
  const std::vector<double>& temp = m.layer.at("temperature");
  const std::vector<double>& sk = m.layer.at("stress_kinetic");
  const std::vector<double>& sc = m.layer.at("stress_contact");
  auto& ux = profile("u_x");
  auto& uy = profile("u_y");
  auto& uz = profile("u_z");
  for (std::size_t k = 0; k < K; ++k) {
    ux[k] = vel[3 * k + 0];
    uy[k] = vel[3 * k + 1];
    uz[k] = vel[3 * k + 2];
  }
  auto& gd = profile("gammadot");
  for (std::size_t k = 0; k < K; ++k) gd[k] = local_slope(ctx.z, ux, k, 1);

  auto& tyy = profile("T_yy");
  auto& szz = profile("sigma_zz");
  auto& sxz = profile("sigma_xz");
  auto& mu = profile("mu");
  auto& mu_avg = profile("mu_ratio_of_averages");
  auto& inertial = profile("I");
  auto& theta = profile("Theta");
  auto& szz_p = profile("sigma_zz_over_p");
  auto& sxz_mp = profile("sigma_xz_over_mu_wall_p");
  d.mu_wall = m.force_top[2] != 0 ? -m.force_top[0] / m.force_top[2] : nan;
  d.gap = m.z_top - 0.5 * ctx.wall_diameter - ctx.z_origin;
  for (std::size_t k = 0; k < K; ++k) {
    tyy[k] = temp[6 * k + sym::yy];
    szz[k] = sk[6 * k + sym::zz] + sc[9 * k + full::zz];
    sxz[k] = -(sk[6 * k + sym::xz] + sc[9 * k + full::zx]);
    mu[k] = m.mu_ratio[k];
    mu_avg[k] = szz[k] != 0 ? sxz[k] / szz[k] : nan;
    if (szz[k] > 0) {
      inertial[k] = gd[k] * ctx.diameter * std::sqrt(ctx.density / szz[k]);
      theta[k] = ctx.density * tyy[k] / szz[k];
    }
    szz_p[k] = szz[k] / ctx.pressure;
    sxz_mp[k] = sxz[k] / (d.mu_wall * ctx.pressure);
  }

  // Fabric anisotropies from the time-averaged tensors.
  const std::vector<double>& phi = m.layer.at("fabric_contact");
  const std::vector<double>& fn = m.layer.at("fabric_normal");
  const std::vector<double>& ftl = m.layer.at("fabric_tangential_lammps");
  const std::vector<double>& ftv = m.layer.at("fabric_tangential_vector");
  const std::vector<double>& contacts = m.layer.at("contacts");
  auto& ac_t = d.tensors["a_c"] = std::vector<double>(6 * K, nan);
  auto& an_t = d.tensors["a_n"] = std::vector<double>(6 * K, nan);
  auto& at_t = d.tensors["a_t"] = std::vector<double>(6 * K, nan);
  auto& atv_t = d.tensors["a_t_vector"] = std::vector<double>(6 * K, nan);
  auto& ac = profile("a_c");
  auto& an = profile("a_n");
  auto& at = profile("a_t");
  auto& atv = profile("a_t_vector");
  auto& ac_xz = profile("a_c_xz");
  auto& an_xz = profile("a_n_xz");
  auto& at_xz = profile("a_t_xz");
  auto& atv_xz = profile("a_t_vector_xz");
  auto& muf = profile("mu_fabric");
  auto& muf_xz = profile("mu_fabric_xz");
  auto& mufv = profile("mu_fabric_vector");
  auto& mufv_xz = profile("mu_fabric_vector_xz");
  for (std::size_t k = 0; k < K; ++k) {
    if (!(contacts[k] > 0)) continue;
    const Sym6 N = sym_at(fn, k);
    const double f0 = trace(N);
    const Sym6 a_c = contact_anisotropy(sym_at(phi, k));
    Sym6 a_n{}, a_t{}, a_tv{};
    a_n.fill(nan);
    a_t.fill(nan);
    a_tv.fill(nan);
    if (f0 > 0) {
      a_n = normal_anisotropy(N);
      a_t = tangential_anisotropy_lammps(sym_at(ftl, k), f0);
      a_tv = tangential_anisotropy_vector(sym_at(ftv, k), f0);
    }
    for (std::size_t c = 0; c < 6; ++c) {
      ac_t[6 * k + c] = a_c[c];
      an_t[6 * k + c] = a_n[c];
      at_t[6 * k + c] = a_t[c];
      atv_t[6 * k + c] = a_tv[c];
    }
    ac[k] = anisotropy_magnitude(a_c);
    an[k] = anisotropy_magnitude(a_n);
    at[k] = anisotropy_magnitude(a_t);
    atv[k] = anisotropy_magnitude(a_tv);
    // xz components in the sign convention of sigma_xz (negated, see shear_stress).
    ac_xz[k] = -a_c[sym::xz];
    an_xz[k] = -a_n[sym::xz];
    at_xz[k] = -a_t[sym::xz];
    atv_xz[k] = -a_tv[sym::xz];
    muf[k] = 0.4 * (ac[k] + an[k] + 1.5 * at[k]);
    muf_xz[k] = 0.4 * (ac_xz[k] + an_xz[k] + 1.5 * at_xz[k]);
    mufv[k] = 0.4 * (ac[k] + an[k] + 1.5 * atv[k]);
    mufv_xz[k] = 0.4 * (ac_xz[k] + an_xz[k] + 1.5 * atv_xz[k]);
  }
  for (const char* name : {"temperature", "stress_kinetic", "stress_contact", "fabric_contact", "fabric_normal",
                           "fabric_tangential_lammps", "fabric_tangential_vector"})
    d.tensors[name] = m.layer.at(name);
  d.virial_layers = m.virial_layers;
  d.virial_bulk = m.virial_bulk;
  return d;
}

struct ProfileInfo {
  const char* name;
  const char* unit;
  const char* description;
};

// Output order and documentation of the profiles (docs/analysis.md).
constexpr ProfileInfo profile_info[] = {
    {"count", "1", "grains with their centre in the layer"},
    {"packing_fraction", "1", "solid volume fraction"},
    {"coordination", "1", "contact ends on free grains per grain"},
    {"contacts", "1", "contacts with their branch midpoint in the layer (N_c)"},
    {"u_x", "d/tau", "mean velocity, x"},
    {"u_y", "d/tau", "mean velocity, y"},
    {"u_z", "d/tau", "mean velocity, z"},
    {"gammadot", "1/tau", "du_x/dz, least-squares line through the layer and its neighbours"},
    {"T_yy", "d^2/tau^2", "granular temperature <(v_y - u_y)^2>"},
    {"sigma_zz", "kn/d", "normal stress, kinetic zz + contact zz (compressive positive)"},
    {"sigma_xz", "kn/d", "shear stress -(kinetic xz + contact zx), sign of mu_wall"},
    {"mu", "1", "<sigma_xz / sigma_zz>, time average of the per-sample ratio"},
    {"mu_ratio_of_averages", "1", "<sigma_xz> / <sigma_zz>"},
    {"I", "1", "inertial number gammadot d sqrt(rho / <sigma_zz>)"},
    {"Theta", "1", "rho <T_yy> / <sigma_zz>"},
    {"a_c", "1", "contact anisotropy sqrt(a:a/2), a = (15/2)(phi - I/3)"},
    {"a_n", "1", "normal-force anisotropy sqrt(a:a/2), a = 15/(2 f0)(N - f0/3 I)"},
    {"a_t", "1", "tangential-force anisotropy (LAMMPS form) sqrt(a:a/2), a = (5/f0)(T - trT/3 I)"},
    {"a_t_vector", "1", "tangential-force anisotropy (vector form) sqrt(a:a/2), a = (5/f0) T_v"},
    {"a_c_xz", "1", "-a^c_xz (sign of sigma_xz)"},
    {"a_n_xz", "1", "-a^n_xz (sign of sigma_xz)"},
    {"a_t_xz", "1", "-a^t_xz, LAMMPS form (sign of sigma_xz)"},
    {"a_t_vector_xz", "1", "-a^t_xz, vector form (sign of sigma_xz)"},
    {"mu_fabric", "1", "(2/5)(a_c + a_n + 3/2 a_t), LAMMPS-form a_t"},
    {"mu_fabric_xz", "1", "(2/5)(a_c,xz + a_n,xz + 3/2 a_t,xz), LAMMPS-form a_t"},
    {"mu_fabric_vector", "1", "(2/5)(a_c + a_n + 3/2 a_t), vector-form a_t"},
    {"mu_fabric_vector_xz", "1", "(2/5)(a_c,xz + a_n,xz + 3/2 a_t,xz), vector-form a_t"},
    {"sigma_zz_over_p", "1", "sigma_zz / p (1 in the bulk in steady state)"},
    {"sigma_xz_over_mu_wall_p", "1", "sigma_xz / (mu_wall p) (1 in the bulk in steady state)"},
};

struct TensorInfo {
  const char* name;
  std::size_t components;
  const char* unit;
  const char* description;
};
constexpr TensorInfo tensor_info[] = {
    {"temperature", 6, "d^2/tau^2", "T_ab (xx yy zz xy xz yz), as stored in run.h5"},
    {"stress_kinetic", 6, "kn/d", "kinetic stress (xx yy zz xy xz yz), compressive positive, as stored"},
    {"stress_contact", 9, "kn/d", "contact stress (row-major ab), compressive positive, as stored"},
    {"fabric_contact", 6, "1", "phi_ab = <n_a n_b>"},
    {"fabric_normal", 6, "kn d", "N_ab = sum w f_n n_a n_b"},
    {"fabric_tangential_lammps", 6, "kn d", "sum w |f_t| n_a n_b"},
    {"fabric_tangential_vector", 6, "kn d", "sum w sym(f_t,a n_b)"},
    {"a_c", 6, "1", "a^c_ab = (15/2)(phi - I/3), unflipped signs"},
    {"a_n", 6, "1", "a^n_ab = 15/(2 f0)(N - f0/3 I), unflipped signs"},
    {"a_t", 6, "1", "a^t_ab = (5/f0)(T - trT/3 I), LAMMPS form, unflipped signs"},
    {"a_t_vector", 6, "1", "a^t_ab = (5/f0) T_v, vector form, unflipped signs"},
};

}  // namespace

// ---- fabric helpers ---------------------------------------------------------------------

Sym6 contact_anisotropy(const Sym6& phi) {
  Sym6 a{};
  for (std::size_t c = 0; c < 6; ++c) a[c] = 7.5 * (phi[c] - (c < 3 ? 1.0 / 3.0 : 0.0));
  return a;
}

Sym6 normal_anisotropy(const Sym6& N) {
  const double f0 = trace(N);
  Sym6 a{};
  for (std::size_t c = 0; c < 6; ++c) a[c] = 15.0 / (2.0 * f0) * (N[c] - (c < 3 ? f0 / 3.0 : 0.0));
  return a;
}

Sym6 tangential_anisotropy_lammps(const Sym6& T, double f0) {
  const double t = trace(T);
  Sym6 a{};
  for (std::size_t c = 0; c < 6; ++c) a[c] = 5.0 / f0 * (T[c] - (c < 3 ? t / 3.0 : 0.0));
  return a;
}

Sym6 tangential_anisotropy_vector(const Sym6& Tv, double f0) {
  Sym6 a{};
  for (std::size_t c = 0; c < 6; ++c) a[c] = 5.0 / f0 * Tv[c];
  return a;
}

double anisotropy_magnitude(const Sym6& a) {
  double aa = 0;
  for (std::size_t c = 0; c < 6; ++c) aa += (c < 3 ? 1.0 : 2.0) * a[c] * a[c];
  return std::sqrt(0.5 * aa);
}

// ---- Analysis ---------------------------------------------------------------------------

const Profile& Analysis::profile(const std::string& name) const {
  for (const Profile& p : profiles)
    if (p.name == name) return p;
  throw std::out_of_range("no profile " + name);
}

const TensorProfile& Analysis::tensor(const std::string& name) const {
  for (const TensorProfile& t : tensors)
    if (t.name == name) return t;
  throw std::out_of_range("no tensor profile " + name);
}

Analysis analyze(const RunData& run, const AnalysisOptions& options) {
  if (!std::isfinite(options.from_strain)) throw std::invalid_argument("--from-strain must be a finite number");
  if (options.blocks < 2)
    throw std::invalid_argument(fmt::format("--blocks {}: need at least 2 blocks", options.blocks));
  const Config& cfg = run.config;
  const ObservablesData& o = run.observables;
  const std::size_t S = o.samples(), K = o.layer_count();

  Analysis a;
  a.run_path = run.path;
  a.pressure = cfg.derived.pressure;
  a.density = cfg.grains.density;
  a.diameter = 1.0;
  a.L = cfg.cell.L;
  a.wall_diameter = cfg.walls.diameter;
  a.amplitude = cfg.derived.amplitude;
  a.frequency = cfg.derived.frequency;
  a.wall_speed = cfg.derived.wall_speed;
  const double omega = 2.0 * kPi * a.frequency;
  a.vibration_gamma = a.pressure > 0 ? a.density * a.diameter * a.amplitude * omega * omega / a.pressure : 0.0;
  a.T0_reference = a.amplitude * a.amplitude * omega * omega;
  a.z = o.z;

  // Layer geometry: the samples' attributes, with fallbacks.
  const std::string& g = o.group;
  a.area = o.has_area ? o.area : a.L * a.L;
  if (!o.has_area) a.notes.push_back(g + " has no 'area' attribute: using L^2 from /parameters");
  if (o.has_layer_thickness) {
    a.layer_thickness = o.layer_thickness;
  } else if (K >= 2) {
    a.layer_thickness = (o.z.back() - o.z.front()) / static_cast<double>(K - 1);
    a.notes.push_back(g + " has no 'layer_thickness' attribute: using the spacing of " + g + "/layers/z");
  } else {
    a.layer_thickness = 1.0;
    a.notes.push_back(g + " has no 'layer_thickness' attribute: assuming h = 1 d");
  }
  if (o.has_z0) {
    a.z_origin = o.z0;
  } else {
    a.z_origin = mean(o.z_bottom) + 0.5 * a.wall_diameter;
    a.notes.push_back(g + " has no 'z0' attribute: using mean(z_bottom) + wall diameter / 2");
  }

  // Steady-state window.
  Window& w = a.window;
  w.from_strain = options.from_strain;
  w.run_samples = S;
  w.frequency = a.frequency;
  const double tol = strain_tolerance(options.from_strain);
  for (std::size_t s = 0; s < S; ++s) {
    if (!(w.run_strain_max >= o.strain[s])) w.run_strain_max = o.strain[s];
    if (o.strain[s] >= options.from_strain - tol) w.samples.push_back(s);
  }
  if (S == 0)
    throw std::runtime_error(
        fmt::format("{}: the run has no samples ({}/strain is empty): nothing to analyse", run.path, g));
  if (w.samples.empty())
    throw std::runtime_error(
        fmt::format("{}: no samples in the steady-state window strain >= {} (--from-strain): the run has {} samples in "
                    "{}/strain, reaching strain {:.6g} at most; use a smaller --from-strain or a longer run",
                    run.path, options.from_strain, S, g, w.run_strain_max));
  const std::size_t n = w.samples.size();
  w.strain_first = o.strain[w.samples.front()];
  w.strain_last = o.strain[w.samples.back()];
  w.time_first = o.time[w.samples.front()];
  w.time_last = o.time[w.samples.back()];
  w.duration = w.time_last - w.time_first;
  w.sample_interval = n > 1 ? w.duration / static_cast<double>(n - 1) : nan;
  w.vibration_periods = a.frequency * w.duration;
  const Blocks blocks(n, options.blocks);
  w.blocks = blocks.count();
  w.block_samples = blocks.min_size();
  if (w.blocks < options.blocks)
    a.notes.push_back(
        fmt::format("only {} samples in the window: {} blocks instead of {}", n, w.blocks, options.blocks));
  if (w.blocks < 2) a.notes.push_back("a single sample: no error estimates");

  // Means and derived quantities over the window and over each block.
  Context ctx;
  ctx.z = o.z;
  ctx.pressure = a.pressure;
  ctx.density = a.density;
  ctx.diameter = a.diameter;
  ctx.z_origin = a.z_origin;
  ctx.wall_diameter = a.wall_diameter;
  ctx.area = a.area;
  ctx.h = a.layer_thickness;
  const Derived all = derive(range_means(run, ctx, w.samples, 0, n), ctx);
  std::vector<Derived> parts;
  parts.reserve(blocks.count());
  for (std::size_t b = 0; b < blocks.count(); ++b)
    parts.push_back(derive(range_means(run, ctx, w.samples, blocks.begin(b), blocks.end(b)), ctx));
  std::vector<double> block_values(blocks.count());
  auto error_of = [&](auto&& value_of_block) {
    for (std::size_t b = 0; b < parts.size(); ++b) block_values[b] = value_of_block(parts[b]);
    return block_error(block_values);
  };

  for (const ProfileInfo& info : profile_info) {
    Profile p{info.name, info.unit, info.description, all.profiles.at(info.name), std::vector<double>(K, nan)};
    for (std::size_t k = 0; k < K; ++k)
      p.error[k] = error_of([&](const Derived& d) { return d.profiles.at(info.name)[k]; });
    a.profiles.push_back(std::move(p));
  }
  for (const TensorInfo& info : tensor_info) {
    const std::vector<double>& value = all.tensors.at(info.name);
    TensorProfile t{info.name,       info.unit, info.description,
                    info.components, value,     std::vector<double>(value.size(), nan)};
    for (std::size_t j = 0; j < value.size(); ++j)
      t.error[j] = error_of([&](const Derived& d) { return d.tensors.at(info.name)[j]; });
    a.tensors.push_back(std::move(t));
  }
  a.mu_wall = {all.mu_wall, error_of([](const Derived& d) { return d.mu_wall; })};
  a.gap = {all.gap, error_of([](const Derived& d) { return d.gap; })};

  // mu_wall from /thermo over the same strain window.
  {
    const ThermoShear& t = run.thermo;
    std::vector<double> fx, fz;
    for (std::size_t i = 0; i < t.rows(); ++i)
      if (t.strain[i] >= options.from_strain - tol) {
        fx.push_back(t.force_top[3 * i + 0]);
        fz.push_back(t.force_top[3 * i + 2]);
      }
    a.thermo_rows = fx.size();
    if (!fx.empty()) {
      const Blocks tb(fx.size(), options.blocks);
      auto mu_of = [&](std::size_t b0, std::size_t b1) {
        const double z = mean(fz, b0, b1);
        return z != 0 ? -mean(fx, b0, b1) / z : nan;
      };
      std::vector<double> values(tb.count());
      for (std::size_t b = 0; b < tb.count(); ++b) values[b] = mu_of(tb.begin(b), tb.end(b));
      a.mu_wall_thermo = {mu_of(0, fx.size()), block_error(values)};
    } else {
      a.notes.push_back("no /thermo shear rows in the window: no thermo mu_wall");
    }
  }

  // Correlation time of the bulk shear stress.
  {
    const Series& bk = o.bulk_series("stress_kinetic");
    const Series& bc = o.bulk_series("stress_contact");
    std::vector<double> series(n);
    for (std::size_t i = 0; i < n; ++i) series[i] = shear_stress(bk, bc, w.samples[i], 0);
    a.correlation.tau = integrated_autocorrelation_time(series);
    a.correlation.time = a.correlation.tau.tau * w.sample_interval;
    a.correlation.strain =
        n > 1 ? a.correlation.tau.tau * (w.strain_last - w.strain_first) / static_cast<double>(n - 1) : nan;
    if (!a.correlation.tau.reliable)
      a.notes.push_back("correlation time of the bulk sigma_xz: " + a.correlation.tau.message);
    else if (a.correlation.tau.tau < 0.5)
      a.notes.push_back(
          fmt::format("correlation time of the bulk sigma_xz: tau_int = {:.3g} < 1/2, an "
                      "anticorrelated or periodic series (e.g. sampled vibration)",
                      a.correlation.tau.tau));
    else if (static_cast<double>(w.block_samples) < 4.0 * a.correlation.tau.tau)
      a.notes.push_back(fmt::format(
          "blocks of {} samples are shorter than 4 tau_int = {:.3g} samples: the errors may be underestimated "
          "(use fewer --blocks)",
          w.block_samples, 4.0 * a.correlation.tau.tau));
  }

  // Bulk layers: fully inside [0, H], without the first layer next to each wall.
  const double h = a.layer_thickness, H = a.gap.value;
  a.bulk.assign(K, 0);
  std::vector<std::size_t> inside;
  for (std::size_t k = 0; k < K; ++k)
    if (o.z[k] - 0.5 * h >= -1e-9 * h && o.z[k] + 0.5 * h <= H + 1e-9 * h) inside.push_back(k);
  if (inside.size() > 2)
    for (std::size_t i = 1; i + 1 < inside.size(); ++i) {
      a.bulk_layers.push_back(inside[i]);
      a.bulk[inside[i]] = 1;
    }
  if (a.bulk_layers.empty())
    a.notes.push_back(fmt::format("no bulk layers: {} layers lie fully inside the gap H = {:.4g} d", inside.size(), H));

  // The paper's layers, centred nearest z = 2d, 4d, 6d.
  for (double target : {2.0, 4.0, 6.0}) {
    PaperLayer pl;
    pl.target = target * a.diameter;
    std::size_t best = 0;
    for (std::size_t k = 1; k < K; ++k)
      if (std::abs(o.z[k] - pl.target) < std::abs(o.z[best] - pl.target)) best = k;
    pl.layer = best;
    pl.z = o.z[best];
    pl.bulk = a.bulk[best] != 0;
    a.paper_layers.push_back(pl);
  }
  if (std::any_of(a.paper_layers.begin(), a.paper_layers.end(),
                  [&](const PaperLayer& pl) { return std::abs(pl.z - pl.target) > 1e-6 * h; }))
    a.notes.push_back(fmt::format(
        "the layers (centres {:.4g} + k {:.4g} d) are not centred at z = 2d, 4d, 6d: the nearest ones are "
        "reported as the paper's layers (sample.layer_thickness = 1 with sample.layer_offset = 0.5 centres them)",
        o.z.front(), h));

  // Theta(z) fits over the bulk layers.
  {
    const Profile& theta = a.profile("Theta");
    std::vector<double> zb, tb, eb;
    for (std::size_t k : a.bulk_layers) {
      zb.push_back(o.z[k]);
      tb.push_back(theta.value[k]);
      eb.push_back(theta.error[k]);
    }
    const bool enough = zb.size() >= 3;
    const bool positive = std::all_of(tb.begin(), tb.end(), [](double t) { return finite(t) && t > 0; });
    if (!enough) {
      a.exponential.names = {"Theta0", "z0"};
      a.exponential.message = fmt::format("skipped: {} bulk layers (the fit needs at least 3)", zb.size());
    } else if (!positive) {
      a.exponential.names = {"Theta0", "z0"};
      a.exponential.message = "skipped: Theta <= 0 (or undefined) in a bulk layer";
    } else {
      a.exponential = fit_exponential(zb, tb, eb);
    }
    if (!enough || !positive) {
      a.plateau.names = {"Theta0", "z0", "Theta_inf"};
      a.plateau.message = a.exponential.message;
    } else {
      a.plateau = fit_exponential_plateau(zb, tb, eb);
    }
    a.exponential.points = a.plateau.points = zb.size();
    const double scale = a.pressure / a.density;
    if (a.exponential.ok) a.T0 = {a.exponential.value(0) * scale, a.exponential.error(0) * scale};
    if (a.plateau.ok) a.T0_plateau = {a.plateau.value(0) * scale, a.plateau.error(0) * scale};
    if (!a.exponential.ok) a.notes.push_back("exponential Theta fit: " + a.exponential.message);
    if (!a.plateau.ok) a.notes.push_back("Theta fit with plateau: " + a.plateau.message);
  }

  // Virial check.
  {
    VirialCheck& v = a.virial;
    for (std::size_t c = 0; c < 9; ++c) {
      v.layers[c] = {all.virial_layers[c], error_of([c](const Derived& d) { return d.virial_layers[c]; })};
      v.bulk[c] = {all.virial_bulk[c], error_of([c](const Derived& d) { return d.virial_bulk[c]; })};
    }
    v.scale = std::abs(v.bulk[0].value + v.bulk[4].value + v.bulk[8].value) / 3.0;
    v.max_difference = 0;
    for (std::size_t c = 0; c < 9; ++c) {
      v.difference[c] = v.scale > 0 ? (v.layers[c].value - v.bulk[c].value) / v.scale : nan;
      v.max_difference = std::max(v.max_difference, std::abs(v.difference[c]));
    }
    if (!(v.scale > 0)) v.max_difference = nan;
  }
  return a;
}

}  // namespace tremor::analysis
