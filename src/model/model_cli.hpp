#pragma once
// The options of `tremor model` (docs/model.md) for the command line in src/cli/main.cpp.
// Header-only: only the executable links CLI11.
#include <CLI/CLI.hpp>

#include "src/model/model_command.hpp"

namespace tremor::model {

inline CLI::App* add_model_subcommand(CLI::App& app, ModelCommand& options) {
  CLI::App* model = app.add_subcommand(
      "model",
      "Closure prediction (docs/model.md): solves z0^2 Theta'' - Theta + c I^a = 0 between the walls, "
      "coupled with mu = F(I) Theta^(-alpha) = mu_wall, for Theta(z), I(z), v(z) and mu_wall; "
      "simulation units d = rho = k_n/d = 1");
  model
      ->add_option("--calibration", options.calibration,
                   "Closure calibration (TOML, format \"tremor-closure\", written by `tremor collapse`)")
      ->required()
      ->type_name("closure.toml");
  model->add_option("--gamma", options.gamma, "Gamma = rho d A (2 pi f)^2 / p; 0: no vibration")
      ->type_name("G")
      ->capture_default_str();
  model->add_option("--amplitude", options.amplitude, "Vibration amplitude A~ = A/d; 0: no vibration")
      ->type_name("A")
      ->capture_default_str();
  model->add_option("--pressure", options.pressure, "Confining pressure p~ = p/E (> 0)")->required()->type_name("P");
  CLI::Option* speed = model->add_option("--wall-speed", options.wall_speed, "Top-wall speed v [d/t]")->type_name("V");
  CLI::Option* inertial = model
                              ->add_option("--inertial-number", options.inertial_number,
                                           "Instead of --wall-speed: I_wall = v d / (H sqrt(p/rho))")
                              ->type_name("I");
  speed->excludes(inertial);
  model->add_option("--height", options.height, "Gap H between the walls [d]")->required()->type_name("H");
  model->add_option("--points", options.points, "Grid nodes, both walls included")
      ->type_name("N")
      ->capture_default_str()
      ->check(CLI::Range(3, 10000000));
  model
      ->add_option("--top-bc", options.top_boundary,
                   "Sheared wall: flux (dTheta/dz = 0) or equilibrium (Theta = c I^a there)")
      ->type_name("flux|equilibrium")
      ->capture_default_str()
      ->check(CLI::IsMember({"flux", "equilibrium"}));
  model
      ->add_option("--extrapolate", options.extrapolate,
                   "Use F this many decades of I beyond rheology.I_range on each side")
      ->type_name("DECADES")
      ->capture_default_str();
  model
      ->add_option("--tolerance", options.tolerance,
                   "Newton converges when max |dTheta|/Theta and |d ln mu_wall| of an update are below this")
      ->type_name("TOL")
      ->capture_default_str();
  model->add_option("--max-iterations", options.max_iterations, "Newton iterations per solve")
      ->type_name("N")
      ->capture_default_str();
  model->add_flag("--transient", options.transient,
                  "Also integrate (1/B) dTheta/dt = ... by backward Euler from the no-vibration state to --t-end; "
                  "prints the final profile");
  model->add_option("--t-end", options.t_end, "End of the transient [t_p = d sqrt(rho/p)]")->type_name("T");
  model->add_option("--dt", options.dt, "Time step of the transient [t_p]; default t_end/1000")->type_name("DT");
  model->add_option("--rate", options.rate, "B, the relaxation rate of Theta [1/t_p] (transient only)")
      ->type_name("B")
      ->capture_default_str();
  model->add_flag("--json", options.json, "Print one JSON object instead of the table");
  model->add_option("--out,-o", options.out, "Also write the profile to FILE: .h5 (HDF5) or .csv")->type_name("FILE");
  return model;
}

}  // namespace tremor::model
