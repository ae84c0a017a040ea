#pragma once
// The `tremor collapse` subcommand's command line (CLI11), for src/cli/main.cpp.
#include <CLI/CLI.hpp>

#include <string>

#include "src/collapse/collapse.hpp"

namespace tremor::collapse {

// Adds `collapse` to `app`; the parsed options land in `command`.
inline CLI::App* add_collapse_subcommand(CLI::App& app, CollapseCommand& command) {
  CLI::App* sub = app.add_subcommand(
      "collapse",
      "Aggregate analysis of a campaign (docs/collapse.md): Theta = c I^b and mu(I) without vibration, "
      "the collapse mu Theta^alpha = F(I), the wall's T0 and z0, the fabric checks; writes "
      "CAMPAIGN_DIR/collapse.h5, collapse.json and closure.toml and prints a table");
  CollapseSettings& s = command.settings;
  sub->add_option("campaign_dir", command.campaign_dir,
                  "Campaign directory: index.csv (else every subdirectory holding analysis.h5)")
      ->required()
      ->type_name("CAMPAIGN_DIR");
  sub->add_option("--layers", command.layers,
                  "Records used by the fits: bulk (all bulk layers), paper (the layers at z = 2, 4, 6 d) or all")
      ->type_name("WHICH")
      ->capture_default_str()
      ->check(CLI::IsMember({"bulk", "paper", "all"}));
  sub->add_option("--friction", s.friction,
                  "Grain friction mu_g whose runs give the collapse, the wall fits, the fabric and closure.toml "
                  "(default: the most common in the campaign)")
      ->type_name("MU_G")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--mu-min", s.mu_min, "The collapse excludes records with mu below this")
      ->type_name("MU")
      ->capture_default_str();
  sub->add_option("--fabric-I", s.fabric_I, "Inertial number at which the fabric is fitted against Theta")
      ->type_name("I")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--fabric-window", s.fabric_window, "Relative half-width of that I window (0.2: +-20%)")
      ->type_name("FRACTION")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--theta-max", s.theta_max, "The stress-fabric check covers records with Theta below this")
      ->type_name("THETA")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--gamma-min", s.gamma_min, "z0 of the closure: mean over the vibrated runs with Gamma >= this")
      ->type_name("GAMMA")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--bootstrap", s.bootstrap, "Bootstrap resamples over runs for the collapse errors (0: none)")
      ->type_name("N")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  sub->add_option("--seed", s.seed, "Seed of the bootstrap")->type_name("N")->capture_default_str();
  sub->add_option("--F-form", s.F_form,
                  "Form of F in closure.toml: log_quadratic (ln F quadratic in ln I) or power_crossover "
                  "(F = k I^s0 (1 + I/I_c)^(s1 - s0)); both are fitted and reported")
      ->type_name("FORM")
      ->capture_default_str()
      ->check(CLI::IsMember({"log_quadratic", "power_crossover"}));
  sub->add_option("--F-small-exponent", s.F_small_exponent,
                  "Hold s0, the small-I exponent of the power-crossover F, at this value (default: fitted)")
      ->type_name("S0")
      ->check(CLI::PositiveNumber);
  sub->add_option("--T0-exponent", s.T0_exponent,
                  "Hold the exponent s of the wall relation T0 = k ((A 2 pi f)^2)^s at this value (the paper: 1; "
                  "default: fitted)")
      ->type_name("S")
      ->check(CLI::PositiveNumber);
  sub->add_option("--wall-form", s.wall_form,
                  "Wall relation in closure.toml: velocity_power (T0 = k ((A 2 pi f)^2)^s) or drive_power "
                  "(Theta0 = k Gamma^m A~^q); both are fitted and reported")
      ->type_name("FORM")
      ->capture_default_str()
      ->check(CLI::IsMember({"velocity_power", "drive_power"}));
  sub->add_option("--wall-gamma-min", s.wall_gamma_min,
                  "The wall relations are fitted over the vibrated runs with Gamma >= this (0: all)")
      ->type_name("GAMMA")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  sub->add_flag("--slip", s.slip,
                "Fit the wall slip (ln I_s = g0 + g1 ln mu_wall + g2 ln Theta of the layer next to each wall) and "
                "write it to closure.toml ([slip])");
  sub->add_flag("--slip-vibrated", s.slip_vibrated,
                "With --slip: also write the bottom slip law of the vibrated runs alone, with a ln Gamma term "
                "(slip.bottom_vibrated), which the closure uses at vibrated points");
  sub->add_flag("--fit-temperature", s.fit_temperature,
                "Take closure.toml's z0 and c from a fit of the temperature equation to every run's Theta(z), each "
                "with its own I(z) as the source and its own wall value, instead of the mean decay length and the "
                "no-vibration c");
  sub->add_option("--wall-values", s.wall_values,
                  "Each vibrated run's wall value Theta(0) for the wall relations, the temperature fit and the bottom "
                  "slip law: exponential (Theta0 of the exponential fit, extrapolated to z = 0), layer (the measured "
                  "Theta of the layer next to the wall) or fitted (fitted with z0 and c; needs --fit-temperature)")
      ->type_name("WHICH")
      ->capture_default_str()
      ->check(CLI::IsMember({"exponential", "layer", "fitted"}));
  sub->add_option("--z0-form", s.z0_form,
                  "Decay length in closure.toml: constant (the paper) or drive_power (z0 = k Gamma^m A~^q, from each "
                  "vibrated run's own z0 at the temperature fit's c; needs --fit-temperature)")
      ->type_name("FORM")
      ->capture_default_str()
      ->check(CLI::IsMember({"constant", "drive_power"}));
  sub->add_option("--theta0-ranges", command.theta0_ranges,
                  "z ranges (layer centres, d; ZMIN:ZMAX, comma-separated) over which the exponential fit of "
                  "Theta(z) is repeated to show how Theta0, the wall relations and z0 depend on the range "
                  "(default 1:4,2:5,2:8,4:8)")
      ->delimiter(',')
      ->type_name("ZMIN:ZMAX,...");
  sub->add_option("--hold-out", command.hold_out,
                  "Points (index.csv point numbers or directory names, comma-separated) kept out of every fit; "
                  "closure.toml lists them and `tremor validate-model` checks the model on them")
      ->delimiter(',')
      ->type_name("POINT,...");
  sub->add_flag("--json", command.json, "Print the JSON summary instead of the table (notes go to stderr)");
  sub->add_flag("--plot", command.plot,
                "Also draw collapse_fig1b..5.png into CAMPAIGN_DIR with scripts/plot_collapse.py (/usr/bin/python3)");
  return sub;
}

}  // namespace tremor::collapse
