#pragma once
// The physics of `tremor analyze` (docs/analysis.md; physics.md sections 4-5): the
// steady-state window, time-averaged layer profiles with block errors (u_x, gammadot,
// sigma_zz, sigma_xz, mu, I, Theta, fabric anisotropies), the bulk and paper layers, the
// exponential fits of Theta(z) and the consistency diagnostics.
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "src/analysis/run_data.hpp"
#include "src/analysis/statistics.hpp"

namespace tremor::analysis {

struct AnalysisOptions {
  double from_strain = 1.0;  // window: samples with strain >= from_strain
  std::size_t blocks = 10;   // blocks for the standard errors (>= 2)
};

// One profile over the K layers: value and block error per layer.
struct Profile {
  std::string name;
  std::string unit;
  std::string description;
  std::vector<double> value;
  std::vector<double> error;
};

// A tensor profile [K][components] (row-major), time-averaged, with block errors.
struct TensorProfile {
  std::string name;
  std::string unit;
  std::string description;
  std::size_t components = 6;
  std::vector<double> value;
  std::vector<double> error;
};

struct Window {
  double from_strain = 1.0;
  std::vector<std::size_t> samples;  // indices into /observables of the window's samples
  double strain_first = nan, strain_last = nan;
  double time_first = nan, time_last = nan;
  double duration = nan;         // time_last - time_first [tau]
  double sample_interval = nan;  // mean time between samples [tau]
  double frequency = 0;          // f [1/tau] (0: no vibration)
  double vibration_periods = 0;  // f * duration
  std::size_t blocks = 0;
  std::size_t block_samples = 0;  // samples in the smallest block
  std::size_t run_samples = 0;    // samples in the whole run
  double run_strain_max = nan;    // largest strain in the run
};

struct CorrelationTime {
  std::string series = "bulk sigma_xz";
  AutocorrelationTime tau;  // in samples
  double time = nan;        // tau_int * sample interval [tau]
  double strain = nan;      // tau_int * strain per sample
};

// The layer centred nearest to a target height (the paper's z = 2d, 4d, 6d).
struct PaperLayer {
  double target = 0;
  std::size_t layer = 0;
  double z = nan;
  bool bulk = false;
};

// Layer-summed contact virial vs the bulk one, per component (row-major ab, 9).
struct VirialCheck {
  std::array<Estimate, 9> layers{};    // sum_k stress_contact(k) * area * h   [kn d^2]
  std::array<Estimate, 9> bulk{};      // bulk stress_contact * area * gap(t)
  std::array<double, 9> difference{};  // (layers - bulk) / scale
  double scale = nan;                  // |trace of bulk| / 3
  double max_difference = nan;         // max |difference|
};

struct Analysis {
  std::string run_path;
  // Scene (from /parameters/toml) and layer geometry.
  double pressure = nan;  // p
  double density = nan;   // rho
  double diameter = 1.0;  // d (mean grain diameter, the unit of length)
  double L = nan;
  double area = nan;             // L^2 (or the /observables area attribute)
  double layer_thickness = nan;  // h
  double z_origin = nan;         // z0 of the layers (mean bottom-wall surface)
  double wall_diameter = nan;
  double amplitude = 0, frequency = 0, wall_speed = 0;
  double vibration_gamma = 0;  // rho d A (2 pi f)^2 / p

  Window window;
  CorrelationTime correlation;
  Estimate mu_wall;             // -<F_x>/<F_z> of /observables/walls/force_top, window
  Estimate mu_wall_thermo;      // the same from the /thermo shear rows in the window
  std::size_t thermo_rows = 0;  // /thermo shear rows in the window
  Estimate gap;                 // H = <z_top> - wall_diameter/2 - z0

  std::vector<double> z;  // [K] layer centres relative to z0
  std::vector<int> bulk;  // [K] 1 for the bulk layers
  std::vector<std::size_t> bulk_layers;
  std::vector<PaperLayer> paper_layers;
  std::vector<Profile> profiles;
  std::vector<TensorProfile> tensors;

  FitResult exponential;      // Theta0 exp(-z/z0) over the bulk layers
  FitResult plateau;          // Theta0 exp(-z/z0) + Theta_inf
  Estimate T0, T0_plateau;    // Theta0 p / rho
  double T0_reference = nan;  // (A 2 pi f)^2

  VirialCheck virial;
  std::vector<std::string> notes;  // warnings and skipped steps, for the reports

  const Profile& profile(const std::string& name) const;  // throws if unknown
  const TensorProfile& tensor(const std::string& name) const;
  std::size_t layers() const { return z.size(); }
};

// Runs the whole analysis. Throws std::runtime_error when the window is empty (naming the
// run's largest strain) or the options are invalid.
Analysis analyze(const RunData& run, const AnalysisOptions& options);

// Symmetric-tensor helpers (6 components xx yy zz xy xz yz).
using Sym6 = std::array<double, 6>;
// a^c = (15/2)(phi - I/3)
Sym6 contact_anisotropy(const Sym6& phi);
// a^n = 15/(2 f0) (N - (f0/3) I), f0 = tr N
Sym6 normal_anisotropy(const Sym6& N);
// a^t = (5/f0)(T - (tr T/3) I) (LAMMPS `compute fabric` form)
Sym6 tangential_anisotropy_lammps(const Sym6& T, double f0);
// a^t = (5/f0) T_v (vector form)
Sym6 tangential_anisotropy_vector(const Sym6& Tv, double f0);
// a = sqrt(a:a / 2)
double anisotropy_magnitude(const Sym6& a);

}  // namespace tremor::analysis
