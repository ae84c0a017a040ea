#pragma once
// `tremor model` (docs/model.md): the closure's prediction of Theta(z), I(z), v(z) and
// mu_wall for a sheared, vibrated flow, from a calibration file written by `tremor collapse`.
// Simulation units d = rho = 1 and E = k_n/d = 1 (so p = p~); times of the transient in
// t_p = d sqrt(rho/p).
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "src/model/calibration.hpp"
#include "src/model/closure_solver.hpp"

namespace tremor::model {

struct ModelCommand {
  std::string calibration;            // --calibration: closure.toml
  double gamma = 0;                   // --gamma: Gamma = rho d A (2 pi f)^2 / p; 0: no vibration
  double amplitude = 0;               // --amplitude: A~ = A/d; 0: no vibration
  double pressure = 0;                // --pressure: p~ (> 0)
  double wall_speed = 0;              // --wall-speed: top-wall speed v [d/t] ...
  double inertial_number = 0;         // --inertial-number: ... or I_wall = v d / (H sqrt(p/rho))
  double height = 0;                  // --height: gap H [d]
  std::size_t points = 201;           // --points: grid nodes, both walls included
  std::string top_boundary = "flux";  // --top-bc: "flux" or "equilibrium"
  double extrapolate = 0;             // --extrapolate: decades of I beyond rheology.I_range on each side
  double tolerance = 1e-10;           // --tolerance: Newton convergence (relative update)
  int max_iterations = 50;            // --max-iterations: per Newton solve
  bool transient = false;             // --transient
  double t_end = 0;                   // --t-end [t_p]
  double dt = 0;                      // --dt [t_p]; 0: t_end / 1000
  double rate = 1;                    // --rate: B [1/t_p]
  bool json = false;                  // --json
  std::string out;                    // --out: profile.h5 or profile.csv
};

// "flux" or "equilibrium" (--top-bc); throws ConfigError naming the option otherwise.
TopBoundary parse_top_boundary(const std::string& name);

// Theta0 = rho T0 / p with T0 = k ((A 2 pi f)^2)^s and (A 2 pi f)^2 = Gamma p A / (rho d)
// (wall form velocity_power), or Theta0 = k_Theta Gamma^m A~^q (drive_power); none without
// vibration (Gamma = 0 or A = 0).
std::optional<double> wall_temperature(const ClosureCalibration& calibration, double gamma, double amplitude,
                                       double pressure);

// The vibration frequency f = sqrt(Gamma p / (rho d A)) / (2 pi) [1/t]; NaN without vibration.
double vibration_frequency(double gamma, double amplitude, double pressure);

// The closure's constants from the calibration, with F used over rheology.I_range widened
// by `extrapolate_decades` on each side. Throws ConfigError (naming
// rheology.F_coefficients) if F does not increase over that range.
ClosureLaw closure_law(const ClosureCalibration& calibration, double extrapolate_decades);

// The decay length z0 [d] of a point: the calibration's z0, or z0 Gamma^m_z A~^q_z for a
// vibrated point when the calibration has the drive exponents.
double decay_length(const ClosureCalibration& calibration, double gamma, double amplitude);

// The closure law of one point: closure_law with that point's decay length and, at a vibrated
// point with slip.bottom_vibrated, its bottom slip (the ln Gamma term folded into g0).
ClosureLaw point_law(const ClosureCalibration& calibration, double extrapolate_decades, double gamma, double amplitude);

struct ModelPrediction {
  ClosureState state;                    // Theta(z), I(z), mu_wall: the steady state, or the transient's end
  std::vector<double> velocity;          // v(z) [d/t] in the frame of the vibrating wall: v(0) = its slip
                                         // (0 without a slip law), v(H) = v minus the top wall's slip
  bool has_slip = false;                 // the calibration has a slip law
  std::vector<double> shear_rate;        // gammadot(z) = I sqrt(p/rho)/d [1/t]
  std::optional<double> theta0;          // wall temperature; none: no vibration
  double frequency = 0;                  // NaN without vibration
  double z0 = 0;                         // the decay length used [d] (decay_length)
  double wall_inertial_number = 0;       // I_wall
  double wall_speed = 0;                 // v [d/t]
  std::optional<SteadySolution> steady;  // absent only if a transient was asked and the steady solve failed
  std::string steady_failure;
  std::optional<TransientSolution> transient;
  std::vector<std::string> notes;  // warnings about the inputs (printed, and in the JSON)
};

// Validates the command's numbers (ConfigError naming the option) and solves.
ModelPrediction predict(const ClosureCalibration& calibration, const ModelCommand& command);

// The report: a header, mu_wall and the table z, Theta, I, v; or one JSON object.
std::string format_model_table(const ModelCommand& command, const ModelPrediction& prediction);
std::string format_model_json(const ModelCommand& command, const ModelPrediction& prediction);

// The profile (and the transient, if any) as HDF5 (.h5) or CSV (.csv), chosen by the extension.
void write_model_output(const std::string& path, const ModelCommand& command, const ModelPrediction& prediction);

// `tremor model`: reads the calibration, predicts, prints, writes --out. Returns 0; throws
// ConfigError for bad input, ClosureError when the solver fails.
int model_command(const ModelCommand& command);

}  // namespace tremor::model
