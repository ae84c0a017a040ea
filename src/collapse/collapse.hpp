#pragma once
// `tremor collapse CAMPAIGN_DIR` (docs/collapse.md): the aggregate analysis of a campaign --
// the no-vibration laws Theta = c I^b and mu(I), the collapse mu Theta^alpha = F(I), the
// vibrating wall's T0 and z0, the fabric checks -- and its reports: collapse.h5,
// collapse.json, closure.toml, the table on stdout and the figures.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/collapse/campaign.hpp"
#include "src/collapse/fits.hpp"

namespace tremor::collapse {

enum class LayerChoice { bulk, paper, all };
// "bulk", "paper", "all"; throws ConfigError otherwise.
LayerChoice parse_layer_choice(const std::string& text);
const char* layer_choice_name(LayerChoice choice);

struct CollapseSettings {
  LayerChoice layers = LayerChoice::bulk;  // which records enter the fits
  double friction = nan;                   // mu_g analysed (collapse, walls, fabric, closure); NaN: most common
  double mu_min = 0.1;                     // the collapse excludes mu < mu_min
  double theta_max = 0.1;                  // stress-fabric check over Theta < theta_max
  double fabric_I = 1e-4;                  // fabric against Theta at I = fabric_I (1 +- fabric_window)
  double fabric_window = 0.2;
  double gamma_min = 10;        // z0 for the closure: mean over Gamma >= gamma_min
  std::size_t bootstrap = 200;  // bootstrap replicas over runs for the collapse errors
  std::uint64_t seed = 1;
  // The closure's choices (closure.toml): F's form, "log_quadratic" or "power_crossover";
  // s0 of the power-crossover F held at this value (NaN: fitted); the wall relation's
  // exponent s held at this value (NaN: fitted); a slip law fitted and written ([slip]).
  std::string F_form = "log_quadratic";
  double F_small_exponent = nan;
  double T0_exponent = nan;
  bool slip = false;
  // With slip: also a bottom slip law for vibrated points, fitted over the vibrated runs alone
  // with a ln Gamma term (closure.toml slip.bottom_vibrated).
  bool slip_vibrated = false;
  // The wall relation in closure.toml: "velocity_power" (T0 = k ((A 2 pi f)^2)^s) or
  // "drive_power" (Theta0 = k Gamma^m A~^q); both are fitted over the vibrated runs with
  // Gamma >= wall_gamma_min.
  std::string wall_form = "velocity_power";
  double wall_gamma_min = 0;
  // closure.toml's z0 and c from the fit of the temperature equation to the runs' Theta(z)
  // (temperature_fit below) instead of the mean exponential decay length and the
  // no-vibration c.
  bool fit_temperature = false;
  // Each vibrated run's wall value Theta(0), which the wall relations, the temperature fit and
  // the bottom slip law use: "exponential" (Theta0 of its exponential fit, an extrapolation to
  // z = 0), "layer" (the measured Theta of the layer next to the wall) or "fitted" (fitted with
  // (z0, c) by the temperature fit; needs fit_temperature).
  std::string wall_values = "exponential";
  // The decay length in closure.toml: "constant" (the paper) or "drive_power" (z0 = k Gamma^m
  // A~^q from each vibrated run's own z0 at the temperature fit's c; needs fit_temperature).
  std::string z0_form = "constant";
  // The z ranges [z_min, z_max] of layer centres [d] over which the exponential fit of
  // Theta(z) is repeated, to show how Theta0, T0's slope and z0 depend on the fit's range.
  std::vector<std::array<double, 2>> theta0_ranges{{1.0, 4.0}, {2.0, 5.0}, {2.0, 8.0}, {4.0, 8.0}};
};

// The no-vibration fits of one grain friction.
struct FrictionFits {
  double friction = nan;
  std::size_t runs = 0;
  Summary theta_power;  // Theta = c I^b
  Summary mu_of_I;      // ln mu = c0 + c1 ln I + c2 (ln I)^2
};

// One fabric anisotropy (a_c, a_n, a_t): against Theta at I ~ fabric_I, and a Theta^alpha vs I.
struct FabricFits {
  std::string name;
  double paper_exponent = nan;  // a ~ Theta^paper_exponent (-1/6, -2/5, -2/5)
  Summary vs_theta;             // a = c Theta^b
  Summary collapse;             // ln a + alpha ln Theta = quadratic in ln I
};

// The numbers of CAMPAIGN_DIR/closure.toml (format in docs/collapse.md).
struct Closure {
  bool ok = false;
  std::string message;                   // why not written
  double friction = nan;                 // the mu_g they belong to
  std::string F_form = "log_quadratic";  // or "power_crossover" (then format_version 2)
  double alpha = nan, alpha_error = nan;
  std::array<double, 3> F_coefficients{nan, nan, nan};
  // power_crossover: F = k I^s0 (1 + I/I_c)^(s1 - s0)
  double F_prefactor = nan, F_exponent_small = nan, F_exponent_large = nan, F_crossover_I = nan;
  // [slip] (format_version 2): ln I_s = g0 + g1 ln mu_wall + g2 ln Theta(wall) at each wall.
  bool has_slip = false;
  std::array<double, 3> slip_bottom{nan, nan, nan}, slip_top{nan, nan, nan};
  // slip.bottom_vibrated: ln I_s = g0 + g1 ln mu_wall + g2 ln Theta(0) + g3 ln Gamma at vibrated points.
  bool has_slip_vibrated = false;
  std::array<double, 4> slip_bottom_vibrated{nan, nan, nan, nan};
  std::array<double, 2> I_range{nan, nan};
  double c = nan, c_error = nan, b = nan, b_error = nan;
  double T0_prefactor = nan, T0_prefactor_error = nan, T0_exponent = nan, T0_exponent_error = nan;
  std::string wall_form = "velocity_power";  // or "drive_power" (then format_version 2)
  double theta0_prefactor = nan, theta0_prefactor_error = nan;
  double theta0_gamma_exponent = nan, theta0_gamma_exponent_error = nan;
  double theta0_amplitude_exponent = nan, theta0_amplitude_exponent_error = nan;
  double z0 = nan, z0_error = nan;
  // z0 = z0 Gamma^m_z A~^q_z at a vibrated point (format_version 2) instead of a constant.
  bool has_z0_drive = false;
  double z0_gamma_exponent = nan, z0_amplitude_exponent = nan;
  std::vector<std::string> held_out;  // directories of the points kept out of the fits
};

struct CollapseResult {
  Campaign campaign;
  CollapseSettings settings;
  double friction = nan;         // the mu_g analysed
  std::vector<int> selected;     // [records] in the chosen layers and of that friction
  std::vector<int> in_collapse;  // [records] used by the mu collapse
  std::vector<FrictionFits> no_vibration;
  Summary collapse;
  Summary collapse_crossover;     // the same with the power-crossover F
  Summary slip_bottom, slip_top;  // the wall slip laws (ln I_s on ln mu_wall, ln Theta_w)
  Summary slip_bottom_vibrated;   // the bottom law over the vibrated runs, with ln Gamma
  Summary T0;                     // T0 = k ((A 2 pi f)^2)^s
  Summary theta0_drive;           // Theta0 = k Gamma^m A~^q
  // The temperature equation z0^2 Theta'' - Theta + c I^a = 0 fitted to Theta(z) of every
  // run of the analysed friction, with each run's own I(z) as the source and its own wall
  // value Theta0 (the exponential fit; zero flux without vibration): z0, c, rms of ln Theta.
  Summary temperature_fit;
  // [runs]: the wall value fitted with the temperature equation (wall_values "fitted"; NaN
  // for the runs without one), and the wall value used (settings.wall_values; NaN without).
  std::vector<double> theta0_equation, wall_value;
  // [runs]: each vibrated run's own z0 of the temperature equation (z0_form "drive_power"),
  // and their law z0 = k Gamma^m A~^q (prefactor, gamma_exponent, amplitude_exponent, rms).
  std::vector<double> z0_equation;
  Summary z0_drive;
  // The wall fits repeated over settings.theta0_ranges (arrays per range: z_min, z_max,
  // runs, T0_exponent, gamma_exponent, amplitude_exponent with errors, drive_rms,
  // z0_mean with its error, z0_spread), and [runs][ranges] the Theta0 and z0 of each run.
  Summary theta0_ranges;
  std::vector<std::vector<double>> theta0_by_range, z0_by_range;
  // Both wall relations with the measured Theta of the layer next to the wall in place of
  // Theta0 (exponent, gamma_exponent, amplitude_exponent with errors, drive_rms, and the
  // geometric mean of Theta_wall_layer / Theta0 over the runs with both).
  Summary theta0_wall_layer;
  Summary z0;                         // mean z0 over z0_set
  std::string z0_set;                 // which runs the z0 mean covers
  std::vector<GroupMeans> z0_groups;  // by gamma (all vibrated), pressure, restitution, amplitude
  Summary stress_fabric;              // (mu_fabric - mu)/mu for Theta < theta_max
  std::vector<FabricFits> fabric;
  Closure closure;
  std::vector<std::string> notes;
};

// Runs every fit. Throws ConfigError if settings.friction matches no run.
CollapseResult analyze_campaign(Campaign campaign, const CollapseSettings& settings);

// closure.toml text (the tremor-closure format, version 1).
std::string format_closure(const Closure& closure, const std::string& campaign_dir);

// collapse.h5 (via a temporary and a rename), the JSON summary, the table.
void write_collapse_file(const CollapseResult& result, const std::string& path);
std::string format_collapse_json(const CollapseResult& result);
std::string format_collapse_table(const CollapseResult& result);

struct CollapseCommand {
  std::string campaign_dir;
  CollapseSettings settings;
  std::string layers = "bulk";
  bool json = false;
  bool plot = false;
  std::vector<std::string> hold_out;       // --hold-out: points kept out of every fit (validation set)
  std::vector<std::string> theta0_ranges;  // --theta0-ranges: "ZMIN:ZMAX" each (empty: the default)
};

// "ZMIN:ZMAX" with finite ZMIN < ZMAX; throws ConfigError naming --theta0-ranges otherwise.
std::array<double, 2> parse_theta0_range(const std::string& text);

// `tremor collapse`: reads the campaign, writes collapse.h5, collapse.json and (when every
// fit it needs succeeded) closure.toml into CAMPAIGN_DIR, prints the table or the JSON,
// and with `plot` draws the figures with scripts/plot_collapse.py. Returns the exit
// status (0, or 1 if the plot script failed); throws on errors.
int collapse_command(const CollapseCommand& command);

}  // namespace tremor::collapse
