// `tremor collapse` (src/collapse): synthetic campaigns built from known laws -- Theta = c I^b
// without vibration, mu = F(I) Theta^(-alpha), T0 = k ((A 2 pi f)^2)^s, Theta(z) = Theta0
// exp(-z/z0), fabric a = g(I) Theta^e -- written with the real writers (analysis.h5 by
// analysis::write_analysis_file, run.h5 by RunFile) and read back through the command.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "src/analysis/profiles.hpp"
#include "src/analysis/report.hpp"
#include "src/analysis/statistics.hpp"
#include "src/collapse/campaign.hpp"
#include "src/collapse/collapse.hpp"
#include "src/collapse/fits.hpp"
#include "src/config/config.hpp"
#include "src/io/run_file.hpp"
#include "src/model/calibration.hpp"
#include "src/model/model_command.hpp"
#include "tests/support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace tremor;
using namespace tremor::collapse;
using tremor::analysis::Analysis;
using tremor::analysis::Profile;
using tremor::testing::TempDir;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The laws of the synthetic campaign.
struct Laws {
  double alpha = 1.0 / 6.0;
  double F[3] = {-0.5, 0.25, -0.005};  // ln F = F0 + F1 ln I + F2 ln^2 I
  double c = 2.0, b = 1.5;             // mu_g = 0.5: Theta = c I^b without vibration
  double c_frictionless = 0.5, b_frictionless = 1.0;
  double T0_k = 0.8, T0_s = 1.0;     // T0 = k ((A 2 pi f)^2)^s
  double z0 = 2.0, z0_gamma3 = 1.4;  // decay length for Gamma >= 10 and Gamma = 3
  double fabric_k[3] = {0.6, 0.5, 0.2};
  double fabric_e[3] = {-1.0 / 6.0, -0.4, -0.4};
  double fabric_I_power = 0.1;  // a = k I^0.1 Theta^e
  double noise_mu = 0.01, noise_theta = 0.02, noise_I = 0.005;
  double stress_fabric_factor = 0;  // > 0: a_t set so that mu_fabric = factor * mu (Theta < 0.1)

  double ln_F(double I) const {
    const double x = std::log(I);
    return F[0] + F[1] * x + F[2] * x * x;
  }
};

struct Point {
  double friction = 0.5, restitution = 0.5, pressure = 1e-3;
  double gamma = 0, amplitude = 0, I = 1e-3;
  bool write_run_h5 = true;
};

constexpr std::size_t kLayers = 10;  // centres z = k + 1/2; bulk layers 1..8; paper layers 1, 3, 5

Profile profile(const std::string& name, const std::vector<double>& value, const std::vector<double>& error) {
  Profile p;
  p.name = name;
  p.unit = "1";
  p.value = value;
  p.error = error;
  return p;
}

// Writes DIR/analysis.h5 (and DIR/run.h5) of one synthetic point.
void write_point(const fs::path& dir, const Point& pt, const Laws& laws, std::mt19937_64& rng) {
  fs::create_directories(dir);
  std::normal_distribution<double> normal(0.0, 1.0);
  Config config;
  config.contact.friction = pt.friction;
  config.contact.restitution = pt.restitution;
  config.drive.pressure = pt.pressure;
  config.drive.inertial_number = pt.I;
  config.drive.gamma = pt.gamma;
  config.drive.amplitude = pt.amplitude;
  resolve(config);
  if (pt.write_run_h5) {
    RunFileInfo info;
    info.parameters_toml = to_toml(config);
    info.tremor_version = "test";
    const RunFile run((dir / "run.h5").string(), info);
  }

  Analysis a;
  a.run_path = (dir / "run.h5").string();
  a.pressure = pt.pressure;
  a.density = 1.0;
  a.L = 10;
  a.area = 100;
  a.layer_thickness = 1.0;
  a.z_origin = 0.0;
  a.wall_diameter = 1.0;
  a.amplitude = pt.amplitude;
  a.vibration_gamma = pt.gamma;
  a.frequency = pt.gamma > 0 ? std::sqrt(pt.gamma * pt.pressure / (a.density * pt.amplitude)) / (2 * kPi) : 0.0;
  a.wall_speed = 0.01;
  const bool vibrated = pt.gamma > 0;
  const double x_ref = std::pow(2 * kPi * a.frequency * pt.amplitude, 2);
  const double theta0 = vibrated ? laws.T0_k * std::pow(x_ref, laws.T0_s) * a.density / pt.pressure : 0.0;
  const double z0 = pt.gamma >= 10 ? laws.z0 : laws.z0_gamma3;
  const double c = pt.friction > 0 ? laws.c : laws.c_frictionless;
  const double b = pt.friction > 0 ? laws.b : laws.b_frictionless;

  std::vector<double> mu(kLayers), mu_e(kLayers), I(kLayers), I_e(kLayers), th(kLayers), th_e(kLayers);
  std::vector<std::vector<double>> fab(3, std::vector<double>(kLayers)), fab_e(3, std::vector<double>(kLayers));
  std::vector<double> mu_fab(kLayers), ones(kLayers, 1.0), zeros(kLayers, 0.0);
  for (std::size_t k = 0; k < kLayers; ++k) {
    const double z = static_cast<double>(k) + 0.5;
    a.z.push_back(z);
    const bool bulk = k >= 1 && k <= 8;
    a.bulk.push_back(bulk ? 1 : 0);
    if (bulk) a.bulk_layers.push_back(k);
    const double I_true = vibrated ? pt.I * (1.0 + 0.05 * (z - 5.0) / 5.0) : pt.I;
    const double theta_true = vibrated ? theta0 * std::exp(-z / z0) : c * std::pow(I_true, b);
    th[k] = theta_true * std::exp(laws.noise_theta * normal(rng));
    th_e[k] = laws.noise_theta * th[k];
    I[k] = I_true * std::exp(laws.noise_I * normal(rng));
    I_e[k] = laws.noise_I * I[k];
    const double mu_true = std::exp(laws.ln_F(I_true)) * std::pow(theta_true, -laws.alpha);
    mu[k] = mu_true * std::exp(laws.noise_mu * normal(rng));
    mu_e[k] = laws.noise_mu * mu[k];
    for (std::size_t j = 0; j < 3; ++j) {
      fab[j][k] = laws.fabric_k[j] * std::pow(I_true, laws.fabric_I_power) * std::pow(theta_true, laws.fabric_e[j]) *
                  std::exp(0.01 * normal(rng));
      fab_e[j][k] = 0.01 * fab[j][k];
    }
    if (laws.stress_fabric_factor > 0) {
      // mu_fabric = factor * mu below Theta = 0.1, 0.5 mu above (excluded by the check).
      const double factor = th[k] < 0.1 ? laws.stress_fabric_factor : 0.5;
      fab[2][k] = (factor * mu[k] / 0.4 - fab[0][k] - fab[1][k]) / 1.5;
    }
    mu_fab[k] = 0.4 * (fab[0][k] + fab[1][k] + 1.5 * fab[2][k]);
  }
  for (double target : {2.0, 4.0, 6.0}) {
    analysis::PaperLayer p;
    p.target = target;
    p.layer = static_cast<std::size_t>(target - 1.0);  // ties go to the lower layer: z = 1.5, 3.5, 5.5
    p.z = a.z[p.layer];
    p.bulk = true;
    a.paper_layers.push_back(p);
  }
  a.profiles = {profile("mu", mu, mu_e),
                profile("I", I, I_e),
                profile("Theta", th, th_e),
                profile("a_c", fab[0], fab_e[0]),
                profile("a_n", fab[1], fab_e[1]),
                profile("a_t", fab[2], fab_e[2]),
                profile("mu_fabric", mu_fab, zeros),
                profile("sigma_zz_over_p", ones, zeros),
                profile("sigma_xz_over_mu_wall_p", ones, zeros)};
  // The wall fit, by the analysis' own exponential fit over the bulk layers.
  std::vector<double> zb, tb, eb;
  for (std::size_t k : a.bulk_layers) {
    zb.push_back(a.z[k]);
    tb.push_back(th[k]);
    eb.push_back(th_e[k]);
  }
  a.T0_reference = x_ref;
  if (vibrated) {
    a.exponential = analysis::fit_exponential(zb, tb, eb);
    a.T0 = {a.exponential.value(0) * pt.pressure / a.density, a.exponential.error(0) * pt.pressure / a.density};
  } else {
    a.exponential.message = "no vibration";
  }
  analysis::write_analysis_file(a, (dir / "analysis.h5").string());
}

// A campaign directory with index.csv; returns the points written.
std::vector<Point> paper_like_points() {
  std::vector<Point> points;
  for (double I : {1e-4, 3e-4, 1e-3, 3e-3, 1e-2}) {
    Point p;
    p.I = I;
    points.push_back(p);
    p.friction = 0.0;
    points.push_back(p);
  }
  for (double gamma : {3.0, 10.0, 30.0, 100.0})
    for (double amplitude : {0.001, 0.01, 0.03})
      for (double I : {1e-4, 1e-3, 1e-2}) {
        Point p;
        p.gamma = gamma;
        p.amplitude = amplitude;
        p.I = I;
        p.restitution = amplitude == 0.01 ? 0.2 : 0.5;
        points.push_back(p);
      }
  return points;
}

void write_campaign(const fs::path& dir, const std::vector<Point>& points, const Laws& laws, unsigned seed = 3,
                    bool with_index = true) {
  std::mt19937_64 rng(seed);
  std::ofstream index;
  if (with_index) {
    index.open(dir / "index.csv");
    index << "point,dir,status,drive.gamma,drive.amplitude,contact.friction\n";
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::string name = "p" + std::to_string(i);
    write_point(dir / name, points[i], laws, rng);
    if (with_index)
      index << i << "," << name << ",done," << points[i].gamma << "," << points[i].amplitude << ","
            << points[i].friction << "\n";
  }
}

CollapseResult run_collapse(const fs::path& dir, CollapseSettings settings = {}) {
  return analyze_campaign(read_campaign(dir.string()), settings);
}

const FrictionFits* fits_of(const CollapseResult& r, double friction) {
  for (const FrictionFits& f : r.no_vibration)
    if (same_value(f.friction, friction)) return &f;
  return nullptr;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

double h5_attribute(const fs::path& file, const std::string& object, const std::string& name) {
  const hid_t f = H5Fopen(file.string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(f, 0);
  double value = std::nan("");
  const hid_t a = H5Aopen_by_name(f, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a >= 0) {
    H5Aread(a, H5T_NATIVE_DOUBLE, &value);
    H5Aclose(a);
  }
  H5Fclose(f);
  return value;
}

}  // namespace

TEST(Collapse, RecoversTheLawsOfASyntheticCampaign) {
  TempDir tmp("tremor_test_collapse");
  const Laws laws;
  write_campaign(tmp.path(), paper_like_points(), laws);
  CollapseCommand command;
  command.campaign_dir = tmp.path().string();
  command.plot = true;
  ASSERT_EQ(collapse_command(command), 0);
  // The figures, where Python has the modules (otherwise the command only notes it).
  if (std::system("/usr/bin/python3 -c 'import numpy, h5py, matplotlib' 2>/dev/null") == 0) {
    for (const char* fig : {"1b", "2", "3", "4", "5"})
      EXPECT_GT(fs::file_size(tmp.path() / fmt::format("collapse_fig{}.png", fig)), 10000u) << fig;
  }
  const CollapseResult r = run_collapse(tmp.path());

  EXPECT_EQ(r.campaign.runs.size(), 46u);
  EXPECT_DOUBLE_EQ(r.friction, 0.5);  // the most common friction
  // Without vibration: Theta = c I^b per friction.
  const FrictionFits* f05 = fits_of(r, 0.5);
  const FrictionFits* f0 = fits_of(r, 0.0);
  ASSERT_NE(f05, nullptr);
  ASSERT_NE(f0, nullptr);
  ASSERT_TRUE(f05->theta_power.ok) << f05->theta_power.message;
  EXPECT_NEAR(f05->theta_power.estimate("b").value, 1.5, 0.02);
  EXPECT_NEAR(f05->theta_power.estimate("c").value, 2.0, 0.1);
  EXPECT_GT(f05->theta_power.estimate("b").error, 0.0);
  EXPECT_LT(f05->theta_power.estimate("b").error, 0.02);
  ASSERT_TRUE(f0->theta_power.ok);
  EXPECT_NEAR(f0->theta_power.estimate("b").value, 1.0, 0.02);
  EXPECT_NEAR(f0->theta_power.estimate("c").value, 0.5, 0.03);
  // mu(I) without vibration = F(I) (c I^b)^(-alpha): ln mu is exactly log-quadratic.
  ASSERT_TRUE(f05->mu_of_I.ok);
  // (8 layers x 5 runs with 1% noise: the errors are about 0.01 and 0.0007; within 4 of them.)
  const Estimate mu_c1 = f05->mu_of_I.estimate("c1"), mu_c2 = f05->mu_of_I.estimate("c2");
  EXPECT_LT(mu_c1.error, 0.02);
  EXPECT_LT(mu_c2.error, 0.0015);
  EXPECT_NEAR(mu_c1.value, laws.F[1] - laws.alpha * laws.b, 4 * mu_c1.error);
  EXPECT_NEAR(mu_c2.value, laws.F[2], 4 * mu_c2.error);
  EXPECT_NEAR(f05->mu_of_I.estimate("c0").value, laws.F[0] - laws.alpha * std::log(laws.c),
              4 * f05->mu_of_I.estimate("c0").error);

  // The collapse.
  const Summary& col = r.collapse;
  ASSERT_TRUE(col.ok) << col.message;
  const Estimate alpha = col.estimate("alpha");
  EXPECT_NEAR(alpha.value, 1.0 / 6.0, 0.01);
  EXPECT_GT(alpha.error, 0.0);
  EXPECT_LT(alpha.error, 0.01);
  EXPECT_EQ(col.number("error_from_bootstrap"), 1.0);
  EXPECT_GE(col.number("bootstrap"), 150.0);
  EXPECT_NEAR(col.estimate("c0").value, laws.F[0], 0.08);
  EXPECT_NEAR(col.estimate("c1").value, laws.F[1], 0.02);
  EXPECT_NEAR(col.estimate("c2").value, laws.F[2], 0.002);
  EXPECT_LT(col.number("scatter_after"), 0.02);  // noise: 0.01 in ln mu, 0.02/6 through Theta
  EXPECT_GT(col.number("scatter_before"), 5 * col.number("scatter_after"));
  // mu < 0.1 records are excluded.
  for (std::size_t i = 0; i < r.campaign.records.size(); ++i)
    if (r.in_collapse[i]) {
      EXPECT_GE(r.campaign.records[i].mu.value, 0.1);
    }
  // The scan of the objective has its minimum at the fitted alpha (the centre).
  const std::vector<double> scan = col.array("scan_scatter");
  ASSERT_EQ(scan.size(), 101u);
  for (std::size_t k = 0; k < scan.size(); ++k)
    if (k != 50) {
      EXPECT_GT(scan[k], scan[50]) << k;
    }

  // The wall.
  ASSERT_TRUE(r.T0.ok) << r.T0.message;
  EXPECT_NEAR(r.T0.estimate("exponent").value, 1.0, 0.02);
  EXPECT_NEAR(r.T0.estimate("prefactor").value, 0.8, 0.04);
  EXPECT_NEAR(r.T0.number("ratio_geometric_mean"), 0.8, 0.04);
  ASSERT_TRUE(r.z0.ok);
  EXPECT_NEAR(r.z0.estimate("mean").value, 2.0, 0.05);
  EXPECT_EQ(r.z0.number("count"), 27.0);  // Gamma 10, 30, 100 x 3 amplitudes x 3 I
  const GroupMeans& by_gamma = r.z0_groups[0];
  ASSERT_EQ(by_gamma.keys.size(), 4u);
  EXPECT_DOUBLE_EQ(by_gamma.keys[0], 3.0);
  EXPECT_NEAR(by_gamma.means[0], 1.4, 0.05);
  for (std::size_t g = 1; g < 4; ++g) EXPECT_NEAR(by_gamma.means[g], 2.0, 0.05);
  const GroupMeans& by_restitution = r.z0_groups[2];
  ASSERT_EQ(by_restitution.keys.size(), 2u);
  EXPECT_EQ(by_restitution.counts[0], 9.0);  // e_n = 0.2: amplitude 0.01

  // Fabric against Theta at I = 1e-4 and the a Theta^alpha collapse.
  ASSERT_EQ(r.fabric.size(), 3u);
  for (std::size_t j = 0; j < 3; ++j) {
    const FabricFits& f = r.fabric[j];
    ASSERT_TRUE(f.vs_theta.ok) << f.name << ": " << f.vs_theta.message;
    EXPECT_NEAR(f.vs_theta.estimate("b").value, laws.fabric_e[j], 0.02) << f.name;
    ASSERT_TRUE(f.collapse.ok) << f.name << ": " << f.collapse.message;
    EXPECT_NEAR(f.collapse.estimate("alpha").value, -laws.fabric_e[j], 0.02) << f.name;
    EXPECT_LT(f.collapse.number("scatter_after"), f.collapse.number("scatter_before")) << f.name;
  }

  // closure.toml: parsed back, it holds the fitted numbers.
  ASSERT_TRUE(r.closure.ok) << r.closure.message;
  const fs::path closure = tmp.path() / "closure.toml";
  ASSERT_TRUE(fs::exists(closure));
  const toml::table t = toml::parse_file(closure.string());
  EXPECT_EQ(t["format"].value<std::string>().value_or(""), "tremor-closure");
  EXPECT_EQ(t["format_version"].value<std::int64_t>().value_or(0), 1);
  auto number = [&](const char* section, const char* key) {
    const auto v = t[section][key].value<double>();
    EXPECT_TRUE(v.has_value()) << section << "." << key;
    return v.value_or(std::nan(""));
  };
  EXPECT_DOUBLE_EQ(number("rheology", "alpha"), alpha.value);
  EXPECT_DOUBLE_EQ(number("rheology", "alpha_error"), alpha.error);
  const toml::array* F = t["rheology"]["F_coefficients"].as_array();
  ASSERT_NE(F, nullptr);
  ASSERT_EQ(F->size(), 3u);
  for (std::size_t j = 0; j < 3; ++j)
    EXPECT_DOUBLE_EQ((*F)[j].value<double>().value_or(0), col.estimate("c" + std::to_string(j)).value);
  const toml::array* I_range = t["rheology"]["I_range"].as_array();
  ASSERT_NE(I_range, nullptr);
  EXPECT_DOUBLE_EQ((*I_range)[0].value<double>().value_or(0), col.number("I_min"));
  EXPECT_DOUBLE_EQ(number("source", "b"), f05->theta_power.estimate("b").value);
  EXPECT_DOUBLE_EQ(number("source", "c"), f05->theta_power.estimate("c").value);
  EXPECT_DOUBLE_EQ(number("source", "c_error"), f05->theta_power.estimate("c").error);
  EXPECT_DOUBLE_EQ(number("wall", "T0_prefactor"), r.T0.estimate("prefactor").value);
  EXPECT_DOUBLE_EQ(number("wall", "T0_exponent_error"), r.T0.estimate("exponent").error);
  EXPECT_DOUBLE_EQ(number("wall", "z0"), r.z0.estimate("mean").value);
  EXPECT_DOUBLE_EQ(number("wall", "z0_error"), r.z0.estimate("mean").error);

  // collapse.h5 and collapse.json hold the same numbers.
  const fs::path h5 = tmp.path() / "collapse.h5";
  EXPECT_DOUBLE_EQ(h5_attribute(h5, "/collapse", "alpha"), alpha.value);
  EXPECT_DOUBLE_EQ(h5_attribute(h5, "/walls/z0", "mean"), r.z0.estimate("mean").value);
  EXPECT_DOUBLE_EQ(h5_attribute(h5, "/no_vibration/friction_0/theta_power", "b"), f05->theta_power.estimate("b").value);
  const std::string json = read_text(tmp.path() / "collapse.json");
  EXPECT_NE(json.find(fmt::format("\"alpha\": {{\"value\": {}", alpha.value)), std::string::npos);
  EXPECT_EQ(json, format_collapse_json(r));
}

// A closure that its own readers (tremor model, validate-model) would refuse is not written:
// here the wall temperature falls as the wall's velocity grows, a negative T0 exponent.
TEST(Collapse, AClosureItsReadersRefuseIsNotWritten) {
  TempDir tmp("tremor_test_collapse");
  Laws laws;
  laws.T0_k = 0.02;
  laws.T0_s = -0.2;
  write_campaign(tmp.path(), paper_like_points(), laws);
  std::ofstream(tmp.path() / "closure.toml") << "stale\n";
  CollapseCommand command;
  command.campaign_dir = tmp.path().string();
  command.json = true;
  ASSERT_EQ(collapse_command(command), 0);
  const CollapseResult r = run_collapse(tmp.path());
  ASSERT_TRUE(r.T0.ok) << r.T0.message;
  EXPECT_NEAR(r.T0.estimate("exponent").value, -0.2, 0.05);
  EXPECT_FALSE(fs::exists(tmp.path() / "closure.toml"));  // neither written nor the stale one kept
  const std::string json = read_text(tmp.path() / "collapse.json");
  EXPECT_NE(json.find("\"closure\": {\"ok\": false"), std::string::npos);
  EXPECT_NE(json.find("wall.T0_exponent"), std::string::npos) << json.substr(json.find("\"closure\""), 600);
}

TEST(Collapse, DataWithoutThetaDependenceGiveAlphaNearZero) {
  TempDir tmp("tremor_test_collapse");
  Laws laws;
  laws.alpha = 0.0;
  write_campaign(tmp.path(), paper_like_points(), laws, 5);
  const CollapseResult r = run_collapse(tmp.path());
  ASSERT_TRUE(r.collapse.ok) << r.collapse.message;
  EXPECT_NEAR(r.collapse.estimate("alpha").value, 0.0, 0.01);
  // Nothing to collapse: the scatter hardly changes.
  EXPECT_NEAR(r.collapse.number("scatter_after"), r.collapse.number("scatter_before"),
              0.1 * r.collapse.number("scatter_before"));
}

TEST(Collapse, RefusesWithTooFewRuns) {
  TempDir tmp("tremor_test_collapse");
  const Laws laws;
  Point still;
  Point vibrated;
  vibrated.gamma = 10;
  vibrated.amplitude = 0.01;
  write_campaign(tmp.path(), {still, vibrated}, laws);
  std::ofstream(tmp.path() / "closure.toml") << "stale\n";
  CollapseCommand command;
  command.campaign_dir = tmp.path().string();
  command.json = true;
  ASSERT_EQ(collapse_command(command), 0);
  const CollapseResult r = run_collapse(tmp.path());
  const FrictionFits* f = fits_of(r, 0.5);
  ASSERT_NE(f, nullptr);
  EXPECT_FALSE(f->theta_power.ok);
  EXPECT_NE(f->theta_power.message.find("too few"), std::string::npos) << f->theta_power.message;
  EXPECT_TRUE(std::isnan(f->theta_power.estimate("b").value));
  EXPECT_FALSE(r.collapse.ok);
  EXPECT_NE(r.collapse.message.find("too few"), std::string::npos) << r.collapse.message;
  EXPECT_FALSE(r.T0.ok);
  EXPECT_TRUE(r.z0.ok);  // one run still gives a mean, with that run's fit error
  EXPECT_NEAR(r.z0.estimate("mean").value, 2.0, 0.1);
  EXPECT_GT(r.z0.estimate("mean").error, 0.0);
  EXPECT_FALSE(r.closure.ok);
  EXPECT_FALSE(fs::exists(tmp.path() / "closure.toml"));  // the stale one is gone
  const std::string json = read_text(tmp.path() / "collapse.json");
  EXPECT_NE(json.find("\"collapse\": {\"ok\": false"), std::string::npos);
  EXPECT_NE(json.find("\"closure\": {\"ok\": false"), std::string::npos);
}

TEST(Collapse, OnlyNoVibrationRunsLeaveAlphaUndetermined) {
  TempDir tmp("tremor_test_collapse");
  std::vector<Point> points;
  for (double I : {1e-4, 1e-3, 3e-3, 1e-2}) {
    Point p;
    p.I = I;
    points.push_back(p);
  }
  write_campaign(tmp.path(), points, Laws{});
  const CollapseResult r = run_collapse(tmp.path());
  EXPECT_TRUE(fits_of(r, 0.5)->theta_power.ok);
  EXPECT_FALSE(r.collapse.ok);
  EXPECT_NE(r.collapse.message.find("not determined"), std::string::npos) << r.collapse.message;
}

TEST(Collapse, NoisyNoVibrationRunsStillLeaveAlphaUndetermined) {
  // With 20% noise on Theta, ln Theta is far from a smooth function of ln I, yet the noise
  // carries no information on alpha: only vibrated runs do.
  TempDir tmp("tremor_test_collapse");
  Laws laws;
  laws.noise_theta = 0.2;
  std::vector<Point> points;
  for (double I : {1e-4, 3e-4, 1e-3, 3e-3, 1e-2}) {
    Point p;
    p.I = I;
    points.push_back(p);
  }
  Point one_vibrated;
  one_vibrated.gamma = 10;
  one_vibrated.amplitude = 0.01;
  points.push_back(one_vibrated);
  write_campaign(tmp.path(), points, laws);
  const CollapseResult r = run_collapse(tmp.path());
  EXPECT_GT(r.collapse.number("theta_independent_fraction"), 0.01);  // the old guard alone would pass
  EXPECT_FALSE(r.collapse.ok);
  EXPECT_DOUBLE_EQ(r.collapse.number("vibrated_runs"), 1.0);
  EXPECT_NE(r.collapse.message.find("alpha is not determined"), std::string::npos) << r.collapse.message;
  EXPECT_FALSE(r.closure.ok);
}

TEST(Collapse, StressFabricDeviationOverLowTheta) {
  TempDir tmp("tremor_test_collapse");
  Laws laws;
  laws.stress_fabric_factor = 0.95;
  write_campaign(tmp.path(), paper_like_points(), laws);
  const CollapseResult r = run_collapse(tmp.path());
  ASSERT_TRUE(r.stress_fabric.ok) << r.stress_fabric.message;
  EXPECT_NEAR(r.stress_fabric.estimate("mean_relative_deviation").value, -0.05, 1e-9);
  EXPECT_NEAR(r.stress_fabric.number("mean_absolute_relative_deviation"), 0.05, 1e-9);
  std::size_t low = 0;
  for (std::size_t i = 0; i < r.campaign.records.size(); ++i)
    low += r.selected[i] && r.campaign.records[i].theta.value < 0.1 ? 1 : 0;
  EXPECT_EQ(r.stress_fabric.number("count"), static_cast<double>(low));
  EXPECT_LT(low, r.campaign.records.size());
}

TEST(Collapse, IndexStatusFrictionColumnAndMissingAnalyses) {
  TempDir tmp("tremor_test_collapse");
  std::mt19937_64 rng(1);
  const Laws laws;
  Point a;
  a.write_run_h5 = false;  // friction from the index column
  a.friction = 0.1;
  write_point(tmp.path() / "a", a, laws, rng);
  Point b;
  write_point(tmp.path() / "b", b, laws, rng);
  fs::create_directories(tmp.path() / "c");  // done but never analysed
  std::ofstream(tmp.path() / "index.csv") << "point,dir,status,contact.friction\n"
                                          << "0,a,done,0.1\n1,b,done,0.5\n2,c,done,0.5\n3,d,pending,0.5\n"
                                          << "4,e,failed,0.5\n";
  const Campaign c = read_campaign(tmp.path().string());
  ASSERT_EQ(c.runs.size(), 2u);
  EXPECT_DOUBLE_EQ(c.runs[0].friction, 0.1);
  EXPECT_DOUBLE_EQ(c.runs[1].friction, 0.5);
  EXPECT_EQ(c.runs[1].point, "1");
  EXPECT_EQ(c.records.size(), 2u * 8u);  // bulk layers 1..8 (the paper's layers are among them)
  std::string notes;
  for (const std::string& n : c.notes) notes += n + "\n";
  EXPECT_NE(notes.find("point 2"), std::string::npos) << notes;
  EXPECT_NE(notes.find("pending"), std::string::npos) << notes;
  EXPECT_NE(notes.find("failed"), std::string::npos) << notes;
  // Without index.csv every subdirectory with analysis.h5 is a point.
  fs::remove(tmp.path() / "index.csv");
  EXPECT_THROW(read_campaign(tmp.path().string()), std::runtime_error);  // a: friction unknown now
  fs::remove_all(tmp.path() / "a");
  const Campaign d = read_campaign(tmp.path().string());
  ASSERT_EQ(d.runs.size(), 1u);
  EXPECT_EQ(d.runs[0].dir, "b");
  // A bad header is refused with the file named.
  std::ofstream(tmp.path() / "index.csv") << "dir,point,status\n";
  try {
    read_campaign(tmp.path().string());
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("index.csv"), std::string::npos) << e.what();
  }
}

// index.csv as `tremor sweep` writes a campaign whose point names hold commas, quotes and a
// line break (a `name` column, RFC 4180 quoted): read field for field, and a malformed row is
// refused naming the file and the line.
TEST(Collapse, QuotedFieldsOfTheIndex) {
  TempDir tmp("tremor_test_collapse");
  std::vector<Point> points = paper_like_points();
  points.resize(12);  // without and with vibration: few enough to stay fast
  points.erase(points.begin() + 4, points.begin() + 10);
  write_campaign(tmp.path(), points, Laws{});
  std::string index = "point,dir,status,drive.gamma,drive.amplitude,contact.friction,name\r\n";
  for (std::size_t i = 0; i < points.size(); ++i)
    index += fmt::format("{},p{},done,{},{},{},\"\"\"point {}, \"\"the\"\"\nname\"\"\"\r\n", i, i, points[i].gamma,
                         points[i].amplitude, points[i].friction, i);
  std::ofstream(tmp.path() / "index.csv", std::ios::binary) << index;
  const Campaign c = read_campaign(tmp.path().string());
  ASSERT_EQ(c.runs.size(), points.size());
  EXPECT_EQ(c.runs[3].point, "3");
  EXPECT_EQ(c.runs[3].dir, "p3");
  EXPECT_DOUBLE_EQ(c.runs[1].friction, 0.0);
  CollapseCommand command;  // what `tremor collapse DIR` runs
  command.campaign_dir = tmp.path().string();
  ASSERT_EQ(collapse_command(command), 0);

  std::ofstream(tmp.path() / "index.csv", std::ios::binary)
      << "point,dir,status,contact.friction,name\n0,p0,done,0.5,\"a, b\"\n1,p1,done,0.5,a, b\n";
  try {
    read_campaign(tmp.path().string());
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("index.csv:3: 6 fields, the header has 5"), std::string::npos) << e.what();
  }
  std::ofstream(tmp.path() / "index.csv", std::ios::binary)
      << "point,dir,status,contact.friction,name\n0,p0,done,0.5,\"a, b\n1,p1,done,0.5,c\n";
  try {
    read_campaign(tmp.path().string());
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("index.csv:2: unterminated quoted field"), std::string::npos) << e.what();
  }
}

TEST(Collapse, FrictionSelection) {
  TempDir tmp("tremor_test_collapse");
  write_campaign(tmp.path(), paper_like_points(), Laws{});
  CollapseSettings s;
  s.friction = 0.3;
  EXPECT_THROW(run_collapse(tmp.path(), s), ConfigError);
  s.friction = 0.0;
  const CollapseResult r = run_collapse(tmp.path(), s);
  EXPECT_DOUBLE_EQ(r.friction, 0.0);
  EXPECT_FALSE(r.T0.ok);  // no vibrated run with mu_g = 0
  EXPECT_FALSE(r.closure.ok);
}

TEST(Collapse, LogPolynomialFitWithErrorsInBothCoordinates) {
  // Exact power law: recovered to rounding; the error scale stays 1 for chi2/dof < 1.
  std::vector<Estimate> x, y;
  std::vector<std::size_t> run;
  for (int i = 0; i < 8; ++i) {
    const double I = std::pow(10.0, -4 + 0.4 * i);
    x.push_back({I, 0.01 * I});
    y.push_back({3.0 * std::pow(I, 1.25), 0.02 * 3.0 * std::pow(I, 1.25)});
    run.push_back(static_cast<std::size_t>(i));
  }
  const Summary s = fit_log_polynomial(x, y, run, 1);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_NEAR(s.estimate("b").value, 1.25, 1e-12);
  EXPECT_NEAR(s.estimate("c").value, 3.0, 1e-10);
  EXPECT_EQ(s.number("error_scale"), 1.0);
  // The x errors enter through the slope: sigma_ln = sqrt(0.02^2 + 1.25^2 0.01^2).
  const double sigma = std::sqrt(0.02 * 0.02 + 1.25 * 1.25 * 0.01 * 0.01);
  double sxx = 0, xm = 0;
  for (const Estimate& e : x) xm += std::log(e.value) / 8.0;
  for (const Estimate& e : x) sxx += (std::log(e.value) - xm) * (std::log(e.value) - xm);
  EXPECT_NEAR(s.estimate("b").error, sigma / std::sqrt(sxx), 1e-9);
  // All points from one run: refused.
  const Summary one = fit_log_polynomial(x, y, std::vector<std::size_t>(8, 0), 1);
  EXPECT_FALSE(one.ok);
  EXPECT_NE(one.message.find("1 runs"), std::string::npos) << one.message;
}

TEST(Collapse, PowerCrossoverFitRecoversItsLaw) {
  // ln mu = ln k + s0 ln I + (s1 - s0) ln(1 + I/I_c) - alpha ln Theta with 1% noise; 12 "runs"
  // of 8 records each, Theta varying independently of I within and across runs.
  const double k = 0.6, s0 = 0.25, s1 = 0.45, I_c = 3e-3, alpha = 0.2;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(0.0, 1.0);
  CollapseData d;
  for (std::size_t run = 0; run < 12; ++run) {
    for (int j = 0; j < 8; ++j) {
      const double ln_I = std::log(1e-5) + std::log(1e4) * (static_cast<double>(run) * 8.0 + j) / 95.0;
      const double ln_theta = std::log(1e-5) + 0.9 * static_cast<double>(run % 4) + 0.3 * j;
      const double ln_F = std::log(k) + s0 * ln_I + (s1 - s0) * std::log1p(std::exp(ln_I) / I_c);
      d.ln_I.push_back(ln_I);
      d.ln_theta.push_back(ln_theta);
      d.ln_q.push_back(ln_F - alpha * ln_theta + 0.01 * normal(rng));
      d.run.push_back(run);
      d.vibrated.push_back(run % 4 != 0 ? 1 : 0);
    }
  }
  const Summary s = fit_collapse_crossover(d, CollapseOptions{50, 1, analysis::nan});
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_NEAR(s.estimate("alpha").value, alpha, 0.01);
  EXPECT_NEAR(s.estimate("F_exponent_small").value, s0, 0.02);
  EXPECT_NEAR(s.estimate("F_exponent_large").value, s1, 0.03);
  EXPECT_NEAR(std::log(s.estimate("F_crossover_I").value / I_c), 0.0, 0.5);
  EXPECT_NEAR(std::log(s.estimate("F_prefactor").value / k), 0.0, 0.15);
  EXPECT_LT(s.number("scatter_after"), 0.012);
  EXPECT_GT(s.estimate("alpha").error, 0.0);  // from the bootstrap
  // The small-I exponent held: it is reported as held and the others still come out.
  const Summary held = fit_collapse_crossover(d, CollapseOptions{0, 1, analysis::nan}, 0.25);
  ASSERT_TRUE(held.ok) << held.message;
  EXPECT_DOUBLE_EQ(held.estimate("F_exponent_small").value, 0.25);
  EXPECT_NEAR(held.estimate("F_exponent_large").value, s1, 0.03);
  EXPECT_NEAR(held.estimate("alpha").value, alpha, 0.01);
}

TEST(Collapse, SlipFitAndTheVersionTwoClosureFile) {
  std::vector<double> slip, mu, theta;
  for (int i = 0; i < 6; ++i) {
    mu.push_back(0.1 + 0.05 * i);
    theta.push_back(1e-5 * std::pow(3.0, i % 4) * (1 + 0.1 * i));
    slip.push_back(std::exp(1.5 + 2.0 * std::log(mu.back()) + 0.7 * std::log(theta.back())));
  }
  const Summary s = fit_slip(slip, mu, theta);
  ASSERT_TRUE(s.ok) << s.message;
  EXPECT_NEAR(s.estimate("g0").value, 1.5, 1e-9);
  EXPECT_NEAR(s.estimate("g1").value, 2.0, 1e-9);
  EXPECT_NEAR(s.estimate("g2").value, 0.7, 1e-9);
  EXPECT_FALSE(fit_slip({1, 2, 3}, {0.1, 0.2, 0.3}, {1e-4, 1e-3, 1e-2}).ok);  // 3 runs: too few
  // With a ln Gamma term (the vibrated runs' law): 4 coefficients, 5 runs needed.
  std::vector<double> gamma, slip_v;
  for (int i = 0; i < 6; ++i) {
    gamma.push_back(std::pow(3.0, (i * 5) % 4));
    slip_v.push_back(std::exp(-2.5 + 0.1 * std::log(mu[i]) + 0.2 * std::log(theta[i]) + 0.25 * std::log(gamma[i])));
  }
  const Summary sv = fit_slip(slip_v, mu, theta, &gamma);
  ASSERT_TRUE(sv.ok) << sv.message;
  EXPECT_NEAR(sv.estimate("g0").value, -2.5, 1e-9);
  EXPECT_NEAR(sv.estimate("g1").value, 0.1, 1e-9);
  EXPECT_NEAR(sv.estimate("g2").value, 0.2, 1e-9);
  EXPECT_NEAR(sv.estimate("g3").value, 0.25, 1e-9);
  const std::vector<double> four(gamma.begin(), gamma.begin() + 4);
  EXPECT_FALSE(fit_slip({slip_v.begin(), slip_v.begin() + 4}, {mu.begin(), mu.begin() + 4},
                        {theta.begin(), theta.begin() + 4}, &four)
                   .ok);

  Closure c;
  c.ok = true;
  c.friction = 0.5;
  c.F_form = "power_crossover";
  c.alpha = 0.2;
  c.alpha_error = 0.01;
  c.F_prefactor = 0.6;
  c.F_exponent_small = 0.25;
  c.F_exponent_large = 0.45;
  c.F_crossover_I = 3e-3;
  c.I_range = {1e-5, 0.1};
  c.c = 0.2;
  c.c_error = 0.01;
  c.b = 1.5;
  c.b_error = 0.02;
  c.T0_prefactor = 0.02;
  c.T0_prefactor_error = 0.002;
  c.T0_exponent = 1.0;
  c.T0_exponent_error = 0.0;
  c.z0 = 2.0;
  c.z0_error = 0.1;
  c.has_slip = true;
  c.slip_bottom = {1.5, 2.0, 0.7};
  c.slip_top = {-2.0, 1.0, 0.1};
  const std::string text = format_closure(c, "campaign");
  EXPECT_NE(text.find("format_version = 2"), std::string::npos);
  const model::ClosureCalibration cal = model::parse_calibration(text, "closure.toml");
  EXPECT_EQ(cal.form, model::FrictionForm::power_crossover);
  EXPECT_DOUBLE_EQ(cal.F_crossover.crossover_I, 3e-3);
  EXPECT_DOUBLE_EQ(cal.F_crossover.exponent_large, 0.45);
  ASSERT_TRUE(cal.slip.has_value());
  EXPECT_DOUBLE_EQ(cal.slip->bottom[2], 0.7);
  EXPECT_DOUBLE_EQ(cal.slip->top[0], -2.0);
  // Without the version-2 features the file stays version 1, as before.
  c.F_form = "log_quadratic";
  c.F_coefficients = {-0.5, 0.25, 0.0};
  c.has_slip = false;
  EXPECT_NE(format_closure(c, "campaign").find("format_version = 1"), std::string::npos);
}

TEST(Collapse, WallRelationsAndTheClosureChoices) {
  TempDir tmp("tremor_test_collapse");
  write_campaign(tmp.path(), paper_like_points(), Laws{});
  CollapseSettings s;
  s.wall_form = "drive_power";
  s.T0_exponent = 1.0;
  s.F_form = "power_crossover";
  s.slip = true;
  s.bootstrap = 0;
  CollapseResult r = run_collapse(tmp.path(), s);
  // Theta0 = 0.8 Gamma A~ (T0 = 0.8 (A 2 pi f)^2): the drive-power fit finds m = q = 1.
  ASSERT_TRUE(r.theta0_drive.ok) << r.theta0_drive.message;
  EXPECT_NEAR(r.theta0_drive.estimate("gamma_exponent").value, 1.0, 0.02);
  EXPECT_NEAR(r.theta0_drive.estimate("amplitude_exponent").value, 1.0, 0.02);
  EXPECT_NEAR(r.theta0_drive.estimate("prefactor").value, 0.8, 0.05);
  // The velocity-power relation with s held at 1: k is the geometric mean of T0/x.
  ASSERT_TRUE(r.T0.ok) << r.T0.message;
  EXPECT_DOUBLE_EQ(r.T0.estimate("exponent").value, 1.0);
  EXPECT_NEAR(r.T0.estimate("prefactor").value, 0.8, 0.04);
  EXPECT_NEAR(r.T0.estimate("fitted_exponent").value, 1.0, 0.02);
  // These synthetic analyses have no u_x profile: no slip can be fitted, and --slip then
  // keeps closure.toml from being written, saying why.
  EXPECT_FALSE(r.slip_bottom.ok);
  EXPECT_FALSE(r.closure.ok);
  EXPECT_NE(r.closure.message.find("slip"), std::string::npos) << r.closure.message;
  s.slip = false;
  r = run_collapse(tmp.path(), s);
  ASSERT_TRUE(r.closure.ok) << r.closure.message;
  const model::ClosureCalibration cal = model::parse_calibration(format_closure(r.closure, "c"), "closure.toml");
  EXPECT_EQ(cal.format_version, 2);
  EXPECT_EQ(cal.form, model::FrictionForm::power_crossover);
  EXPECT_EQ(cal.wall_form, model::ClosureCalibration::WallForm::drive_power);
  const double theta0 = *model::wall_temperature(cal, 10.0, 0.01, 1e-3);
  EXPECT_NEAR(theta0 / (0.8 * 10.0 * 0.01), 1.0, 0.06);
}

TEST(Collapse, Theta0AgainstTheFitRangeAndTheWallLayer) {
  // Noise-free Theta = Theta0 exp(-z/z0): the exponential fit over every range gives back the
  // same Theta0 and z0, so the wall relations and the z0 mean do not depend on the range; the
  // layer next to the wall (centre z = 0.5) holds Theta0 exp(-0.5/z0).
  TempDir tmp("tremor_test_collapse");
  Laws laws;
  laws.noise_theta = laws.noise_mu = laws.noise_I = 0;
  std::vector<Point> points;
  for (const Point& p : paper_like_points())
    if (p.I == 1e-3) points.push_back(p);  // 2 without vibration, 12 vibrated (9 with Gamma >= 10)
  write_campaign(tmp.path(), points, laws);
  CollapseSettings s;
  s.bootstrap = 0;
  s.wall_gamma_min = 10;
  const CollapseResult r = run_collapse(tmp.path(), s);
  ASSERT_TRUE(r.theta0_ranges.ok) << r.theta0_ranges.message;
  const std::vector<double> z_min = r.theta0_ranges.array("z_min"), runs = r.theta0_ranges.array("runs");
  ASSERT_EQ(z_min.size(), 4u);
  for (std::size_t j = 0; j < z_min.size(); ++j) {
    EXPECT_EQ(runs[j], 9.0) << j;  // Gamma = 10, 30, 100 times 3 amplitudes
    EXPECT_NEAR(r.theta0_ranges.array("T0_exponent")[j], 1.0, 1e-9) << j;
    EXPECT_NEAR(r.theta0_ranges.array("gamma_exponent")[j], 1.0, 1e-9) << j;
    EXPECT_NEAR(r.theta0_ranges.array("amplitude_exponent")[j], 1.0, 1e-9) << j;
    EXPECT_NEAR(r.theta0_ranges.array("z0_mean")[j], 2.0, 1e-9) << j;
  }
  for (std::size_t i = 0; i < r.campaign.runs.size(); ++i) {
    const RunInfo& run = r.campaign.runs[i];
    EXPECT_DOUBLE_EQ(run.wall_layer_z, 0.5) << run.point;
    if (!run.vibrated) {
      EXPECT_TRUE(std::isnan(r.theta0_by_range[i][0])) << run.point;
      continue;
    }
    const double z0 = run.gamma >= 10 ? 2.0 : 1.4;
    EXPECT_NEAR(run.theta_wall_layer.value / run.theta0.value, std::exp(-0.5 / z0), 1e-9) << run.point;
    for (std::size_t j = 0; j < z_min.size(); ++j) {
      EXPECT_NEAR(r.theta0_by_range[i][j] / run.theta0.value, 1.0, 1e-9) << run.point;
      EXPECT_NEAR(r.z0_by_range[i][j], z0, 1e-9) << run.point;
    }
  }
  // The wall layer in place of Theta0: the same slope, the prefactor times exp(-0.5/z0).
  ASSERT_TRUE(r.theta0_wall_layer.ok) << r.theta0_wall_layer.message;
  EXPECT_NEAR(r.theta0_wall_layer.estimate("exponent").value, 1.0, 1e-9);
  EXPECT_NEAR(r.theta0_wall_layer.estimate("prefactor").value, 0.8 * std::exp(-0.25), 1e-9);
  EXPECT_NEAR(r.theta0_wall_layer.number("ratio_to_theta0_geometric_mean"), std::exp(-0.25), 1e-9);

  // --wall-values layer: the wall relations are fitted to the wall layer's Theta, the same
  // as theta0_wall_layer; fitted values need the temperature fit.
  CollapseSettings layer = s;
  layer.wall_values = "layer";
  const CollapseResult rl = run_collapse(tmp.path(), layer);
  ASSERT_TRUE(rl.T0.ok) << rl.T0.message;
  EXPECT_NEAR(rl.T0.estimate("exponent").value, 1.0, 1e-9);
  EXPECT_NEAR(rl.T0.estimate("prefactor").value, 0.8 * std::exp(-0.25), 1e-9);
  EXPECT_NE(rl.T0.message.find("layer"), std::string::npos) << rl.T0.message;
  for (std::size_t i = 0; i < rl.campaign.runs.size(); ++i) {
    if (rl.campaign.runs[i].vibrated) {
      EXPECT_DOUBLE_EQ(rl.wall_value[i], rl.campaign.runs[i].theta_wall_layer.value);
    }
  }
  CollapseSettings fitted = s;
  fitted.wall_values = "fitted";
  EXPECT_THROW(run_collapse(tmp.path(), fitted), ConfigError);
  fitted.wall_values = "extrapolated";
  EXPECT_THROW(run_collapse(tmp.path(), fitted), ConfigError);

  // A range with too few layers leaves that range without runs, not the others.
  CollapseSettings narrow = s;
  narrow.theta0_ranges = {{2.0, 8.0}, {4.0, 5.0}};
  const CollapseResult rn = run_collapse(tmp.path(), narrow);
  EXPECT_EQ(rn.theta0_ranges.array("runs")[0], 9.0);
  EXPECT_EQ(rn.theta0_ranges.array("runs")[1], 0.0);
  EXPECT_TRUE(std::isnan(rn.theta0_ranges.array("T0_exponent")[1]));

  // collapse.h5 and the JSON carry them.
  CollapseCommand command;
  command.campaign_dir = tmp.path().string();
  command.settings = s;
  command.theta0_ranges = {"1:4", "2.5:8"};
  ASSERT_EQ(collapse_command(command), 0);
  EXPECT_NEAR(h5_attribute(tmp.path() / "collapse.h5", "/walls/theta0_wall_layer", "exponent"), 1.0, 1e-9);
  const std::string json = read_text(tmp.path() / "collapse.json");
  EXPECT_NE(json.find("\"theta0_ranges\": [[1, 4], [2.5, 8]]"), std::string::npos);
  EXPECT_NE(json.find("\"Theta_wall_layer\""), std::string::npos);
  EXPECT_NE(json.find("\"Theta0_by_range\""), std::string::npos);
}

TEST(Collapse, Theta0RangeOptionIsChecked) {
  EXPECT_EQ(parse_theta0_range("2:8"), (std::array<double, 2>{2.0, 8.0}));
  EXPECT_EQ(parse_theta0_range("-0.5:1e1"), (std::array<double, 2>{-0.5, 10.0}));
  for (const char* bad : {"8:2", "2:2", "2", "a:3", "2:3x", ":3", "2:", "nan:3"}) {
    try {
      parse_theta0_range(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find("--theta0-ranges"), std::string::npos) << e.what();
    }
  }
}

TEST(Collapse, FrictionFromTheSceneOfAnOlderRun) {
  // Only contact.friction and contact.restitution are read from run.h5's scene: a key that a
  // newer scene check refuses (check.every = 0) does not make the point unreadable; a scene
  // without contact.friction is an error naming the key and the file.
  TempDir tmp("tremor_test_collapse");
  std::mt19937_64 rng(5);
  Point pt;
  pt.write_run_h5 = false;
  write_point(tmp.path() / "p0", pt, Laws{}, rng);
  auto write_scene = [&](const std::string& toml) {
    fs::remove(tmp.path() / "p0" / "run.h5");
    RunFileInfo info;
    info.parameters_toml = toml;
    info.tremor_version = "test";
    const RunFile run((tmp.path() / "p0" / "run.h5").string(), info);
  };
  write_scene("[contact]\nfriction = 0.3\nrestitution = 0.4\n[check]\nevery = 0\n");
  std::vector<Record> records;
  const RunInfo run = read_point(tmp.path().string(), "0", "p0", {}, records, 0);
  EXPECT_DOUBLE_EQ(run.friction, 0.3);
  EXPECT_DOUBLE_EQ(run.restitution, 0.4);
  write_scene("[contact]\nrestitution = 0.4\n");
  try {
    read_point(tmp.path().string(), "0", "p0", {}, records, 0);
    ADD_FAILURE() << "a scene without contact.friction was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("contact.friction"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("run.h5"), std::string::npos) << e.what();
  }
}
